"""Bio-inspired DMP (thesis eq. 2.23) and the figure-eight problem of the classic DMP (fig. 2.2)."""

from __future__ import annotations

import numpy as np
import pytest

from vmp.baselines import DMP, BioDMP
from vmp.exceptions import DemonstrationError, NotFittedError

DURATION = 2.0
GAP = 0.01  # goal - start of the demonstrated figure eight in both dimensions


def figure_eight(gap: float = GAP, n: int = 401) -> tuple[np.ndarray, np.ndarray]:
    """A 2-D figure eight (size about 2 x 1) whose goal lies ``gap`` from its start."""
    t = np.linspace(0.0, DURATION, n)
    s = t / DURATION
    m = 10 * s**3 - 15 * s**4 + 6 * s**5
    phi = 2 * np.pi * m
    return t, np.stack([np.sin(phi) + gap * m, np.sin(phi) * np.cos(phi) + gap * m], axis=1)


def test_reproduces_its_demonstration() -> None:
    t, y = figure_eight()
    rollout = BioDMP(2).fit(t, y).rollout(t)
    assert np.abs(rollout.y - y).max() < 0.03  # measured 0.027, the same as the classic DMP


def test_small_goal_change_distorts_the_dmp_but_not_the_bio_dmp() -> None:
    t, y = figure_eight()
    deviation = {}
    for cls in (DMP, BioDMP):
        primitive = cls(2).fit(t, y)
        primitive.set_goal(y[-1] + np.array([0.05, 0.0]))
        deviation[cls] = np.abs(primitive.rollout(t).y - y).max()
    # The DMP's forcing term is scaled by (g - y0): 0.06 / 0.01 stretches x by 6 (measured 4.97).
    assert deviation[DMP] > 4.0
    # The bio-inspired attractor moves by (1 - x) * 0.05 only (measured 0.052).
    assert deviation[BioDMP] < 0.05 + 0.03
    assert deviation[DMP] > 50 * deviation[BioDMP]


def test_goal_on_the_other_side_mirrors_the_dmp_only() -> None:
    t, y = figure_eight()
    demo = y - y[0]
    for cls, sign in ((DMP, -1.0), (BioDMP, 1.0)):
        primitive = cls(2).fit(t, y)
        primitive.set_goal(y[0] - GAP)  # g - y0 changes sign
        shape = primitive.rollout(t).y - y[0]
        assert np.abs(shape - sign * demo).max() < 0.05  # measured 0.027 and 0.041
        assert sign * np.corrcoef(shape.ravel(), demo.ravel())[0, 1] > 0.999


def test_learns_a_closed_figure_eight_that_the_dmp_cannot() -> None:
    t, y = figure_eight(gap=0.0)
    with pytest.raises(DemonstrationError, match="goal equals its start"):
        DMP(2).fit(t, y)
    primitive = BioDMP(2).fit(t, y)
    assert np.abs(primitive.rollout(t).y - y).max() < 0.03
    goal = np.array([0.3, 0.0])
    primitive.set_goal(goal)
    settled = primitive.rollout(np.linspace(0.0, 2 * DURATION, 801))
    assert np.abs(settled.y[-1] - goal).max() < 1e-3  # measured 4.7e-4


def test_new_start_and_temporal_scaling() -> None:
    t, y = figure_eight()
    primitive = BioDMP(2).fit(t, y)
    shift = np.array([0.5, -0.5])
    primitive.set_start(y[0] + shift)
    moved = primitive.rollout(t)
    np.testing.assert_array_equal(moved.y[0], y[0] + shift)
    # The attractor moves by x * shift: the shape is translated, never rescaled (measured 0.50).
    assert np.abs(moved.y - y).max() < 0.5 + 0.03
    primitive.duration = 2 * DURATION
    slow = primitive.rollout(2 * t)
    np.testing.assert_allclose(slow.y, moved.y, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(slow.yd, moved.yd / 2, rtol=1e-12, atol=1e-12)


def test_bad_input_is_rejected() -> None:
    t, y = figure_eight()
    with pytest.raises(NotFittedError, match="BioDMP is not fitted"):
        BioDMP(2).initial_state()
    with pytest.raises(DemonstrationError, match="at least 2 samples"):
        BioDMP(2).fit(t[:1], y[:1])
