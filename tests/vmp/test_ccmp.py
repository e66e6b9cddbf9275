"""Tests of the Coordinate Change Movement Primitive (thesis sec. 5.1, eq. 5.1-5.2)."""

from __future__ import annotations

import numpy as np
import pytest

from vmp import quaternion as quat
from vmp.ccmp import CoordinateChangeMP, chain_world, to_leader_frame, to_world
from vmp.exceptions import (
    ConfigError,
    DemonstrationError,
    NonFiniteError,
    NotFittedError,
    QuaternionError,
    ShapeError,
)
from vmp.periodic import PeriodicVMP
from vmp.taskspace import TaskSpaceVMP
from vmp.vmp import VMP

DURATION = 5.0  # [s]
PERIOD = 1.25  # [s]: four cycles in the periodic demo
T = np.linspace(0.0, DURATION, 401)
S = T / DURATION  # progress 0 -> 1
STILL = np.array([0.4, -0.2, 0.9, *quat.exp([0.2, -0.5, 0.7])])  # a rotated, shifted leader


def moving_leader(t: np.ndarray, seed: int = 0) -> np.ndarray:
    """(n, 7) a leader that translates and turns about a changing axis."""
    a, b, c = np.random.default_rng(seed).uniform(0.5, 1.5, 3)
    position = np.column_stack([0.5 + 0.2 * np.sin(a * t), 0.3 * t, 0.3 * np.cos(b * t)])
    rotvec = np.column_stack([0.6 * np.sin(c * t), 0.8 * t, -0.4 * t + 0.2])
    return np.hstack([position, quat.exp(rotvec)])


def local_positions(s: np.ndarray) -> np.ndarray:
    """(n, 3) follower positions in the leader frame along progress s in [0, 1]."""
    return np.column_stack([0.3 * s + 0.1, 0.1 * np.sin(np.pi * s), 0.05 * s**2 - 0.2])


def local_poses(s: np.ndarray) -> np.ndarray:
    """(n, 7) follower poses in the leader frame (an approach with a turning hand)."""
    rotvec = np.column_stack([0.4 * s, -0.3 * np.sin(np.pi * s), 0.1 + 0.2 * s])
    return np.hstack([local_positions(s), quat.exp(rotvec)])


def local_cycle(t: np.ndarray) -> np.ndarray:
    """(n, 3) periodic follower positions in the leader frame (a wiping ellipse and a bob)."""
    angle = 2.0 * np.pi * t / PERIOD
    return np.column_stack([0.1 * np.cos(angle), 0.05 * np.sin(angle) + 0.02, 0.01 * np.sin(2.0 * angle)])


def fitted(
    follower: VMP | TaskSpaceVMP | PeriodicVMP, leader: np.ndarray, world: np.ndarray
) -> CoordinateChangeMP:
    """A CC-MP fitted on one demo (T, leader, world); the periodic follower is told its period."""
    ccmp = CoordinateChangeMP(follower)
    if isinstance(follower, PeriodicVMP):  # the FFT estimate is 0.04% off: 3e-4 after four cycles
        follower.fit(ccmp.local_demos([(T, leader, world)]), period=PERIOD)
        return ccmp
    return ccmp.fit([(T, leader, world)])


# The three follower kinds: (model factory, local demo).
KINDS = {
    "position": (lambda: VMP(3, n_kernels=30), local_positions(S)),
    "pose": (lambda: TaskSpaceVMP(30), local_poses(S)),
    "periodic": (PeriodicVMP, local_cycle(T)),
}


@pytest.mark.parametrize("kind", KINDS)
def test_still_leader_reproduces_the_demonstration(kind: str) -> None:
    factory, local = KINDS[kind]
    follower_demo = to_world(STILL, local)  # what the demonstrator did in the world
    ccmp = fitted(factory(), np.tile(STILL, (T.size, 1)), follower_demo)
    produced = ccmp.world(ccmp.phase(T), STILL)
    scale = np.ptp(follower_demo[:, :3], axis=0).max()
    assert produced.shape == follower_demo.shape
    if ccmp.width == 7:
        assert np.max(quat.geodesic_distance(produced[:, 3:], follower_demo[:, 3:])) < 1e-3  # [rad]
    assert np.max(np.abs(produced[:, :3] - follower_demo[:, :3])) < 1e-3 * scale


@pytest.mark.parametrize("kind", KINDS)
def test_learned_in_the_moving_leader_frame(kind: str) -> None:
    """Demonstrated with a moving leader, the local model is the follower's path relative to it."""
    factory, local = KINDS[kind]
    leader = moving_leader(T, seed=1)
    ccmp = fitted(factory(), leader, to_world(leader, local))
    produced_local = ccmp.local(ccmp.phase(T))
    assert np.max(np.abs(produced_local[:, :3] - local[:, :3])) < 1e-3 * np.ptp(local[:, :3], axis=0).max()


@pytest.mark.parametrize("kind", KINDS)
def test_follower_keeps_its_local_pose_when_the_leader_moves(kind: str) -> None:
    factory, local = KINDS[kind]
    ccmp = fitted(factory(), np.tile(STILL, (T.size, 1)), to_world(STILL, local))
    leader_now = moving_leader(T, seed=2)  # not the demonstrated leader
    steps = []
    for t_now, pose_now in zip(T, leader_now, strict=True):  # a controller, step by step
        x = ccmp.phase(t_now)
        steps.append(ccmp.world(x, pose_now)[0])
    world = np.array(steps)
    relative = to_leader_frame(leader_now, world)
    expected = ccmp.local(ccmp.phase(T))
    np.testing.assert_allclose(relative[:, :3], expected[:, :3], rtol=0, atol=1e-12)
    if ccmp.width == 7:
        np.testing.assert_allclose(relative[:, 3:], expected[:, 3:], rtol=0, atol=1e-12)
    # and the follower really moved with the leader in the world
    assert np.max(np.abs(world[:, :3] - to_world(STILL, expected)[:, :3])) > 0.1


def test_frame_round_trip_and_broadcasting() -> None:
    leader = moving_leader(T[:20])
    local = local_poses(S[:20])
    np.testing.assert_allclose(to_leader_frame(leader, to_world(leader, local)), local, rtol=0, atol=1e-14)
    one = to_world(STILL, local[0])
    assert one.shape == (7,)
    np.testing.assert_allclose(to_world(STILL, local)[0], one, rtol=0, atol=0)
    np.testing.assert_allclose(to_world(leader, local[0, :3])[5], to_world(leader[5], local[0, :3]), atol=0)


def test_two_link_chain_keeps_the_grandchild_on_its_parent() -> None:
    """Surface (root) -> discrete hand path (pose link) -> periodic pattern (position link)."""
    root_demo = moving_leader(T, seed=3)
    child_local = local_poses(S)
    child_demo = to_world(root_demo, child_local)
    grandchild_demo = to_world(child_demo, local_cycle(T))  # the pattern moves in the child's frame
    child = CoordinateChangeMP(TaskSpaceVMP(30)).fit([(T, root_demo, child_demo)])
    grandchild = CoordinateChangeMP(PeriodicVMP()).fit([(T, child_demo, grandchild_demo)])

    root_now = moving_leader(T, seed=4)  # the root moves differently at execution
    x = [child.phase(T), grandchild.phase(T)]
    child_world, grandchild_world = chain_world([child, grandchild], x, root_now)
    np.testing.assert_allclose(child_world, child.world(x[0], root_now), rtol=0, atol=1e-15)
    np.testing.assert_allclose(
        to_leader_frame(child_world, grandchild_world), grandchild.local(x[1]), rtol=0, atol=1e-12
    )
    np.testing.assert_allclose(
        to_leader_frame(root_now, child_world)[:, :3], child.local(x[0])[:, :3], atol=1e-12
    )
    # A still root reproduces the demonstrated grandchild (the demo's root stood still here too).
    still = chain_world([child, grandchild], x, STILL)[1]
    expected = to_world(to_world(STILL, child.local(x[0])), grandchild.local(x[1]))
    np.testing.assert_allclose(still, expected, rtol=0, atol=1e-12)


def test_position_link_in_a_chain_carries_its_leaders_axes() -> None:
    middle = CoordinateChangeMP(VMP(3, n_kernels=30)).fit(
        [(T, np.tile(STILL, (T.size, 1)), to_world(STILL, local_positions(S)))]
    )
    frame = middle.frame(middle.phase(T), STILL)
    assert frame.shape == (T.size, 7)
    np.testing.assert_allclose(frame[:, 3:], np.tile(STILL[3:], (T.size, 1)), atol=1e-15)
    np.testing.assert_allclose(frame[:, :3], middle.world(middle.phase(T), STILL), atol=0)


def test_bad_input_raises_named_errors() -> None:
    leader = moving_leader(T)
    follower = to_world(leader, local_positions(S))
    ccmp = CoordinateChangeMP(VMP(3))
    with pytest.raises(
        ShapeError, match=r"demo 0 leader poses must have shape \(7,\) or \(n, 7\), got \(401, 6\)"
    ):
        ccmp.fit([(T, leader[:, :6], follower)])
    with pytest.raises(
        ShapeError, match=r"demo 0 follower must have shape \(3,\) or \(n, 3\), got \(401, 7\)"
    ):
        ccmp.fit([(T, leader, to_world(leader, local_poses(S)))])
    with pytest.raises(
        ShapeError, match=r"demo 0 follower must have shape \(401, 3\) to match t, got \(400, 3\)"
    ):
        ccmp.fit([(T, leader, follower[:-1])])
    bad = leader.copy()
    bad[7, 3:] *= 1.1
    with pytest.raises(
        QuaternionError, match=r"demo 0 leader poses orientation must be a unit quaternion.*index \(7,\)"
    ):
        ccmp.fit([(T, bad, follower)])
    with pytest.raises(DemonstrationError, match="triple"):
        ccmp.fit([(T, follower)])
    with pytest.raises(DemonstrationError, match="non-empty list"):
        ccmp.fit([])
    with pytest.raises(ShapeError, match="leader poses have 401 rows but follower has 400"):
        to_leader_frame(leader, follower[:-1])
    with pytest.raises(ShapeError, match=r"leader pose must have shape \(7,\) or \(n, 7\), got \(6,\)"):
        to_world(STILL[:6], local_positions(S))
    with pytest.raises(QuaternionError, match="leader pose orientation must be a unit quaternion"):
        to_world(np.r_[STILL[:3], 0.0, 0.0, 0.0, 0.0], local_positions(S))
    with pytest.raises(NonFiniteError, match="local must be finite"):
        to_world(STILL, [0.0, np.nan, 0.0])
    with pytest.raises(ConfigError, match=r"a VMP follower must have 3 dimensions.*got 2"):
        CoordinateChangeMP(VMP(2))
    with pytest.raises(ConfigError, match=r"follower must be a TaskSpaceVMP.*got list"):
        CoordinateChangeMP([])  # type: ignore[arg-type]
    with pytest.raises(NotFittedError):
        CoordinateChangeMP(PeriodicVMP()).world(0.0, STILL)
    with pytest.raises(ConfigError, match=r"one phase array per link.*got 1 for 2 links"):
        chain_world([ccmp, ccmp], [0.5], STILL)
