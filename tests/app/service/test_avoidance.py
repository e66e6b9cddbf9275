""" "Avoid obstacles" on the seeded pick-and-place skill: a via-point the user put low before the
obstacle makes the motion cut its corner; the planner places one via-point that clears it,
stored like any other and removed by one undo."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from app.errors import ConflictError
from app.seed import seed_examples
from app.service import Studio
from app.service.avoidance import DEFAULT_MARGIN, REACH_STEPS
from app.sim.kinematics import solve_joint_trajectory
from app.sim.scene import Scene
from app.skills import ViaPointRecord
from app.store import Store
from vmp.exceptions import ConfigError

PHASES = np.linspace(1.0, 0.0, 400)
#: Where the user's via-point goes: 5 cm outside the obstacle's cover, low before it.
LOW = ViaPointRecord(phase=0.85, position=(0.42, -0.28, 0.82), source="drag")


@pytest.fixture
def studio(tmp_path: Path) -> Iterator[Studio]:
    store = Store(tmp_path / "s.db")
    studio = Studio(store, simulate=False)
    seed_examples(studio, train=False)
    yield studio
    studio.close()
    store.close()


def _skill(studio: Studio, name: str) -> int:
    return next(s.id for s in studio.skills.all() if s.name == name)


def _closest(studio: Studio, skill_id: int) -> float:
    """The skill's mean's closest approach [m] to the pick-and-place obstacle's cover."""
    positions = studio.skills.mean(skill_id, PHASES)[:, :3]
    return float(studio.avoidance.obstacles("pick_place").gaps(positions).min())


def test_placed_via_points_clear_the_obstacle_and_one_undo_removes_them(studio: Studio) -> None:
    skill = _skill(studio, "pick and place")
    assert _closest(studio, skill) > DEFAULT_MARGIN  # the demonstrations go over it
    user = studio.skills.add_via_point(skill, LOW)
    cutting = _closest(studio, skill)
    assert cutting < 0.0  # the motion now cuts the obstacle's corner

    result = studio.avoidance.avoid(skill)
    assert result.clear and result.gap_before == pytest.approx(cutting, abs=2e-3)
    assert len(result.via_points) >= 1 and result.gap_after >= DEFAULT_MARGIN
    assert _closest(studio, skill) >= DEFAULT_MARGIN - 1e-3  # on a finer grid than the planner's
    stored = studio.skills.via_points(skill)
    assert [v.id for v in stored if v.source == "drag"] == [user.id]  # the user's stays as it was
    assert stored[[v.id for v in stored].index(user.id)].position == user.position
    for placed in result.via_points:
        assert placed.source == "planner" and placed.mode == "elementary" and placed.orientation is None
        mean = studio.skills.mean(skill, [placed.phase])[0, :3]
        np.testing.assert_allclose(mean, placed.position, atol=1e-9)  # the motion passes through it

    assert [v.id for v in studio.skills.undo(skill)] == [user.id]  # one undo removes them all
    assert _closest(studio, skill) == pytest.approx(cutting)
    assert len(studio.skills.redo(skill)) == 1 + len(result.via_points)


def test_a_clear_motion_gets_no_via_point_and_no_change(studio: Studio) -> None:
    skill = _skill(studio, "pick and place")
    result = studio.avoidance.avoid(skill)
    assert result.clear and result.via_points == () and result.gap_before == result.gap_after
    with pytest.raises(ConflictError, match="nothing to undo"):
        studio.skills.undo(skill)


def test_what_cannot_be_avoided_is_refused_with_its_reason_and_changes_nothing(studio: Studio) -> None:
    skill = _skill(studio, "pick and place")
    inside = studio.skills.add_via_point(skill, ViaPointRecord(0.5, (0.42, -0.375, 0.88), source="drag"))
    with pytest.raises(
        ConflictError, match=rf"via-point {inside.id} at phase 0.500 lies -0.0\d\d m from an obstacle"
    ):
        studio.avoidance.avoid(skill)
    assert [v.id for v in studio.skills.via_points(skill)] == [inside.id]
    for margin in (-0.01, 0.6, float("nan")):
        with pytest.raises(ConfigError, match=r"margin must be a distance in \[0, 0.5\] m"):
            studio.avoidance.avoid(skill, margin)
    with pytest.raises(ConflictError, match="the scene has no obstacle"):
        studio.avoidance.avoid(_skill(studio, "reach to the gap"))
    with pytest.raises(ConflictError, match=r"obstacles are 3-D; skill .* moves in 2 dimensions"):
        studio.avoidance.avoid(_skill(studio, "hit ball"))


def test_the_arm_is_checked_along_the_new_motion_and_pulled_back_into_reach(studio: Studio) -> None:
    skill = _skill(studio, "pick and place")
    high = [
        ViaPointRecord(phase=0.65, position=(0.42, -0.30, 1.25), source="drag"),
        ViaPointRecord(phase=0.35, position=(0.42, -0.45, 1.25), source="drag"),
    ]
    users = studio.skills.add_via_points(skill, high)  # both reachable; the arc between them is not
    scene = Scene.load("pick_place")
    x = np.linspace(1.0, 0.0, REACH_STEPS)
    duration = studio.skills.get(skill).duration
    before = solve_joint_trajectory(scene, "right", studio.skills.mean(skill, x), (1.0 - x) * duration, x)
    assert not before.report.within_tolerance
    (span,) = before.report.out_of_reach
    assert 0.35 < span.last_phase <= span.first_phase < 0.65  # between the user's via-points

    result = studio.avoidance.avoid(skill)
    assert result.reach is not None and result.reach.within_tolerance, result.reach
    assert result.via_points and all(
        span.last_phase <= v.phase <= span.first_phase for v in result.via_points
    )
    after = solve_joint_trajectory(scene, "right", studio.skills.mean(skill, x), (1.0 - x) * duration, x)
    assert after.report.within_tolerance
    assert result.reach.min_manipulability > 0.0 and 0.0 <= result.reach.manipulability_phase <= 1.0
    assert [v.id for v in studio.skills.undo(skill)] == [v.id for v in users]


def test_a_via_point_out_of_reach_is_reported_and_left_to_the_user(studio: Studio) -> None:
    skill = _skill(studio, "pick and place")
    studio.skills.add_via_point(skill, ViaPointRecord(phase=0.45, position=(0.4, -0.38, 1.45), source="drag"))
    result = studio.avoidance.avoid(skill)
    assert result.reach is not None and not result.reach.within_tolerance
    assert result.via_points == () and "out of reach: phases" in result.reach.summary
