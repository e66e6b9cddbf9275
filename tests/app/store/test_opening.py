"""What opening a store checks and repairs: the file lock, damage, old schemas, interrupted work,
bad locations."""

from __future__ import annotations

import multiprocessing
import sqlite3
import threading
from pathlib import Path

import numpy as np
import pytest
from sqlalchemy import select, text
from sqlalchemy.dialects import sqlite
from sqlalchemy.exc import OperationalError
from sqlalchemy.schema import CreateIndex, CreateTable

from app.bench.cluster import Cluster
from app.store import (
    INTERRUPTED,
    INTERRUPTED_EXECUTION,
    Base,
    Execution,
    Generalizer,
    LocationError,
    Skill,
    Store,
    StoreError,
    ViaPoint,
    head,
    lock_path,
    to_npy,
)


def new_skill(store: Store, name: str) -> int:
    with store.transaction() as session:
        skill = Skill(name=name, kind="position", config={"n_dims": 2})
        session.add(skill)
        session.flush()
        return skill.id


def test_a_second_store_on_the_same_file_is_refused_until_the_first_closes(tmp_path: Path) -> None:
    path = tmp_path / "studio.sqlite3"
    first = Store(path)
    with pytest.raises(StoreError, match="in use by another VMP Studio server") as refused:
        Store(path)
    assert str(lock_path(path)) in str(refused.value) and "--db" in str(refused.value)
    first.close()
    with Store(path) as second:
        assert new_skill(second, "after") == 1


def test_several_stores_share_a_postgresql_database(postgres: Cluster) -> None:
    url = postgres.create()
    with Store(url) as first, Store(url) as second:
        assert first.shared and second.shared and first.path is None
        made = new_skill(first, "made by the first")
        with second.read() as session:
            assert session.get(Skill, made).name == "made by the first"


def open_and_close(url: str, together: threading.Barrier) -> None:
    """Child process: opens the store at ``url`` as soon as every sibling is ready to."""
    together.wait()
    Store(url).close()


def test_processes_opening_a_shared_database_at_once_upgrade_it_once(postgres: Cluster) -> None:
    url = postgres.create()
    with Store(url) as running:  # a studio serving on meanwhile: the others are not alone
        with running.transaction() as session:  # the database as revision 0003 left it
            session.execute(text("ALTER TABLE skills DROP COLUMN generation"))
            session.execute(text("UPDATE alembic_version SET version_num = '0003'"))
        context = multiprocessing.get_context("spawn")
        together = context.Barrier(3)
        processes = [context.Process(target=open_and_close, args=(url, together)) for _ in range(3)]
        for process in processes:
            process.start()
        for process in processes:
            process.join(120)
        assert [process.exitcode for process in processes] == [0, 0, 0]  # none failed to upgrade
        with running.read() as session:
            assert session.execute(text("SELECT version_num FROM alembic_version")).all() == [(head(),)]
        assert new_skill(running, "after the upgrade") == 1  # skills.generation is back


def test_ids_of_deleted_rows_are_never_reused(database: str | Path) -> None:
    with Store(database) as store:
        first, second = new_skill(store, "a"), new_skill(store, "b")
        with store.transaction() as session:
            session.delete(session.get(Skill, second))
        assert (first, second, new_skill(store, "c")) == (1, 2, 3)


def write_version_1(path: Path) -> None:
    """A database as schema version 1 wrote it: the same tables without AUTOINCREMENT."""
    with sqlite3.connect(path) as connection:
        for table in Base.metadata.sorted_tables:
            ddl = str(CreateTable(table).compile(dialect=sqlite.dialect()))
            connection.execute(ddl.replace(" AUTOINCREMENT", ""))
            for index in table.indexes:
                connection.execute(str(CreateIndex(index).compile(dialect=sqlite.dialect())))
        connection.execute(
            "CREATE TABLE schema_info (key VARCHAR NOT NULL PRIMARY KEY, value VARCHAR NOT NULL)"
        )
        connection.execute("INSERT INTO schema_info VALUES ('version', '1')")
        for skill_id, name in ((1, "kept"), (2, "deleted")):
            connection.execute(
                "INSERT INTO skills (id, name, kind, config, revision, created_at, updated_at) "
                "VALUES (?, ?, 'position', '{}', 0, '2026-01-01', '2026-01-01')",
                (skill_id, name),
            )
        connection.execute(
            "INSERT INTO via_points (skill_id, phase, position, position_sigma, orientation_sigma, mode, "
            "source, created_at) VALUES (1, 0.5, '[0.1, 0.2]', 0, 0, 'auto', 'api', '2026-01-01')"
        )
        connection.execute("DELETE FROM skills WHERE id = 2")
    connection.close()


def test_a_version_1_database_is_upgraded_keeping_rows_and_ids(tmp_path: Path) -> None:
    path = tmp_path / "v1.sqlite3"
    write_version_1(path)
    with Store(path) as store:
        with store.read() as session:
            assert [(s.id, s.name) for s in session.scalars(select(Skill))] == [(1, "kept")]
            assert [(p.skill_id, p.phase, p.position) for p in session.scalars(select(ViaPoint))] == [
                (1, 0.5, [0.1, 0.2])
            ]
        # Ids deleted under version 1 left no trace, but from now on none is handed out again.
        assert new_skill(store, "new") == 2
        with store.transaction() as session:
            session.delete(session.get(Skill, 2))
        assert new_skill(store, "newer") == 3
        with store.transaction() as session:
            session.delete(session.get(Skill, 1))  # the foreign keys point at the new tables
        with store.read() as session:
            assert session.scalars(select(ViaPoint)).all() == []


@pytest.mark.parametrize("page", ["schema", "last"])
def test_a_damaged_file_is_refused_naming_it(tmp_path: Path, page: str) -> None:
    path = tmp_path / "damaged.sqlite3"
    with Store(path) as store, store.transaction() as session:
        for index in range(300):
            session.add(Skill(name=f"skill-{index:04d}", kind="position", config={"n": index}))
    with sqlite3.connect(path) as connection:
        page_size, pages = (
            connection.execute(f"PRAGMA {name}").fetchone()[0] for name in ("page_size", "page_count")
        )
    connection.close()
    assert pages > 10
    with path.open("r+b") as file:  # scribble over one page: of the schema's tables, or a late one
        file.seek((2 if page == "schema" else pages - 2) * page_size)
        file.write(np.random.default_rng(0).integers(0, 256, page_size, np.uint8).tobytes())
    with pytest.raises(StoreError, match=f"the database {path} is damaged .*restore it from a backup"):
        Store(path)
    Store(tmp_path / "other.sqlite3").close()  # the refused store released its lock and connections


def leave_running(store: Store) -> None:
    """A training generalizer, a trained one and a running execution, as a server killed meanwhile leaves them."""
    with store.transaction() as session:
        skill = Skill(name="reach", kind="position", config={})
        skill.generalizers.append(Generalizer(name="g", kind="gpr", parameter_names=["x"], config={}))
        skill.generalizers[0].status = "training"
        skill.generalizers.append(Generalizer(name="done", kind="gpr", parameter_names=["x"], config={}))
        skill.generalizers[1].status = "trained"
        skill.executions.append(Execution(kind="play", outcome="running", details={"speed": 1.0}))
        session.add(skill)


def statuses(store: Store) -> tuple[dict[str, tuple[str, str | None]], tuple[str, dict[str, object]]]:
    """Each generalizer's (status, error) by name, and the execution's (outcome, details)."""
    with store.read() as session:
        execution = session.scalars(select(Execution)).one()
        generalizers = {g.name: (g.status, g.error) for g in session.scalars(select(Generalizer))}
        return generalizers, (execution.outcome, execution.details)


FAILED = (
    {"g": ("failed", INTERRUPTED), "done": ("trained", None)},
    ("failure", {"speed": 1.0, "error": INTERRUPTED_EXECUTION}),
)


def test_work_left_running_by_a_stopped_server_is_marked_failed(database: str | Path) -> None:
    with Store(database) as store:
        leave_running(store)
    with Store(database) as store:
        assert statuses(store) == FAILED
        with store.read() as session:
            assert session.scalars(select(Execution)).one().finished_at is not None


def test_work_running_in_another_process_of_a_shared_database_is_left_alone(postgres: Cluster) -> None:
    url = postgres.create()
    with Store(url) as serving:
        leave_running(serving)
        running = statuses(serving)
        with Store(url) as joining:  # the first store still has the database open: its work runs on
            assert statuses(joining) == running
    with Store(url) as alone:  # every store closed: what was running is left over
        assert statuses(alone) == FAILED


@pytest.mark.parametrize(
    ("location", "message"),
    [
        (
            "mysql://host/studio",
            "--db mysql://... is not supported: give the path of an SQLite file or a PostgreSQL URL",
        ),
        (
            "postgresql://user:secret@host",
            "--db postgresql\\+psycopg://user:\\*\\*\\*@host names no database",
        ),
    ],
)
def test_a_bad_location_is_refused_naming_what_is_allowed(location: str, message: str) -> None:
    with pytest.raises(LocationError, match=message):
        Store(location)


def test_an_unreachable_postgresql_server_is_refused_without_the_password(tmp_path: Path) -> None:
    with pytest.raises(
        StoreError, match="cannot open the database postgresql\\+psycopg://user:\\*\\*\\*@/studio"
    ) as refused:
        Store(f"postgresql://user:secret@/studio?host={tmp_path}")
    assert "secret" not in str(refused.value)


def test_a_full_disk_fails_the_write_and_keeps_every_acknowledged_one(tmp_path: Path) -> None:
    acknowledged = []
    with Store(tmp_path / "s.sqlite3", max_bytes=256 * 1024) as store:
        with pytest.raises(OperationalError, match="database or disk is full"):
            for index in range(1000):
                with store.transaction() as session:
                    skill = Skill(name=f"s{index}", kind="position", config={})
                    session.add(skill)
                    session.flush()
                    skill.params = {"blob": to_npy(np.zeros(1000)).hex()}
                acknowledged.append(f"s{index}")
        assert len(acknowledged) > 5
    with Store(tmp_path / "s.sqlite3") as store, store.read() as session:
        assert session.scalars(select(Skill.name).order_by(Skill.id)).all() == acknowledged
