"""Stored executions of replays and sample tries: they start before they finish."""

from __future__ import annotations

from datetime import UTC, datetime

import numpy as np
import pytest

from app.seed import EXAMPLES, seed_examples
from app.service import Studio
from app.store import Store
from tests.support.waiting import wait_for


@pytest.fixture
def hit_ball(tmp_path):
    """A studio without the live simulation, its hit-ball skill and a trained GPR generalizer."""
    store = Store(tmp_path / "s.db")
    studio = Studio(store, simulate=False)
    seed_examples(studio, train=False)
    hit = next(s.id for s in studio.skills.all() if s.name == "hit ball")
    demos = studio.skills.demonstrations(hit)[:12]
    with np.load(EXAMPLES) as data:
        stops = data["hit_ball_stops"][:12]
    gen = studio.generalizers.create(
        "gpr", hit, "gpr", ["stop_x", "stop_y"], {"variance": 1.0}, "hit_ball", 100.0
    )
    job = studio.generalizers.train(gen.id, stops, demonstration_ids=[d.id for d in demos])
    wait_for(lambda: studio.job(job.id).status not in ("queued", "running"))
    assert studio.job(job.id).status == "done", studio.job(job.id).error
    yield studio, hit, gen.id, stops[0]
    studio.close()
    store.close()


@pytest.mark.parametrize(("n_samples", "kind"), [(0, "replay"), (2, "samples")])
def test_a_stored_replay_starts_when_called_and_finishes_after_it_started(hit_ball, n_samples, kind):
    studio, skill, generalizer, stop = hit_ball
    called = datetime.now(UTC)
    result = studio.replay(generalizer, stop, n_samples=n_samples)
    returned = datetime.now(UTC)
    (execution,) = [e for e in studio.executions(skill) if e.id == result.execution_id]
    started, finished = (
        datetime.fromisoformat(execution.started_at),
        datetime.fromisoformat(execution.finished_at),
    )
    assert execution.kind == kind
    # SQLite keeps microseconds: the stored times bracket the simulation's run, in order
    assert called <= started < finished <= returned
