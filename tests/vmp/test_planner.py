"""The local via-point planner: it clears obstacles with the margin, through the VMP's own via-points."""

import numpy as np
import pytest

from vmp import VMP
from vmp.exceptions import ConfigError, ShapeError
from vmp.planner import Spheres, place_via_points


def _straight_vmp() -> VMP:
    """A 2-D VMP fitted on slightly bent demonstrations from (0, 0) to (10, 0)."""
    t = np.linspace(0.0, 1.0, 100)
    demos = [(t, np.column_stack([10 * t, a * np.sin(np.pi * t)])) for a in (-0.2, 0.0, 0.2)]
    return VMP(2, n_kernels=10, elementary="linear").fit(demos)


X = np.linspace(1.0, 0.0, 400)


def test_a_disc_on_the_path_is_cleared_with_the_margin_and_the_ends_stay() -> None:
    vmp = _straight_vmp()
    disc = Spheres(np.array([[5.0, 0.3]]), np.array([1.5]))
    assert disc.gaps(vmp.mean(X)).min() < 0  # the demonstrated motion runs through it
    plan = place_via_points(vmp, disc, margin=0.2)
    assert plan.clear and 1 <= len(plan.via_points) <= 6
    path = vmp.mean(X)
    assert disc.gaps(path).min() >= 0.2 and plan.min_gap == pytest.approx(
        disc.gaps(vmp.mean(np.linspace(1, 0, 200))).min()
    )
    np.testing.assert_allclose(path[[0, -1]], [[0.0, 0.0], [10.0, 0.0]], atol=1e-9)
    for via in plan.via_points:  # every placed via-point is on the VMP, and the mean passes through it
        assert any(np.isclose(p.x, via.x) for p, _ in vmp.via_points)
        np.testing.assert_allclose(vmp.mean(np.array([via.x]))[0], via.y, atol=1e-9)
    assert path[:, 1].min() < -1.0  # round the side it already passed (the centre is above the line)


def test_a_clear_path_gets_no_via_point() -> None:
    vmp = _straight_vmp()
    plan = place_via_points(vmp, Spheres(np.array([[5.0, 5.0]]), np.array([1.0])), margin=0.5)
    assert plan.clear and plan.via_points == () and vmp.via_points == []


def test_overlapping_discs_are_passed_round_as_one() -> None:
    vmp = _straight_vmp()
    discs = Spheres(np.array([[4.5, -0.8], [5.5, 0.8]]), np.array([1.2, 1.2]))
    plan = place_via_points(vmp, discs, margin=0.2)
    assert plan.clear and discs.gaps(vmp.mean(X)).min() >= 0.2


def test_bad_input_gets_a_specific_error() -> None:
    vmp = _straight_vmp()
    with pytest.raises(ConfigError, match=r"start or the goal is within the margin 0\.5"):
        place_via_points(vmp, Spheres(np.array([[0.0, 0.5]]), np.array([0.2])), margin=0.5)
    with pytest.raises(ShapeError, match="3-D but the VMP has 2 dims"):
        place_via_points(vmp, Spheres(np.zeros((1, 3)), np.array([1.0])), margin=0.5)
    with pytest.raises(ConfigError, match="radii must be > 0"):
        Spheres(np.zeros((1, 2)), np.array([0.0]))
    with pytest.raises(ShapeError, match="one radius per centre"):
        Spheres(np.zeros((2, 2)), np.array([1.0]))
    with pytest.raises(ConfigError, match="margin must be finite and >= 0, got -1"):
        place_via_points(vmp, Spheres(np.array([[5.0, 5.0]]), np.array([1.0])), margin=-1)
    with pytest.raises(ConfigError, match="max_via_points must be an integer >= 1, got 0"):
        place_via_points(vmp, Spheres(np.array([[5.0, 5.0]]), np.array([1.0])), margin=0.1, max_via_points=0)
