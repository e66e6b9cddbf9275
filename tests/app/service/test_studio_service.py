"""The studio facade with the real MuJoCo simulation and real generalizers."""

from __future__ import annotations

import numpy as np
import pytest

from app.errors import ConflictError
from app.seed import seed_examples, select_default
from app.service import Studio
from app.store import Store
from tests.support.waiting import wait_for


@pytest.fixture
def studio(tmp_path):
    store = Store(tmp_path / "s.db")
    studio = Studio(store, scene="reach", realtime=True)
    seed_examples(studio, train=False)
    select_default(studio)
    yield studio
    studio.close()
    store.close()


def test_seeding_gives_three_fitted_skills_and_an_active_reach(studio):
    skills = studio.skills.all()
    assert [(s.name, s.kind, s.fitted) for s in skills] == [
        ("reach to the gap", "taskspace", True),
        ("pick and place", "taskspace", True),
        ("hit ball", "position", True),
    ]
    state = studio.simulation().state()
    assert state.skill_id == skills[0].id and state.scene == "reach"
    assert not seed_examples(studio)  # a second start seeds nothing


def test_stop_correct_accept_resume_adds_a_correction_via_point(studio):
    sim = studio.simulation()
    skill = sim.skill_id
    assert skill is not None
    sim.set_speed(2.0)
    sim.play()
    wait_for(lambda: sim.state().phase < 0.6)
    sim.stop()
    held = sim.state()
    assert held.state == "holding" and held.hand_pose is not None
    target = np.array(held.hand_pose[:3]) + np.array([0.0, 0.0, 0.04])
    sim.correct(target, held.hand_pose[3:])
    wait_for(lambda: np.linalg.norm(np.array(sim.state().hand_pose[:3]) - target) < 0.01)
    point = studio.accept_correction()
    assert point.source == "correction" and point.phase == pytest.approx(held.phase)
    mean = studio.skills.model(skill).mean([point.phase])[0]
    assert np.allclose(mean[:3], point.position, atol=1e-9)
    sim.resume()
    wait_for(lambda: studio.executions(skill)[-1].outcome != "running")  # seen at the snapshot rate
    assert studio.executions(skill)[-1].outcome == "success"


def test_accept_needs_a_stopped_robot(studio):
    with pytest.raises(ConflictError, match="holding"):
        studio.accept_correction()


def test_teaching_records_a_demonstration_of_the_dragged_hand(studio):
    skill = studio.skills.all()[1].id
    before = len(studio.skills.demonstrations(skill))
    studio.select(skill)
    sim = studio.simulation()
    start_pose = studio.skills.model(skill).mean([1.0])[0]
    wait_for(lambda: np.linalg.norm(np.array(sim.state().hand_pose[:3]) - start_pose[:3]) < 0.01)  # settled
    studio.start_teaching(skill)
    start = np.array(sim.state().hand_pose)
    for k in range(1, 16):
        sim.correct(start[:3] + np.array([0.0, 0.004 * k, 0.0]), start[3:])
        now = sim.state().time
        wait_for(lambda now=now: sim.state().time >= now + 0.03)  # 30 ms of simulation per drag step
    demo = studio.stop_teaching("dragged").demonstration.summary
    assert demo.source == "teach" and demo.n_steps >= 10
    assert len(studio.skills.demonstrations(skill)) == before + 1
    values = studio.skills.demonstration(skill, demo.id).values
    assert values.shape[1] == 7 and values[-1, 1] - values[0, 1] > 0.02  # the hand moved along +y


def test_generalizer_trains_as_a_job_queries_modes_and_replays_in_the_sim(studio):
    hit = studio.skills.all()[2].id
    demos = studio.skills.demonstrations(hit)[:20]
    data = np.load("app/data/examples.npz")
    gen = studio.generalizers.create(
        "gpr", hit, "gpr", ["stop_x", "stop_y"], {"variance": 1.0}, "hit_ball", 100.0
    )
    job = studio.generalizers.train(
        gen.id, data["hit_ball_stops"][:20], demonstration_ids=[d.id for d in demos]
    )
    wait_for(lambda: studio.job(job.id).status not in ("queued", "running"))
    assert studio.job(job.id).status == "done", studio.job(job.id).error
    assert studio.generalizers.get(gen.id).status == "trained"
    answer = studio.generalizers.query(gen.id, data["hit_ball_stops"][0], n_samples=2, n_steps=50)
    assert sum(m.weight for m in answer.modes) == pytest.approx(1.0)
    assert answer.modes[0].path.shape == (50, 2) and len(answer.samples) == 2
    result = studio.replay(gen.id, data["hit_ball_stops"][0])
    assert result.tries == 1 and result.details["distance"] >= 0.0
    assert len(result.frames) > 30  # about 1/30 s apart: the viewer replays them
    (execution,) = studio.executions(hit)
    assert execution.id == result.execution_id and execution.kind == "replay"
    assert execution.details["weights"] == result.weights.tolist()
    assert studio.executions(hit)[-1].kind == "replay"
