"""The simulation panels follow the state, on a real studio and front end (no browser).

The enabled controls, the Phase slider, the readout and the recording indicator are updated
from the simulation's snapshots; the tests wait for them, as a user would.
"""

from __future__ import annotations

import threading

import numpy as np
import pytest

from app.errors import ConflictError
from app.service import Studio
from app.service.views import SkillView
from app.studio.controls_state import CONTROLS
from app.studio.front import FrontEnd
from app.studio.sim_panels import RECORD_DEMO, RECORD_PATH
from tests.app.service.test_teaching import drag_hand, wait_sim

from .conftest import wait_until


def enabled(front: FrontEnd) -> set[str]:
    handles = {**front.playback.controls, **front.correction.buttons}
    return {name for name in CONTROLS if not handles[name].disabled}


def test_controls_phase_slider_and_readout_follow_a_playback(
    studio: Studio, front: FrontEnd, skill: SkillView
) -> None:
    idle = {"Play", "Reset", "Speed", "Phase", "Record demo", "Fit from demos"}
    wait_until(lambda: enabled(front) == idle, message=f"the idle controls {idle}")
    front.set_speed(3.0)
    front.play()
    sim = studio.simulation()
    wait_until(lambda: sim.state().state == "finished", timeout=30.0, message="the skill finished")
    wait_until(lambda: enabled(front) == idle, message="the controls of a finished skill")
    assert front.correction.buttons["Resume"].disabled
    with pytest.raises(ConflictError, match="'finished'"):
        front.resume()
    wait_until(lambda: front.playback.phase.value == 0.0, message="the Phase slider at the goal")
    wait_until(
        lambda: (
            "**finished** · phase 0.000 (100 %)" in front.playback.readout.content
            and "speed ×3.00" in front.playback.readout.content
        ),
        message="the readout of the finished skill",
    )
    front.playback.phase.value = 0.5  # the user seeks: the runner follows, the slider stays
    assert front.worker.wait_idle()
    assert sim.state().phase == 0.5
    wait_until(lambda: "phase 0.500 (50 %)" in front.playback.readout.content, message="the sought phase")
    assert front.playback.phase.value == 0.5


def test_a_seek_keeps_the_users_phase_when_the_slider_follows_the_robot_before_the_worker_runs(
    studio: Studio, front: FrontEnd, skill: SkillView
) -> None:
    """The Phase slider also shows the robot's phase: a seek waiting behind other work still
    goes where the user put the slider, not where the robot was when the worker got to it."""
    sim = studio.simulation()
    front.set_speed(3.0)
    front.play()
    wait_until(lambda: sim.state().state == "finished", timeout=30.0, message="the skill finished")
    assert front.worker.wait_idle()
    busy = threading.Event()
    front.worker.submit(busy.wait, 10.0)  # the worker is busy, e.g. redrawing
    try:
        front.playback.phase.value = 0.5  # the user seeks
        front.quiet.assign(front.playback.phase, 0.0)  # the slider follows the robot, still at the goal
    finally:
        busy.set()
    assert front.worker.wait_idle()
    assert sim.state().phase == 0.5


def test_recording_shows_its_path_and_the_demonstration_until_fitted(
    studio: Studio, front: FrontEnd, skill: SkillView
) -> None:
    sim = studio.simulation()
    wait_sim(sim, 1.0)
    front.record_demo()
    recording = {"Speed", "Stop recording"}
    wait_until(lambda: enabled(front) == recording, message=f"only {recording} while recording")
    stop = front.correction.buttons["Stop recording"]
    wait_until(lambda: "waiting for the hand to move" in front.correction.recording.content)
    assert front.correction.recording.visible and stop.color == "red"
    drag_hand(sim, np.array([0.0, 0.06, 0.0]))
    wait_until(
        lambda: (
            front.correction.path is not None and "mm from the start" in front.correction.recording.content
        ),
        message="the live path and the indicator",
    )
    assert front.correction.path.name == RECORD_PATH
    assert stop.label.startswith("Stop recording · ") and stop.label.endswith(" mm")
    wait_sim(sim, 3.0)
    status = sim.recording_status()
    assert status is not None and status.seconds < 1.6 and status.idle > 2.5  # the wait is not motion
    taught = front.stop_recording()
    summary = taught.demonstration.summary
    assert 0.9 < summary.duration < 1.6 and taught.idle_after > 2.0
    title, body, level = front.notifier.history[-1]
    assert (title, level) == (f"Demonstration {summary.name!r} recorded", "success")
    assert body.startswith(f"{summary.n_steps} samples, {summary.duration:.2f} s of motion kept; ")
    assert f"{taught.idle_before + taught.idle_after:.1f} s of idle time trimmed" in body
    demo = front.correction.demo
    assert demo is not None and demo.name == RECORD_DEMO and front.correction.path is None
    np.testing.assert_allclose(demo.points[-1], taught.demonstration.values[-1, :3], atol=1e-6)
    assert studio.skills.get(skill.id).n_demonstrations == 2  # stored ...
    assert studio.skills.get(skill.id).duration == pytest.approx(2.0)  # ... not fitted in
    wait_until(lambda: "Fit from demos" in enabled(front) and "Stop recording" not in enabled(front))
    wait_until(lambda: not front.correction.recording.visible and stop.label == "Stop recording")
    front.fit_from_demos()
    assert front.correction.demo is None


def test_a_periodic_task_counts_cycles_and_disables_the_skill_controls(
    studio: Studio, front: FrontEnd, skill: SkillView
) -> None:
    studio.start_task("board-wiping")  # as REST would: the front end then shows no skill
    wait_until(lambda: enabled(front) == set(), message="the skill controls disabled while a task runs")
    wait_until(
        lambda: "cycle 1, " in front.playback.readout.content, timeout=30.0, message="the first stroke"
    )
    assert "phase" not in front.playback.readout.content and "speed" not in front.playback.readout.content
    assert front.playback.phase.disabled
    studio.stop_task()
    front.select_skill(skill.id)
    wait_until(lambda: "Play" in enabled(front), message="the skill controls back after the task")


def test_a_new_skill_is_taught_recorded_and_fitted_from_the_panels(
    studio: Studio, front: FrontEnd, skill: SkillView
) -> None:
    new = studio.skills.create("new", {"kind": "taskspace"}, scene="reach", arm="right")
    front.select_skill(new.id)  # drawn; not fitted: the simulation keeps its skill until it is
    assert front.skill_id == new.id and studio.simulation().skill_id != new.id
    assert not [n for n in front.notifier.history if n[2] == "error"]
    wait_until(lambda: enabled(front) == {"Reset", "Speed", "Record demo"}, message="only Record demo")
    front.record_demo()
    sim = studio.simulation()
    assert sim.skill_id == new.id and sim.recording
    drag_hand(sim, np.array([0.05, 0.0, 0.0]))
    wait_sim(sim, 1.0)
    front.stop_recording()
    wait_until(lambda: "Fit from demos" in enabled(front) and "Play" not in enabled(front), message="Fit on")
    front.fit_from_demos()
    wait_until(lambda: "Play" in enabled(front), message="Play once fitted")
    front.play()
    assert sim.state().state == "playing"
