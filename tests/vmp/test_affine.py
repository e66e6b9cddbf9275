"""The compiled VMP's block algebra against dense Gaussian conditioning of the stacked z."""

from __future__ import annotations

import numpy as np
import pytest

from vmp import gaussian
from vmp.affine import Observation
from vmp.viapoint import ViaPoint
from vmp.vmp import VMP

X = np.linspace(1.0, 0.0, 201)


def bumpy_demos(n_demos: int = 20, n_dims: int = 3, seed: int = 0) -> list[tuple[np.ndarray, np.ndarray]]:
    """Demos whose shapes vary in many directions: two bumps of random height, centre, width per dim."""
    rng = np.random.default_rng(seed)
    demos = []
    for _ in range(n_demos):
        t = np.linspace(0.0, rng.uniform(1.5, 2.5), int(rng.integers(80, 160)))
        s = (t / t[-1])[:, None]
        height, centre = rng.normal(0.0, 0.2, (2, 1, n_dims)), rng.uniform(0.25, 0.75, (2, 1, n_dims))
        bumps = height * np.exp(-0.5 * ((s - centre) / rng.uniform(0.1, 0.25, (2, 1, n_dims))) ** 2)
        demos.append((t, s * np.arange(1, n_dims + 1) + np.sin(np.pi * s) * bumps.sum(axis=0)))
    return demos


def dense_reference(model: VMP, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Mean (n, D) and variance (n, D) at x by conditioning vec(z) with full matrices.

    The observation of each conditioning via-point is built as kron(I_D, R(x_j)), the targets
    minus the affine offset, the noise from the via-points' sigmas: no block structure used.
    """
    compiled = model._compiled()
    frame = compiled.frame
    prior = frame.prior
    n_dims, width, n_kernels = model.n_dims, frame.width, model.config.n_kernels
    mean = prior.mean.T.ravel()  # vec(z), dimension-major
    cov = prior.cov
    points = [p for p, mode in model._points.values() if mode == "conditioning"]
    if points:
        xs = np.array([p.x for p in points])
        c, joined, rows = frame.design.at(xs)
        observation = np.kron(np.eye(n_dims), rows)  # (D J, D W), rows (d, j)
        offset = c + joined[:, n_kernels:] @ compiled.u  # (J, D)
        value = (np.array([p.y for p in points]) - offset).T.ravel()
        noise = (np.array([p.sigma for p in points]) ** 2).T.ravel()
        mean, cov = gaussian.condition(mean, cov, observation, value, noise)
    c, joined, rows = frame.design.at(x)
    offset = c + joined[:, n_kernels:] @ compiled.u
    z = mean.reshape(n_dims, width)
    out_mean = offset + (rows @ z.T)
    blocks = cov.reshape(n_dims, width, n_dims, width)
    variance = np.stack(
        [np.einsum("nw,wv,nv->n", rows, blocks[d, :, d], rows) for d in range(n_dims)], axis=1
    )
    return out_mean, variance


@pytest.mark.parametrize("start_sigma", [0.0, 0.05])
def test_conditioning_equals_the_dense_solve_with_hard_and_soft_knots(start_sigma: float) -> None:
    model = VMP(3, n_kernels=12).fit(bumpy_demos())
    model.set_start(model.start, sigma=start_sigma)
    xs = np.array([0.7, 0.45, 0.2])
    targets = model.sample(xs, 1, rng=4)[0]  # on the learned distribution: every target can be met
    model.add_via_points(
        [ViaPoint(xs[0], targets[0]), ViaPoint(xs[1], targets[1], 0.02), ViaPoint(xs[2], targets[2])],
        mode="conditioning",
    )
    mean, variance = dense_reference(model, X)
    np.testing.assert_allclose(model.mean(X), mean, rtol=0, atol=1e-10)
    np.testing.assert_allclose(model.std(X) ** 2, variance, rtol=0, atol=1e-10)


def test_one_by_one_and_in_one_call_give_the_same_model() -> None:
    demos = bumpy_demos()
    xs = [0.75, 0.5, 0.25]
    reference = VMP(3, n_kernels=12).fit(demos)
    values = 0.5 * (reference.mean(xs) + reference.sample(xs, 1, rng=5)[0])  # on it, inside the band
    points = [ViaPoint(x, y) for x, y in zip(xs, values, strict=True)]
    together = VMP(3, n_kernels=12).fit(demos)
    assert together.add_via_points(points) == ["conditioning"] * 3
    apart = VMP(3, n_kernels=12).fit(demos)
    for point in points:  # each solve's observation extends the one before by the new phase
        apart.add_via_point(point)
    np.testing.assert_allclose(apart.mean(X), together.mean(X), rtol=0, atol=1e-12)
    np.testing.assert_allclose(apart.std(X) ** 2, together.std(X) ** 2, rtol=0, atol=1e-12)
    np.testing.assert_allclose(together.mean(xs), values, rtol=0, atol=1e-10)


@pytest.mark.parametrize("start_sigma", [0.0, 0.05])
def test_an_observation_extended_by_a_phase_equals_the_one_observed_at_once(start_sigma: float) -> None:
    """Via-points added one by one: the solve at J phases extends the one at J - 1 by the new phase."""
    model = VMP(3, n_kernels=12).fit(bumpy_demos())
    model.set_start(model.start, sigma=start_sigma)  # soft knots: observed anew, not extended
    prior = model._base_model().frame.prior
    xs = np.array([0.75, 0.5, 0.25])
    for count in range(1, xs.size + 1):  # as add_via_point asks: the new phase, then all so far
        prior.observation(xs[count - 1 : count])
        extended = prior.observation(xs[:count])
    fresh = prior._observe(xs)
    for name in Observation.__slots__:
        np.testing.assert_allclose(
            getattr(extended, name), getattr(fresh, name), rtol=0, atol=1e-14, err_msg=name
        )
    assert extended.innovation.shape == (3 * xs.size, 3 * xs.size)
