"""The minimum-jerk progress and elementary trajectory of vmp.elementary: values, derivatives, segments."""

import numpy as np
import pytest

from vmp.elementary import Knot, MinJerkElementary, minimum_jerk
from vmp.exceptions import ConfigError


def test_polynomial_values_and_clipping() -> None:
    s = np.array([-0.5, 0.0, 0.25, 0.5, 1.0, 2.0])
    expected = np.array([0.0, 0.0, 10 / 64 - 15 / 256 + 6 / 1024, 0.5, 1.0, 1.0])
    np.testing.assert_allclose(minimum_jerk(s), expected, atol=1e-15)


def test_derivatives_match_finite_differences_and_rest_at_the_ends() -> None:
    s = np.linspace(0.01, 0.99, 50)
    h = 1e-6
    for order in (1, 2, 3):
        numeric = (minimum_jerk(s + h, order - 1) - minimum_jerk(s - h, order - 1)) / (2 * h)
        np.testing.assert_allclose(minimum_jerk(s, order), numeric, rtol=1e-5, atol=1e-5)
    for order in (1, 2):
        np.testing.assert_allclose(minimum_jerk(np.array([0.0, 1.0]), order), 0.0, atol=1e-12)
    np.testing.assert_array_equal(minimum_jerk(np.array([-1.0, 3.0]), 1), 0.0)


def test_shape_is_kept() -> None:
    assert minimum_jerk(np.zeros((4, 1))).shape == (4, 1)
    assert minimum_jerk(0.5).shape == ()


def test_bad_order_names_the_value() -> None:
    with pytest.raises(ConfigError, match="order must be 0, 1, 2 or 3, got 4"):
        minimum_jerk(0.5, 4)


@pytest.mark.parametrize("order", [0, 1, 2])
def test_a_grid_from_start_to_goal_gets_the_rows_of_the_same_phases_in_any_order(order: int) -> None:
    rng = np.random.default_rng(0)
    knots = [
        Knot(x, reference_velocity=rng.standard_normal(2), reference_acceleration=rng.standard_normal(2))
        for x in (1.0, 0.7, 0.4, 0.15, 0.0)
    ]
    elementary = MinJerkElementary(knots, 2)
    grid = np.concatenate([np.linspace(1.0, 0.0, 41), [0.7, 0.4, 0.15]])  # knots inside and repeated
    grid = np.sort(grid)[::-1]  # from start to goal: one slice per segment
    shuffled = rng.permutation(grid.size)
    b_grid, c_grid = elementary.design(grid, order)
    b_any, c_any = elementary.design(grid[shuffled], order)
    np.testing.assert_array_equal(b_grid[shuffled], b_any)
    np.testing.assert_array_equal(c_grid[shuffled], c_any)
