"""Two studios on one PostgreSQL database, as two processes sharing it are: each sees the other's
changes through its cached models, and undo/redo moves one cursor per skill."""

from __future__ import annotations

import time
from collections.abc import Iterator
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest
from sqlalchemy import Engine, event

from app.bench.cluster import Cluster
from app.errors import ConflictError, NotFoundError
from app.service import Studio
from app.skills import ViaPointRecord
from app.store import Store

T = np.linspace(0.0, 1.0, 30)


@pytest.fixture
def studios(postgres: Cluster) -> Iterator[tuple[Studio, Studio]]:
    """Two studios, each with its own store (connections and caches), on one new database."""
    url = postgres.create()
    with Store(url) as first_store, Store(url) as second_store:
        first, second = Studio(first_store, simulate=False), Studio(second_store, simulate=False)
        yield first, second
        first.close()
        second.close()


def fitted(studio: Studio) -> int:
    """A fitted 2-D position skill with two demonstrations (y bulging by 0 and by 1)."""
    skill = studio.skills.create("shared", {"kind": "position", "n_dims": 2, "n_kernels": 8}).id
    demos = [(f"bend {k}", T, np.column_stack([T, k * np.sin(np.pi * T)])) for k in range(2)]
    studio.skills.add_demonstrations(skill, demos)
    studio.skills.fit(skill)
    return skill


def same_everywhere(a: Studio, b: Studio, skill: int) -> np.ndarray:
    """The skill's mean trajectory, after checking both studios serve the same one and via-points."""
    assert a.skills.via_points(skill) == b.skills.via_points(skill)
    assert a.skills.get(skill).revision == b.skills.get(skill).revision
    mean = a.skills.generate(skill, n_steps=21).mean
    np.testing.assert_array_equal(b.skills.generate(skill, n_steps=21).mean, mean)
    np.testing.assert_array_equal(b.skills.model(skill).mean(np.linspace(1, 0, 21)), mean)
    return mean


def test_fits_edits_and_undo_through_either_studio_are_seen_by_the_other(
    studios: tuple[Studio, Studio],
) -> None:
    a, b = studios
    skill = fitted(a)
    first_fit = same_everywhere(a, b, skill)  # both have the model cached now
    b.skills.add_via_point(skill, ViaPointRecord(0.5, position=(0.5, 2.0)))
    np.testing.assert_allclose(a.skills.mean(skill, [0.5])[0], [0.5, 2.0], atol=1e-9)  # not a's cached model
    with_point = same_everywhere(a, b, skill)
    a.skills.undo(skill)
    assert b.skills.via_points(skill) == []
    np.testing.assert_array_equal(same_everywhere(a, b, skill), first_fit)
    b.skills.redo(skill)
    np.testing.assert_array_equal(same_everywhere(a, b, skill), with_point)

    demo = b.skills.demonstrations(skill)[1].id
    b.skills.set_excluded(skill, demo, True)
    a.skills.fit(skill)  # a re-fit on the other studio: b's cached model is replaced
    refit = same_everywhere(a, b, skill)
    assert not np.allclose(refit, with_point)
    b.skills.undo(skill)  # undo of a's fit through b
    np.testing.assert_array_equal(same_everywhere(a, b, skill), with_point)

    a.skills.delete(skill)
    with pytest.raises(NotFoundError):
        b.skills.model(skill)
    with pytest.raises(NotFoundError):
        b.skills.via_points(skill)


def test_concurrent_changes_through_both_studios_make_one_undo_history(
    studios: tuple[Studio, Studio],
) -> None:
    a, b = studios
    skill = fitted(a)
    phases = [round(0.1 + 0.08 * k, 2) for k in range(10)]

    def add(index: int) -> None:
        studio = (a, b)[index % 2]
        studio.skills.add_via_point(skill, ViaPointRecord(phases[index], position=(phases[index], 0.5)))

    with ThreadPoolExecutor(4) as pool:
        list(pool.map(add, range(len(phases))))  # re-raises any error
    assert sorted(p.phase for p in b.skills.via_points(skill)) == phases
    assert a.skills.get(skill).revision == len(phases)  # no change lost, none counted twice
    for undone in range(1, len(phases) + 1):
        (a, b)[undone % 2].skills.undo(skill)  # alternately through each studio
        assert len(same_everywhere_points(a, b, skill)) == len(phases) - undone
    for studio in (a, b):
        with pytest.raises(ConflictError, match="nothing to undo"):
            studio.skills.undo(skill)


def same_everywhere_points(a: Studio, b: Studio, skill: int) -> list[float]:
    """The skill's via-point phases, after checking both studios serve the same."""
    same_everywhere(a, b, skill)
    return [p.phase for p in a.skills.via_points(skill)]


def trained(studio: Studio, generalizer: int, weights: np.ndarray) -> None:
    """Trains the generalizer on two (query, weights) pairs: queries 0 and 1."""
    job = studio.generalizers.train(generalizer, [[0.0], [1.0]], weights)
    deadline = time.monotonic() + 60
    while studio.job(job.id).status in ("queued", "running"):
        assert time.monotonic() < deadline, "training did not end within 60 s"
        time.sleep(0.05)
    assert studio.job(job.id).status == "done", studio.job(job.id).error


@pytest.mark.filterwarnings("ignore::sklearn.exceptions.ConvergenceWarning")
def test_a_generalizer_trained_again_by_the_other_studio_answers_anew(studios: tuple[Studio, Studio]) -> None:
    a, b = studios
    skill = fitted(a)
    body = {"name": "g", "skill_id": skill, "kind": "kernel_regression", "parameter_names": ["b"]}
    generalizer = a.generalizers.create(**body).id
    n_weights = 2 * 8  # n_dims x n_kernels
    trained(a, generalizer, np.zeros((2, n_weights)))
    before = b.generalizers.query(generalizer, [0.5], n_steps=5).modes[0].weights  # b caches the model
    np.testing.assert_allclose(before, 0.0, atol=1e-9)
    trained(a, generalizer, np.ones((2, n_weights)))
    after = b.generalizers.query(generalizer, [0.5], n_steps=5).modes[0].weights
    np.testing.assert_allclose(after, 1.0, atol=1e-6)


def test_a_cached_model_costs_one_primary_key_lookup_per_use(studios: tuple[Studio, Studio]) -> None:
    a, _ = studios
    skill = fitted(a)
    a.skills.generate(skill, n_steps=21)  # the model, its configuration and the trajectory cached
    a.skills.via_points(skill)  # and the via-points
    statements: list[str] = []

    def record(_connection: object, _cursor: object, statement: str, *_: object) -> None:
        statements.append(" ".join(statement.split()))

    event.listen(Engine, "before_cursor_execute", record)
    try:
        a.skills.model(skill)
        a.skills.generate(skill, n_steps=21)
        a.skills.via_points(skill)
    finally:
        event.remove(Engine, "before_cursor_execute", record)
    assert len(statements) == 3, statements
    for statement in statements:
        assert statement.startswith("SELECT skills.revision, skills.generation FROM skills WHERE skills.id =")
