"""The studio's view of an engine model: skill configuration, via-point records, trajectories.

A skill is either a task-space skill ("taskspace": poses [x, y, z in m, qw, qx, qy, qz], played
by one arm in the simulation) or a plain n-D skill ("position": an n-D :class:`~vmp.vmp.VMP`, e.g.
a 2-D path, REST only). This module turns stored records into engine objects and back; it holds
no state and knows nothing about the database or the web.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass, fields, replace
from typing import Any, Literal, get_args

import numpy as np

from app.limits import MAX_DURATION, check_via_point
from vmp.demos import Demonstration
from vmp.exceptions import ConfigError, ShapeError, ViaPointError
from vmp.taskspace import PoseViaPoint, TaskSpaceVMP
from vmp.viapoint import ViaPoint, check_mode
from vmp.vmp import VMP

#: Skill kinds, elementary trajectories and sources of via-points and demonstrations (the one
#: definition; the REST schemas build their ``Literal``s from these).
SkillKind = Literal["taskspace", "position"]
ElementaryKind = Literal["linear", "minjerk", "optimized"]
Source = Literal["drag", "button", "correction", "api", "seed", "teach", "planner"]
DemoSource = Literal["api", "teach", "bundled"]
KINDS: tuple[SkillKind, ...] = get_args(SkillKind)
ELEMENTARY: tuple[ElementaryKind, ...] = get_args(ElementaryKind)
SOURCES: tuple[Source, ...] = get_args(Source)
DEMO_SOURCES: tuple[DemoSource, ...] = get_args(DemoSource)
Model = TaskSpaceVMP | VMP
#: A skill config as stored or requested: field name -> value.
SkillConfigDict = dict[str, str | int | float]
#: A new value of a via-point field (see :meth:`ViaPointRecord.moved`).
ViaPointChange = float | str | tuple[float, ...] | None


@dataclass(frozen=True)
class SkillConfig:
    """How a skill's model is built.

    Attributes:
        kind: "taskspace" (7-D poses) or "position" (``n_dims``-D values).
        n_dims: Dimension of the position part (3 for "taskspace").
        n_kernels: Kernels per dimension.
        elementary: Elementary trajectory: "linear", "minjerk" or "optimized".
        duration: Duration T in [s] before fitting (fitting sets the demos' mean).
        regularization: Ridge lambda of the weight regression.
    """

    kind: str = "taskspace"
    n_dims: int = 3
    n_kernels: int = 20
    elementary: str = "minjerk"
    duration: float = 2.0
    regularization: float = 1e-6

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ConfigError(f"skill kind must be one of {list(KINDS)}, got {self.kind!r}")
        if self.kind == "taskspace" and self.n_dims != 3:
            raise ConfigError(f"a taskspace skill has n_dims = 3 (its position), got {self.n_dims}")
        if not 1 <= self.n_dims <= 32:
            raise ConfigError(f"n_dims must be an integer in [1, 32], got {self.n_dims!r}")
        if not 2 <= self.n_kernels <= 200:
            raise ConfigError(f"n_kernels must be an integer in [2, 200], got {self.n_kernels!r}")
        if self.elementary not in ELEMENTARY:
            raise ConfigError(f"elementary must be one of {list(ELEMENTARY)}, got {self.elementary!r}")
        if not (math.isfinite(self.duration) and 0 < self.duration <= MAX_DURATION):
            raise ConfigError(f"duration must be in (0, {MAX_DURATION:g}] s, got {self.duration!r}")
        if not (math.isfinite(self.regularization) and self.regularization >= 0):
            raise ConfigError(f"regularization must be a finite number >= 0, got {self.regularization!r}")

    @property
    def value_dims(self) -> int:
        """Columns of a demonstration: 7 for a pose, else ``n_dims``."""
        return 7 if self.kind == "taskspace" else self.n_dims

    def to_dict(self) -> dict[str, Any]:
        """Plain dict, the stored form."""
        return asdict(self)

    @classmethod
    def from_dict(cls, data: SkillConfigDict) -> SkillConfig:
        """Validated config from a stored or requested dict (unknown keys are rejected)."""
        unknown = set(data) - set(cls.__dataclass_fields__)
        if unknown:
            raise ConfigError(
                f"unknown skill config keys {sorted(unknown)}; allowed: {sorted(cls.__dataclass_fields__)}"
            )
        return cls(**data)  # type: ignore[arg-type]


@dataclass(frozen=True)
class ViaPointRecord:
    """A via-point as the studio stores it.

    Attributes:
        phase: Phase x in [0, 1] (1 = start, 0 = goal).
        position: (n_dims,) position, or None to leave it free.
        orientation: (4,) unit quaternion (w, x, y, z), or None (task-space skills only).
        position_sigma: Tolerance (standard deviation) of the position in [m], >= 0 (0 = hard).
        orientation_sigma: Tolerance of the orientation in [rad], >= 0.
        mode: Insertion: "auto", "elementary" or "conditioning".
        source: Where it came from: "drag" (a gizmo), "button" ("Add via-point"), "correction",
            "api", "seed", "teach" or "planner" ("Avoid obstacles").
    """

    phase: float
    position: tuple[float, ...] | None = None
    orientation: tuple[float, ...] | None = None
    position_sigma: float = 0.0
    orientation_sigma: float = 0.0
    mode: str = "auto"
    source: str = "api"

    def __post_init__(self) -> None:
        if not (math.isfinite(self.phase) and 0.0 <= self.phase <= 1.0):
            raise ViaPointError(f"via-point phase must be in [0, 1], got {self.phase!r}")
        if self.position is None and self.orientation is None:
            raise ViaPointError("a via-point must give a position, an orientation or both")
        for name in ("position", "orientation"):
            value = getattr(self, name)
            if value is not None:
                values = tuple(float(v) for v in value)
                if not all(math.isfinite(v) for v in values):
                    raise ViaPointError(f"via-point {name} must be finite, got {list(values)}")
                object.__setattr__(self, name, values)
        if self.orientation is not None:
            if len(self.orientation) != 4:
                raise ShapeError(
                    f"via-point orientation must be 4 numbers (w, x, y, z), got {len(self.orientation)}"
                )
            norm = math.sqrt(sum(v * v for v in self.orientation))
            if norm < 1e-9:
                raise ViaPointError("via-point orientation must be a non-zero quaternion")
            object.__setattr__(self, "orientation", tuple(v / norm for v in self.orientation))
        for name in ("position_sigma", "orientation_sigma"):
            value = float(getattr(self, name))
            if not (math.isfinite(value) and value >= 0):
                raise ViaPointError(f"via-point {name} must be a finite number >= 0, got {value!r}")
            object.__setattr__(self, name, value)
        check_mode(self.mode)
        if self.source not in SOURCES:
            raise ViaPointError(f"via-point source must be one of {list(SOURCES)}, got {self.source!r}")

    def to_dict(self) -> dict[str, Any]:
        """Plain dict (lists for vectors), the form stored in revisions."""
        data = {
            field.name: getattr(self, field.name) for field in fields(self)
        }  # asdict copies deeply: slower
        for name in ("position", "orientation"):
            if data[name] is not None:
                data[name] = list(data[name])
        return data

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> ViaPointRecord:
        """Record from a stored dict."""
        names = ("phase", "position", "orientation", "position_sigma", "orientation_sigma", "mode", "source")
        return cls(**{name: data[name] for name in names if name in data})

    def moved(self, **changes: ViaPointChange) -> ViaPointRecord:
        """A copy with some fields changed (validated again)."""
        return replace(self, **changes)  # type: ignore[arg-type]


def check_record(config: SkillConfig, record: ViaPointRecord) -> None:
    """Raises ShapeError/ViaPointError if ``record`` does not fit a skill of ``config``."""
    if record.position is not None and len(record.position) != config.n_dims:
        raise ShapeError(
            f"via-point position must have {config.n_dims} numbers for this skill, got {len(record.position)}"
        )
    if record.orientation is not None and config.kind != "taskspace":
        raise ViaPointError(f"an orientation via-point needs a taskspace skill, this one is {config.kind!r}")
    sigmas = {"position_sigma": record.position_sigma, "orientation_sigma": record.orientation_sigma}
    check_via_point(record.position, sigmas)


def new_model(config: SkillConfig) -> Model:
    """An unfitted engine model of ``config``."""
    if config.kind == "taskspace":
        return TaskSpaceVMP(
            config.n_kernels,
            config.elementary,
            duration=config.duration,
            regularization=config.regularization,
        )
    return VMP(
        config.n_dims,
        config.n_kernels,
        config.elementary,
        duration=config.duration,
        regularization=config.regularization,
    )


def fit_model(config: SkillConfig, demos: Sequence[Demonstration]) -> Model:
    """A model of ``config`` learned from ``(t, values)`` pairs, values (n_steps, value_dims)."""
    if not demos:
        raise ConfigError("fitting needs at least one demonstration; upload one first")
    for i, (_, values) in enumerate(demos):
        columns = np.asarray(values).shape[-1] if np.ndim(values) == 2 else None
        if columns != config.value_dims:
            raise ShapeError(
                f"demonstration {i} must have shape (n_steps, {config.value_dims}), got {np.shape(values)}"
            )
    return new_model(config).fit(demos)


def model_from_params(config: SkillConfig, params: dict[str, Any]) -> Model:
    """Rebuild a fitted model from its stored ``to_dict()``."""
    if config.kind == "taskspace":
        return TaskSpaceVMP.from_dict(params)
    return VMP.from_dict(params)


def apply_via_points(model: Model, records: Sequence[ViaPointRecord]) -> None:
    """Insert every record into ``model`` (a record at the phase of another replaces it).

    Raises:
        ViaPointError: A record cannot be met; ``model`` is then partly changed, so callers
            apply records to a fresh copy.
    """
    for record in records:
        add_record(model, record)


def add_record(model: Model, record: ViaPointRecord) -> None:
    """Insert one record (replacing the via-point at its phase)."""
    if isinstance(model, TaskSpaceVMP):
        point = PoseViaPoint(
            record.phase,
            position=None if record.position is None else np.asarray(record.position),
            orientation=None if record.orientation is None else np.asarray(record.orientation),
            position_sigma=record.position_sigma,
            orientation_sigma=record.orientation_sigma,
        )
        model.add_via_point(point, record.mode)
    else:
        if record.position is None:
            raise ViaPointError("a via-point of a position skill needs a position")
        model.add_via_point(
            ViaPoint(record.phase, np.asarray(record.position), record.position_sigma), record.mode
        )


def copy_model(model: Model) -> Model:
    """An independent, exact copy; a position part shares the caches of what its via-point values
    do not change (see ``VMP.__deepcopy__``), so the copy's first evaluation reuses them."""
    return copy.deepcopy(model)


def end_points(model: Model) -> list[tuple[float, np.ndarray]]:
    """Every via-point of ``model`` (start and goal included) as (phase, value), value (7,) or (n,).

    For a task-space model a part left free at a phase is filled from the mean there.
    """
    if isinstance(model, TaskSpaceVMP):
        points = model.via_points
        if not points:
            return []
        means = model.mean([p.x for p in points])
        return [
            (
                p.x,
                np.concatenate(
                    [
                        means[i, :3] if p.position is None else p.position,
                        means[i, 3:] if p.orientation is None else p.orientation,
                    ]
                ),
            )
            for i, p in enumerate(points)
        ]
    return [(point.x, np.asarray(point.y)) for point, _ in sorted(model.via_points, key=lambda e: -e[0].x)]
