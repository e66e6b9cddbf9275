"""Classic DMP (thesis eq. 2.12-2.22): reproduction, goal and time scaling, phase stopping, LWR."""

from __future__ import annotations

import numpy as np
import pytest
from movement_primitives.dmp import DMP as PeerDMP

from vmp.baselines import DMP, DmpBasis, DmpState, IncrementalLWR
from vmp.basis import SquaredExponentialBasis
from vmp.exceptions import (
    ConfigError,
    DemonstrationError,
    NonFiniteError,
    NotFittedError,
    PhaseRangeError,
    ShapeError,
)

DURATION = 1.5
# Max position error of a 50-kernel LWR fit replaying its demo (range about 3.5): measured 0.016.
REPRODUCTION_TOLERANCE = 0.02


def demonstration(n: int = 301) -> tuple[np.ndarray, np.ndarray]:
    """A 2-D rest-to-rest curve with min-jerk timing, (n,) times and (n, 2) positions."""
    t = np.linspace(0.0, DURATION, n)
    s = t / DURATION
    m = 10 * s**3 - 15 * s**4 + 6 * s**5
    return t, np.stack([0.5 * np.sin(np.pi * m) + m, np.cos(2 * np.pi * m) - 1 + 2 * m**2], axis=1)


@pytest.fixture
def fitted() -> DMP:
    return DMP(2).fit(*demonstration())


def test_reproduces_its_demonstration(fitted: DMP) -> None:
    t, y = demonstration()
    rollout = fitted.rollout(t)
    assert np.abs(rollout.y - y).max() < REPRODUCTION_TOLERANCE
    np.testing.assert_array_equal(rollout.y[0], y[0])
    np.testing.assert_allclose(rollout.x[[0, -1]], [1.0, 0.01])  # x(tau) = final_phase


def test_reaches_a_new_goal_and_starts_at_a_new_start(fitted: DMP) -> None:
    goal, start = np.array([1.3, 0.8]), np.array([-0.2, 0.1])
    fitted.set_goal(goal)
    fitted.set_start(start)
    rollout = fitted.rollout(np.linspace(0.0, 2 * DURATION, 601))
    np.testing.assert_array_equal(rollout.y[0], start)
    assert np.abs(rollout.y[-1] - goal).max() < 1e-3
    assert np.abs(rollout.yd[-1]).max() < 1e-2


def test_doubling_tau_gives_the_same_path_at_half_speed(fitted: DMP) -> None:
    normal = fitted.rollout(200)
    fitted.duration = 2 * DURATION
    slow = fitted.rollout(200)
    np.testing.assert_allclose(slow.t, 2 * normal.t, rtol=1e-12)
    np.testing.assert_allclose(slow.y, normal.y, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(slow.yd, normal.yd / 2, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(slow.ydd, normal.ydd / 4, rtol=1e-12, atol=1e-12)


def test_rollout_derivatives_match_finite_differences(fitted: DMP) -> None:
    rollout = fitted.rollout(3001)
    scale = np.abs(rollout.ydd).max()
    # measured 3.7e-7 and 4.0e-5 of the peak acceleration
    assert np.abs(np.gradient(rollout.y, rollout.t, axis=0) - rollout.yd)[1:-1].max() < 1e-6 * scale
    assert np.abs(np.gradient(rollout.yd, rollout.t, axis=0) - rollout.ydd)[1:-1].max() < 1e-4 * scale


def test_euler_converges_to_rk4(fitted: DMP) -> None:
    rk4 = fitted.rollout(301)
    assert np.abs(fitted.rollout(3001).y[::10] - rk4.y).max() < 1e-6  # measured 7.8e-8
    coarse = np.abs(fitted.rollout(301, integrator="euler").y - rk4.y).max()
    fine = np.abs(fitted.rollout(3001, integrator="euler").y[::10] - rk4.y).max()
    assert fine < coarse / 5 and fine < 5e-3


def test_matches_the_peer_library_qualitatively() -> None:
    t, y = demonstration()
    peer = PeerDMP(2, execution_time=DURATION, dt=t[1] - t[0], n_weights_per_dim=50)
    peer.imitate(t, y)
    peer_t, peer_y = peer.open_loop()
    ours = DMP(2).fit(t, y)
    # Both replay the demo; the peer (ridge regression, wide kernels) within 0.05 (measured 0.050).
    assert np.abs(peer_y[: t.size] - y).max() < 0.06
    assert np.abs(ours.rollout(peer_t[: t.size]).y - y).max() < REPRODUCTION_TOLERANCE
    goal = y[-1] + np.array([0.3, -0.2])
    peer.configure(goal_y=goal)
    ours.set_goal(goal)
    _, peer_long = peer.open_loop(run_t=2 * DURATION)
    ours_long = ours.rollout(np.linspace(0.0, 2 * DURATION, 601))
    assert np.abs(peer_long[-1] - goal).max() < 5e-3  # measured 3.0e-3
    assert np.abs(ours_long.y[-1] - goal).max() < 5e-3  # measured 2.3e-4


def test_stepping_without_error_reproduces_the_rollout(fitted: DMP) -> None:
    rollout = fitted.rollout(101)
    state = fitted.initial_state()
    for _ in range(100):
        state = fitted.step(state, rollout.t[1], y_actual=state.y + 5.0, alpha_error=0.0)
    np.testing.assert_allclose(state.y, rollout.y[-1], atol=1e-12)
    np.testing.assert_allclose(state.x, rollout.x[-1], rtol=1e-12)


def test_phase_stopping_slows_the_phase_by_eq_2_26(fitted: DMP) -> None:
    state = DmpState(0.6, np.array([0.4, 0.2]), np.array([0.1, 0.0]))
    dt, alpha_error, error = 0.01, 20.0, np.array([0.3, -0.4])  # ||error|| = 0.5
    free = fitted.step(state, dt)
    held = fitted.step(state, dt, y_actual=state.y + error, alpha_error=alpha_error)
    rate = fitted.alpha_x / (DURATION * (1.0 + alpha_error * 0.5))
    assert held.x == pytest.approx(0.6 * np.exp(-rate * dt), rel=1e-14)
    assert np.log(0.6 / held.x) / np.log(0.6 / free.x) == pytest.approx(1.0 / 11.0, rel=1e-12)


def test_basis_centres_sit_at_the_phases_of_evenly_spaced_times(fitted: DMP) -> None:
    basis = DmpBasis(12)
    np.testing.assert_allclose(basis.centres, fitted.phase(np.linspace(0.0, DURATION, 12)), rtol=1e-12)
    x, h = np.linspace(0.02, 0.98, 50), 1e-6
    for order in (1, 2):
        numeric = (basis(x + h, order - 1) - basis(x - h, order - 1)) / (2 * h)
        np.testing.assert_allclose(basis(x, order), numeric, atol=1e-6 * np.abs(numeric).max())


def test_incremental_lwr_equals_batch_lwr() -> None:
    basis = SquaredExponentialBasis(15, width=0.05)
    rng = np.random.default_rng(1)
    x = rng.uniform(0.0, 1.0, 400)
    f = np.stack([np.sin(6 * x), x**2], axis=1) + 0.01 * rng.standard_normal((400, 2))
    lwr = IncrementalLWR(basis, n_dims=2)
    for xi, fi in zip(x, f, strict=True):
        lwr.update(xi, fi)
    psi = basis(x)
    batch = psi.T @ f / psi.sum(axis=0)[:, None]  # eq. 2.18
    np.testing.assert_allclose(lwr.weights, batch, rtol=1e-10, atol=1e-10)
    np.testing.assert_allclose(lwr.predict(x), psi @ batch / psi.sum(axis=1, keepdims=True), atol=1e-10)


def test_incremental_lwr_with_prior_one_follows_eq_2_21_and_2_22() -> None:
    basis = SquaredExponentialBasis(8, width=0.1)
    x = np.linspace(0.0, 1.0, 60)
    f = np.cos(4 * x)
    w, p = np.zeros(8), np.ones(8)  # w_0 = 0, P_0 = 1
    for xi, fi in zip(x, f, strict=True):
        psi = basis(xi)[0]
        p = p / (1.0 + p * psi)  # eq. 2.21
        w = w + psi * p * (fi - w)  # eq. 2.22
    lwr = IncrementalLWR(basis, prior=1.0)
    lwr.update(x, f)  # one batch gives the same as the recursion
    np.testing.assert_allclose(lwr.weights[:, 0], w, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(lwr.kernel_mass, 1.0 / p, rtol=1e-12)


def test_goal_at_the_start_cannot_be_learned() -> None:
    t, y = demonstration()
    y[-1, 1] = y[0, 1]
    with pytest.raises(DemonstrationError, match=r"dimension 1: .* use BioDMP"):
        DMP(2).fit(t, y)


def test_bad_input_is_rejected(fitted: DMP) -> None:
    t, y = demonstration()
    with pytest.raises(NotFittedError, match="call fit"):
        DMP(2).rollout()
    with pytest.raises(NotFittedError, match="call fit"):
        DMP(2).set_goal([0.0, 0.0])
    with pytest.raises(NotFittedError, match="call fit"):
        DMP(2).duration = 2.0
    with pytest.raises(DemonstrationError, match="at least 2 samples, got 1"):
        DMP(2).fit(t[:1], y[:1])
    with pytest.raises(DemonstrationError, match="strictly increasing"):
        DMP(2).fit(t[::-1], y)
    with pytest.raises(NonFiniteError, match="nan"):
        DMP(2).fit(t, np.where(t[:, None] > 1.0, np.nan, y))
    with pytest.raises(ShapeError, match=r"\(n_steps, 3\)"):
        DMP(3).fit(t, y)
    with pytest.raises(ShapeError, match=r"goal must have shape \(2,\)"):
        fitted.set_goal([1.0, 2.0, 3.0])
    with pytest.raises(ConfigError, match="integrator must be one of"):
        fitted.rollout(10, integrator="leapfrog")
    with pytest.raises(ConfigError, match=r"strictly increasing, got t\[1\]=0.2 then 0.1"):
        fitted.rollout([0.0, 0.2, 0.1])
    with pytest.raises(ConfigError, match="at least 2 times, got 1"):
        fitted.rollout([0.3])
    with pytest.raises(ConfigError, match="number of samples >= 2"):
        fitted.rollout(1)
    with pytest.raises(ConfigError, match="final_phase must lie in"):
        DMP(2, final_phase=1.5)
    with pytest.raises(ConfigError, match="either basis or n_kernels"):
        DMP(2, 10, basis=DmpBasis(10))
    with pytest.raises(ConfigError, match="duration must be finite and > 0"):
        fitted.duration = -1.0
    with pytest.raises(ConfigError, match="dt must be finite and > 0"):
        fitted.step(fitted.initial_state(), 0.0)
    with pytest.raises(ShapeError, match=r"y_actual must have shape \(2,\)"):
        fitted.step(fitted.initial_state(), 0.01, y_actual=[1.0])
    with pytest.raises(PhaseRangeError, match=r"x must lie in \[0.0, 1.0\], got 1.5"):
        fitted.forcing([0.5, 1.5])
