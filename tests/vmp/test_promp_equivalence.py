"""Trained with h = 0, VMP conditioning is ProMP conditioning (sec. 3.2.2), checked on the peer."""

from __future__ import annotations

import numpy as np
import pytest

from tests.vmp.conftest import wavy_demos
from vmp import VMP, ViaPoint

promp = pytest.importorskip("movement_primitives.promp")

N_KERNELS = 15


def peer_width(n_kernels: int) -> float:
    """Standard deviation of the peer's RBFs: variance h = -1 / (8 N^2 ln 0.7)."""
    return float(np.sqrt(-1.0 / (8.0 * n_kernels**2 * np.log(0.7))))


def promp_like_vmp(n_dims: int) -> VMP:
    """A VMP with h = 0 and the peer's normalised kernels (its time t in [0,1] is our 1 - x)."""
    return VMP(
        n_dims,
        n_kernels=N_KERNELS,
        elementary="zero",
        normalized_kernels=True,
        centre_low=1.0,
        centre_high=0.0,
        kernel_width=peer_width(N_KERNELS),
        regularization=1e-10,
    )


def same_time_demos(n_demos: int = 6) -> list[tuple[np.ndarray, np.ndarray]]:
    """Demos on one time grid t in [0, 1] (the peer learns on a shared grid)."""
    t = np.linspace(0.0, 1.0, 101)
    return [
        (t, np.stack([np.interp(t, tt / tt[-1], y[:, d]) for d in range(2)], 1))
        for tt, y in wavy_demos(n_demos)
    ]


def test_per_demo_weights_equal_the_peers() -> None:
    demos = same_time_demos()
    vmp = promp_like_vmp(2).fit(demos)
    peer = promp.ProMP(n_dims=2, n_weights_per_dim=N_KERNELS)
    peer_weights = np.stack([peer.weights(t.copy(), y, lmbda=1e-10) for t, y in demos])
    np.testing.assert_allclose(vmp.weight_mean, peer_weights.mean(axis=0), atol=1e-8)
    centred = peer_weights - peer_weights.mean(axis=0)
    np.testing.assert_allclose(vmp.weight_cov, centred.T @ centred / len(demos), atol=1e-8)


def test_conditioning_equals_peer_condition_position() -> None:
    demos = same_time_demos()
    vmp = promp_like_vmp(2).fit(demos)
    peer = promp.ProMP(n_dims=2, n_weights_per_dim=N_KERNELS)
    peer.from_weight_distribution(vmp.weight_mean.copy(), vmp.weight_cov.copy())
    t = np.linspace(0.0, 1.0, 201)
    x = 1.0 - t
    rng = np.random.default_rng(1)
    for t_star in (0.3, 0.55, 0.8):
        y_star = vmp.sample([1.0 - t_star], 1, rng=rng)[0, 0]  # a point the prior can explain
        y_cov = np.diag([1e-4, 4e-4])
        peer = peer.condition_position(y_star, y_cov=y_cov, t=t_star, t_max=1.0)
        mode = vmp.add_via_point(ViaPoint(1.0 - t_star, y_star, sigma=np.sqrt(np.diag(y_cov))))
        assert mode == "conditioning"
    np.testing.assert_allclose(vmp.mean(x), peer.mean_trajectory(t.copy()), atol=1e-8)
    np.testing.assert_allclose(vmp.std(x) ** 2, peer.var_trajectory(t.copy()), atol=1e-8)
