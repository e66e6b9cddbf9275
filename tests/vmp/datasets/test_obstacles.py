"""The random-obstacle generator and its success check (thesis sec. 4.4.2)."""

from __future__ import annotations

import numpy as np
import pytest

from vmp import VMP, ConfigError, ShapeError
from vmp.datasets.obstacles import ObstacleCheck, ObstacleWorld, line_trajectories, make_demos

WORLD = ObstacleWorld()


@pytest.fixture(scope="module")
def demos():
    return make_demos(WORLD, 60, rng=3)


def test_seeded_and_reproducible(demos) -> None:
    again = make_demos(WORLD, 60, rng=3)
    np.testing.assert_array_equal(demos.trajectories, again.trajectories)
    np.testing.assert_array_equal(demos.queries, again.queries)
    assert not np.array_equal(make_demos(WORLD, 5, rng=4).queries, demos.queries[:5])


def test_tasks_in_the_author_ranges(demos) -> None:
    centres, starts, goals = WORLD.split(demos.queries)
    assert demos.queries.shape == (60, 10)
    assert centres.min() >= -5 and centres.max() <= 5
    assert starts.min() >= -9 and starts.max() <= 0 and goals.min() >= 0 and goals.max() <= 9


def test_demos_join_start_and_goal_clear_of_the_drawn_discs(demos) -> None:
    _, starts, goals = WORLD.split(demos.queries)
    np.testing.assert_allclose(demos.trajectories[:, 0], starts, atol=1e-12)
    np.testing.assert_allclose(demos.trajectories[:, -1], goals, atol=1e-12)
    assert WORLD.gaps(demos.queries, demos.trajectories).min() >= WORLD.clearance
    assert np.abs(demos.trajectories).max() <= WORLD.workspace


def test_several_modes(demos) -> None:
    assert set(demos.modes.tolist()) == {-1, 0, 1}
    several = demos.feasible.sum(axis=1) > 1
    assert several.mean() > 0.5  # most tasks admit more than one mode
    assert len(set(demos.modes[several].tolist())) == 3  # and the demonstrator uses them all


def test_fast_formula_equals_mean_for_weights(demos) -> None:
    vmp = VMP(2, n_kernels=12, elementary="linear")
    weights = vmp.demo_weights(demos.as_demos()[:4])
    vmp.fit(demos.as_demos()[:4])
    _, starts, goals = WORLD.split(demos.queries[:4])
    fast = line_trajectories(vmp, starts, goals, weights, 50)
    for i in range(4):
        vmp.set_start(starts[i])
        vmp.set_goal(goals[i])
        reference = vmp.mean_for_weights(weights[i : i + 1], np.linspace(1, 0, 50))[0]
        np.testing.assert_allclose(fast[i], reference, rtol=0, atol=1e-12)


def test_demo_weights_reproduce_successful_paths(demos) -> None:
    vmp = VMP(2, n_kernels=15, elementary="linear")
    weights = vmp.demo_weights(demos.as_demos())
    check = ObstacleCheck(vmp, WORLD)
    assert np.abs(check.trajectories(demos.queries, weights) - demos.trajectories).max() < 0.02
    assert check(demos.queries, weights).all()


def test_check_on_hand_made_cases() -> None:
    vmp = VMP(2, n_kernels=10, elementary="linear")
    check = ObstacleCheck(vmp, WORLD)
    zero = np.zeros((2, 20))  # straight lines from start to goal
    clear = [8, 8, 8, -8, -8, 8, -5, -5, 5, 5]  # discs far from the diagonal
    blocked = [0, 0, 8, -8, -8, 8, -5, -5, 5, 5]  # a disc on the diagonal
    np.testing.assert_array_equal(check(np.array([clear, blocked], float), zero), [True, False])
    # horizontal line from x = -4.95 to 4.95: the 100 points are 0.1 apart, one at x = 0.05
    for offset, inside in ((1e-3, False), (-1e-3, True)):
        query = np.array([[0.05, 2.0 + offset, 8, -8, -8, 8, -4.95, 0, 4.95, 0]])
        assert check(query, zero[:1])[0] != inside


def test_check_rejects_leaving_the_workspace() -> None:
    vmp = VMP(2, n_kernels=10, elementary="linear")
    query = np.array([[8, 8, 8, -8, -8, 8, -5, -5, 5, 5]], float)
    bulge = np.tile(vmp.basis(np.array([0.5]))[0], 2)[None] / vmp.basis(np.array([0.5]))[0].sum()
    assert ObstacleCheck(vmp, WORLD)(query, 4.0 * bulge)[0]  # bends 4 off the diagonal
    assert not ObstacleCheck(vmp, WORLD)(query, 12.0 * bulge)[0]  # bends out of [-10, 10]^2


def test_errors_name_the_bad_value() -> None:
    with pytest.raises(ShapeError, match=r"\(m, 10\)"):
        WORLD.split(np.zeros((2, 9)))
    with pytest.raises(ConfigError, match="linear"):
        line_trajectories(VMP(2, n_kernels=5), np.zeros((1, 2)), np.ones((1, 2)), np.zeros((1, 10)), 5)
    with pytest.raises(ConfigError, match="mode_probabilities"):
        ObstacleWorld(mode_probabilities=(1.0, 0.0, 1.0))
