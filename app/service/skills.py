"""Skills, demonstrations and via-points.

:class:`Skills` holds skills, demonstrations and via-points: every change is one store
transaction, validated on a fresh engine model before anything is written, so a rejected
request changes nothing. Each change publishes an event (``topic, payload``) that the 3D
studio listens to, so the browser and the API can never disagree. Fitted models are cached per
skill; the cache is replaced only after a successful commit.
"""

from __future__ import annotations

import threading
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from sqlalchemy import delete, func, select
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session

from app.errors import ConflictError, NotFoundError
from app.service.events import Events
from app.sim.scene import SceneError, load_robot_config, resolve_scene
from app.skills import (
    Model,
    SkillConfig,
    ViaPointRecord,
    apply_via_points,
    check_record,
    copy_model,
    fit_model,
    model_from_params,
    trajectory,
)
from app.store import Demonstration, Skill, Store, ViaPoint, ViaPointRevision, from_npy, to_npy
from vmp._validate import finite_array
from vmp.exceptions import ConfigError, ShapeError

#: A via-point's id (None: not stored yet) and its values.
Keyed = tuple[int | None, ViaPointRecord]

#: Largest demonstration accepted, in samples.
MAX_DEMO_STEPS = 100_000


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


def _via_point_view(row: ViaPoint) -> dict[str, Any]:
    return {"id": row.id, **_record(row).to_dict()}


def _skill_view(skill: Skill, n_demos: int, n_via_points: int) -> dict[str, Any]:
    return {
        "id": skill.id,
        "name": skill.name,
        "kind": skill.kind,
        "scene": skill.scene,
        "arm": skill.arm,
        "config": dict(skill.config),
        "fitted": skill.params is not None,
        "duration": None if skill.params is None else _duration(skill),
        "n_demonstrations": n_demos,
        "n_via_points": n_via_points,
        "revision": skill.revision,
        "created_at": skill.created_at.isoformat(),
        "updated_at": skill.updated_at.isoformat(),
    }


def _duration(skill: Skill) -> float:
    params = skill.params or {}
    part = params.get("position", params)
    return float(part.get("duration", SkillConfig.from_dict(skill.config).duration))


def demo_arrays(
    times: Any, values: Any, value_dims: int, name: str = "demonstration"
) -> tuple[np.ndarray, np.ndarray]:
    """Validated (n,) time stamps in [s] and (n, value_dims) values of one demonstration."""
    t = finite_array(f"{name} times", times, ndim=1)
    y = finite_array(f"{name} values", values, ndim=2)
    if y.shape[1] != value_dims:
        raise ShapeError(f"{name} values must have {value_dims} columns for this skill, got shape {y.shape}")
    if len(t) != len(y):
        raise ShapeError(f"{name} has {len(t)} time stamps but {len(y)} rows of values")
    if not 2 <= len(t) <= MAX_DEMO_STEPS:
        raise ShapeError(f"{name} must have 2 to {MAX_DEMO_STEPS} samples, got {len(t)}")
    if np.any(np.diff(t) <= 0):
        raise ShapeError(f"{name} times must increase strictly")
    return t, y


class Skills:
    """Skills, their demonstrations and via-points, with undo/redo; thread-safe.

    Args:
        store: The open store.
        events: Where changes are published.
    """

    def __init__(self, store: Store, events: Events) -> None:
        self.store, self.events = store, events
        self._models: dict[int, Model] = {}
        self._configs: dict[int, SkillConfig] = {}
        # Trajectories of the current models, by (skill id, n_steps, n_samples, seed, velocity):
        # a model's outputs do not change until its next change, which clears its entries.
        self._trajectories: dict[tuple[int, int, int, int, bool], dict[str, Any]] = {}
        self._lock = threading.RLock()

    # ------------------------------------------------------------------ skills
    def all(self) -> list[dict[str, Any]]:
        """Every skill, by id."""
        with self.store.read() as session:
            skills = session.scalars(select(Skill).order_by(Skill.id)).all()
            return [self._view(session, skill) for skill in skills]

    def get(self, skill_id: int) -> dict[str, Any]:
        """One skill's summary."""
        with self.store.read() as session:
            return self._view(session, self._skill(session, skill_id))

    def create(
        self, name: str, config: dict[str, Any], scene: str | None = None, arm: str | None = None
    ) -> dict[str, Any]:
        """A new, unfitted skill. Raises ConflictError if the name is taken."""
        checked = SkillConfig.from_dict(config)
        name = check_name(name)
        check_place(scene, arm)
        if checked.kind == "taskspace" and arm is None:
            arm = "right"
        try:
            with self.store.transaction() as session:
                skill = Skill(name=name, kind=checked.kind, scene=scene, arm=arm, config=checked.to_dict())
                session.add(skill)
                session.flush()
                view = self._view(session, skill)
        except IntegrityError as error:
            raise ConflictError(f"a skill named {name!r} exists already") from error
        self.events.publish("skills", {"id": view["id"]})
        return view

    def update(
        self, skill_id: int, name: str | None = None, scene: str | None = None, arm: str | None = None
    ) -> dict[str, Any]:
        """Rename a skill or move it to another scene or arm."""
        if scene is not None or arm is not None:
            current = self.get(skill_id)
            check_place(scene or current["scene"], arm or current["arm"])
        try:
            with self.store.transaction() as session:
                skill = self._skill(session, skill_id)
                if name is not None:
                    skill.name = check_name(name)
                if scene is not None:
                    skill.scene = scene
                if arm is not None:
                    skill.arm = arm
                session.flush()
                view = self._view(session, skill)
        except IntegrityError as error:
            raise ConflictError(f"a skill named {name!r} exists already") from error
        self.events.publish("skills", {"id": skill_id})
        self.events.publish("skill", {"id": skill_id})
        return view

    def delete(self, skill_id: int) -> None:
        """Delete a skill with its demonstrations, via-points, generalizers and executions."""
        with self.store.transaction() as session:
            session.delete(self._skill(session, skill_id))
        with self._lock:
            self._models.pop(skill_id, None)
            self._configs.pop(skill_id, None)
            self._forget_trajectories(skill_id)
        self.events.publish("skills", {"id": skill_id, "deleted": True})

    # ------------------------------------------------------------------ demonstrations
    def add_demonstrations(
        self, skill_id: int, demos: Sequence[tuple[str, Any, Any]], source: str = "api"
    ) -> list[dict[str, Any]]:
        """Store ``(name, times (n,) [s], values (n, d))`` demonstrations, all or none."""
        if not demos:
            raise ShapeError("no demonstrations given")
        with self.store.transaction() as session:
            skill = self._skill(session, skill_id)
            dims = SkillConfig.from_dict(skill.config).value_dims
            rows = []
            for i, (name, times, values) in enumerate(demos):
                t, y = demo_arrays(times, values, dims, f"demonstration {i} ({name!r})")
                rows.append(
                    Demonstration(
                        skill_id=skill_id,
                        name=check_name(name),
                        source=source,
                        times=to_npy(t),
                        values=to_npy(y),
                    )
                )
            session.add_all(rows)
            session.flush()
            views = [self._demo_view(row) for row in rows]
        self.events.publish("skill", {"id": skill_id})
        return views

    def demonstrations(self, skill_id: int) -> list[dict[str, Any]]:
        """Summaries of a skill's demonstrations."""
        with self.store.read() as session:
            return [self._demo_view(row) for row in self._skill(session, skill_id).demonstrations]

    def demonstration(self, skill_id: int, demo_id: int) -> dict[str, Any]:
        """One demonstration with its arrays as lists."""
        with self.store.read() as session:
            row = self._demo(session, skill_id, demo_id)
            return {
                **self._demo_view(row),
                "times": from_npy(row.times).tolist(),
                "values": from_npy(row.values).tolist(),
            }

    def delete_demonstration(self, skill_id: int, demo_id: int) -> None:
        """Delete one demonstration (the fitted model stays until the next fit)."""
        with self.store.transaction() as session:
            session.delete(self._demo(session, skill_id, demo_id))
        self.events.publish("skill", {"id": skill_id})

    def demo_arrays(self, skill_id: int) -> list[tuple[np.ndarray, np.ndarray]]:
        """Every demonstration of a skill as (times, values)."""
        with self.store.read() as session:
            return [
                (from_npy(r.times), from_npy(r.values)) for r in self._skill(session, skill_id).demonstrations
            ]

    def fit(self, skill_id: int) -> dict[str, Any]:
        """(Re)learn a skill from all its demonstrations, keeping its via-points.

        Raises:
            ConflictError: The skill has no demonstrations.
            ViaPointError: A stored via-point cannot be met by the new model (nothing changes).
        """
        with self.store.transaction() as session:
            skill = self._skill(session, skill_id)
            if not skill.demonstrations:
                raise ConflictError(f"skill {skill_id} has no demonstrations to fit; upload some first")
            config = SkillConfig.from_dict(skill.config)
            demos = [(from_npy(r.times), from_npy(r.values)) for r in skill.demonstrations]
            base = fit_model(config, demos)
            model = copy_model(base)
            apply_via_points(model, [_record(row) for row in skill.via_points])
            skill.params = base.to_dict()
            session.flush()
            view = self._view(session, skill)
        self._cache(skill_id, model)
        self.events.publish("skill", {"id": skill_id, "fitted": True})
        return view

    # ------------------------------------------------------------------ via-points
    def via_points(self, skill_id: int) -> list[dict[str, Any]]:
        """A skill's stored via-points, from phase 1 to 0."""
        with self.store.read() as session:
            return [_via_point_view(row) for row in self._skill(session, skill_id).via_points]

    def add_via_point(self, skill_id: int, record: ViaPointRecord) -> dict[str, Any]:
        """Add (or replace at the same phase) a via-point; re-plans and stores it."""

        def change(points: list[Keyed]) -> list[Keyed]:
            return [(i, r) for i, r in points if r.phase != record.phase] + [(None, record)]

        rows = self._change(skill_id, change)
        return next(_via_point_view(row) for row in rows if row.phase == record.phase)

    def update_via_point(self, skill_id: int, via_point_id: int, **changes: Any) -> dict[str, Any]:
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

        rows = self._change(skill_id, change)
        return next(_via_point_view(row) for row in rows if row.phase == holder["phase"])

    def delete_via_point(self, skill_id: int, via_point_id: int) -> None:
        """Delete a stored via-point; the skill re-plans without it."""

        def change(points: list[Keyed]) -> list[Keyed]:
            if via_point_id not in dict(points):
                raise NotFoundError(f"skill {skill_id} has no via-point with id {via_point_id}")
            return [(i, r) for i, r in points if i != via_point_id]

        self._change(skill_id, change)

    def undo(self, skill_id: int) -> list[dict[str, Any]]:
        """Return the via-points to the state before the last change (ConflictError if none)."""
        return self._step_revision(skill_id, -1)

    def redo(self, skill_id: int) -> list[dict[str, Any]]:
        """Re-apply the change undone last (ConflictError if none)."""
        return self._step_revision(skill_id, +1)

    # ------------------------------------------------------------------ models
    def model(self, skill_id: int) -> Model:
        """The skill's current model with its via-points (shared: do not change it; copy it)."""
        with self._lock:
            if skill_id in self._models:
                return self._models[skill_id]
            with self.store.read() as session:
                skill = self._skill(session, skill_id)
                if skill.params is None:
                    raise ConflictError(f"skill {skill_id} ({skill.name!r}) is not fitted yet; fit it first")
                model = model_from_params(SkillConfig.from_dict(skill.config), skill.params)
                apply_via_points(model, [_record(row) for row in skill.via_points])
            self._models[skill_id] = model
            return model

    def config(self, skill_id: int) -> SkillConfig:
        """The skill's configuration (fixed at creation, so cached)."""
        with self._lock:
            if skill_id not in self._configs:
                with self.store.read() as session:
                    self._configs[skill_id] = SkillConfig.from_dict(self._skill(session, skill_id).config)
            return self._configs[skill_id]

    def generate(
        self, skill_id: int, n_steps: int = 100, n_samples: int = 0, seed: int = 0, velocity: bool = False
    ) -> dict[str, Any]:
        """The skill's trajectory (see :func:`app.skills.trajectory`); cached until the skill changes."""
        key = (skill_id, n_steps, n_samples, seed, velocity)
        with self._lock:
            if key not in self._trajectories:
                if len(self._trajectories) > 256:
                    self._trajectories.clear()
                self._trajectories[key] = trajectory(self.model(skill_id), n_steps, n_samples, seed, velocity)
            return dict(self._trajectories[key])  # a new dict: callers may add keys

    def preview(self, skill_id: int, record: ViaPointRecord, n_steps: int = 100) -> np.ndarray:
        """Mean (n_steps, d) with ``record`` added, without storing it (live drag re-planning).

        Uses one scratch copy of the model per skill, so a drag's updates cost one re-plan each.
        """
        check_record(self.config(skill_id), record)
        with self._lock:
            key = -skill_id
            if key not in self._models:
                self._models[key] = copy_model(self.model(skill_id))
            scratch = self._models[key]
            try:
                apply_via_points(scratch, [record])
            except Exception:
                del self._models[key]
                raise
            return scratch.mean(np.linspace(1.0, 0.0, n_steps))

    def end_preview(self, skill_id: int) -> None:
        """Drop the scratch copy of a drag."""
        with self._lock:
            self._models.pop(-skill_id, None)

    # ------------------------------------------------------------------ internals
    def _change(self, skill_id: int, change: Callable[[list[Keyed]], list[Keyed]]) -> list[ViaPoint]:
        """Apply ``change`` to the (id, record) list in one transaction, as a new revision."""
        with self._lock:
            with self.store.transaction() as session:
                skill = self._skill(session, skill_id)
                rows, model = self._replace(
                    session, skill, change([(r.id, _record(r)) for r in skill.via_points])
                )
                session.execute(
                    delete(ViaPointRevision).where(
                        ViaPointRevision.skill_id == skill_id, ViaPointRevision.number > skill.revision
                    )
                )
                skill.revision += 1
                session.add(
                    ViaPointRevision(
                        skill_id=skill_id, number=skill.revision, points=[_via_point_view(r) for r in rows]
                    )
                )
            self._cache(skill_id, model)
        self.events.publish("skill", {"id": skill_id})
        return rows

    def _cache(self, skill_id: int, model: Model | None) -> None:
        """After a commit: the skill's new model (None: not fitted), and no drag scratch copy."""
        with self._lock:
            self._models.pop(-skill_id, None)
            self._forget_trajectories(skill_id)
            if model is None:
                self._models.pop(skill_id, None)
            else:
                self._models[skill_id] = model

    def _forget_trajectories(self, skill_id: int) -> None:
        for key in [k for k in self._trajectories if k[0] == skill_id]:
            del self._trajectories[key]

    def _replace(
        self, session: Session, skill: Skill, points: Sequence[Keyed]
    ) -> tuple[list[ViaPoint], Model | None]:
        """Validate ``points`` on a fresh model, then make them the skill's stored via-points.

        Ids stay with their via-point for its whole life: a point with the id of a stored row
        updates that row in place, one whose row is gone (undo of a deletion) is stored again
        under its old id, one without id (None) gets a new id, and stored rows not named are
        deleted.

        Returns:
            The stored rows of ``points``, in their order, and the model with them (None when
            the skill is not fitted).
        """
        config = SkillConfig.from_dict(skill.config)
        for _, record in points:
            check_record(config, record)
        model = None
        if skill.params is not None:
            model = model_from_params(config, skill.params)
            apply_via_points(model, sorted((r for _, r in points), key=lambda r: -r.phase))
        stored = {row.id: row for row in skill.via_points}
        named = {i for i, _ in points if i is not None}
        for row in stored.values():
            if row.id not in named:
                session.delete(row)
        # (skill, phase) is unique row by row: park moved rows on free phases (< 0) first.
        for i, record in points:
            if i in stored and stored[i].phase != record.phase:
                stored[i].phase = -float(i)
        session.flush()
        rows = []
        for i, record in points:
            row = stored.get(i) if i is not None else None
            if row is None:
                row = ViaPoint(id=i, skill_id=skill.id)
                session.add(row)
            for name, value in record.to_dict().items():
                setattr(row, name, value)
            rows.append(row)
        session.flush()
        session.refresh(skill)
        return rows, model

    def _step_revision(self, skill_id: int, step: int) -> list[dict[str, Any]]:
        with self._lock:
            with self.store.transaction() as session:
                skill = self._skill(session, skill_id)
                target = skill.revision + step
                if target < 0:
                    raise ConflictError("nothing to undo")
                points: list[Keyed] = []
                if target > 0:
                    revision = session.scalar(
                        select(ViaPointRevision).where(
                            ViaPointRevision.skill_id == skill_id, ViaPointRevision.number == target
                        )
                    )
                    if revision is None:
                        raise ConflictError("nothing to redo" if step > 0 else "nothing to undo")
                    # Revisions of schema version 1 hold no ids: those points get new ones.
                    points = [(p.get("id"), ViaPointRecord.from_dict(p)) for p in revision.points]
                rows, model = self._replace(session, skill, points)
                skill.revision = target
                views = [_via_point_view(row) for row in sorted(rows, key=lambda r: -r.phase)]
            self._cache(skill_id, model)
        self.events.publish("skill", {"id": skill_id})
        return views

    @staticmethod
    def _skill(session: Session, skill_id: int) -> Skill:
        skill = session.get(Skill, skill_id)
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
    def _demo_view(row: Demonstration) -> dict[str, Any]:
        times = from_npy(row.times)
        return {
            "id": row.id,
            "name": row.name,
            "source": row.source,
            "n_steps": len(times),
            "duration": float(times[-1] - times[0]),
            "created_at": row.created_at.isoformat(),
        }

    @staticmethod
    def _view(session: Session, skill: Skill) -> dict[str, Any]:
        n_demos = session.scalar(select(func.count()).where(Demonstration.skill_id == skill.id)) or 0
        n_points = session.scalar(select(func.count()).where(ViaPoint.skill_id == skill.id)) or 0
        return _skill_view(skill, n_demos, n_points)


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
