"""Teaching by dragging the hand and resuming, on the studio with the real MuJoCo simulation.

The simulation runs as fast as it can (``realtime=False``), so waiting is counted in simulated
seconds: a recording that waits 1 s, follows a 9 cm drag made in 1 s and then waits 4 s more
must store a demonstration about as long as the drag, not the 6 s of the recording.
"""

from __future__ import annotations

import threading
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from app.errors import ConflictError
from app.service import Studio
from app.service.simulation import Simulation
from app.sim.loop import Snapshot
from app.store import Store
from tests.app.studio.conftest import reach_demo
from tests.support.waiting import wait_for

DRAG = 0.09  # [m]
DRAG_STEPS = 30  # one correction per snapshot (1/30 s): the drag lasts 1 s


@pytest.fixture
def studio(tmp_path: Path) -> Iterator[Studio]:
    store = Store(tmp_path / "s.db")
    studio = Studio(store, scene="reach", realtime=False)
    try:
        yield studio
    finally:
        studio.close()
        store.close()


def fitted_reach(studio: Studio) -> int:
    view = studio.skills.create("reach", {"kind": "taskspace"}, scene="reach", arm="right")
    t, poses = reach_demo()
    studio.skills.add_demonstrations(view.id, [("demo", t, poses)])
    studio.skills.fit(view.id)
    return view.id


def wait_sim(sim: Simulation, seconds: float) -> None:
    """Wait until ``seconds`` of simulated time have passed."""
    until = sim.state().time + seconds
    wait_for(lambda: sim.state().time >= until, timeout=60.0, message=f"{seconds} s of simulation")


def drag_hand(sim: Simulation, offset: np.ndarray) -> tuple[np.ndarray, float]:
    """Move the held hand by ``offset`` (3,) [m] in DRAG_STEPS corrections, one per snapshot
    (1/30 s of simulation: issued from the loop's thread, as the loop publishes each snapshot).

    Returns:
        The (7,) hand pose before and the simulation time [s] of the first correction.
    """
    start = np.array(sim.state().hand_pose)
    steps = iter(range(1, DRAG_STEPS + 1))
    done = threading.Event()
    began: list[float] = []

    def step(snapshot: Snapshot) -> None:
        k = next(steps, None)
        if k is None:
            done.set()
        else:
            began[:] = began or [snapshot.time]
            sim.correct(start[:3] + offset * k / DRAG_STEPS, start[3:])

    sim.on_snapshot(step)
    try:
        wait_for(done.is_set, timeout=60.0, message="the drag")
    finally:
        sim.remove_listener(step)
    return start, began[0]


def test_a_recording_keeps_the_drag_and_trims_the_waiting(studio: Studio) -> None:
    skill = fitted_reach(studio)
    studio.select(skill)
    sim = studio.simulation()
    wait_sim(sim, 2.0)  # the hand settles on the skill's start
    studio.start_teaching(skill)
    began = sim.state().time
    wait_sim(sim, 1.0)
    start, dragged = drag_hand(sim, np.array([0.0, DRAG, 0.0]))
    wait_sim(sim, 4.0)
    recorded = sim.state().time - began
    taught = studio.stop_teaching("drag")
    stopped = sim.state().time - began  # the recording ended between the two readings

    demo = taught.demonstration
    assert not sim.recording and taught.skill_id == skill
    assert recorded > 6.0
    # the hand lags the gizmo: it moves a little longer than the 1 s drag and settles within 2 mm
    assert 0.9 < demo.summary.duration < 1.6, demo.summary.duration
    # the waiting ends where the drag began; the corrections reach the loop from the snapshot
    # fan-out, a few ticks late on a loaded machine (measured up to 0.11 s, so the hand moves later)
    assert -0.1 <= taught.idle_before - (dragged - began) <= 0.3, (taught.idle_before, dragged - began)
    assert taught.idle_after > 3.0
    total = taught.idle_before + demo.summary.duration + taught.idle_after
    assert recorded - 0.1 <= total <= stopped + 0.1, (recorded, total, stopped)  # the parts add up
    assert demo.summary.source == "teach" and demo.summary.n_steps == len(demo.times)
    assert demo.times[0] == 0.0 and demo.times[-1] == pytest.approx(demo.summary.duration)
    assert np.linalg.norm(demo.values[0, :3] - start[:3]) < 0.0025  # from where the hand rested
    assert demo.values[-1, 1] - demo.values[0, 1] == pytest.approx(DRAG, abs=0.006)
    stored = studio.skills.demonstration(skill, demo.summary.id)
    np.testing.assert_array_equal(stored.values, demo.values)
    assert studio.skills.get(skill).duration == pytest.approx(2.0)  # stored, not fitted in


def test_a_skill_with_no_demonstrations_is_taught_from_nothing(studio: Studio) -> None:
    fitted_reach(studio)  # active first
    new = studio.skills.create("new", {"kind": "taskspace"}, scene="reach", arm="right")
    sim = studio.simulation()
    state = studio.start_teaching(new.id)
    assert state.skill_id == new.id and state.recording and not sim.playable
    with pytest.raises(ConflictError, match="'new' is not fitted yet"):
        sim.play()
    drag_hand(sim, np.array([0.0, 0.0, -0.06]))
    wait_sim(sim, 2.0)
    studio.stop_teaching()
    assert studio.skills.get(new.id).n_demonstrations == 1 and not studio.skills.get(new.id).fitted
    studio.skills.fit(new.id)
    assert sim.playable
    sim.play()
    assert sim.state().state == "playing"


def test_stopping_a_recording_without_motion_stores_nothing(studio: Studio) -> None:
    skill = fitted_reach(studio)
    studio.select(skill)
    sim = studio.simulation()
    wait_sim(sim, 2.0)
    studio.start_teaching(skill)
    wait_sim(sim, 1.0)
    with pytest.raises(ConflictError, match="did not move more than 2 mm"):
        studio.stop_teaching()
    assert not sim.recording and studio.skills.get(skill).n_demonstrations == 1


def test_resume_on_a_finished_skill_is_refused_and_logs_no_run(studio: Studio) -> None:
    skill = fitted_reach(studio)
    studio.select(skill)
    sim = studio.simulation()
    sim.set_speed(3.0)
    with pytest.raises(ConflictError, match=r"stopped mid-motion.*it is 'idle' at phase 1\.000"):
        sim.resume()
    sim.play()
    wait_for(lambda: sim.state().state == "finished", timeout=60.0, message="the skill finished")
    wait_for(lambda: [e.outcome for e in studio.executions(skill)] == ["success"], message="one success")
    with pytest.raises(ConflictError, match=r"it is 'finished' at phase 0\.000: press Play"):
        sim.resume()
    assert sim.state().state == "finished"
    wait_sim(sim, 0.5)
    assert [e.outcome for e in studio.executions(skill)] == ["success"]  # no second run
