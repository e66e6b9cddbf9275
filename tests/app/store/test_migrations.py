"""Upgrading a database of schema version 2 (no exclusion flag, no fit revisions) to the current one."""

from __future__ import annotations

import sqlite3
from pathlib import Path

import numpy as np
from sqlalchemy import select

from app.service import Studio
from app.skills import ViaPointRecord
from app.store import SCHEMA_VERSION, Demonstration, SchemaInfo, Skill, Store, ViaPointRevision


def write_version_2(path: Path) -> tuple[int, list[int]]:
    """A database as schema version 2 wrote it, with a fitted skill, two demonstrations and one
    via-point change; returns the skill's id and its demonstrations' ids."""
    with Store(path) as store:
        studio = Studio(store, simulate=False)
        skill = studio.skills.create("old", {"kind": "position", "n_dims": 2, "n_kernels": 6}).id
        t = np.linspace(0.0, 1.0, 30)
        demos = [(f"d{k}", t, np.column_stack([t, np.sin(np.pi * t) + k])) for k in range(2)]
        ids = [v.id for v in studio.skills.add_demonstrations(skill, demos)]
        studio.skills.fit(skill)
        studio.skills.add_via_point(skill, ViaPointRecord(0.5, position=(0.5, 2.0)))
        studio.close()
    with sqlite3.connect(path) as connection:
        connection.execute("ALTER TABLE demonstrations DROP COLUMN excluded")
        connection.execute("ALTER TABLE via_point_revisions DROP COLUMN params")
        connection.execute("ALTER TABLE via_point_revisions DROP COLUMN previous_params")
        connection.execute("UPDATE schema_info SET value = '2' WHERE key = 'version'")
    connection.close()
    return skill, ids


def test_a_version_2_database_is_upgraded_and_its_skills_work_as_before(tmp_path: Path) -> None:
    path = tmp_path / "v2.sqlite3"
    skill, demo_ids = write_version_2(path)
    with Store(path) as store:
        with store.read() as session:
            version = session.scalar(select(SchemaInfo.value).where(SchemaInfo.key == "version"))
            assert version == str(SCHEMA_VERSION) == "3"
            assert [(d.id, d.excluded) for d in session.scalars(select(Demonstration))] == [
                (demo_ids[0], False),
                (demo_ids[1], False),
            ]
            revisions = session.scalars(select(ViaPointRevision)).all()
            assert [(r.number, r.params, r.previous_params) for r in revisions] == [(1, None, None)]
            params = session.get(Skill, skill).params
        studio = Studio(store, simulate=False)
        try:
            fitted = studio.skills.model(skill).to_dict()
            studio.skills.set_excluded(skill, demo_ids[1], True)
            studio.skills.fit(skill)  # a re-fit is now a revision ...
            assert studio.skills.get(skill).revision == 2
            studio.skills.undo(skill)  # ... and undo brings the old model back
            assert studio.skills.model(skill).to_dict() == fitted
            studio.skills.undo(skill)  # the old via-point revision keeps the weights
            assert studio.skills.via_points(skill) == []
            with store.read() as session:
                assert session.get(Skill, skill).params == params
        finally:
            studio.close()
