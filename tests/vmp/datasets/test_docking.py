"""The docking generator and its success check (thesis sec. 4.4.3)."""

from __future__ import annotations

import numpy as np
import pytest

from vmp import VMP, ConfigError, ShapeError
from vmp.datasets.docking import DockingCheck, DockingWorld, make_demos

WORLD = DockingWorld()


@pytest.fixture(scope="module")
def demos():
    return make_demos(WORLD, 80, rng=5)


def _query(start, a_s, goal, a_g) -> np.ndarray:
    return np.array([[*start, np.cos(a_s), np.sin(a_s), *goal, np.cos(a_g), np.sin(a_g)]])


def test_seeded_and_reproducible(demos) -> None:
    np.testing.assert_array_equal(make_demos(WORLD, 80, rng=5).trajectories, demos.trajectories)
    assert not np.array_equal(make_demos(WORLD, 3, rng=6).queries, demos.queries[:3])


def test_demos_dock_without_touching_a_wall(demos) -> None:
    c_s, _, c_g, _ = WORLD.split(demos.queries)
    assert c_s.min() >= 0 and c_s.max() <= 1 and c_g.min() >= 11 and c_g.max() <= 20
    np.testing.assert_allclose(demos.trajectories[:, 0], c_s, atol=1e-9)
    np.testing.assert_allclose(demos.trajectories[:, -1], c_g, atol=1e-9)
    assert (
        WORLD.wall_distance(demos.queries, demos.trajectories).min()
        > WORLD.wall_thickness / 2 + WORLD.clearance
    )
    assert WORLD.success(demos.queries, demos.trajectories).all()


def test_demos_leave_and_enter_through_the_openings(demos) -> None:
    _, a_s, _, a_g = WORLD.split(demos.queries)
    out = demos.trajectories[:, 5] - demos.trajectories[:, 0]
    into = demos.trajectories[:, -1] - demos.trajectories[:, -6]
    assert (out[:, 0] * np.cos(a_s) + out[:, 1] * np.sin(a_s) > 0.9 * np.linalg.norm(out, axis=1)).all()
    assert (into[:, 0] * np.cos(a_g) + into[:, 1] * np.sin(a_g) < -0.9 * np.linalg.norm(into, axis=1)).all()


def test_both_ways_round_each_station(demos) -> None:
    for column in (0, 1):
        assert set(demos.sides[:, column].tolist()) == {-1, 0, 1}
    behind = make_demos(WORLD, 40, rng=7)
    # start opening facing away from the goal: both ways round are demonstrated
    _, a_s, _, _ = WORLD.split(behind.queries)
    away = np.abs(np.angle(np.exp(1j * (a_s - np.pi / 4)))) > 2.5
    assert set(behind.sides[away, 0].tolist()) == {-1, 1}


def test_walls_form_a_u_open_along_the_heading_round_a_deep_docking_point() -> None:
    walls = WORLD.walls(np.zeros((1, 2)), np.zeros(1))[0]  # heading +x, docking point at the origin
    np.testing.assert_allclose(walls[0], [[-0.75, -1.5], [-0.75, 1.5]])  # back wall, 0.75 behind
    assert walls[:, :, 0].max() == pytest.approx(2.75) and np.abs(walls[:, :, 1]).max() == pytest.approx(1.5)


def test_check_on_hand_made_cases() -> None:
    vmp = VMP(2, n_kernels=10, elementary="linear")
    check = DockingCheck(vmp, WORLD)
    line = np.zeros((1, 20))  # the straight line between the centres
    q = _query((0.5, 0.5), np.pi / 4, (15.5, 15.5), -3 * np.pi / 4)  # openings face each other
    assert check(q, line)[0]
    assert not check(_query((0.5, 0.5), -3 * np.pi / 4, (15.5, 15.5), -3 * np.pi / 4), line)[
        0
    ]  # through back wall
    assert not check(_query((0.5, 0.5), np.pi / 4, (15.5, 15.5), np.pi / 4), line)[0]
    # a straight path along y = 0 crosses a thin side wall between two samples
    y = np.stack([np.linspace(0, 10, 3), np.zeros(3)], axis=1)[None]
    side_on = _query((0, 0), 0.0, (5, 0), np.pi / 2)
    assert WORLD.wall_distance(side_on, y)[0] == 0.0
    assert not WORLD.success(side_on, y)[0]
    far_end = _query((0, 0), 0.0, (10, 0), np.pi)
    assert WORLD.success(far_end, y)[0]
    short = y.copy()
    short[0, -1, 0] -= 1.1  # the end 1.1 before the centre
    assert not WORLD.success(far_end, short)[0]


def test_errors_name_the_bad_value() -> None:
    with pytest.raises(ShapeError, match=r"\(m, 8\)"):
        WORLD.split(np.zeros((1, 6)))
    with pytest.raises(ConfigError, match="depth"):
        DockingWorld(depth=0.5)  # the clearance from the back wall could never be kept
    with pytest.raises(ConfigError, match="2 dims"):
        DockingCheck(VMP(3, n_kernels=5, elementary="linear"), WORLD)
