"""Improving a generalizer's skill in its task (thesis sec. 6.2.2, RL on top of SL), on real hit-ball rollouts.

The kernel-regression generalizer of the bundled hit-ball skill (as in the ranking tests) starts
CMA-ES or PI^BB at its mode or at the skill; tiny runs (2 updates x 3 rollouts, in this process) keep it fast.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from app.errors import ConflictError
from app.service import Studio
from app.sim.success import HitBallCheck
from tests.app.service.test_ranking import _finish, _hit_ball
from tests.support.waiting import wait_for
from vmp.exceptions import ConfigError

#: A target 0.5 m ahead of the ball [m] (the studio's initial marker).
TARGET = [1.15, -0.25]


def _events(studio: Studio) -> list[dict[str, Any]]:
    """The payloads of the "improve" events published from now on, each with its job's progress then."""
    seen: list[dict[str, Any]] = []

    def listen(topic: str, payload: dict[str, Any]) -> None:
        if topic == "improve":
            seen.append({**payload, "progress": studio.job(payload["job_id"]).progress})

    studio.subscribe(listen)
    return seen


def _weights(studio: Studio, skill_id: int) -> np.ndarray:
    return studio.skills.position_vmp(skill_id).weight_mean


@pytest.mark.parametrize("method", ["pibb", "cmaes"])
def test_improve_stores_the_best_weights_as_one_undoable_revision(studio: Studio, method: str) -> None:
    gid, _ = _hit_ball(studio)
    skill_id = studio.generalizers.get(gid).skill_id
    assert skill_id is not None
    before, revision = _weights(studio, skill_id), studio.skills.get(skill_id).revision
    events = _events(studio)
    job = studio.generalizers.improve(
        gid, TARGET, method=method, n_updates=2, batch_size=3, seed=1, workers=1
    )
    result = _finish(studio, job.id)

    curve = result["curve"]  # the mode's mean at 0 rollouts, then one point per update
    assert [p["rollouts"] for p in curve] == [0, 3, 6] and result["rollouts"] == 6 and not result["stopped"]
    best = [p["best_cost"] for p in curve]
    assert best[0] == result["start_cost"] and best[2] <= best[1] <= min(best[0], curve[1]["mean_cost"])
    assert result["best_cost"] == best[-1] < result["skill_cost"] and result["stored"]
    assert [(e["job_id"], e["update"], e["best_cost"]) for e in events] == [
        (job.id, k, cost) for k, cost in enumerate(best)
    ]
    progress = [e["progress"] for e in events]  # (2 + 3 k) / 8 rollouts after update k
    assert progress == pytest.approx([2 / 8, 5 / 8, 1.0]) and studio.job(job.id).progress == 1.0

    stored = _weights(studio, skill_id)
    np.testing.assert_array_equal(stored, result["best_weights"])
    assert result["revision"] == revision + 1 == studio.skills.get(skill_id).revision
    again = HitBallCheck().run(stored, TARGET)  # the stored skill, rolled out again
    assert again.details["distance"] == pytest.approx(result["best_cost"], abs=1e-9)
    assert result["success"] == again.success

    # the same run again finds the same best, which the skill has now: nothing is stored
    job = studio.generalizers.improve(
        gid, TARGET, method=method, n_updates=2, batch_size=3, seed=1, workers=1
    )
    same = _finish(studio, job.id)
    assert same["best_cost"] == same["skill_cost"] == result["best_cost"] and not same["stored"]
    assert same["revision"] == revision + 1 == studio.skills.get(skill_id).revision
    np.testing.assert_array_equal(_weights(studio, skill_id), stored)

    studio.skills.undo(skill_id)
    np.testing.assert_array_equal(_weights(studio, skill_id), before)
    assert studio.skills.get(skill_id).revision == revision
    studio.skills.redo(skill_id)
    np.testing.assert_array_equal(_weights(studio, skill_id), stored)


def test_a_run_from_the_skill_stores_only_weights_that_beat_the_skill(studio: Studio) -> None:
    gid, _ = _hit_ball(studio)
    skill_id = studio.generalizers.get(gid).skill_id
    assert skill_id is not None
    before, revision = _weights(studio, skill_id), studio.skills.get(skill_id).revision
    # seeded: the first draw of 2 misses the skill's own stop, the second beats it
    kept = _finish(
        studio, studio.generalizers.improve(gid, TARGET, "skill", n_updates=1, batch_size=2, workers=1).id
    )
    assert not kept["stored"] and kept["best_cost"] == kept["start_cost"] and kept["revision"] == revision
    np.testing.assert_array_equal(_weights(studio, skill_id), before)
    assert studio.skills.get(skill_id).revision == revision
    run = studio.generalizers.improve(gid, TARGET, "skill", n_updates=1, batch_size=2, seed=1, workers=1)
    better = _finish(studio, run.id)
    assert better["stored"] and better["best_cost"] < better["start_cost"] == kept["start_cost"]
    assert better["revision"] == revision + 1
    np.testing.assert_array_equal(_weights(studio, skill_id), better["best_weights"])


def test_a_stop_after_the_first_update_ends_early_and_keeps_its_best(studio: Studio) -> None:
    gid, _ = _hit_ball(studio)
    skill_id = studio.generalizers.get(gid).skill_id
    assert skill_id is not None
    revision = studio.skills.get(skill_id).revision
    studio.subscribe(
        lambda topic, payload: (
            studio.generalizers.stop_improving(gid) if topic == "improve" and payload["update"] == 1 else None
        )
    )
    job = studio.generalizers.improve(gid, TARGET, n_updates=5, batch_size=3, workers=1)
    result = _finish(studio, job.id)
    assert result["stopped"] and result["rollouts"] == 3 and len(result["curve"]) == 2
    assert result["best_cost"] == result["curve"][1]["best_cost"] <= result["start_cost"]
    np.testing.assert_array_equal(_weights(studio, skill_id), result["best_weights"])
    assert studio.skills.get(skill_id).revision == result["revision"] == revision + 1
    with pytest.raises(ConflictError, match=f"generalizer {gid} is not improving its skill; nothing to stop"):
        studio.generalizers.stop_improving(gid)


def test_a_cancelled_job_stores_nothing(studio: Studio) -> None:
    gid, _ = _hit_ball(studio)
    skill_id = studio.generalizers.get(gid).skill_id
    assert skill_id is not None
    before, revision = _weights(studio, skill_id), studio.skills.get(skill_id).revision
    studio.subscribe(
        lambda topic, payload: studio.cancel_job(payload["job_id"]) if topic == "improve" else None
    )
    job = studio.generalizers.improve(gid, TARGET, n_updates=5, batch_size=3, workers=1)
    wait_for(lambda: studio.job(job.id).status not in ("queued", "running"), timeout=60.0, message="the job")
    cancelled = studio.job(job.id)
    assert cancelled.status == "cancelled" and 0.0 < cancelled.progress < 1.0  # its rollouts advanced it
    np.testing.assert_array_equal(_weights(studio, skill_id), before)
    assert studio.skills.get(skill_id).revision == revision


def test_bad_requests_get_a_specific_error_and_change_nothing(studio: Studio) -> None:
    gid, _ = _hit_ball(studio)
    skill_id = studio.generalizers.get(gid).skill_id
    assert skill_id is not None
    before, revision = _weights(studio, skill_id), studio.skills.get(skill_id).revision
    improve = studio.generalizers.improve
    for options, message in (
        ({"method": "adam"}, r"method must be one of \['cmaes', 'pibb'\], got 'adam'"),
        ({"start": "demo"}, r"start must be one of \['mode', 'skill'\], got 'demo'"),
        ({"n_updates": 0}, r"n_updates must be an integer in \[1, 200\], got 0"),
        ({"n_updates": 201}, r"n_updates must be an integer in \[1, 200\], got 201"),
        ({"batch_size": 1}, r"batch_size must be an integer in \[2, 32\], got 1"),
        ({"batch_size": 33}, r"batch_size must be an integer in \[2, 32\], got 33"),
        ({"seed": -1}, r"seed must be an integer >= 0, got -1"),
        ({"mode": 1}, r"mode must be an integer in \[0, 0\] \(the generalizer has 1 modes here\), got 1"),
    ):
        with pytest.raises(ConfigError, match=message):
            improve(gid, TARGET, **options)
    no_task, _ = _hit_ball(studio, task=None)
    with pytest.raises(
        ConflictError, match=f"generalizer {no_task} has no task, so its rollouts have no cost"
    ):
        improve(no_task, TARGET)
    untrained = studio.generalizers.create(
        "untrained", skill_id, "kernel_regression", ["stop_x", "stop_y"], task_name="hit_ball"
    )
    with pytest.raises(ConflictError, match="is not trained yet, so it has no mode to start from"):
        improve(untrained.id, TARGET)

    running = improve(gid, TARGET, n_updates=200, batch_size=2, workers=1)
    with pytest.raises(
        ConflictError, match=f"generalizer {gid} is improving its skill already \\(job {running.id}\\)"
    ):
        improve(gid, TARGET)
    with pytest.raises(
        ConflictError, match=f"skill {skill_id} is being improved already through generalizer {gid}"
    ):
        improve(untrained.id, TARGET, start="skill")
    studio.cancel_job(running.id)
    wait_for(lambda: studio.job(running.id).status == "cancelled", timeout=60.0, message="the cancel")
    np.testing.assert_array_equal(_weights(studio, skill_id), before)
    assert studio.skills.get(skill_id).revision == revision
