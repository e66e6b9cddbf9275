"""ProMP (thesis eq. 2.27-2.32): learning, conditioning and equivalence with movement_primitives."""

from __future__ import annotations

import numpy as np
import pytest
from movement_primitives.promp import ProMP as PeerProMP

from vmp.baselines import ProMP
from vmp.basis import SquaredExponentialBasis
from vmp.exceptions import (
    ConfigError,
    DemonstrationError,
    NonFiniteError,
    NotFittedError,
    PhaseRangeError,
    ShapeError,
    ViaPointError,
)
from vmp.viapoint import ViaPoint

N_KERNELS, LAMBDA = 10, 1e-6


def demonstrations(n_demos: int = 12, start: float = 0.0, duration: float = 1.0) -> list:
    """2-D demos with their own lengths (80, 85, ... samples) over ``[start, start + duration]``.

    Each dimension is a base shape plus random offset, slope and three sine modes.
    """
    rng = np.random.default_rng(0)
    demos = []
    for i in range(n_demos):
        t = np.linspace(start, start + duration, 80 + 5 * i)
        s = (t - start) / duration
        features = np.stack([np.ones_like(s), s, *(np.sin(k * np.pi * s) for k in (1, 2, 3))], axis=1)
        base = np.stack([np.sin(np.pi * s), np.cos(np.pi * s)], axis=1)
        demos.append((t, base + features @ (0.1 * rng.standard_normal((5, 2)))))
    return demos


def peer_basis() -> SquaredExponentialBasis:
    """Our phase x = 1 - t with the peer's normalised RBFs: centres linspace(0, 1) in t, variance h."""
    h = -1.0 / (8.0 * N_KERNELS**2 * np.log(0.7))
    return SquaredExponentialBasis(
        N_KERNELS, centre_low=1.0, centre_high=0.0, width=np.sqrt(h), normalized=True
    )


@pytest.fixture
def fitted() -> ProMP:
    return ProMP(2, basis=peer_basis(), regularization=LAMBDA).fit(demonstrations())


def test_weights_are_dimension_major_with_1_over_m_statistics(fitted: ProMP) -> None:
    weights = fitted.demo_weights
    assert weights.shape == (12, 2 * N_KERNELS)
    np.testing.assert_allclose(fitted.weight_mean, weights.mean(axis=0), atol=1e-14)
    np.testing.assert_allclose(fitted.weight_cov, np.cov(weights.T, bias=True), atol=1e-14)
    t, y = demonstrations()[0]
    psi = fitted.basis(1.0 - t)  # (n, N)
    ridge = np.linalg.solve(psi.T @ psi + LAMBDA * np.eye(N_KERNELS), psi.T @ y)  # eq. 2.30, (N, 2)
    for d in range(2):  # block d of a demo's weights is the regression of its dimension d
        np.testing.assert_allclose(weights[0, d * N_KERNELS : (d + 1) * N_KERNELS], ridge[:, d], atol=1e-10)


def test_each_demo_is_learned_on_its_own_phase() -> None:
    shifted = ProMP(2, N_KERNELS).fit(demonstrations(start=3.0, duration=2.5))
    reference = ProMP(2, N_KERNELS).fit(demonstrations())
    np.testing.assert_allclose(shifted.demo_weights, reference.demo_weights, atol=1e-9)
    assert shifted.duration == pytest.approx(2.5)


def test_velocities_are_basis_derivatives(fitted: ProMP) -> None:
    x, h = np.linspace(0.05, 0.95, 30), 1e-6
    numeric = (fitted.mean(x + h) - fitted.mean(x - h)) / (2 * h)
    np.testing.assert_allclose(fitted.mean(x, order=1), numeric, atol=1e-6)
    assert fitted.std(x, order=1).shape == (30, 2)


def test_conditioned_mean_passes_through_the_via_points(fitted: ProMP) -> None:
    x, y = [0.7, 0.3, 0.0], np.array([[0.5, 0.2], [0.9, -0.3], [0.1, -1.2]])
    conditioned = fitted.condition(x, y)
    assert np.abs(conditioned.mean(x) - y).max() < 1e-9
    assert conditioned.std(x).max() < 1e-6
    samples = conditioned.sample(x, 5, np.random.default_rng(2))
    assert samples.shape == (5, 3, 2)
    assert np.abs(samples - y).max() < 1e-6
    assert np.abs(fitted.mean(x) - y).max() > 0.05  # a new ProMP; the prior is unchanged


def test_soft_via_point_with_the_prior_std_moves_the_mean_halfway() -> None:
    one_dim = ProMP(1, N_KERNELS).fit([(t, y[:, 0]) for t, y in demonstrations()])
    prior, spread = one_dim.mean(0.5)[0, 0], one_dim.std(0.5)[0, 0]
    posterior = one_dim.condition(0.5, prior + 1.0, sigma=spread).mean(0.5)[0, 0]
    assert posterior == pytest.approx(prior + 0.5, abs=1e-12)


def test_via_point_with_phase_velocity(fitted: ProMP) -> None:
    value, slope = np.array([0.8, 0.1]), np.array([-1.0, 2.0])
    conditioned = fitted.condition_on([ViaPoint(0.4, value, phase_velocity=slope)])
    np.testing.assert_allclose(conditioned.mean(0.4)[0], value, atol=1e-9)
    np.testing.assert_allclose(conditioned.mean(0.4, order=1)[0], slope, atol=1e-8)


def test_matches_the_peer_promp() -> None:
    demos = demonstrations()
    ours = ProMP(2, basis=peer_basis(), regularization=LAMBDA).fit(demos)
    peer = PeerProMP(2, N_KERNELS)
    for (t, y), weights in zip(demos, ours.demo_weights, strict=True):
        np.testing.assert_allclose(peer.weights(t.copy(), y, lmbda=LAMBDA), weights, atol=1e-8)
    peer.from_weight_distribution(ours.weight_mean, ours.weight_cov)
    t = np.linspace(0.0, 1.0, 101)  # the peer divides t by max(t) in place: pass copies
    np.testing.assert_allclose(peer.mean_trajectory(t.copy()), ours.mean(1 - t), atol=1e-8)
    np.testing.assert_allclose(peer.var_trajectory(t.copy()), ours.std(1 - t) ** 2, atol=1e-8)
    np.testing.assert_allclose(peer.mean_velocities(t.copy()), -ours.mean(1 - t, order=1), atol=1e-8)
    # Hard via-point, then two soft ones at once against the peer's one-at-a-time conditioning.
    first, second = np.array([0.5, 0.2]), np.array([0.9, -0.3])
    peer_hard = peer.condition_position(first, t=0.4)
    np.testing.assert_allclose(
        peer_hard.mean_trajectory(t.copy()), ours.condition(0.6, first).mean(1 - t), atol=1e-8
    )
    noise = 0.01**2 * np.eye(2)
    peer_soft = peer.condition_position(first, y_cov=noise, t=0.4).condition_position(
        second, y_cov=noise, t=0.8
    )
    ours_soft = ours.condition([0.6, 0.2], [first, second], sigma=0.01)
    np.testing.assert_allclose(peer_soft.mean_trajectory(t.copy()), ours_soft.mean(1 - t), atol=1e-8)
    np.testing.assert_allclose(peer_soft.weight_cov, ours_soft.weight_cov, atol=1e-8)


def test_samples_follow_the_distribution(fitted: ProMP) -> None:
    x = np.linspace(0.0, 1.0, 7)
    samples = fitted.sample(x, 4000, np.random.default_rng(3))
    assert samples.shape == (4000, 7, 2)
    np.testing.assert_allclose(samples.mean(axis=0), fitted.mean(x), atol=0.02)
    np.testing.assert_allclose(samples.std(axis=0), fitted.std(x), rtol=0.1, atol=1e-3)


def test_one_demo_has_no_variance_for_via_points() -> None:
    single = ProMP(2, N_KERNELS).fit(demonstrations(1))
    assert single.std(np.linspace(0, 1, 5)).max() == 0.0
    with pytest.raises(ViaPointError, match="no variance"):
        single.condition(0.5, [3.0, 3.0])


def test_bad_input_is_rejected(fitted: ProMP) -> None:
    t, y = demonstrations(1)[0]
    with pytest.raises(NotFittedError, match="call fit"):
        ProMP(2).mean([0.5])
    with pytest.raises(NotFittedError, match="call fit"):
        ProMP(2).condition(0.5, [0.0, 0.0])
    with pytest.raises(DemonstrationError, match="demo 1 must have at least 2 samples, got 1"):
        ProMP(2).fit([(t, y), (t[:1], y[:1])])
    with pytest.raises(DemonstrationError, match="strictly increasing"):
        ProMP(2).fit([(t[::-1], y)])
    with pytest.raises(DemonstrationError, match="at least one"):
        ProMP(2).fit([])
    with pytest.raises(NonFiniteError, match="nan"):
        ProMP(2).fit([(t, np.full_like(y, np.nan))])
    with pytest.raises(ShapeError, match=r"\(n_steps, 3\)"):
        ProMP(3).fit([(t, y)])
    with pytest.raises(PhaseRangeError, match=r"x must lie in \[0.0, 1.0\], got -0.2"):
        fitted.mean([0.5, -0.2])
    with pytest.raises(PhaseRangeError, match=r"got 1\.3"):
        fitted.condition(1.3, [0.0, 0.0])
    with pytest.raises(ShapeError, match=r"y must have shape \(2, 2\)"):
        fitted.condition([0.2, 0.4], [0.0, 0.0, 1.0])
    with pytest.raises(ShapeError, match="sigma must broadcast"):
        fitted.condition([0.2, 0.4], [[0.0, 0.0], [1.0, 1.0]], sigma=[0.1, 0.1, 0.1])
    with pytest.raises(ConfigError, match="via-point sigma must be >= 0"):
        fitted.condition(0.2, [0.0, 0.0], sigma=-1.0)
    with pytest.raises(ConfigError, match=r"numpy\.random\.Generator"):
        fitted.sample([0.5], 3, np.random.RandomState(0))  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match="either basis or n_kernels"):
        ProMP(2, 10, basis=peer_basis())
    with pytest.raises(ConfigError, match="regularization must be finite and >= 0"):
        ProMP(2, regularization=-1.0)
