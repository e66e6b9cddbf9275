"""SkillTable: the skill sampled on a phase grid equals the skill's own mean and velocity."""

from __future__ import annotations

import numpy as np

from app.sim.skill_table import SkillTable
from tests.app.sim.test_controller import offset_pose, reaching_skill
from vmp import quaternion as quat
from vmp.taskspace import PoseViaPoint

HOME = np.array([0.3, -0.2, 1.0, 1.0, 0.0, 0.0, 0.0])


def test_table_matches_the_skill_between_grid_points() -> None:
    skill = reaching_skill(HOME, offset_pose(HOME, [0.10, 0.0, -0.10], [0.0, 0.3, 0.0]))
    skill.add_via_point(PoseViaPoint(0.4, position=skill.mean([0.4])[0, :3] + [0.0, 0.04, 0.0]))
    table = SkillTable(skill)
    x = np.random.default_rng(0).uniform(0.0, 1.0, 200)
    poses = np.array([table.pose(v) for v in x])
    velocities = np.array([table.velocity(v) for v in x])
    expected = skill.mean(x)
    assert np.abs(poses[:, :3] - expected[:, :3]).max() < 1e-7
    assert max(quat.geodesic_distance(p[3:], e[3:]) for p, e in zip(poses, expected, strict=True)) < 1e-6
    np.testing.assert_allclose(velocities, skill.velocity(x), atol=1e-4)
    np.testing.assert_allclose(table.pose(0.4)[:3], skill.mean([0.4])[0, :3], atol=1e-9)
    assert table.duration == skill.duration


def test_phase_outside_the_range_is_clipped() -> None:
    skill = reaching_skill(HOME, offset_pose(HOME, [0.10, 0.0, -0.10], [0.0, 0.3, 0.0]))
    table = SkillTable(skill)
    np.testing.assert_allclose(table.pose(-0.1), table.pose(0.0))
    np.testing.assert_allclose(table.pose(1.5), skill.mean([1.0])[0], atol=1e-12)
