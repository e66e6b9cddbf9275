"""Tables of the studio database, as SQLAlchemy 2 typed declarative models.

A :class:`Skill` owns its demonstrations, via-points, via-point revisions, generalizers and
executions: deleting a skill deletes them all, through the ORM (``delete-orphan`` cascades) and
through SQL alike (``ON DELETE CASCADE`` foreign keys; the store turns foreign keys on). A
generalizer may also exist without a skill (``skill_id`` NULL).

Arrays are stored as ``.npy`` bytes and saved directories as zip bytes (see
:mod:`app.store.arrays`). JSON columns track assignment and top-level changes (``d[k] = v``,
``lst.append(v)``); a change deeper inside (``points[0]["phase"] = 0.5``) needs the whole value
assigned again. Timestamps are timezone-aware UTC datetimes. Byte columns are BLOB on SQLite, bytea on
PostgreSQL. :mod:`app.store.migrations` holds the revisions of these tables.
"""

from __future__ import annotations

from datetime import datetime, timezone
from typing import Any

from sqlalchemy import JSON, DateTime, Dialect, ForeignKey, UniqueConstraint, false
from sqlalchemy.ext.mutable import MutableDict, MutableList
from sqlalchemy.orm import DeclarativeBase, Mapped, mapped_column, relationship
from sqlalchemy.types import TypeDecorator

_JSON_DICT = MutableDict.as_mutable(JSON(none_as_null=True))  # None is SQL NULL, not "null"
_JSON_LIST = MutableList.as_mutable(JSON(none_as_null=True))
_OWNED = "all, delete-orphan"


def _utcnow() -> datetime:
    """Returns the current time as a timezone-aware UTC datetime."""
    return datetime.now(timezone.utc)


class UTCDateTime(TypeDecorator[datetime]):
    """A datetime stored as naive UTC (SQLite keeps no zone) and read back as aware UTC."""

    impl = DateTime
    cache_ok = True

    def process_bind_param(self, value: datetime | None, dialect: Dialect) -> datetime | None:
        """Converts an aware datetime to naive UTC; a naive one is refused as ambiguous."""
        if value is None:
            return None
        if value.tzinfo is None:
            raise ValueError(f"naive datetime {value} is ambiguous: give a timezone-aware (UTC) datetime")
        return value.astimezone(timezone.utc).replace(tzinfo=None)

    def process_result_value(self, value: datetime | None, dialect: Dialect) -> datetime | None:
        """Marks a stored naive UTC datetime as UTC."""
        return None if value is None else value.replace(tzinfo=timezone.utc)


_NEVER_REUSE_IDS = {"sqlite_autoincrement": True}  # ids of deleted rows are never handed out again


class Base(DeclarativeBase):
    """Declarative base of all studio tables."""

    type_annotation_map = {datetime: UTCDateTime}  # noqa: RUF012 (read by SQLAlchemy, never mutated)


class Skill(Base):
    """A learned movement: its configuration, the fitted model and everything attached to it.

    ``kind`` is "taskspace" or "position". ``config`` holds the learning settings (kernel count,
    elementary kind, duration, n_dims, ...), ``params`` the fitted engine model's ``to_dict()``
    without user via-points (None before fitting). ``revision`` is the undo cursor: the number
    of the :class:`ViaPointRevision` the current via-points correspond to; it moves back on undo.
    ``generation`` only grows: by one in every transaction that changes ``params``, the
    via-points or ``revision``, so a process's cached model is current while it matches.
    """

    __tablename__ = "skills"
    __table_args__ = _NEVER_REUSE_IDS

    id: Mapped[int] = mapped_column(primary_key=True)
    name: Mapped[str] = mapped_column(unique=True)
    kind: Mapped[str]
    scene: Mapped[str | None]
    arm: Mapped[str | None]
    config: Mapped[dict[str, Any]] = mapped_column(_JSON_DICT)
    params: Mapped[dict[str, Any] | None] = mapped_column(_JSON_DICT)
    revision: Mapped[int] = mapped_column(default=0)
    generation: Mapped[int] = mapped_column(default=0, server_default="0")
    created_at: Mapped[datetime] = mapped_column(default=_utcnow)
    updated_at: Mapped[datetime] = mapped_column(default=_utcnow, onupdate=_utcnow)

    demonstrations: Mapped[list[Demonstration]] = relationship(
        back_populates="skill", cascade=_OWNED, passive_deletes=True, order_by="Demonstration.id"
    )
    via_points: Mapped[list[ViaPoint]] = relationship(
        back_populates="skill", cascade=_OWNED, passive_deletes=True, order_by="ViaPoint.phase.desc()"
    )
    revisions: Mapped[list[ViaPointRevision]] = relationship(
        back_populates="skill", cascade=_OWNED, passive_deletes=True, order_by="ViaPointRevision.number"
    )
    generalizers: Mapped[list[Generalizer]] = relationship(
        back_populates="skill", cascade=_OWNED, passive_deletes=True, order_by="Generalizer.id"
    )
    executions: Mapped[list[Execution]] = relationship(
        back_populates="skill", cascade=_OWNED, passive_deletes=True, order_by="Execution.id"
    )


class Demonstration(Base):
    """One recorded trajectory of a skill.

    ``source`` is "bundled", "upload", "teach" or "api". ``times`` is the ``.npy`` of the
    (n_steps,) sample times in [s], ``values`` that of the (n_steps, n_dims) samples. An
    ``excluded`` demonstration is kept but left out of fitting.
    """

    __tablename__ = "demonstrations"
    __table_args__ = _NEVER_REUSE_IDS

    id: Mapped[int] = mapped_column(primary_key=True)
    skill_id: Mapped[int] = mapped_column(ForeignKey("skills.id", ondelete="CASCADE"), index=True)
    name: Mapped[str]
    source: Mapped[str]
    times: Mapped[bytes]
    values: Mapped[bytes]
    excluded: Mapped[bool] = mapped_column(default=False, server_default=false())
    created_at: Mapped[datetime] = mapped_column(default=_utcnow)

    skill: Mapped[Skill] = relationship(back_populates="demonstrations")


class ViaPoint(Base):
    """A user via-point of a skill, at most one per phase.

    ``phase`` lies in [0, 1] (1 = start, 0 = goal). ``position`` and ``orientation`` (a unit
    quaternion w, x, y, z) may each be None when only the other is constrained; the sigmas are
    the allowed deviations (0 = pass exactly). ``mode`` is "auto", "elementary" or
    "conditioning"; ``source`` is "drag", "button", "correction", "api", "seed", "planner" or
    "teach".
    """

    __tablename__ = "via_points"
    __table_args__ = (UniqueConstraint("skill_id", "phase"), _NEVER_REUSE_IDS)

    id: Mapped[int] = mapped_column(primary_key=True)
    skill_id: Mapped[int] = mapped_column(ForeignKey("skills.id", ondelete="CASCADE"), index=True)
    phase: Mapped[float]
    position: Mapped[list[float] | None] = mapped_column(_JSON_LIST)
    orientation: Mapped[list[float] | None] = mapped_column(_JSON_LIST)
    position_sigma: Mapped[float] = mapped_column(default=0.0)
    orientation_sigma: Mapped[float] = mapped_column(default=0.0)
    mode: Mapped[str]
    source: Mapped[str]
    created_at: Mapped[datetime] = mapped_column(default=_utcnow)

    skill: Mapped[Skill] = relationship(back_populates="via_points")


class ViaPointRevision(Base):
    """The full via-point list of a skill after one change, for undo and redo.

    ``points`` holds one dict per via-point with its ``id`` and the :class:`ViaPoint` columns
    except timestamps (phase, position, orientation, sigmas, mode, source), so undo and redo
    restore every point under its own id. Revisions written by schema version 1 have no ``id``.

    A re-fit is a revision too: ``params`` holds the skill's fitted parameters after it and
    ``previous_params`` those before it (redo sets the first, undo the second); both are None
    for a via-point change, which keeps the parameters.
    """

    __tablename__ = "via_point_revisions"
    __table_args__ = (UniqueConstraint("skill_id", "number"), _NEVER_REUSE_IDS)

    id: Mapped[int] = mapped_column(primary_key=True)
    skill_id: Mapped[int] = mapped_column(ForeignKey("skills.id", ondelete="CASCADE"))
    number: Mapped[int]
    points: Mapped[list[dict[str, Any]]] = mapped_column(_JSON_LIST)
    params: Mapped[dict[str, Any] | None] = mapped_column(_JSON_DICT)
    previous_params: Mapped[dict[str, Any] | None] = mapped_column(_JSON_DICT)

    skill: Mapped[Skill] = relationship(back_populates="revisions")


class Generalizer(Base):
    """A model mapping task parameters to skill parameters (e.g. kind "mdn" or "gpr").

    Deleted with its skill, if it has one. ``state`` is the packed directory its
    ``Generalizer.save`` wrote (None before training). ``status`` is "untrained", "training",
    "trained" or "failed"; ``progress`` lies in [0, 1]; ``error`` says why training failed.
    """

    __tablename__ = "generalizers"
    __table_args__ = _NEVER_REUSE_IDS

    id: Mapped[int] = mapped_column(primary_key=True)
    name: Mapped[str] = mapped_column(unique=True)
    skill_id: Mapped[int | None] = mapped_column(ForeignKey("skills.id", ondelete="CASCADE"), index=True)
    kind: Mapped[str]
    parameter_names: Mapped[list[str]] = mapped_column(_JSON_LIST)
    config: Mapped[dict[str, Any]] = mapped_column(_JSON_DICT)
    state: Mapped[bytes | None]
    status: Mapped[str] = mapped_column(default="untrained")
    progress: Mapped[float] = mapped_column(default=0.0)
    error: Mapped[str | None]
    metrics: Mapped[dict[str, Any]] = mapped_column(_JSON_DICT, default=dict)
    created_at: Mapped[datetime] = mapped_column(default=_utcnow)
    updated_at: Mapped[datetime] = mapped_column(default=_utcnow, onupdate=_utcnow)

    skill: Mapped[Skill | None] = relationship(back_populates="generalizers")


class Execution(Base):
    """One run of a skill in the simulator.

    ``kind`` is "play", "replay" or "samples"; ``outcome`` is "running", "success", "failure" or
    "stopped"; ``finished_at`` stays None while running.
    """

    __tablename__ = "executions"
    __table_args__ = _NEVER_REUSE_IDS

    id: Mapped[int] = mapped_column(primary_key=True)
    skill_id: Mapped[int] = mapped_column(ForeignKey("skills.id", ondelete="CASCADE"), index=True)
    kind: Mapped[str]
    outcome: Mapped[str]
    details: Mapped[dict[str, Any]] = mapped_column(_JSON_DICT, default=dict)
    started_at: Mapped[datetime] = mapped_column(default=_utcnow)
    finished_at: Mapped[datetime | None]

    skill: Mapped[Skill] = relationship(back_populates="executions")
