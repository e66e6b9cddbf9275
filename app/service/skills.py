"""Skills, demonstrations and via-points.

:class:`Skills` holds skills, demonstrations and via-points: every change is one store
transaction, validated on a fresh engine model before anything is written, so a rejected
request changes nothing. Each change publishes an event (``topic, payload``) that the 3D
studio listens to, so the browser and the API can never disagree. Methods return frozen views
(:mod:`app.service.views`), never store rows or shared engine objects.

Via-point changes: the new list is validated and re-planned on a copy of the skill's fitted
base model before the store's write lock is taken; then one short transaction (SQLAlchemy Core,
:mod:`app.store.via_point_rows`) writes the rows that differ and the undo revision. Each skill
has its own change lock, so changes of different skills only queue for the store's writer.
The via-points after a change are cached, so reading them costs no store query.

A re-fit of a fitted skill is a revision too, holding the parameters before and after it:
undo restores the skill as it was before the fit (weights and via-points), redo refits it. So is
setting new weights (:meth:`Skills.set_weights`, e.g. the best found by "Improve").
A skill's first fit is not undoable (before it there is no model to go back to).

Models: each fitted skill has one immutable snapshot (the model with its via-points and its
base model without them), replaced after every successful commit. Evaluations run outside the
service's locks: a lock of the snapshot only (engine models cache lazily) and a short one around
the cache lookups, so a long generate on one skill never holds up another skill. Trajectories
are cached in a byte-bounded LRU (:data:`TRAJECTORY_CACHE_BYTES`).

Every cache entry belongs to one stored generation of its skill (:attr:`Skill.generation`, which
every committed change of the model, via-points or undo cursor raises). On a shared store
(PostgreSQL, where other studio processes write too) each use of a cached model or via-point
list first reads the stored generation (one primary-key lookup) and drops what is older. A
change is planned on what the process knows and committed only if the skill's row, locked in
the transaction, still has that generation; otherwise it is planned again on the newer state,
so undo and redo move one cursor per skill whichever process asks.
"""

from __future__ import annotations

import copy
import threading
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field, replace
from typing import Any, Literal

import numpy as np
import numpy.typing as npt
from sqlalchemy import func, select
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session

from app.errors import ConflictError, NotFoundError
from app.limits import MAX_DEMO_STEPS, check_demonstration, check_output_size
from app.service.cache import ByteLRU
from app.service.departures import Departures
from app.service.events import Events
from app.service.previews import DragPreviews
from app.service.views import (
    DemonstrationData,
    DemonstrationView,
    DepartureView,
    SkillView,
    Trajectory,
    ViaPointView,
)
from app.sim.loop import frozen
from app.sim.scene import SceneError, load_robot_config, resolve_scene
from app.skills import (
    DEMO_SOURCES,
    Model,
    SkillConfig,
    SkillConfigDict,
    ViaPointChange,
    ViaPointRecord,
    apply_via_points,
    check_record,
    copy_model,
    end_points,
    fit_model,
    model_from_params,
)
from app.store import Demonstration, Skill, Store, ViaPoint, ViaPointRevision, from_npy, to_npy
from app.store.via_point_rows import (
    Revision,
    SkillState,
    lock_skill,
    record_revision,
    replace_via_point_rows,
    revision,
    set_params,
    set_revision,
    skill_state,
    via_point_rows,
)
from vmp._validate import finite_array, vector
from vmp._validate import phases as phases_array
from vmp.departure import N_PHASES
from vmp.exceptions import ConfigError, ShapeError
from vmp.phase import LinearPhase
from vmp.vmp import VMP

#: A via-point's id (None: not stored yet) and its values.
Keyed = tuple[int | None, ViaPointRecord]

#: Most phases of one generated trajectory.
MAX_STEPS = 10_000
#: Most sampled trajectories of one request.
MAX_SAMPLES = 100
#: Derivatives a generate may add: per unit phase (dy/dx) or per second (dy/dt).
VelocityDomain = Literal["phase", "time"]
VELOCITY_DOMAINS: tuple[VelocityDomain, ...] = ("phase", "time")
#: Bytes of generated trajectories kept for repeated requests.
TRAJECTORY_CACHE_BYTES = 64 * 2**20

#: Cache key of a trajectory: skill id, model generation, n_steps, n_samples, seed, velocity.
TrajectoryKey = tuple[int, int, int, int, int, VelocityDomain | None]
#: Most times a change is planned again because another process changed the skill meanwhile.
CHANGE_ATTEMPTS = 50


class _Stale(Exception):
    """The skill's stored generation moved on since the change was planned (rolls it back)."""

    def __init__(self, generation: int) -> None:
        super().__init__(f"the skill is at generation {generation} now")
        self.generation = generation


@dataclass(frozen=True)
class _Snapshot:
    """A skill's model as of one stored generation; never changed once published.

    ``lock``: engine models fill caches lazily, so evaluations of one snapshot go one at a time.
    """

    model: Model
    base: Model  # the fitted model without user via-points: only copied, never evaluated
    generation: int
    lock: threading.Lock = field(default_factory=threading.Lock, compare=False)


def _record(row: ViaPoint) -> ViaPointRecord:
    return ViaPointRecord(
        phase=row.phase,
        position=None if row.position is None else tuple(row.position),
        orientation=None if row.orientation is None else tuple(row.orientation),
        position_sigma=row.position_sigma,
        orientation_sigma=row.orientation_sigma,
        mode=row.mode,
        source=row.source,
    )


def _stored_dict(view: ViaPointView) -> dict[str, Any]:
    """A via-point as stored in a revision: its id and its record's values."""
    return {"id": view.id, **view.record.to_dict()}


def _by_phase(views: Sequence[ViaPointView]) -> tuple[ViaPointView, ...]:
    """``views`` from phase 1 to 0."""
    return tuple(sorted(views, key=lambda view: -view.phase))


def _skill_view(skill: Skill, n_demos: int, n_via_points: int, latest_revision: int) -> SkillView:
    return SkillView(
        id=skill.id,
        name=skill.name,
        kind=skill.kind,
        scene=skill.scene,
        arm=skill.arm,
        config=SkillConfig.from_dict(skill.config),
        fitted=skill.params is not None,
        duration=None if skill.params is None else _duration(skill),
        n_demonstrations=n_demos,
        n_via_points=n_via_points,
        revision=skill.revision,
        can_undo=skill.revision > 0,
        can_redo=latest_revision > skill.revision,
        created_at=skill.created_at.isoformat(),
        updated_at=skill.updated_at.isoformat(),
    )


def _duration(skill: Skill) -> float:
    params = skill.params or {}
    part = params.get("position", params)
    return float(part.get("duration", SkillConfig.from_dict(skill.config).duration))


def demo_arrays(
    times: npt.ArrayLike, values: npt.ArrayLike, value_dims: int, name: str = "demonstration"
) -> tuple[np.ndarray, np.ndarray]:
    """Validated (n,) time stamps in [s] and (n, value_dims) values of one demonstration.

    Raises:
        ShapeError: Wrong shapes, times not increasing, or values out of the limits of
            :mod:`app.limits` (the message names the value and the range).
    """
    t = finite_array(f"{name} times", times, ndim=1)
    y = finite_array(f"{name} values", values, ndim=2)
    if y.shape[1] != value_dims:
        raise ShapeError(f"{name} values must have {value_dims} columns for this skill, got shape {y.shape}")
    if len(t) != len(y):
        raise ShapeError(f"{name} has {len(t)} time stamps but {len(y)} rows of values")
    if not 2 <= len(t) <= MAX_DEMO_STEPS:
        raise ShapeError(f"{name} must have 2 to {MAX_DEMO_STEPS} samples, got {len(t)}")
    check_demonstration(name, t, y)  # before any arithmetic on the values
    if np.any(np.diff(t) <= 0):
        raise ShapeError(f"{name} times must increase strictly")
    return t, y


def trajectory(model: Model, kind: str, x: np.ndarray, velocity: VelocityDomain | None) -> Trajectory:
    """``model``'s mean trajectory at (n,) phases ``x`` (from 1 to 0), without samples."""
    mean = model.mean(x)
    return Trajectory(
        kind=kind,
        phase=frozen(x),
        time=frozen(LinearPhase(model.duration).time(x)),
        mean=frozen(mean),
        std=frozen(model.std(x)),
        samples=frozen(np.zeros((0, *mean.shape))),
        velocity=None if velocity is None else frozen(model.velocity(x, time=velocity == "time")),
    )


@contextmanager
def _unique_name(name: str | None) -> Iterator[None]:
    """Turns the store's refusal of a second skill named ``name`` into a ConflictError."""
    try:
        yield
    except IntegrityError as error:
        raise ConflictError(f"a skill named {name!r} exists already") from error


class Skills:
    """Skills, their demonstrations and via-points, with undo/redo; thread-safe.

    Args:
        store: The open store.
        events: Where changes are published.
        cache_bytes: Budget of the cache of generated trajectories in [bytes].
    """

    def __init__(self, store: Store, events: Events, cache_bytes: int = TRAJECTORY_CACHE_BYTES) -> None:
        self.store, self._events = store, events
        self._models: dict[int, _Snapshot] = {}
        self._generations: dict[int, int] = {}  # newest stored generation known; never goes back
        self._configs: dict[int, SkillConfig] = {}
        self._via_point_views: dict[int, tuple[int, tuple[ViaPointView, ...]]] = {}  # by generation
        self._trajectories: ByteLRU[TrajectoryKey, Trajectory] = ByteLRU(cache_bytes, lambda t: t.nbytes)
        self._previews = DragPreviews()
        self._departures = Departures()
        self._cache_lock = threading.Lock()  # the dicts above; held for lookups only
        self._locks: dict[int, threading.Lock] = {}  # per skill: orders its changes with their cache updates

    # ------------------------------------------------------------------ skills
    def all(self) -> list[SkillView]:
        """Every skill, by id."""
        with self.store.read() as session:
            skills = session.scalars(select(Skill).order_by(Skill.id)).all()
            return [self._view(session, skill) for skill in skills]

    def get(self, skill_id: int) -> SkillView:
        """One skill's summary."""
        with self.store.read() as session:
            return self._view(session, self._skill(session, skill_id))

    def create(
        self, name: str, config: SkillConfigDict, scene: str | None = None, arm: str | None = None
    ) -> SkillView:
        """A new, unfitted skill. Raises ConflictError if the name is taken."""
        checked = SkillConfig.from_dict(config)
        name = check_name(name)
        check_place(scene, arm)
        if checked.kind == "taskspace" and arm is None:
            arm = "right"
        with _unique_name(name), self.store.transaction() as session:
            skill = Skill(name=name, kind=checked.kind, scene=scene, arm=arm, config=checked.to_dict())
            session.add(skill)
            session.flush()
            view = self._view(session, skill)
        self._events.publish("skills", {"id": view.id})
        return view

    def update(
        self, skill_id: int, name: str | None = None, scene: str | None = None, arm: str | None = None
    ) -> SkillView:
        """Rename a skill or move it to another scene or arm."""
        if scene is not None or arm is not None:
            current = self.get(skill_id)
            check_place(scene or current.scene, arm or current.arm)
        with _unique_name(name), self.store.transaction() as session:
            skill = self._skill(session, skill_id)
            if name is not None:
                skill.name = check_name(name)
            if scene is not None:
                skill.scene = scene
            if arm is not None:
                skill.arm = arm
            session.flush()
            view = self._view(session, skill)
        self._events.publish("skills", {"id": skill_id})
        self._events.publish("skill", {"id": skill_id})
        return view

    def duplicate(self, skill_id: int, name: str) -> SkillView:
        """A copy of a skill named ``name``: its configuration, place, fitted model, demonstrations
        (with their ``excluded`` flags) and via-points (under new ids), without its undo history,
        generalizers or executions. Its first revision is the copied via-points.

        Raises:
            ConflictError: The name is taken. NotFoundError: No such skill.
        """
        name = check_name(name)
        with _unique_name(name), self.store.transaction() as session:
            original = self._skill(session, skill_id, lock=True)  # its rows as of one state
            copy_row = Skill(
                name=name,
                kind=original.kind,
                scene=original.scene,
                arm=original.arm,
                config=dict(original.config),
                params=None if original.params is None else copy.deepcopy(dict(original.params)),
                revision=1,
            )
            session.add(copy_row)
            session.flush()
            session.add_all(
                Demonstration(
                    skill_id=copy_row.id,
                    name=d.name,
                    source=d.source,
                    times=d.times,
                    values=d.values,
                    excluded=d.excluded,
                )
                for d in original.demonstrations
            )
            points = [(None, _record(row).to_dict()) for row in original.via_points]
            ids = replace_via_point_rows(session.connection(), copy_row.id, [], points)
            stored = [{"id": i, **values} for i, (_, values) in zip(ids, points, strict=True)]
            record_revision(session.connection(), copy_row.id, 1, Revision(stored))
            session.flush()
            view = self._view(session, copy_row)
        self._events.publish("skills", {"id": view.id})
        return view

    def delete(self, skill_id: int) -> None:
        """Delete a skill with its demonstrations, via-points, generalizers and executions."""
        with self.store.transaction() as session:
            session.delete(self._skill(session, skill_id))
        self._forget(skill_id)
        self._events.publish("skills", {"id": skill_id, "deleted": True})

    def _forget(self, skill_id: int) -> None:
        """Drops everything cached of a deleted skill (ids are never reused)."""
        with self._cache_lock:
            self._models.pop(skill_id, None)
            self._configs.pop(skill_id, None)
            self._via_point_views.pop(skill_id, None)
            self._locks.pop(skill_id, None)
            self._generations[skill_id] = self._generations.get(skill_id, 0) + 1
        self._previews.invalidate(skill_id)
        self._departures.forget(skill_id)
        self._trajectories.discard(lambda key: key[0] != skill_id)

    # ------------------------------------------------------------------ demonstrations
    def add_demonstrations(
        self, skill_id: int, demos: Sequence[tuple[str, npt.ArrayLike, npt.ArrayLike]], source: str = "api"
    ) -> list[DemonstrationView]:
        """Store ``(name, times (n,) [s], values (n, d))`` demonstrations, all or none."""
        if source not in DEMO_SOURCES:
            raise ConfigError(f"a demonstration's source must be one of {list(DEMO_SOURCES)}, got {source!r}")
        if not demos:
            raise ShapeError("no demonstrations given")
        dims = self.config(skill_id).value_dims
        checked = [
            (check_name(name), *demo_arrays(times, values, dims, f"demonstration {i} ({name!r})"))
            for i, (name, times, values) in enumerate(demos)
        ]  # before the transaction: validation never holds the store's write lock
        with self.store.transaction() as session:
            self._skill(session, skill_id)
            rows = [
                Demonstration(skill_id=skill_id, name=name, source=source, times=to_npy(t), values=to_npy(y))
                for name, t, y in checked
            ]
            session.add_all(rows)
            session.flush()
            views = [self._demo_view(row) for row in rows]
        self._events.publish("skill", {"id": skill_id})
        return views

    def demonstrations(self, skill_id: int) -> list[DemonstrationView]:
        """Summaries of a skill's demonstrations."""
        with self.store.read() as session:
            return [self._demo_view(row) for row in self._skill(session, skill_id).demonstrations]

    def demonstration(self, skill_id: int, demo_id: int) -> DemonstrationData:
        """One demonstration with its arrays."""
        with self.store.read() as session:
            row = self._demo(session, skill_id, demo_id)
            return DemonstrationData(
                self._demo_view(row), frozen(from_npy(row.times)), frozen(from_npy(row.values))
            )

    def delete_demonstration(self, skill_id: int, demo_id: int) -> None:
        """Delete one demonstration (the fitted model stays until the next fit)."""
        with self.store.transaction() as session:
            session.delete(self._demo(session, skill_id, demo_id))
        self._events.publish("skill", {"id": skill_id})

    def set_excluded(self, skill_id: int, demo_id: int, excluded: bool) -> DemonstrationView:
        """Leave a demonstration out of fitting (``excluded``) or take it in again; the fitted
        model stays until the next fit."""
        if not isinstance(excluded, bool):
            raise ConfigError(f"excluded must be true or false, got {excluded!r}")
        with self.store.transaction() as session:
            row = self._demo(session, skill_id, demo_id)
            row.excluded = excluded
            session.flush()
            view = self._demo_view(row)
        self._events.publish("skill", {"id": skill_id})
        return view

    def demo_arrays(self, skill_id: int) -> list[tuple[np.ndarray, np.ndarray]]:
        """Every demonstration of a skill as (times, values)."""
        with self.store.read() as session:
            return [
                (from_npy(r.times), from_npy(r.values)) for r in self._skill(session, skill_id).demonstrations
            ]

    def fit(self, skill_id: int) -> SkillView:
        """(Re)learn a skill from its demonstrations not excluded, keeping its via-points.

        A re-fit is a new revision (undo returns to the model before it); a first fit is not.
        The regression runs outside every lock; if the demonstrations change meanwhile, the fit
        is refused (ConflictError) rather than stored for a set it did not see.

        Raises:
            ConflictError: The skill has no demonstrations (or all are excluded), or they
                changed during the fit.
            ViaPointError: A stored via-point cannot be met by the new model (nothing changes).
        """
        with self.store.read() as session:
            skill = self._skill(session, skill_id)
            rows = [r for r in skill.demonstrations if not r.excluded]
            if not rows:
                what = "all its demonstrations are excluded" if skill.demonstrations else "it has none"
                raise ConflictError(
                    f"skill {skill_id} has no demonstrations to fit ({what}); upload some first"
                )
            config = SkillConfig.from_dict(skill.config)
            seen = [(r.id, r.excluded) for r in skill.demonstrations]
            demos = [(from_npy(r.times), from_npy(r.values)) for r in rows]
        base = fit_model(config, demos)
        with self._change_lock(skill_id), self.store.transaction() as session:
            skill = self._skill(session, skill_id, lock=True)  # its rows read after the lock
            if [(r.id, r.excluded) for r in skill.demonstrations] != seen:
                raise ConflictError(
                    f"the demonstrations of skill {skill_id} changed during the fit; fit again"
                )
            model, view, generation = self._store_base(session, skill, base)
        self._cache(skill_id, model, base, generation)
        self._events.publish("skill", {"id": skill_id, "fitted": True})
        return view

    def set_weights(self, skill_id: int, weights: npt.ArrayLike) -> SkillView:
        """Make ``weights`` the mean of a position skill's weight distribution (e.g. improved by
        reinforcement learning), as one undoable revision: undo restores the weights before it,
        redo re-applies them. The via-points and the weight covariance stay.

        Args:
            weights: (n_dims * n_kernels,) weight mean, dimension-major.

        Raises:
            ConflictError: The skill is not fitted or not a position skill.
            ShapeError, NonFiniteError: ``weights`` has another length or is not finite.
            ViaPointError: A stored via-point cannot be met with them (nothing changes).
        """
        with self._change_lock(skill_id), self.store.transaction() as session:
            skill = self._skill(session, skill_id, lock=True)
            if skill.params is None:
                raise ConflictError(f"skill {skill_id} ({skill.name!r}) is not fitted yet; fit it first")
            config = SkillConfig.from_dict(skill.config)
            if config.kind == "taskspace":
                raise ConflictError(
                    f"skill {skill_id} is a task-space skill; weights are set on position skills"
                )
            size = len(skill.params["weight_mean"])
            params = {
                **copy.deepcopy(dict(skill.params)),
                "weight_mean": vector("weights", weights, size).tolist(),
            }
            base = model_from_params(config, params)
            model, view, generation = self._store_base(session, skill, base)
        self._cache(skill_id, model, base, generation)
        self._events.publish("skill", {"id": skill_id, "fitted": True})
        return view

    def _store_base(self, session: Session, skill: Skill, base: Model) -> tuple[Model, SkillView, int]:
        """In the transaction that locked ``skill``'s row: make ``base`` its fitted model, keeping its
        via-points, as a new revision unless the skill was not fitted (a first fit is not undoable).
        Returns the model with the via-points, the skill's view and its new stored generation."""
        records = [_record(row) for row in skill.via_points]
        model = copy_model(base)
        apply_via_points(model, records)
        previous, params = skill.params, base.to_dict()
        if previous is not None:
            points = [
                {"id": row.id, **record.to_dict()}
                for row, record in zip(skill.via_points, records, strict=True)
            ]
            changed = Revision(points, params, copy.deepcopy(dict(previous)))
            record_revision(session.connection(), skill.id, skill.revision + 1, changed)
            skill.revision += 1
        skill.params = params
        skill.generation += 1
        session.flush()
        return model, self._view(session, skill), skill.generation

    # ------------------------------------------------------------------ via-points
    def cached_via_points(self, skill_id: int) -> list[ViaPointView] | None:
        """:meth:`via_points` if known without reading the store (after any change), else None;
        always None on a shared store, where another process may have changed them."""
        if self.store.shared:
            return None
        with self._cache_lock:
            cached = self._via_point_views.get(skill_id)
            current = cached is not None and cached[0] == self._generations.get(skill_id)
        return list(cached[1]) if cached is not None and current else None

    def via_points(self, skill_id: int) -> list[ViaPointView]:
        """A skill's stored via-points, from phase 1 to 0 (read once per change of the skill)."""
        return list(self._points(skill_id)[1])

    def _points(self, skill_id: int) -> tuple[int, tuple[ViaPointView, ...]]:
        """The skill's stored via-points and the generation they are of."""
        self._refresh(skill_id)
        with self._cache_lock:
            cached = self._via_point_views.get(skill_id)
            if cached is not None and cached[0] == self._generations.get(skill_id):
                return cached
        with self.store.read() as session:
            state = skill_state(session.connection(), skill_id)
            if state is None:
                raise NotFoundError(f"no skill with id {skill_id}")
            rows = via_point_rows(session.connection(), skill_id)
        views = tuple(ViaPointView.of(row["id"], ViaPointRecord.from_dict(row)) for row in rows)
        self._seen(skill_id, state.generation)
        with self._cache_lock:
            if self._generations.get(skill_id) == state.generation:
                self._via_point_views[skill_id] = (state.generation, views)
        return state.generation, views

    def add_via_point(self, skill_id: int, record: ViaPointRecord) -> ViaPointView:
        """Add (or replace at the same phase) a via-point; re-plans and stores it."""

        def change(points: list[Keyed]) -> list[Keyed]:
            return [(i, r) for i, r in points if r.phase != record.phase] + [(None, record)]

        views = self._change(skill_id, change)
        return next(view for view in views if view.phase == record.phase)

    def add_via_points(self, skill_id: int, records: Sequence[ViaPointRecord]) -> list[ViaPointView]:
        """Add several via-points (each replacing one at its phase) as one change: one undo removes
        them all. Returns the views of the added ones, in the order of ``records``."""
        phases = [record.phase for record in records]

        def change(points: list[Keyed]) -> list[Keyed]:
            kept = [(i, r) for i, r in points if r.phase not in phases]
            return kept + [(None, record) for record in records]

        views = {view.phase: view for view in self._change(skill_id, change)}
        return [views[phase] for phase in phases]

    def update_via_point(self, skill_id: int, via_point_id: int, **changes: ViaPointChange) -> ViaPointView:
        """Change fields of a stored via-point (phase, position, orientation, tolerances, mode)."""
        holder: dict[str, float] = {}

        def change(points: list[Keyed]) -> list[Keyed]:
            stored = dict(points)
            if via_point_id not in stored:
                raise NotFoundError(f"skill {skill_id} has no via-point with id {via_point_id}")
            moved = stored[via_point_id].moved(**changes)
            holder["phase"] = moved.phase
            kept = [(i, r) for i, r in points if i != via_point_id and r.phase != moved.phase]
            return [*kept, (via_point_id, moved)]

        views = self._change(skill_id, change)
        return next(view for view in views if view.phase == holder["phase"])

    def delete_via_point(self, skill_id: int, via_point_id: int) -> None:
        """Delete a stored via-point; the skill re-plans without it."""

        def change(points: list[Keyed]) -> list[Keyed]:
            if via_point_id not in dict(points):
                raise NotFoundError(f"skill {skill_id} has no via-point with id {via_point_id}")
            return [(i, r) for i, r in points if i != via_point_id]

        self._change(skill_id, change)

    def undo(self, skill_id: int) -> list[ViaPointView]:
        """Return the via-points to the state before the last change (ConflictError if none)."""
        return self._step_revision(skill_id, -1)

    def redo(self, skill_id: int) -> list[ViaPointView]:
        """Re-apply the change undone last (ConflictError if none)."""
        return self._step_revision(skill_id, +1)

    # ------------------------------------------------------------------ models
    def model(self, skill_id: int) -> Model:
        """A private copy of the skill's current model with its via-points (free to change)."""
        snapshot = self._snapshot(skill_id)
        with snapshot.lock:
            return copy_model(snapshot.model)

    def mean(self, skill_id: int, phases: npt.ArrayLike) -> np.ndarray:
        """(n, d) mean of the skill at ``phases`` (poses for a task-space skill)."""
        snapshot = self._snapshot(skill_id)
        with snapshot.lock:
            return snapshot.model.mean(np.atleast_1d(np.asarray(phases, dtype=float)))

    def end_points(self, skill_id: int) -> list[tuple[float, np.ndarray]]:
        """Every constrained phase of the skill (start and goal included) as (phase, value)."""
        snapshot = self._snapshot(skill_id)
        with snapshot.lock:
            return end_points(snapshot.model)

    def mean_for_weights(self, skill_id: int, weights: npt.ArrayLike, phases: np.ndarray) -> np.ndarray:
        """(m, n, n_dims) means at (n,) ``phases`` of a position skill run with (m, n_weights) ``weights``."""
        snapshot = self._snapshot(skill_id)
        if not isinstance(snapshot.model, VMP):
            raise ConflictError("generalizers work on position skills (their VMP weights)")
        with snapshot.lock:
            return snapshot.model.mean_for_weights(weights, phases)

    def position_vmp(self, skill_id: int) -> VMP:
        """A copy of a position skill's VMP (ConflictError for a task-space skill)."""
        model = self.model(skill_id)
        if not isinstance(model, VMP):
            raise ConflictError("generalizers work on position skills (their VMP weights)")
        return model

    def config(self, skill_id: int) -> SkillConfig:
        """The skill's configuration (fixed at creation, so cached)."""
        with self._cache_lock:
            config = self._configs.get(skill_id)
        if config is None:
            with self.store.read() as session:
                config = SkillConfig.from_dict(self._skill(session, skill_id).config)
            with self._cache_lock:
                self._configs[skill_id] = config
        return config

    def generate(
        self,
        skill_id: int,
        n_steps: int = 100,
        n_samples: int = 0,
        seed: int = 0,
        velocity: VelocityDomain | None = None,
    ) -> Trajectory:
        """The skill's trajectory at ``n_steps`` phases from 1 to 0; cached until the skill changes.

        Args:
            n_steps: Phases, in [2, 10000]. n_samples: Sampled trajectories, in [0, 100].
            velocity: None, or the mean velocity per unit phase ("phase") or per second ("time").

        Raises:
            ConfigError: Out-of-range sizes, or more than :data:`MAX_OUTPUT_NUMBERS` numbers.
            ConflictError: The skill is not fitted.
        """
        if not isinstance(n_steps, int) or not 2 <= n_steps <= MAX_STEPS:
            raise ConfigError(f"n_steps must be an integer in [2, {MAX_STEPS}], got {n_steps!r}")
        if not isinstance(n_samples, int) or not 0 <= n_samples <= MAX_SAMPLES:
            raise ConfigError(f"n_samples must be an integer in [0, {MAX_SAMPLES}], got {n_samples!r}")
        if velocity not in (None, *VELOCITY_DOMAINS):
            raise ConfigError(f"velocity must be one of {list(VELOCITY_DOMAINS)} or None, got {velocity!r}")
        check_output_size(n_steps, n_samples, self.config(skill_id).value_dims)
        snapshot = self._snapshot(skill_id)
        base_key = (skill_id, snapshot.generation, n_steps, 0, 0, velocity)
        base = self._trajectories.get(base_key)
        if base is None:  # mean, std and velocity: the same for every seed
            with snapshot.lock:  # this skill's model only: other skills go on meanwhile
                base = replace(
                    trajectory(
                        snapshot.model, self.config(skill_id).kind, np.linspace(1.0, 0.0, n_steps), velocity
                    ),
                    departure=self._departures.of(
                        skill_id, snapshot.generation, snapshot.model, snapshot.base
                    ),
                )
            self._trajectories.put(base_key, base)
        if n_samples == 0:
            return base
        key = (skill_id, snapshot.generation, n_steps, n_samples, seed, velocity)
        result = self._trajectories.get(key)
        if result is None:
            with snapshot.lock:
                samples = snapshot.model.sample(base.phase, n_samples, seed)
            samples.setflags(write=False)  # a new array the engine holds no reference to: no copy
            result = replace(base, samples=samples)
            self._trajectories.put(key, result)
        return result

    def motion(self, skill_id: int, phases: npt.ArrayLike, seed: int | None = None) -> Trajectory:
        """The skill at (n,) ``phases`` in [0, 1] (e.g. of a time grid): mean, std and velocity per
        second and, with a ``seed``, the one sample it draws (``samples`` (1, n, d)); not cached.

        Raises:
            ConfigError: Fewer than 2 or more than :data:`MAX_STEPS` phases.
            PhaseRangeError: A phase lies outside [0, 1].
            ConflictError: The skill is not fitted.
        """
        x = phases_array("phases", phases)
        if not 2 <= len(x) <= MAX_STEPS:
            raise ConfigError(f"a motion has 2 to {MAX_STEPS} phases, got {len(x)}")
        snapshot = self._snapshot(skill_id)
        with snapshot.lock:
            result = trajectory(snapshot.model, self.config(skill_id).kind, x, "time")
            if seed is None:
                return result
            samples = snapshot.model.sample(result.phase, 1, seed)
        samples.setflags(write=False)
        return replace(result, samples=samples)

    def preview(self, skill_id: int, record: ViaPointRecord, n_steps: int = 100) -> np.ndarray:
        """Mean with ``record`` added, without storing it (live drag re-planning): (n_steps, 3)
        positions of a task-space skill, (n_steps, d) values of a position skill.

        Uses one private scratch copy per dragged skill (:class:`DragPreviews`), so a drag's
        updates cost one re-plan each; it is dropped when the skill changes.
        """
        return self._preview(skill_id, record, n_steps, measure=False)[0]

    def drag_preview(
        self, skill_id: int, record: ViaPointRecord, n_steps: int = 100
    ) -> tuple[np.ndarray, DepartureView | None]:
        """:meth:`preview` and its departure, from one snapshot of the skill: the preview's
        positions against the stored band, for an intermediate via-point at N_PHASES phases (the
        figure its stored change then gets); None for a dragged start or goal, which moves the
        band itself, or another number of phases."""
        return self._preview(skill_id, record, n_steps, measure=True)

    def _preview(
        self, skill_id: int, record: ViaPointRecord, n_steps: int, measure: bool
    ) -> tuple[np.ndarray, DepartureView | None]:
        check_record(self.config(skill_id), record)
        snapshot = self._snapshot(skill_id)
        with snapshot.lock:
            mean = self._previews.mean(
                skill_id, snapshot.generation, snapshot.model, record, np.linspace(1.0, 0.0, n_steps)
            )
            if not measure or record.phase in (0.0, 1.0) or n_steps != N_PHASES:
                return mean, None
            return mean, self._departures.of_positions(skill_id, snapshot.model, snapshot.base, mean)

    @property
    def cached_bytes(self) -> int:
        """Bytes of generated trajectories cached now (at most ``cache_bytes``)."""
        return self._trajectories.bytes

    def end_preview(self, skill_id: int) -> None:
        """Drop the scratch copy of a drag."""
        self._previews.invalidate(skill_id)

    def _snapshot(self, skill_id: int) -> _Snapshot:
        """The skill's current model snapshot (ConflictError when it is not fitted)."""
        snapshot = self._loaded(skill_id)
        if snapshot is None:
            raise ConflictError(
                f"skill {skill_id} ({self.get(skill_id).name!r}) is not fitted yet; fit it first"
            )
        return snapshot

    def _loaded(self, skill_id: int) -> _Snapshot | None:
        """The skill's current model snapshot, loaded from the store on first use; None if not fitted."""
        self._refresh(skill_id)
        with self._cache_lock:
            snapshot = self._models.get(skill_id)
        if snapshot is not None:
            return snapshot
        with self.store.read() as session:
            skill = self._skill(session, skill_id)
            if skill.params is None:
                return None
            config, params, generation = SkillConfig.from_dict(skill.config), skill.params, skill.generation
            records = [_record(row) for row in skill.via_points]
        base = model_from_params(config, params)
        model = copy_model(base)
        apply_via_points(model, records)
        snapshot = _Snapshot(model, base, generation)
        self._seen(skill_id, generation)
        with self._cache_lock:
            if self._generations.get(skill_id) != generation:
                return snapshot  # changed meanwhile: use it once, cache only the newer one
            return self._models.setdefault(skill_id, snapshot)

    def _refresh(self, skill_id: int) -> None:
        """On a shared store: drops the skill's cached entries older than its stored generation
        (one primary-key lookup). Raises NotFoundError when the skill is gone."""
        if not self.store.shared:
            return  # this process is the only writer: its caches follow every change
        with self.store.read() as session:
            state = skill_state(session.connection(), skill_id)
        if state is None:
            self._forget(skill_id)
            raise NotFoundError(f"no skill with id {skill_id}")
        self._seen(skill_id, state.generation)

    def _seen(self, skill_id: int, generation: int) -> None:
        """Raises the skill's known generation to ``generation`` (read from the store), dropping
        the cached entries of older ones."""
        with self._cache_lock:
            if generation <= self._generations.get(skill_id, -1):
                return
            self._generations[skill_id] = generation
            self._models.pop(skill_id, None)
            self._via_point_views.pop(skill_id, None)
        self._previews.invalidate(skill_id)
        self._trajectories.discard(lambda key: key[0] != skill_id)

    # ------------------------------------------------------------------ internals
    def _change(self, skill_id: int, change: Callable[[list[Keyed]], list[Keyed]]) -> list[ViaPointView]:
        """Apply ``change`` to the (id, record) list as a new revision; returns the views of its result.

        The new list is validated and re-planned first; only then one short transaction writes
        the rows that differ and the revision (planned again if another process changed the
        skill meanwhile).
        """
        with self._change_lock(skill_id):
            for _ in range(CHANGE_ATTEMPTS):
                try:
                    generation, stored = self._points(skill_id)
                    points = change([(view.id, view.record) for view in stored])
                    model, base = self._replanned(skill_id, generation, points)
                    with self.store.transaction() as session:
                        state = self._locked(session, skill_id, generation)
                        views = self._write(session, skill_id, stored, points)
                        stored_views = Revision([_stored_dict(v) for v in views])
                        record_revision(session.connection(), skill_id, state.revision + 1, stored_views)
                        set_revision(session.connection(), skill_id, state.revision + 1)
                except _Stale as stale:
                    self._seen(skill_id, stale.generation)
                    continue
                self._cache(skill_id, model, base, generation + 1, views=_by_phase(views))
                break
            else:
                raise self._contended(skill_id)
        self._events.publish("skill", {"id": skill_id})
        return views

    def _locked(self, session: Session, skill_id: int, generation: int) -> SkillState:
        """Locks the skill's row for the transaction; raises _Stale unless it is at ``generation``."""
        state = lock_skill(session.connection(), skill_id)
        if state is None:
            self._forget(skill_id)
            raise NotFoundError(f"no skill with id {skill_id}")
        if state.generation != generation:
            raise _Stale(state.generation)
        return state

    def _contended(self, skill_id: int) -> ConflictError:
        return ConflictError(
            f"skill {skill_id} changed {CHANGE_ATTEMPTS} times in other studio processes while this "
            "change was planned; try again"
        )

    def _change_lock(self, skill_id: int) -> threading.Lock:
        """The lock that orders the changes of one skill's model and via-points with their cache
        updates (changes of other skills go on meanwhile; the store orders the writes)."""
        with self._cache_lock:
            return self._locks.setdefault(skill_id, threading.Lock())

    def _cache(
        self,
        skill_id: int,
        model: Model | None,
        base: Model | None,
        generation: int,
        views: tuple[ViaPointView, ...] | None = None,
    ) -> None:
        """After a commit that took the skill to stored ``generation``: its new model and its base
        (None: not fitted) and, if known, its via-points; drops its previews and trajectories.
        Nothing changes if a newer generation is known already (another process's later change)."""
        with self._cache_lock:
            if generation < self._generations.get(skill_id, -1):
                return
            self._generations[skill_id] = generation
            if model is None or base is None:
                self._models.pop(skill_id, None)
            else:
                self._models[skill_id] = _Snapshot(model, base, generation)
            if views is None:
                self._via_point_views.pop(skill_id, None)
            else:
                self._via_point_views[skill_id] = (generation, views)
        self._previews.invalidate(skill_id)
        self._trajectories.discard(lambda key: key[0] != skill_id)

    def _replanned(
        self, skill_id: int, generation: int, points: Sequence[Keyed], params: dict[str, Any] | None = None
    ) -> tuple[Model | None, Model | None]:
        """The skill's model with ``points`` and its base, on a fresh copy (both None: not fitted).

        Args:
            generation: The stored generation the change is planned on.
            params: Fitted parameters of a new base (None: the current base).

        Raises:
            ShapeError, ViaPointError: A point does not fit the skill or cannot be met.
            _Stale: The current base is of another generation than ``generation``.
        """
        config = self.config(skill_id)
        for _, record in points:
            check_record(config, record)
        if params is not None:
            base = model_from_params(config, params)
        else:
            snapshot = self._loaded(skill_id)
            if snapshot is None:
                return None, None
            if snapshot.generation != generation:
                raise _Stale(snapshot.generation)
            base = snapshot.base
        model = copy_model(base)
        apply_via_points(model, sorted((r for _, r in points), key=lambda r: -r.phase))
        return model, base

    @staticmethod
    def _write(
        session: Session, skill_id: int, stored: Sequence[ViaPointView], points: Sequence[Keyed]
    ) -> list[ViaPointView]:
        """Make ``points`` the skill's stored via-points, given the ``stored`` ones.

        Ids stay with their via-point for its whole life: a point with the id of a stored row
        updates that row in place, one whose row is gone (undo of a deletion) is stored again
        under its old id, one without id (None) gets a new id, and stored rows not named are
        deleted.

        Returns:
            The views of ``points``, in their order.
        """
        ids = replace_via_point_rows(
            session.connection(),
            skill_id,
            [_stored_dict(view) for view in stored],
            [(i, record.to_dict()) for i, record in points],
        )
        return [ViaPointView.of(i, record) for i, (_, record) in zip(ids, points, strict=True)]

    def _step_revision(self, skill_id: int, step: int) -> list[ViaPointView]:
        """Move the undo cursor one revision (``step`` -1 or +1): its via-points and, past a
        re-fit, the fitted parameters before (undo) or after it (redo)."""
        with self._change_lock(skill_id):
            for _ in range(CHANGE_ATTEMPTS):
                try:
                    views, params = self._step_once(skill_id, step)
                except _Stale as stale:
                    self._seen(skill_id, stale.generation)
                    continue
                break
            else:
                raise self._contended(skill_id)
        self._events.publish("skill", {"id": skill_id, "fitted": params is not None})
        return list(views)

    def _step_once(self, skill_id: int, step: int) -> tuple[tuple[ViaPointView, ...], dict[str, Any] | None]:
        """One attempt of :meth:`_step_revision`: the via-points after it and the parameters it set
        (None: kept). Raises _Stale if the skill changed since this process knew it."""
        generation, stored = self._points(skill_id)
        with self.store.read() as session:
            connection = session.connection()
            state = skill_state(connection, skill_id)
            if state is None:
                raise NotFoundError(f"no skill with id {skill_id}")
            if state.generation != generation:
                raise _Stale(state.generation)
            target = state.revision + step
            if target < 0:
                raise ConflictError("nothing to undo")
            saved = revision(connection, skill_id, target) if target > 0 else Revision([])
            crossed = revision(connection, skill_id, max(state.revision, target))  # the step's revision
        if saved is None:
            raise ConflictError("nothing to redo" if step > 0 else "nothing to undo")
        params = None if crossed is None else crossed.params if step > 0 else crossed.previous_params
        # Revisions of schema version 1 hold no ids: those points get new ones.
        points: list[Keyed] = [(p.get("id"), ViaPointRecord.from_dict(p)) for p in saved.points]
        model, base = self._replanned(skill_id, generation, points, params)
        with self.store.transaction() as session:
            self._locked(session, skill_id, generation)
            views = _by_phase(self._write(session, skill_id, stored, points))
            if params is not None:
                set_params(session.connection(), skill_id, params)
            set_revision(session.connection(), skill_id, target)
        self._cache(skill_id, model, base, generation + 1, views=views)
        return views, params

    @staticmethod
    def _skill(session: Session, skill_id: int, lock: bool = False) -> Skill:
        """The skill's row (locked against other writers of it until the transaction ends if
        ``lock``: FOR NO KEY UPDATE); NotFoundError if none."""
        skill = session.get(Skill, skill_id, with_for_update={"key_share": True} if lock else None)
        if skill is None:
            raise NotFoundError(f"no skill with id {skill_id}")
        return skill

    @staticmethod
    def _demo(session: Session, skill_id: int, demo_id: int) -> Demonstration:
        row = session.get(Demonstration, demo_id)
        if row is None or row.skill_id != skill_id:
            raise NotFoundError(f"skill {skill_id} has no demonstration with id {demo_id}")
        return row

    @staticmethod
    def _demo_view(row: Demonstration) -> DemonstrationView:
        times = from_npy(row.times)
        return DemonstrationView(
            id=row.id,
            name=row.name,
            source=row.source,
            n_steps=len(times),
            duration=float(times[-1] - times[0]),
            excluded=row.excluded,
            created_at=row.created_at.isoformat(),
        )

    @staticmethod
    def _view(session: Session, skill: Skill) -> SkillView:
        counts = select(  # one query: demonstrations, via-points and the latest revision
            select(func.count()).where(Demonstration.skill_id == skill.id).scalar_subquery(),
            select(func.count()).where(ViaPoint.skill_id == skill.id).scalar_subquery(),
            select(func.max(ViaPointRevision.number))
            .where(ViaPointRevision.skill_id == skill.id)
            .scalar_subquery(),
        )
        n_demos, n_points, latest = session.execute(counts).one()
        return _skill_view(skill, n_demos or 0, n_points or 0, latest or 0)


def check_place(scene: str | None, arm: str | None) -> None:
    """Raises ConfigError unless ``scene`` names a scene and ``arm`` an arm of its robot."""
    if scene is not None:
        try:
            resolve_scene(scene)
        except SceneError as error:
            raise ConfigError(str(error)) from error
    if arm is not None:
        arms = load_robot_config(resolve_scene(scene or "reach").parent / "robot.toml").arms
        if arm not in arms:
            raise ConfigError(f"arm must be one of {sorted(arms)}, got {arm!r}")


def check_name(name: str) -> str:
    name = str(name).strip()
    if not 1 <= len(name) <= 100:
        raise ShapeError(f"a name must have 1 to 100 characters, got {len(name)}")
    return name
