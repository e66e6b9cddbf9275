"""Online re-planning (sec. 3.3.4) and phase stopping (eq. 2.26)."""

from __future__ import annotations

import numpy as np
import pytest

from vmp import VMP, LinearPhase, ViaPoint


@pytest.mark.parametrize("kind", ["minjerk", "optimized"])
def test_replanning_continues_without_a_jump(demos: list, kind: str) -> None:
    vmp = VMP(2, n_kernels=20, elementary=kind).fit(demos)
    x_now = 0.6
    y_now, v_now = vmp.mean([x_now])[0], vmp.velocity([x_now])[0]
    target = ViaPoint(0.3, [4.0, -2.0])  # e.g. the object moved
    vmp.replan(x_now, y_now, v_now, [target])
    np.testing.assert_allclose(vmp.mean([x_now])[0], y_now, atol=1e-9)
    np.testing.assert_allclose(vmp.velocity([x_now])[0], v_now, atol=1e-6 * (1 + np.abs(v_now).max()))
    np.testing.assert_allclose(vmp.mean([0.3])[0], target.y, atol=1e-9)
    np.testing.assert_allclose(vmp.mean([0.0])[0], vmp.goal, atol=1e-9)


def test_replanning_from_a_perturbed_state_and_again(demos: list) -> None:
    """The robot is off the plan (pushed): the remainder starts from where it really is."""
    vmp = VMP(2, n_kernels=20).fit(demos)
    y_now, v_now = vmp.mean([0.7])[0] + [0.3, -0.2], vmp.velocity([0.7])[0] * 0.5
    vmp.replan(0.7, y_now, v_now)
    np.testing.assert_allclose(vmp.mean([0.7])[0], y_now, atol=1e-9)
    np.testing.assert_allclose(vmp.velocity([0.7])[0], v_now, atol=1e-9)
    # A second re-planning replaces the first state.
    y_later = vmp.mean([0.5])[0]
    vmp.replan(0.5, y_later, vmp.velocity([0.5])[0], [ViaPoint(0.2, [1.0, 1.0])])
    assert [round(p.x, 6) for p, _ in vmp.via_points] == [0.5, 0.2]
    np.testing.assert_allclose(vmp.mean([0.5])[0], y_later, atol=1e-9)


def test_rejected_replanning_changes_nothing(demos: list) -> None:
    vmp = VMP(2, n_kernels=20).fit(demos)
    before = vmp.to_dict()
    with pytest.raises(Exception, match="ahead of x_now"):
        vmp.replan(0.5, [0.0, 0.0], None, [ViaPoint(0.8, [1.0, 1.0])])
    assert vmp.to_dict() == before


def test_phase_stopping_follows_equation_2_26() -> None:
    phase = LinearPhase(duration=2.0)
    assert phase.step(0.5, 0.01) == pytest.approx(0.5 - 0.01 / 2.0, abs=1e-15)
    # ||y~ - y|| = 0.4 with alpha_err = 10: the phase moves 5 times slower.
    assert phase.step(0.5, 0.01, tracking_error=0.4, alpha_error=10.0) == pytest.approx(
        0.5 - 0.001, abs=1e-15
    )
    held = 0.5
    for _ in range(100):  # a held-back robot makes the phase wait
        held = phase.step(held, 0.01, tracking_error=1e3, alpha_error=100.0)
    assert 0.5 - held < 1e-5
    assert phase.step(0.001, 0.1) == 0.0  # never below the goal


def test_auto_rule_band_and_density(demos: list) -> None:
    vmp = VMP(2, n_kernels=20).fit(demos)
    x = 0.5
    mean, std = vmp.mean([x])[0], vmp.std([x])[0]
    assert vmp.insertion_mode(ViaPoint(x, mean + 1.9 * std * [1, 0])) == "conditioning"
    assert vmp.insertion_mode(ViaPoint(x, mean + 2.1 * std * [1, 0])) == "elementary"
    wide = VMP(2, n_kernels=20, n_sigma=3.0).fit(demos)
    assert wide.insertion_mode(ViaPoint(x, mean + 2.1 * std * [1, 0])) == "conditioning"
    dense = VMP(2, n_kernels=20, auto_rule="density", density_threshold=1e-3).fit(demos)
    assert dense.insertion_mode(ViaPoint(x, mean)) == "conditioning"
    assert dense.insertion_mode(ViaPoint(x, mean + 50 * std)) == "elementary"


def test_outside_via_point_goes_elementary_and_its_variance_vanishes(demos: list) -> None:
    """Fig. 3.6: outside the band, h moves to the via-point, and the variance there is reduced."""
    vmp = VMP(2, n_kernels=20).fit(demos)
    goal = vmp.goal + np.array([3.0, 3.0])
    assert vmp.set_goal(goal) == "elementary"
    np.testing.assert_allclose(vmp.mean([0.0])[0], goal, atol=1e-12)
    np.testing.assert_allclose(vmp.std([0.0])[0], 0.0, atol=1e-12)
    assert vmp.std([0.5]).max() > 0.01  # elsewhere the learned variance stays
