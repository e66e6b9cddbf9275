"""The execution log: the last run of a skill in the live simulation, as ROS 2 MCAP.

The bundled reach is played in a real simulation (``realtime=False``: it steps as fast as it
can); its log is read back with the ``mcap`` reader and ``mcap_ros2``'s decoder.
"""

from __future__ import annotations

import io
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from app.errors import ConflictError
from app.io.exports import encode_run_mcap, ros2
from app.seed import EXAMPLES
from app.service import Studio
from app.service.run_log import RunLog
from app.sim.controller import site_pose
from app.sim.kinematics import forward_kinematics
from app.sim.loop import SimulationLoop
from app.sim.runner import SkillRunner
from app.sim.scene import Scene
from app.store import Store
from tests.support.waiting import wait_for


@pytest.fixture
def studio(tmp_path: Path) -> Iterator[Studio]:
    store = Store(tmp_path / "s.db")
    studio = Studio(store, scene="reach", realtime=False)
    yield studio
    studio.close()
    store.close()


def reach_skill(studio: Studio) -> int:
    """The bundled reach, fitted, played by the right arm in the reach scene."""
    skill = studio.skills.create("reach", {"kind": "taskspace", "n_kernels": 20}, scene="reach", arm="right")
    with np.load(EXAMPLES) as data:
        demos = [
            (f"reach {i}", t, p)
            for i, (t, p) in enumerate(zip(data["reach_times"], data["reach_poses"], strict=True))
        ]
    studio.skills.add_demonstrations(skill.id, demos, source="bundled")
    studio.skills.fit(skill.id)
    return skill.id


def test_the_log_of_a_played_skill_holds_every_topic_once_per_snapshot(studio: Studio) -> None:
    skill_id = reach_skill(studio)
    studio.select(skill_id)
    sim = studio.simulation()
    with pytest.raises(ConflictError, match="no run of a skill has been recorded yet"):
        sim.last_run()
    playing: list[float] = []  # every snapshot of the run, seen from outside the log
    sim.on_snapshot(lambda s: playing.append(s.time) if s.status.stage in ("playing", "finished") else None)
    sim.play()
    wait_for(lambda: studio.executions(skill_id)[-1].outcome == "success", timeout=60.0, message="the reach")
    run = sim.last_run()
    n = len(run.time)
    duration = studio.skills.get(skill_id).duration
    # one sample per snapshot from the first that played (the log starts in the play command,
    # not after it returns: on a loaded machine the loop ran ahead of the caller and lost two)
    assert run.time[0] == playing[0] and run.time.tolist() == playing[:n]
    assert abs(n - duration * sim.snapshot_hz) <= 1
    assert run.outcome == "success" and run.stage[-1] == "finished" and run.phase[-1] == 0.0
    assert run.phase[0] > 0.95 and np.all(np.diff(run.time) > 0)

    file = encode_run_mcap(run)
    assert file.filename == f"run_skill{skill_id}.mcap"
    reader = make_reader(io.BytesIO(file.content), decoder_factories=[DecoderFactory()])
    topics: dict[str, list] = {}
    for _, channel, message, decoded in reader.iter_decoded_messages():
        topics.setdefault(channel.topic, []).append((message.log_time, decoded))
    assert {topic: len(messages) for topic, messages in topics.items()} == {
        "/joint_states": n,
        "/left/hand_pose": n,
        "/right/hand_pose": n,
        "/right/planned_pose": n,
        "/left/wrist_wrench": n,
        "/right/wrist_wrench": n,
    }
    for messages in topics.values():
        assert [t for t, _ in messages] == [round(t * 1e9) for t in run.time]
    (metadata,) = (dict(r.metadata) for r in reader.iter_metadata() if r.name == "run")
    assert metadata == {
        "skill_id": str(skill_id),
        "scene": "reach",
        "arm": "right",
        "outcome": "success",
        "samples": str(n),
        "dropped": "0",
    }

    states = [m for _, m in topics["/joint_states"]]
    scene = sim.scene
    names = [*scene.config.arms["left"].joints, *scene.config.arms["right"].joints]
    assert states[0].name == names
    positions = np.array([m.position for m in states])
    np.testing.assert_array_equal(positions, run.positions)
    np.testing.assert_array_equal([m.velocity for m in states], run.velocities)
    hand = np.array(
        [
            [
                m.pose.position.x,
                m.pose.position.y,
                m.pose.position.z,
                *ros2.wxyz(
                    [m.pose.orientation.x, m.pose.orientation.y, m.pose.orientation.z, m.pose.orientation.w]
                ),
            ]
            for _, m in topics["/right/hand_pose"]
        ]
    )
    np.testing.assert_array_equal(hand, run.hand_poses["right"])
    # the logged joints and hand poses agree: the loop's site poses are those mj_step computed
    # before it integrated qpos by qvel * timestep, so FK of the joints one step back gives them
    before = positions[:, 7:] - run.velocities[:, 7:] * scene.model.opt.timestep
    np.testing.assert_allclose(forward_kinematics(scene, "right", before), hand, atol=1e-9)
    planned = [m.pose for _, m in topics["/right/planned_pose"]]
    goal = studio.skills.mean(skill_id, [0.0])[0]
    last = planned[-1]
    # the last command, one 10 ms tick before the phase reached 0 (the motion ends at rest)
    np.testing.assert_allclose([last.position.x, last.position.y, last.position.z], goal[:3], atol=1e-4)
    assert np.linalg.norm(hand[-1, :3] - goal[:3]) < 0.03  # the hand on its way onto the goal
    wrench = topics["/right/wrist_wrench"][-1][1]
    assert wrench.header.frame_id == run.frames["right"]
    np.testing.assert_array_equal(
        [
            wrench.wrench.force.x,
            wrench.wrench.force.y,
            wrench.wrench.force.z,
            wrench.wrench.torque.x,
            wrench.wrench.torque.y,
            wrench.wrench.torque.z,
        ],
        run.wrenches["right"][-1],
    )
    assert np.linalg.norm(run.wrenches["right"][:, :3], axis=1).min() > 0.1  # the hand's weight [N]


def test_a_long_run_keeps_its_latest_samples_and_counts_the_dropped() -> None:
    scene = Scene.load("reach")
    home = site_pose(scene, "right")
    runner = SkillRunner(scene, None)  # holds the hand at home: the loop still publishes at 30 Hz
    loop = SimulationLoop(runner, realtime=False, snapshot_hz=30.0)
    log, published = RunLog(max_samples=10), []
    loop.subscribe(published.append)
    loop.subscribe(log.add)
    log.start(scene, "reach", 1, "right")
    loop.run_for(1.0)
    log.end("stopped")
    logged = len(published)
    loop.run_for(0.5)  # after the end: not logged
    run = log.last()
    assert run is not None and run.outcome == "stopped" and logged > 10
    assert (len(run.time), run.dropped) == (10, logged - 10)
    np.testing.assert_array_equal(run.time, [s.time for s in published[logged - 10 : logged]])
    assert run.positions.shape == (10, 14) and run.hand_poses["left"].shape == (10, 7)
    np.testing.assert_array_equal(run.planned, np.tile(home, (10, 1)))  # the held home pose
