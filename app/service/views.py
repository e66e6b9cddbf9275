"""What the service hands out: frozen views of its state, shared by REST and the 3D studio.

Views are snapshots: changing the studio afterwards never changes a view, and a view never
gives access to the store or to an engine model. Arrays inside views are read-only.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from app.sim.loop import frozen
from app.sim.success import Outcome
from app.skills import SkillConfig, ViaPointRecord

#: JSON-ready details (an execution's or a job's), as stored.
Details = dict[str, Any]


@dataclass(frozen=True)
class SkillView:
    """One skill's summary.

    Attributes:
        config: How its model is built. duration: Its duration in [s] once fitted.
        revision: Number of its current via-point revision (undo/redo steps through them).
        can_undo, can_redo: Whether :meth:`~app.service.skills.Skills.undo` or ``redo`` has a
            revision to step to (the front end enables its buttons by them).
    """

    id: int
    name: str
    kind: str
    scene: str | None
    arm: str | None
    config: SkillConfig
    fitted: bool
    duration: float | None
    n_demonstrations: int
    n_via_points: int
    revision: int
    can_undo: bool
    can_redo: bool
    created_at: str
    updated_at: str


@dataclass(frozen=True)
class DemonstrationView:
    """One demonstration's summary (``duration`` in [s]; an ``excluded`` one is not fitted)."""

    id: int
    name: str
    source: str
    n_steps: int
    duration: float
    excluded: bool
    created_at: str


@dataclass(frozen=True)
class DemonstrationData:
    """One demonstration with its (n,) times [s] and (n, d) values."""

    summary: DemonstrationView
    times: np.ndarray
    values: np.ndarray


@dataclass(frozen=True)
class TaughtDemonstration:
    """A demonstration recorded by dragging the hand, and the waiting trimmed off the recording.

    Attributes:
        skill_id: The skill it was stored on.
        demonstration: The stored demonstration (its duration is the motion's, in [s]).
        idle_before: Seconds dropped before the hand first moved.
        idle_after: Seconds dropped after it came to rest.
    """

    skill_id: int
    demonstration: DemonstrationData
    idle_before: float
    idle_after: float


@dataclass(frozen=True)
class ViaPointView:
    """A stored via-point: its id (stable for its life) and its fields (see ViaPointRecord)."""

    id: int
    phase: float
    position: tuple[float, ...] | None
    orientation: tuple[float, ...] | None
    position_sigma: float
    orientation_sigma: float
    mode: str
    source: str

    @classmethod
    def of(cls, via_point_id: int, record: ViaPointRecord) -> ViaPointView:
        """The view of ``record`` stored as ``via_point_id``."""
        return cls(
            via_point_id,
            record.phase,
            record.position,
            record.orientation,
            record.position_sigma,
            record.orientation_sigma,
            record.mode,
            record.source,
        )

    @property
    def record(self) -> ViaPointRecord:
        """The via-point as a record (to change and store again)."""
        return ViaPointRecord(
            self.phase,
            self.position,
            self.orientation,
            self.position_sigma,
            self.orientation_sigma,
            self.mode,
            self.source,
        )


@dataclass(frozen=True)
class DepartureView:
    """How far a skill's via-points bend it from its demonstrations (:mod:`vmp.departure`).

    Attributes:
        peak_sigma: Largest deviation of the mean from the demonstrated band (same start and
            goal, no via-points), in the band's standard deviations.
        phase: Phase of that peak.
        outside_share: Share of the motion (of 101 phases) outside the +-2 sigma band, in [0, 1].
        threshold: The peak from which the studio asks for a demonstration.
    """

    peak_sigma: float
    phase: float
    outside_share: float
    threshold: float

    @property
    def ask_for_demonstration(self) -> bool:
        """Whether the via-points bend the skill so far that a new demonstration should be recorded."""
        return self.peak_sigma >= self.threshold


@dataclass(frozen=True)
class Trajectory:
    """A skill's trajectory at n phases from 1 to 0 (read-only arrays).

    Attributes:
        kind: The skill's kind ("taskspace": the mean holds poses x, y, z, qw, qx, qy, qz).
        phase: (n,) phases. time: (n,) times in [s].
        mean: (n, d) mean. std: (n, d') standard deviation (task space: position m, orientation rad).
        samples: (n_samples, n, d) sampled trajectories.
        velocity: (n, d') mean velocity (per second or per unit phase, as asked), or None.
        departure: How far the via-points bend the skill from its demonstrations (set by
            :meth:`~app.service.skills.Skills.generate`).
    """

    kind: str
    phase: np.ndarray
    time: np.ndarray
    mean: np.ndarray
    std: np.ndarray
    samples: np.ndarray
    velocity: np.ndarray | None = None
    departure: DepartureView | None = None

    @property
    def positions(self) -> np.ndarray:
        """(n, n_dims) the position part of the mean."""
        return self.mean[:, :3] if self.kind == "taskspace" else self.mean

    @property
    def nbytes(self) -> int:
        """Bytes of its arrays (what a cache entry costs)."""
        arrays = (self.phase, self.time, self.mean, self.std, self.samples, self.velocity)
        return sum(a.nbytes for a in arrays if a is not None)


@dataclass(frozen=True)
class GeneralizerView:
    """One generalizer's summary.

    Attributes:
        config: {"model": constructor arguments, "task": replay task or None, "weight_scale"}.
        status: "untrained", "training", "trained" or "failed". progress: Of its training in [0, 1].
    """

    id: int
    name: str
    skill_id: int | None
    kind: str
    parameter_names: tuple[str, ...]
    config: Details
    status: str
    progress: float
    error: str | None
    metrics: Details
    trained: bool

    @property
    def task(self) -> str | None:
        """The task whose success check a replay runs, or None."""
        task: str | None = self.config.get("task")
        return task

    @property
    def weight_scale(self) -> float:
        """Factor from the skill's weights to the model's training units."""
        return float(self.config["weight_scale"])


@dataclass(frozen=True)
class Mode:
    """One component of a generalizer's mixture for a query.

    Attributes:
        weight: Mixing weight. weights: (n_weights,) skill weights.
        variances: (n_weights,) variances (model units). path: (n_steps, d) mean path.
        predicted_success: The ranker's predicted success, if the query asked for a ranking.
    """

    weight: float
    weights: np.ndarray
    variances: np.ndarray
    path: np.ndarray
    predicted_success: float | None = None


@dataclass(frozen=True)
class QueryResult:
    """A generalizer's answer to one query: modes by weight, samples (n_samples, n_steps, d) and,
    if ranked, each sample's predicted success (n_samples,)."""

    query: np.ndarray
    modes: tuple[Mode, ...]
    most_probable: int
    samples: np.ndarray
    phase: np.ndarray
    sample_success: np.ndarray | None = None

    @property
    def best(self) -> tuple[str, int] | None:
        """The best-ranked candidate, ("mode" or "sample", index), or None without a ranking."""
        if self.sample_success is None:
            return None
        scores = [(m.predicted_success or 0.0, "mode", i) for i, m in enumerate(self.modes)]
        scores += [(float(p), "sample", i) for i, p in enumerate(self.sample_success)]
        _, kind, index = max(scores, key=lambda score: score[0])
        return kind, index


@dataclass(frozen=True)
class ReplayResult:
    """A replay's outcome: success, tries, the task's measurements, the weights run last.

    Attributes:
        frames: (time in s, (nbody, 7) body poses) of the last try, for the viewer to animate.
        execution_id: The stored execution.
    """

    success: bool
    tries: int
    details: Details
    weights: np.ndarray
    execution_id: int
    frames: tuple[tuple[float, np.ndarray], ...]

    @classmethod
    def of(cls, outcome: Outcome, tries: int, weights: np.ndarray, execution_id: int) -> ReplayResult:
        """The result of a replay whose last try gave ``outcome``."""
        return cls(
            outcome.success,
            tries,
            dict(outcome.details),
            frozen(weights),
            execution_id,
            tuple((time, frozen(poses)) for time, poses in outcome.frames),
        )


@dataclass(frozen=True)
class ExecutionView:
    """A play or replay of a skill (times as ISO 8601 text)."""

    id: int
    kind: str
    outcome: str
    details: Details
    started_at: str
    finished_at: str | None
