"""The store on real SQLite files and PostgreSQL databases: byte encodings, round trip, rollback,
cascades, constraints, schema checks, threads."""

from __future__ import annotations

import io
import zipfile
from collections.abc import Callable, Iterator
from concurrent.futures import ThreadPoolExecutor
from datetime import datetime, timezone
from pathlib import Path

import numpy as np
import pytest
from sqlalchemy import LargeBinary, create_engine, func, inspect, select, text
from sqlalchemy.exc import IntegrityError

from app.store import (
    Demonstration,
    Execution,
    Generalizer,
    Skill,
    Store,
    StoreError,
    ViaPoint,
    ViaPointRevision,
    from_npy,
    head,
    pack_directory,
    parse_location,
    to_npy,
    unpack_directory,
)

OWNED = {Demonstration: 2, ViaPoint: 2, ViaPointRevision: 1, Generalizer: 1, Execution: 1}  # per add_skill


@pytest.fixture
def store(database: str | Path) -> Iterator[Store]:
    with Store(database) as opened:
        yield opened


def test_an_sqlite_file_gets_its_missing_folders(tmp_path: Path) -> None:
    with Store(tmp_path / "data" / "studio.sqlite3") as store:
        assert store.path == tmp_path / "data" / "studio.sqlite3" and not store.shared


def via_point(phase: float, mode: str = "auto", source: str = "api", **columns: object) -> ViaPoint:
    return ViaPoint(phase=phase, mode=mode, source=source, **columns)


def add_skill(store: Store, name: str = "reach") -> int:
    """Writes a skill with two demos, two via-points, a revision, a generalizer and an execution."""
    rng = np.random.default_rng(0)
    with store.transaction() as session:
        skill = Skill(name=name, kind="taskspace", scene="reach", arm="left", config={"n_kernels": 20})
        skill.params = {"weights": [[0.5, 1.5]], "version": 1}
        for index in range(2):
            times, values = to_npy(np.linspace(0.0, 1.0, 50)), to_npy(rng.normal(size=(50, 7)))
            demo = Demonstration(name=f"d{index}", source="upload", times=times, values=values)
            skill.demonstrations.append(demo)
        skill.via_points.append(via_point(0.25, position=[0.1, 0.2, 0.3], source="drag"))
        start_side = via_point(0.75, "elementary", orientation=[1.0, 0, 0, 0], orientation_sigma=0.1)
        skill.via_points.append(start_side)
        skill.revisions.append(ViaPointRevision(number=1, points=[{"phase": 0.25, "mode": "auto"}]))
        gen = Generalizer(name=name + "-mdn", kind="mdn", parameter_names=["x"], config={"k": 3}, state=b"z")
        skill.generalizers.append(gen)
        skill.executions.append(Execution(kind="play", outcome="success", details={"error_mm": 1.5}))
        session.add(skill)
        session.flush()
        return skill.id


def count(store: Store, model: type) -> int:
    with store.read() as session:
        return session.scalar(select(func.count()).select_from(model))


@pytest.mark.parametrize(
    "array", [np.random.default_rng(1).normal(size=(40, 3)), np.float32([1.5, -0.0, 1e-40])]
)
def test_npy_round_trip_is_bit_exact(array: np.ndarray) -> None:
    back = from_npy(to_npy(array))
    assert back.dtype == array.dtype and back.shape == array.shape
    assert back.tobytes() == array.tobytes()


def test_npy_refuses_objects_and_corrupt_bytes() -> None:
    with pytest.raises(StoreError, match="dtype object"):
        to_npy(np.array([1.0, "a"], dtype=object))
    data = to_npy(np.zeros((3, 3)))
    for corrupt in (b"not an array", data[:-4], b""):
        with pytest.raises(StoreError, match="corrupt"):
            from_npy(corrupt)


def test_pack_unpack_round_trip(tmp_path: Path) -> None:
    source = tmp_path / "model"
    (source / "nets").mkdir(parents=True)
    (source / "config.json").write_text('{"kind": "mdn"}')
    (source / "nets" / "state.pt").write_bytes(bytes(range(256)) * 10)
    data = pack_directory(source)
    assert pack_directory(source) == data
    unpack_directory(data, tmp_path / "copy")
    copy = tmp_path / "copy"
    names = sorted(p.relative_to(copy).as_posix() for p in copy.rglob("*"))
    assert names == ["config.json", "nets", "nets/state.pt"]
    for name in ("config.json", "nets/state.pt"):
        assert (copy / name).read_bytes() == (source / name).read_bytes()


@pytest.mark.parametrize("name", ["../evil", "/etc/evil", "a/../../evil"])
def test_unpack_refuses_escaping_names_and_bad_zips(tmp_path: Path, name: str) -> None:
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w") as archive:
        archive.writestr(name, b"x")
    with pytest.raises(StoreError, match="unsafe"):
        unpack_directory(buffer.getvalue(), tmp_path / "out")
    assert not (tmp_path / "evil").exists() and not (tmp_path / "out").exists()
    with pytest.raises(StoreError, match="zip"):
        unpack_directory(b"PK not a zip", tmp_path / "out")


def test_everything_reads_back_after_reopening(store: Store, database: str | Path) -> None:
    skill_id = add_skill(store)
    with store.read() as session:
        demos = [(from_npy(d.times), from_npy(d.values)) for d in session.get(Skill, skill_id).demonstrations]
    store.close()
    with Store(database) as reopened, reopened.read() as session:
        skill = session.get(Skill, skill_id)
        assert (skill.name, skill.kind, skill.scene, skill.arm) == ("reach", "taskspace", "reach", "left")
        assert skill.revision == 0
        assert skill.config == {"n_kernels": 20} and skill.params == {"weights": [[0.5, 1.5]], "version": 1}
        assert skill.created_at.tzinfo == timezone.utc
        assert abs(datetime.now(timezone.utc) - skill.updated_at).total_seconds() < 60
        for demo, (times, values) in zip(skill.demonstrations, demos, strict=True):
            np.testing.assert_array_equal(from_npy(demo.times), times)
            np.testing.assert_array_equal(from_npy(demo.values), values)
        goal_side, start_side = skill.via_points[1], skill.via_points[0]  # ordered start (x = 1) to goal
        assert (start_side.phase, start_side.position, start_side.orientation) == (0.75, None, [1.0, 0, 0, 0])
        assert (goal_side.phase, goal_side.position, goal_side.position_sigma) == (0.25, [0.1, 0.2, 0.3], 0.0)
        assert skill.revisions[0].points == [{"phase": 0.25, "mode": "auto"}]
        gen, run = skill.generalizers[0], skill.executions[0]
        assert (gen.status, gen.progress, gen.metrics, gen.state) == ("untrained", 0.0, {}, b"z")
        assert (gen.kind, gen.parameter_names, gen.config) == ("mdn", ["x"], {"k": 3})
        assert (run.kind, run.outcome, run.details, run.finished_at) == (
            "play",
            "success",
            {"error_mm": 1.5},
            None,
        )


def test_in_place_json_changes_are_saved(store: Store) -> None:
    skill_id = add_skill(store)
    with store.transaction() as session:
        skill = session.get(Skill, skill_id)
        skill.config["duration"] = 2.0
        skill.via_points[1].position[0] = 9.0
    with store.read() as session:
        skill = session.get(Skill, skill_id)
        assert skill.config == {"n_kernels": 20, "duration": 2.0} and skill.via_points[1].position == [
            9.0,
            0.2,
            0.3,
        ]


def test_exception_rolls_everything_back(store: Store) -> None:
    skill_id = add_skill(store)
    with pytest.raises(RuntimeError, match="boom"), store.transaction() as session:
        session.get(Skill, skill_id).name = "renamed"
        session.add(Skill(name="other", kind="position", config={}))
        session.flush()
        raise RuntimeError("boom")
    assert count(store, Skill) == 1
    with store.read() as session:
        assert session.get(Skill, skill_id).name == "reach"


@pytest.mark.parametrize("how", ["orm", "sql"])
def test_deleting_a_skill_deletes_what_it_owns(store: Store, how: str) -> None:
    skill_id = add_skill(store)
    kept_id = add_skill(store, "kept")
    with store.transaction() as session:
        if how == "orm":
            session.delete(session.get(Skill, skill_id))
        else:
            session.execute(text("DELETE FROM skills WHERE id = :id"), {"id": skill_id})
    assert {model: count(store, model) for model in OWNED} == OWNED  # only the kept skill's rows are left
    with store.read() as session:
        assert [s.id for s in session.scalars(select(Skill))] == [kept_id]


def test_same_phase_twice_leaves_nothing(store: Store) -> None:
    skill_id = add_skill(store)
    with pytest.raises(IntegrityError), store.transaction() as session:
        session.add(via_point(0.5, skill_id=skill_id, position=[0.0] * 3))
        session.add(via_point(0.5, skill_id=skill_id, orientation=[1.0, 0, 0, 0]))
    assert count(store, ViaPoint) == 2


def test_a_newer_schema_revision_is_refused_naming_both(store: Store, database: str | Path) -> None:
    assert head() == "0004"
    with store.read() as session:
        assert session.scalar(text("SELECT version_num FROM alembic_version")) == head()
    with store.transaction() as session:
        session.execute(text("UPDATE alembic_version SET version_num = '0099'"))
    store.close()
    with pytest.raises(
        StoreError,
        match=f"has schema revision 0099, which this program does not know .* needs revision {head()}",
    ):
        Store(database)


def test_another_programs_database_is_refused_naming_its_tables(
    make_database: Callable[[], str | Path],
) -> None:
    foreign = make_database()
    engine = create_engine(parse_location(foreign).url)
    with engine.begin() as connection:
        connection.execute(text("CREATE TABLE photos (id INTEGER PRIMARY KEY)"))
    engine.dispose()
    with pytest.raises(StoreError, match="has no VMP Studio schema version \\(tables photos"):
        Store(foreign)


def test_a_file_that_is_no_database_is_refused(tmp_path: Path) -> None:
    (tmp_path / "garbage.sqlite3").write_bytes(b"x" * 4096)
    with pytest.raises(StoreError, match="cannot open"):
        Store(tmp_path / "garbage.sqlite3")


def test_concurrent_writers_and_readers(store: Store) -> None:
    skill_id = add_skill(store)

    def write(worker: int) -> None:
        for index in range(20):
            phase = (worker * 20 + index + 0.5) / 100  # never 0.25 or 0.75
            with store.transaction() as session:
                session.add(via_point(phase, skill_id=skill_id, position=[phase] * 3))
            assert count(store, ViaPoint) >= 3  # a reader in between sees committed writes

    with ThreadPoolExecutor(4) as pool:
        list(pool.map(write, range(4)))  # re-raises any error of a worker ("database is locked", ...)
    assert count(store, ViaPoint) == 2 + 80


def test_arrays_are_stored_as_npy_bytes_in_a_binary_column(store: Store) -> None:
    skill_id = add_skill(store)
    with store.read() as session:
        columns = {c["name"]: c["type"] for c in inspect(session.connection()).get_columns("demonstrations")}
        raw = session.execute(text("SELECT times FROM demonstrations WHERE skill_id = :id"), {"id": skill_id})
        stored = bytes(raw.scalars().first())
    assert isinstance(columns["times"], LargeBinary) and isinstance(
        columns["values"], LargeBinary
    )  # BLOB, bytea
    assert stored.startswith(b"\x93NUMPY")  # the .npy format, never a pickle
    np.testing.assert_array_equal(from_npy(stored), np.linspace(0.0, 1.0, 50))
