"""Skill values become world points and drag values keep the skill's dimensions (the band: test_band_tube.py)."""

from __future__ import annotations

import numpy as np
import pytest

from app.studio.drawing import PATH_HEIGHT, drag_value, drawable, to_points


def test_to_points_by_kind_and_dimension() -> None:
    poses = np.arange(14.0).reshape(2, 7)
    np.testing.assert_array_equal(to_points(poses, "taskspace"), poses[:, :3])
    path = np.array([[0.5, -0.2], [0.6, -0.1]])
    points = to_points(path, "position")
    assert points is not None
    np.testing.assert_array_equal(points[:, :2], path)
    np.testing.assert_array_equal(points[:, 2], PATH_HEIGHT)
    np.testing.assert_array_equal(to_points(np.ones((4, 3)), "position"), np.ones((4, 3)))
    assert to_points(np.ones((4, 5)), "position") is None
    assert drawable("taskspace", 3) and drawable("position", 2) and not drawable("position", 1)
    with pytest.raises(ValueError):
        to_points(np.ones(3), "position")


def test_drag_value_keeps_the_skill_dimensions() -> None:
    assert drag_value("taskspace", 3, [1, 2, 3]) == (1.0, 2.0, 3.0)
    assert drag_value("position", 2, [1, 2, PATH_HEIGHT]) == (1.0, 2.0)
