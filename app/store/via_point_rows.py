"""A skill's state, via-point rows and undo revisions (and its fitted parameters), in SQLAlchemy Core.

A via-point change rewrites a few rows of one skill many times a second while a user drags;
these statements skip the ORM's unit of work (identity map, flush ordering, refreshes), are
built once and touch only the rows that change. Values are plain dicts with the
:class:`ViaPoint` columns except ``skill_id`` and ``created_at`` (``id``, ``phase``,
``position``, ``orientation``, ``position_sigma``, ``orientation_sigma``, ``mode``, ``source``).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from sqlalchemy import Connection, bindparam, delete, insert, select, update

from app.store.models import Skill, ViaPoint, ViaPointRevision

#: The columns of a via-point a change may set (all but its id, skill and creation time).
VALUE_COLUMNS = ("phase", "position", "orientation", "position_sigma", "orientation_sigma", "mode", "source")

_POINTS = ViaPoint.__table__.c
_REVISIONS = ViaPointRevision.__table__.c
_SKILLS = Skill.__table__.c

_SELECT_STATE = select(_SKILLS.revision, _SKILLS.generation).where(_SKILLS.id == bindparam("skill"))
#: FOR NO KEY UPDATE: other writers of the skill wait, inserts of rows referencing it do not.
#: SQLite has no row locks: there the file's one writer is the lock.
_LOCK_STATE = _SELECT_STATE.with_for_update(key_share=True)
_SELECT_ROWS = (
    select(_POINTS.id, *(_POINTS[name] for name in VALUE_COLUMNS))
    .where(_POINTS.skill_id == bindparam("skill"))
    .order_by(_POINTS.phase.desc())
)
_DELETE_ROWS = delete(ViaPoint.__table__).where(_POINTS.id.in_(bindparam("ids", expanding=True)))
_PARK_ROW = update(ViaPoint.__table__).where(_POINTS.id == bindparam("row")).values(phase=bindparam("parked"))
_UPDATE_ROW = update(ViaPoint.__table__).where(_POINTS.id == bindparam("row"))
_INSERT_ROW = insert(ViaPoint.__table__)
_DROP_REVISIONS = delete(ViaPointRevision.__table__).where(
    _REVISIONS.skill_id == bindparam("skill"), _REVISIONS.number >= bindparam("number")
)
_INSERT_REVISION = insert(ViaPointRevision.__table__)
_SELECT_REVISION_ROW = select(_REVISIONS.points, _REVISIONS.params, _REVISIONS.previous_params).where(
    _REVISIONS.skill_id == bindparam("skill"), _REVISIONS.number == bindparam("number")
)
_SET_REVISION = (
    update(Skill.__table__)
    .where(_SKILLS.id == bindparam("skill"))
    .values(revision=bindparam("number"), generation=_SKILLS.generation + 1)
)
_SET_PARAMS = update(Skill.__table__).where(_SKILLS.id == bindparam("skill"))


@dataclass(frozen=True)
class Revision:
    """One stored revision: its via-points (dicts with ``id``) and, for a re-fit, the fitted
    parameters after (``params``) and before it (``previous_params``); both None otherwise."""

    points: list[dict[str, Any]]
    params: dict[str, Any] | None = None
    previous_params: dict[str, Any] | None = None


@dataclass(frozen=True)
class SkillState:
    """A skill's undo cursor (:attr:`Skill.revision`) and change count (:attr:`Skill.generation`)."""

    revision: int
    generation: int


def skill_state(connection: Connection, skill_id: int) -> SkillState | None:
    """The skill's state (one primary-key lookup), or None when there is no such skill."""
    row = connection.execute(_SELECT_STATE, {"skill": skill_id}).first()
    return None if row is None else SkillState(row.revision, row.generation)


def lock_skill(connection: Connection, skill_id: int) -> SkillState | None:
    """:func:`skill_state`, locking the skill's row until the transaction ends (``FOR NO KEY
    UPDATE`` on PostgreSQL; SQLite writers hold the whole file), so no other writer changes the
    skill meanwhile."""
    row = connection.execute(_LOCK_STATE, {"skill": skill_id}).first()
    return None if row is None else SkillState(row.revision, row.generation)


def via_point_rows(connection: Connection, skill_id: int) -> list[dict[str, Any]]:
    """The skill's via-points from phase 1 to 0, each as a dict with its ``id``."""
    return [dict(row._mapping) for row in connection.execute(_SELECT_ROWS, {"skill": skill_id})]


def replace_via_point_rows(
    connection: Connection,
    skill_id: int,
    stored: Sequence[dict[str, Any]],
    points: Sequence[tuple[int | None, dict[str, Any]]],
) -> list[int]:
    """Make ``points`` the skill's via-points, given the ``stored`` rows (:func:`via_point_rows`).

    A point with the id of a stored row updates that row (only if a value differs), one with
    another id is inserted under it (undo of a deletion), one without id (None) gets a new id;
    stored rows not named are deleted.

    Returns:
        The id of each point, in the order of ``points``.
    """
    old = {row["id"]: row for row in stored}
    named = {i for i, _ in points if i is not None}
    gone = [i for i in old if i not in named]
    if gone:
        connection.execute(_DELETE_ROWS, {"ids": gone})
    changed = [(i, values) for i, values in points if i in old and _differs(old[i], values)]
    # (skill, phase) is unique row by row: park moved rows on free phases (< 0) first.
    for i, values in changed:
        if old[i]["phase"] != values["phase"]:
            connection.execute(_PARK_ROW, {"row": i, "parked": -float(i)})
    for i, values in changed:
        connection.execute(_UPDATE_ROW, {"row": i, **_values(values)})
    ids = []
    for i, values in points:
        if i is None or i not in old:
            row = {"skill_id": skill_id, **_values(values)}
            if i is not None:
                row["id"] = i
            i = connection.execute(_INSERT_ROW, row).inserted_primary_key[0]
        ids.append(int(i))
    return ids


def record_revision(connection: Connection, skill_id: int, number: int, revision: Revision) -> None:
    """Store ``revision`` as number ``number`` of the skill, dropping later ones (a new branch)."""
    connection.execute(_DROP_REVISIONS, {"skill": skill_id, "number": number})
    row = {"skill_id": skill_id, "number": number, "points": revision.points}
    connection.execute(
        _INSERT_REVISION, {**row, "params": revision.params, "previous_params": revision.previous_params}
    )


def revision(connection: Connection, skill_id: int, number: int) -> Revision | None:
    """Revision ``number`` of the skill, or None when it has no such revision."""
    row = connection.execute(_SELECT_REVISION_ROW, {"skill": skill_id, "number": number}).first()
    return None if row is None else Revision(row.points, row.params, row.previous_params)


def set_params(connection: Connection, skill_id: int, params: dict[str, Any]) -> None:
    """Make ``params`` the skill's fitted parameters (:attr:`Skill.params`)."""
    connection.execute(_SET_PARAMS, {"skill": skill_id, "params": params})


def set_revision(connection: Connection, skill_id: int, number: int) -> None:
    """Move the skill's undo cursor to ``number`` and count the change in its ``generation``
    (its ``updated_at`` becomes now)."""
    connection.execute(_SET_REVISION, {"skill": skill_id, "number": number})


def _values(values: dict[str, Any]) -> dict[str, Any]:
    return {name: values[name] for name in VALUE_COLUMNS}


def _differs(row: dict[str, Any], values: dict[str, Any]) -> bool:
    return any(row[name] != values[name] for name in VALUE_COLUMNS)
