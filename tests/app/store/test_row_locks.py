"""Row locks of a shared PostgreSQL database: a writer of a skill holds off the other writers of
that skill until it commits, and nothing else (rows referencing the skill, other skills)."""

from __future__ import annotations

import pytest
from sqlalchemy import text
from sqlalchemy.exc import OperationalError

from app.bench.cluster import Cluster
from app.store import Demonstration, Skill, Store
from app.store.via_point_rows import lock_skill


def test_a_locked_skill_waits_for_its_writer_and_only_it(postgres: Cluster) -> None:
    url = postgres.create()
    with Store(url) as first, Store(url) as second:
        with first.transaction() as session:
            session.add_all([Skill(name=name, kind="position", config={}) for name in ("locked", "other")])
        with first.transaction() as writer:
            assert lock_skill(writer.connection(), 1) is not None
            with second.transaction() as session:  # another process's writes that need no lock of skill 1
                session.execute(text("SET LOCAL lock_timeout = '5s'"))
                session.add(Demonstration(skill_id=1, name="d", source="api", times=b"", values=b""))
                session.flush()
                assert lock_skill(session.connection(), 2) is not None
            with pytest.raises(OperationalError, match="lock timeout"), second.transaction() as session:
                session.execute(text("SET LOCAL lock_timeout = '200ms'"))
                lock_skill(session.connection(), 1)  # a second writer of skill 1 waits for the first
        with second.transaction() as session:  # the first committed: its lock is gone
            assert lock_skill(session.connection(), 1) is not None
