"""The studio's push tool: a person's hand gripping the robot's hand, bounded to a person's push."""

from __future__ import annotations

import numpy as np
import pytest

from app.sim.grip import GRIP_DAMPING, GRIP_STIFFNESS, PERSON_FORCE, PERSON_REACH, HandGrip, bounded_reach
from app.sim.leader_follower import DockingTask
from app.sim.loop import SimulationLoop
from app.sim.scene import Scene, SceneError
from vmp.exceptions import ShapeError


def test_bounded_reach_keeps_the_direction_and_shortens_to_ten_centimetres():
    np.testing.assert_array_equal(bounded_reach([0.03, -0.04, 0.0]), [0.03, -0.04, 0.0])
    np.testing.assert_allclose(bounded_reach([0.0, 0.3, -0.4]), [0.0, 0.06, -0.08])
    assert PERSON_REACH == 0.10 and PERSON_FORCE == 40.0 and GRIP_STIFFNESS * PERSON_REACH == PERSON_FORCE


def test_a_grip_far_beyond_the_reach_never_pulls_harder_than_a_person_and_lets_go():
    task = DockingTask(Scene.load("reach"))
    loop = SimulationLoop(task, realtime=False)
    loop.run_for(0.2)
    data, body = task.scene.data, task.grip.body
    start = data.xipos[body].copy()
    task.grab_hand([0.0, 0.0, 2.0])  # a drag of 2 m: the person's hand stops 10 cm above the start
    forces, first = [], None
    for _ in range(100):  # 1 s
        loop.run_for(0.01)
        forces.append(float(np.linalg.norm(data.xfrc_applied[body, :3])))
        if first is None:
            first = data.xfrc_applied[body, :3].copy()
    assert max(forces) <= PERSON_FORCE + 1e-9
    assert max(forces) > 0.9 * PERSON_FORCE  # the stiff arm holds: the spring is stretched to the cap
    assert first[2] > 0.99 * np.linalg.norm(first)  # straight up, towards the person's hand
    assert np.linalg.norm(data.xipos[body] - start) < PERSON_REACH  # pulled, not thrown
    task.release_hand()
    loop.run_for(0.01)
    assert not np.any(data.xfrc_applied[body]) and not task.grip.holding


def test_the_grip_is_a_spring_damper_towards_the_persons_hand():
    scene = Scene.load("reach")
    grip = HandGrip(scene, "right_hand")
    grip.hold([0.0, 0.02, 0.0])  # 2 cm: 8 N, the arm at rest
    force = grip.apply()
    np.testing.assert_allclose(force, [0.0, GRIP_STIFFNESS * 0.02, 0.0], atol=1e-9)
    np.testing.assert_allclose(scene.data.xfrc_applied[grip.body, :3], force)
    assert GRIP_DAMPING > 0.0


def test_a_grip_of_an_unknown_body_or_a_bad_displacement_is_refused():
    scene = Scene.load("reach")
    with pytest.raises(SceneError, match="no body named 'tentacle'"):
        HandGrip(scene, "tentacle")
    grip = HandGrip(scene, "right_hand")
    with pytest.raises(ShapeError, match="grip displacement"):
        grip.hold([0.0, 0.1])
    assert not grip.holding and not np.any(grip.apply())
