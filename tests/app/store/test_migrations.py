"""Upgrading SQLite databases written before Alembic (schema versions 2 and 3) to the newest revision."""

from __future__ import annotations

import sqlite3
from pathlib import Path

import numpy as np
import pytest
from sqlalchemy import select, text

from app.service import Studio
from app.skills import ViaPointRecord
from app.store import Demonstration, Skill, Store, StoreError, ViaPointRevision, head


def write_fitted_skill(path: Path) -> tuple[int, list[int]]:
    """A fitted skill with two demonstrations and one via-point change; returns its id and its
    demonstrations' ids."""
    with Store(path) as store:
        studio = Studio(store, simulate=False)
        skill = studio.skills.create("old", {"kind": "position", "n_dims": 2, "n_kernels": 6}).id
        t = np.linspace(0.0, 1.0, 30)
        demos = [(f"d{k}", t, np.column_stack([t, np.sin(np.pi * t) + k])) for k in range(2)]
        ids = [v.id for v in studio.skills.add_demonstrations(skill, demos)]
        studio.skills.fit(skill)
        studio.skills.add_via_point(skill, ViaPointRecord(0.5, position=(0.5, 2.0)))
        studio.close()
    return skill, ids


def make_legacy(path: Path, version: int) -> None:
    """Turns the file into one as schema ``version`` (2 or 3) wrote it: no skill generations, no
    alembic_version, the version in schema_info; version 2 also lacks exclusions and fit revisions."""
    with sqlite3.connect(path) as connection:
        connection.execute("ALTER TABLE skills DROP COLUMN generation")
        connection.execute("DROP TABLE alembic_version")
        connection.execute(
            "CREATE TABLE schema_info (key VARCHAR NOT NULL PRIMARY KEY, value VARCHAR NOT NULL)"
        )
        connection.execute("INSERT INTO schema_info VALUES ('version', ?)", (str(version),))
        if version == 2:
            connection.execute("ALTER TABLE demonstrations DROP COLUMN excluded")
            connection.execute("ALTER TABLE via_point_revisions DROP COLUMN params")
            connection.execute("ALTER TABLE via_point_revisions DROP COLUMN previous_params")
    connection.close()


@pytest.mark.parametrize("version", [2, 3])
def test_a_pre_alembic_database_is_upgraded_and_its_skills_work_as_before(
    tmp_path: Path, version: int
) -> None:
    path = tmp_path / f"v{version}.sqlite3"
    skill, demo_ids = write_fitted_skill(path)
    make_legacy(path, version)
    with Store(path) as store:
        with store.read() as session:
            tables = {
                row[0] for row in session.execute(text("SELECT name FROM sqlite_master WHERE type = 'table'"))
            }
            assert "schema_info" not in tables
            assert session.scalar(text("SELECT version_num FROM alembic_version")) == head()
            assert [(d.id, d.excluded) for d in session.scalars(select(Demonstration))] == [
                (demo_ids[0], False),
                (demo_ids[1], False),
            ]
            revisions = session.scalars(select(ViaPointRevision)).all()
            assert [(r.number, r.params, r.previous_params) for r in revisions] == [(1, None, None)]
            assert session.get(Skill, skill).generation == 0
            params = session.get(Skill, skill).params
        studio = Studio(store, simulate=False)
        try:
            fitted = studio.skills.model(skill).to_dict()
            studio.skills.set_excluded(skill, demo_ids[1], True)
            studio.skills.fit(skill)  # a re-fit is a revision ...
            assert studio.skills.get(skill).revision == 2
            studio.skills.undo(skill)  # ... and undo brings the old model back
            assert studio.skills.model(skill).to_dict() == fitted
            studio.skills.undo(skill)  # the old via-point revision keeps the weights
            assert studio.skills.via_points(skill) == []
            with store.read() as session:
                assert session.get(Skill, skill).params == params
                assert session.get(Skill, skill).generation == 3  # the fit and both undos
        finally:
            studio.close()


def test_a_newer_pre_alembic_version_is_refused_naming_what_is_upgraded(tmp_path: Path) -> None:
    path = tmp_path / "v9.sqlite3"
    write_fitted_skill(path)
    make_legacy(path, 9)
    with pytest.raises(
        StoreError,
        match=f"schema version 9, which this program cannot upgrade \\(it upgrades versions 1, 2, 3\\); "
        f"this program needs revision {head()}",
    ):
        Store(path)
