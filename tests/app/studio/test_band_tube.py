"""The uncertainty band's tube: rings about the mean, of radius 2 std across the path."""

from __future__ import annotations

import numpy as np
import pytest

from app.studio.drawing import BAND_SIGMAS, band_tube, path_tangents, tube

N_SIDES = 16


def rings(vertices: np.ndarray) -> np.ndarray:
    """(n, k, 3) the tube's vertices ring by ring."""
    return vertices.reshape(-1, N_SIDES, 3)


def test_rings_are_centred_on_the_mean_with_radius_two_sigma_across_a_straight_path() -> None:
    x = np.linspace(0.0, 0.4, 21)
    mean = np.column_stack([x, np.full_like(x, -0.1), np.full_like(x, 0.9)])
    std = np.column_stack([np.full_like(x, 0.5), 0.01 + 0.1 * x, np.full_like(x, 0.02)])
    band = band_tube(mean, std)
    expected = BAND_SIGMAS * np.maximum(std[:, 1], std[:, 2])  # the x spread lies along the path
    ring = rings(band.vertices)
    assert ring.shape == (21, N_SIDES, 3)
    np.testing.assert_allclose(band.radii, expected, rtol=0.0, atol=1e-9)
    np.testing.assert_allclose(
        np.linalg.norm(ring - mean[:, None], axis=2), expected[:, None] * np.ones(N_SIDES), atol=1e-9
    )
    np.testing.assert_allclose(ring.mean(axis=1), mean, atol=1e-9)
    np.testing.assert_allclose(
        ring[..., 0], mean[:, None, 0] * np.ones(N_SIDES), atol=1e-9
    )  # rings normal to x


def test_radius_is_the_largest_std_normal_to_a_curved_path() -> None:
    angle = np.linspace(0.0, np.pi, 61)
    centre = np.array([0.5, 0.0, 0.8])
    mean = centre + 0.2 * np.column_stack([np.cos(angle), np.sin(angle), np.zeros_like(angle)])
    rng = np.random.default_rng(3)
    std = rng.uniform(0.005, 0.05, size=(61, 3))
    band = band_tube(mean, std)
    # normal plane of a circle in x-y: the radial direction (cos, sin, 0) and z (no cross term)
    radial = np.cos(angle) ** 2 * std[:, 0] ** 2 + np.sin(angle) ** 2 * std[:, 1] ** 2
    tangent = path_tangents(mean)
    np.testing.assert_allclose(
        np.abs(tangent[1:-1, :2]), np.abs(np.column_stack([np.sin(angle), np.cos(angle)]))[1:-1], atol=2e-3
    )
    inner = slice(1, -1)  # the end tangents are one-sided differences, not the circle's exactly
    expected = BAND_SIGMAS * np.sqrt(np.maximum(radial, std[:, 2] ** 2))
    np.testing.assert_allclose(band.radii[inner], expected[inner], rtol=2e-3)
    ring = rings(band.vertices)
    np.testing.assert_allclose(
        np.linalg.norm(ring - mean[:, None], axis=2), band.radii[:, None] * np.ones(N_SIDES), atol=1e-9
    )
    np.testing.assert_allclose(ring.mean(axis=1), mean, atol=1e-9)
    np.testing.assert_allclose(np.einsum("nkd,nd->nk", ring - mean[:, None], tangent), 0.0, atol=1e-9)


def test_a_2d_path_has_no_z_spread_and_resting_ends_keep_their_rings() -> None:
    s = np.concatenate([np.zeros(5), np.linspace(0.0, 0.3, 11), np.full(5, 0.3)])  # at rest at both ends
    mean = np.column_stack([0.6 + s, np.full_like(s, -0.25), np.full_like(s, 0.805)])
    std = np.column_stack([np.full_like(s, 0.3), np.full_like(s, 0.04)])  # (x, y) of a 2-D skill
    band = band_tube(mean, std)
    assert np.isfinite(band.vertices).all()
    np.testing.assert_allclose(band.radii, BAND_SIGMAS * 0.04, atol=1e-9)
    np.testing.assert_allclose(path_tangents(mean), np.tile([1.0, 0.0, 0.0], (len(s), 1)), atol=1e-12)
    ring = rings(band.vertices)
    np.testing.assert_allclose(ring.mean(axis=1), mean, atol=1e-9)


def test_faces_join_consecutive_rings_all_round() -> None:
    n = 7
    mean = np.column_stack([np.linspace(0.0, 1.0, n), np.zeros(n), np.zeros(n)])
    mesh = tube(mean, np.full(n, 0.1), n_sides=N_SIDES)
    assert mesh.faces.shape == (2 * (n - 1) * N_SIDES, 3) and mesh.faces.dtype == np.uint32
    ring_of = mesh.faces // N_SIDES
    assert set(map(tuple, np.sort(ring_of, axis=1))) <= {(i, i, i + 1) for i in range(n - 1)} | {
        (i, i + 1, i + 1) for i in range(n - 1)
    }
    edges = {tuple(sorted((int(f[a]), int(f[b])))) for f in mesh.faces for a, b in ((0, 1), (1, 2), (0, 2))}
    around = {
        tuple(sorted((i * N_SIDES + j, i * N_SIDES + (j + 1) % N_SIDES)))
        for i in range(n)
        for j in range(N_SIDES)
    }
    assert around <= edges  # every ring is closed


def test_a_path_that_never_moves_gets_an_upright_tangent() -> None:
    still = np.tile([0.5, 0.0, 1.0], (4, 1))
    np.testing.assert_array_equal(path_tangents(still), np.tile([0.0, 0.0, 1.0], (4, 1)))
    mesh = band_tube(still, np.full((4, 3), 0.01))
    np.testing.assert_allclose(mesh.radii, 0.02, atol=1e-12)
    assert np.isfinite(mesh.vertices).all()


@pytest.mark.parametrize("n_steps", [1, 2])
def test_short_paths(n_steps: int) -> None:
    mean = np.column_stack([np.linspace(0.0, 0.1, n_steps), np.zeros(n_steps), np.zeros(n_steps)])
    mesh = band_tube(mean, np.full((n_steps, 3), 0.01))
    assert mesh.vertices.shape == (n_steps * N_SIDES, 3) and len(mesh.faces) == 2 * (n_steps - 1) * N_SIDES
