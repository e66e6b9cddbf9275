"""The task-space VMP: pose via-points on one phase, parts left free stay untouched."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from tests.vmp.test_orientation import orientation_demos
from vmp import quaternion as quat
from vmp.exceptions import QuaternionError, ShapeError, ViaPointError
from vmp.taskspace import PoseViaPoint, TaskSpaceVMP

X = np.linspace(1.0, 0.0, 401)


def pose_demos(n_demos: int = 6) -> list[tuple[np.ndarray, np.ndarray]]:
    """Orientation demos with positions along a bent line, sharing the time stamps."""
    demos = []
    rng = np.random.default_rng(11)
    for t, q in orientation_demos(n_demos):
        s = t / t[-1]
        bend = 0.1 * rng.standard_normal(3)
        position = np.outer(s, [0.4, -0.2, 0.3]) + np.outer(np.sin(np.pi * s), bend) + [0.5, 0.0, 0.2]
        demos.append((t, np.hstack([position, q])))
    return demos


@pytest.fixture
def model() -> TaskSpaceVMP:
    return TaskSpaceVMP(n_kernels=20).fit(pose_demos())


def position_error(model: TaskSpaceVMP, x: np.ndarray, position: np.ndarray) -> float:
    return float(np.max(np.abs(model.mean(x)[:, :3] - position)))


def orientation_error(model: TaskSpaceVMP, x: np.ndarray, orientation: np.ndarray) -> float:
    return float(np.max(quat.geodesic_distance(model.mean(x)[:, 3:], orientation)))


@pytest.mark.parametrize(("elementary", "progress"), [("minjerk", "quintic"), ("linear", "linear")])
def test_pose_via_points_are_met(elementary: str, progress: str) -> None:
    model = TaskSpaceVMP(elementary=elementary, progress=progress).fit(pose_demos())
    start = np.array([0.3, 0.1, 0.0, *quat.exp([0.0, 0.4, 0.0])])
    goal = np.array([1.0, -0.5, 0.6, *quat.exp([1.0, 0.0, 1.0])])
    model.set_start_pose(start)
    model.set_goal_pose(goal)
    middle = PoseViaPoint(0.5, position=[0.2, 0.9, -0.3], orientation=quat.exp([2.5, 0.0, 0.0]))
    assert model.add_via_point(middle, mode="elementary") == {
        "position": "elementary",
        "orientation": "elementary",
    }
    x = np.array([1.0, 0.5, 0.0])
    wanted = np.stack([start, np.hstack([middle.position, middle.orientation]), goal])
    assert position_error(model, x, wanted[:, :3]) < 1e-9
    assert orientation_error(model, x, wanted[:, 3:]) < 1e-9
    samples = model.sample(x, 20, rng=0)
    assert samples.shape == (20, 3, 7)
    assert np.max(np.abs(samples[..., :3] - wanted[None, :, :3])) < 1e-9
    assert np.max(quat.geodesic_distance(samples[..., 3:], wanted[None, :, 3:])) < 1e-9
    np.testing.assert_allclose(model.std(x), 0.0, atol=1e-9)
    assert [p.x for p in model.via_points] == [1.0, 0.5, 0.0]


def test_constraining_position_only_leaves_the_orientation_unchanged(model: TaskSpaceVMP) -> None:
    before = model.mean(X)
    used = model.add_via_point(PoseViaPoint(0.4, position=[2.0, 2.0, 2.0]))
    assert used == {"position": "elementary"}
    after = model.mean(X)
    np.testing.assert_array_equal(after[:, 3:], before[:, 3:])
    assert position_error(model, np.array([0.4]), np.array([[2.0, 2.0, 2.0]])) < 1e-9
    assert np.max(np.abs(after[:, :3] - before[:, :3])) > 0.5


def test_constraining_orientation_only_leaves_the_position_unchanged(model: TaskSpaceVMP) -> None:
    before = model.mean(X)
    target = quat.exp([0.0, 0.0, 2.0])
    assert model.add_via_point(PoseViaPoint(0.6, orientation=target)) == {"orientation": "elementary"}
    after = model.mean(X)
    np.testing.assert_array_equal(after[:, :3], before[:, :3])
    assert orientation_error(model, np.array([0.6]), target[None]) < 1e-9
    removed = model.remove_via_point(0.6)
    assert removed.position is None and np.array_equal(removed.orientation, target)
    np.testing.assert_array_equal(model.mean(X), before)


def test_velocity_and_std_stack_both_parts(model: TaskSpaceVMP) -> None:
    x = np.linspace(0.95, 0.05, 7)
    velocity = model.velocity(x)
    assert velocity.shape == (7, 6)
    np.testing.assert_array_equal(velocity[:, :3], model.position.velocity(x))
    np.testing.assert_array_equal(velocity[:, 3:], model.orientation.angular_velocity(x))
    # Linear velocity in time against a central difference of the mean in time.
    t = (1.0 - x) * model.duration
    step = 1e-6
    ahead = model.mean(1.0 - (t + step) / model.duration)[:, :3]
    behind = model.mean(1.0 - (t - step) / model.duration)[:, :3]
    np.testing.assert_allclose(velocity[:, :3], (ahead - behind) / (2 * step), atol=1e-6)
    np.testing.assert_array_equal(
        model.velocity(x, time=False)[:, 3:], model.orientation.angular_velocity(x, False)
    )
    assert model.std(x).shape == (7, 6)
    assert model.orientation.duration == model.position.duration == model.duration


def test_failed_orientation_leaves_the_position_unchanged() -> None:
    model = TaskSpaceVMP().fit(pose_demos(1))  # one demo: no variance to condition on
    model.add_via_point(PoseViaPoint(0.5, position=[0.0, 0.0, 0.0]), mode="elementary")
    before = model.mean(X)
    point = PoseViaPoint(0.5, position=[1.0, 1.0, 1.0], orientation=quat.exp([0.0, 0.2, 0.0]))
    with pytest.raises(ViaPointError, match="no variance"):
        model.add_via_point(point, mode="conditioning")
    np.testing.assert_array_equal(model.mean(X), before)


def test_serialization_round_trip_is_exact(model: TaskSpaceVMP, tmp_path: Path) -> None:
    model.add_via_point(PoseViaPoint(0.3, position=[0.1, 0.2, 0.3], orientation=quat.exp([0.1, 0.0, 0.0])))
    model.add_via_point(PoseViaPoint(0.7, orientation=quat.exp([0.0, 0.3, 0.0])))
    data = model.to_dict()
    model.save(tmp_path / "pose.npz")
    for copy in (
        TaskSpaceVMP.from_dict(data),
        TaskSpaceVMP.from_dict(json.loads(json.dumps(data))),
        TaskSpaceVMP.load(tmp_path / "pose.npz"),
    ):
        assert copy.to_dict() == data
        np.testing.assert_array_equal(copy.mean(X), model.mean(X))
        np.testing.assert_array_equal(copy.sample(X, 2, rng=3), model.sample(X, 2, rng=3))
    for point in model.via_points:
        assert PoseViaPoint.from_dict(point.to_dict()).to_dict() == point.to_dict()


def test_bad_inputs_raise() -> None:
    with pytest.raises(ViaPointError, match="must constrain the position, the orientation or both"):
        PoseViaPoint(0.5)
    with pytest.raises(QuaternionError, match=r"got norm 2"):
        PoseViaPoint(0.5, orientation=[2.0, 0.0, 0.0, 0.0])
    with pytest.raises(ShapeError, match=r"via-point position must have shape \(3,\)"):
        PoseViaPoint(0.5, position=[1.0, 2.0])
    t, poses = pose_demos(1)[0]
    with pytest.raises(ShapeError, match=r"demo 0 poses must have shape \(n_steps, 7\)"):
        TaskSpaceVMP().fit([(t, poses[:, :6])])
    with pytest.raises(QuaternionError, match="demo 0 q must be a unit quaternion"):
        TaskSpaceVMP().fit([(t, np.hstack([poses[:, :3], 2 * poses[:, 3:]]))])
    model = TaskSpaceVMP().fit([(t, poses)])
    with pytest.raises(ShapeError, match=r"goal pose must have shape \(7,\)"):
        model.set_goal_pose([0.0, 0.0, 0.0, 1.0])
    with pytest.raises(ViaPointError, match=r"no pose via-point at phase 0\.5"):
        model.remove_via_point(0.5)


def test_replan_starts_at_the_measured_state_and_passes_the_new_point(model: TaskSpaceVMP) -> None:
    x_now = 0.6
    here = model.mean([x_now])[0, :3] + np.array([0.02, -0.01, 0.03])  # measured off the plan
    velocity = np.array([0.1, 0.0, -0.05])
    target = PoseViaPoint(0.3, position=[0.7, 0.1, 0.4], orientation=quat.exp([0.0, 0.2, 0.1]))
    model.replan(x_now, here, velocity, [target])
    np.testing.assert_allclose(model.mean([x_now])[0, :3], here, atol=1e-9)  # no jump at x_now
    np.testing.assert_allclose(model.velocity([x_now])[0, :3], velocity, atol=1e-8)
    np.testing.assert_allclose(model.mean([0.3])[0, :3], target.position, atol=1e-9)
    assert orientation_error(model, np.array([0.3]), np.asarray(target.orientation)) < 1e-6


def test_replan_twice_replaces_the_earlier_state(model: TaskSpaceVMP) -> None:
    model.replan(0.8, model.mean([0.8])[0, :3], None, [PoseViaPoint(0.5, position=[0.6, 0.0, 0.3])])
    later = model.mean([0.4])[0, :3] + 0.01
    model.replan(0.4, later, None, [PoseViaPoint(0.2, position=[0.8, -0.1, 0.4])])
    np.testing.assert_allclose(model.mean([0.4])[0, :3], later, atol=1e-9)
    np.testing.assert_allclose(model.mean([0.2])[0, :3], [0.8, -0.1, 0.4], atol=1e-9)


def test_rejected_replan_changes_nothing(model: TaskSpaceVMP) -> None:
    before = model.mean(X)
    with pytest.raises(ViaPointError, match=r"ahead of x_now=0.5, got x=0.7"):
        model.replan(
            0.5,
            [0.5, 0.0, 0.2],
            None,
            [PoseViaPoint(0.2, position=[0.6, 0.0, 0.3]), PoseViaPoint(0.7, position=[0.0, 0.0, 0.0])],
        )
    with pytest.raises(ViaPointError, match="must be PoseViaPoints, got tuple"):
        model.replan(0.5, [0.5, 0.0, 0.2], None, [(0.2, [0.6, 0.0, 0.3])])  # type: ignore[list-item]
    np.testing.assert_array_equal(model.mean(X), before)


def test_replan_rolls_back_the_position_when_the_orientation_fails(model: TaskSpaceVMP) -> None:
    model.orientation = TaskSpaceVMP(n_kernels=20).fit(pose_demos(1)).orientation  # no variance
    before = model.mean(X)
    point = PoseViaPoint(0.3, position=[0.7, 0.1, 0.4], orientation=quat.exp([0.0, 0.2, 0.1]))
    with pytest.raises(ViaPointError, match="no variance"):
        model.replan(0.6, [0.5, 0.0, 0.2], None, [point], mode="conditioning")
    np.testing.assert_array_equal(model.mean(X), before)
    model.replan(0.6, [0.5, 0.0, 0.2], None, [PoseViaPoint(0.3, position=[0.7, 0.1, 0.4])], "conditioning")
    np.testing.assert_allclose(model.mean([0.3])[0, :3], [0.7, 0.1, 0.4], atol=1e-6)


def test_samples_are_both_parts_drawn_in_turn_and_need_little_beside_the_result(model: TaskSpaceVMP) -> None:
    """Positions, then orientations from one generator; evaluated a few samples at a time, the
    work arrays stay below the result's size (they were about 5 times it)."""
    import tracemalloc

    x = np.linspace(1.0, 0.0, 5000)
    generator = np.random.default_rng(4)
    positions = model.position.sample(x, 2, generator)
    orientations = model.orientation.sample(x, 2, generator)
    np.testing.assert_array_equal(model.sample(x, 2, 4), np.concatenate([positions, orientations], axis=-1))
    tracemalloc.start()
    try:
        poses = model.sample(x, 30, 5)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert poses.shape == (30, 5000, 7)
    assert peak < 2 * poses.nbytes, f"peak {peak / 1e6:.1f} MB for a {poses.nbytes / 1e6:.1f} MB result"
    np.testing.assert_allclose(np.linalg.norm(poses[..., 3:], axis=-1), 1.0, atol=1e-12)
