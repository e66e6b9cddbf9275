"""Ranking a generalizer's candidates (thesis sec. 6.2.2) in the studio's service, on real hit-ball rollouts.

A kernel-regression generalizer of the bundled hit-ball skill (60 demonstrations) learns to rank
from 4 tasks x (1 mode + 2 samples) = 12 real MuJoCo rollouts, of which (seeded, deterministic)
some succeed and most fail.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from app.errors import ConflictError
from app.seed import EXAMPLES
from app.service import Studio
from app.service.ranking import RANK_SAMPLES, ranking_tasks
from app.sim.rollout import HitBallSetup
from app.store import Store
from tests.support.waiting import wait_for
from vmp.exceptions import ConfigError


def _hit_ball(studio: Studio, task: str | None = "hit_ball") -> tuple[int, np.ndarray]:
    """A trained kernel-regression generalizer of the bundled hit-ball skill, and its training stops."""
    setup = HitBallSetup()
    config = {"kind": "position", "n_dims": 2, "n_kernels": setup.n_kernels, "elementary": "linear"}
    skill = studio.skills.create(f"hit ball {task}", config, scene="hit_ball", arm="right")
    with np.load(EXAMPLES, allow_pickle=False) as data:
        times, paths, stops = data["hit_ball_times"], data["hit_ball_paths"], data["hit_ball_stops"]
    demos = [(f"hit {i}", t, p) for i, (t, p) in enumerate(zip(times, paths, strict=True))]
    views = studio.skills.add_demonstrations(skill.id, demos)
    studio.skills.fit(skill.id)
    generalizer = studio.generalizers.create(
        f"stops {task}",
        skill.id,
        "kernel_regression",
        ["stop_x", "stop_y"],
        task_name=task,
        weight_scale=100.0,
    )
    _finish(
        studio, studio.generalizers.train(generalizer.id, stops, demonstration_ids=[v.id for v in views]).id
    )
    return generalizer.id, stops


def _finish(studio: Studio, job_id: int) -> dict:
    wait_for(lambda: studio.job(job_id).status not in ("queued", "running"), timeout=180.0, message="the job")
    job = studio.job(job_id)
    assert job.status == "done", job.error
    return job.result


def test_the_ranker_learns_from_rollouts_and_replays_and_replay_runs_the_best(tmp_path: Path) -> None:
    store = Store(tmp_path / "s.db")
    studio = Studio(store, simulate=False)
    gid, stops = _hit_ball(studio)
    with pytest.raises(ConflictError, match="has not learned to rank its samples yet"):
        studio.generalizers.query(gid, stops[0], rank=True)

    result = _finish(
        studio, studio.generalizers.train_ranker(gid, n_tasks=4, n_samples=2, seed=0, workers=2).id
    )
    assert result["checked"] == 12 and result["outcomes"] == 12 and 0 < result["solved"] < 12
    assert studio.generalizers.get(gid).metrics["ranker"] == {
        "outcomes": 12,
        "solved": result["solved"],
        "last_checked": 12,
        "last_solved": result["solved"],
    }

    answer = studio.generalizers.query(gid, stops[0], n_samples=RANK_SAMPLES, seed=3, rank=True)
    assert answer.sample_success is not None and answer.sample_success.shape == (RANK_SAMPLES,)
    scores = [answer.modes[0].predicted_success, *answer.sample_success]
    assert all(0.0 <= p <= 1.0 for p in scores)
    best = int(np.argmax(scores))
    assert answer.best == (("mode", 0) if best == 0 else ("sample", best - 1))
    studio.close()  # the ranker is stored with the generalizer: a restarted studio ranks alike
    store.close()
    store = Store(tmp_path / "s.db")
    studio = Studio(store, simulate=False)
    restarted = studio.generalizers.query(gid, stops[0], n_samples=RANK_SAMPLES, seed=3, rank=True)
    assert restarted.modes[0].predicted_success == answer.modes[0].predicted_success
    np.testing.assert_array_equal(restarted.sample_success, answer.sample_success)
    unranked = studio.generalizers.query(gid, stops[0], n_samples=RANK_SAMPLES, seed=3)
    np.testing.assert_array_equal(unranked.samples, answer.samples)  # ranking draws the same samples
    assert unranked.sample_success is None and unranked.modes[0].predicted_success is None

    replay = studio.replay(gid, stops[0], seed=3)  # a ranker exists: the best-ranked candidate runs
    assert replay.tries == 1
    assert replay.details["candidate"] == ("mode 1" if best == 0 else f"sample {best}")
    assert replay.details["predicted_success"] == pytest.approx(scores[best])
    expected = answer.modes[0].weights if best == 0 else None
    if expected is not None:
        np.testing.assert_allclose(replay.weights, expected)
    plain = studio.replay(gid, stops[0], seed=3, rank=False)  # the most probable mode, no ranking
    assert "candidate" not in plain.details
    np.testing.assert_allclose(plain.weights, answer.modes[0].weights)

    # the next ranking learns from what it checks, the earlier checks and the ranked replay's try
    again = _finish(
        studio, studio.generalizers.train_ranker(gid, n_tasks=1, n_samples=2, seed=1, workers=1).id
    )
    assert again["checked"] == 3 and again["outcomes"] == 12 + 1 + 3

    # a retrained generalizer has new candidates: its old ranker is dropped
    queries = stops[:30]
    _finish(studio, studio.generalizers.train(gid, queries, weights=np.zeros((30, 20))).id)
    assert "ranker" not in studio.generalizers.get(gid).metrics
    with pytest.raises(ConflictError, match="has not learned to rank"):
        studio.replay(gid, stops[0], rank=True)
    studio.close()
    store.close()


def test_ranking_tasks_lie_near_the_training_queries_inside_their_box() -> None:
    training = np.random.default_rng(0).uniform([0.5, -0.8], [2.5, 0.8], (50, 2))
    tasks = ranking_tasks(training, 500, np.random.default_rng(1))
    assert tasks.shape == (500, 2)
    assert np.all(tasks >= training.min(axis=0)) and np.all(tasks <= training.max(axis=0))
    nearest = np.min(np.linalg.norm(tasks[:, None] - training[None], axis=2), axis=1)
    assert np.median(nearest) < 0.1 * np.linalg.norm(training.std(axis=0)) * 2


def test_bad_ranking_requests_get_a_specific_error_and_change_nothing(studio: Studio) -> None:
    gid, _ = _hit_ball(studio)
    with pytest.raises(ConfigError, match=r"n_tasks must be an integer in \[1, 200\], got 0"):
        studio.generalizers.train_ranker(gid, n_tasks=0)
    with pytest.raises(ConfigError, match=r"n_samples must be an integer in \[0, 20\], got 21"):
        studio.generalizers.train_ranker(gid, n_samples=21)
    no_task, _ = _hit_ball(studio, task=None)
    with pytest.raises(ConflictError, match="has no task whose check could label its samples"):
        studio.generalizers.train_ranker(no_task)
    assert "ranker" not in studio.generalizers.get(gid).metrics
