"""Request and response bodies of the REST API (shapes, types and the limits of :mod:`app.limits`).

Every float a client sends is finite (``NaN``/``Infinity`` in a JSON text are rejected with 422);
phases lie in [0, 1]; sizes, tolerances and coordinates lie within the studio's limits (the
service checks them again). Unknown fields in a request are rejected, so a typo never goes
unnoticed. Responses are read from the service's views (``from_attributes``); views holding
arrays are converted by the ``of`` class methods here, the one place that does it.
"""

from __future__ import annotations

from typing import Annotated, Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, FiniteFloat, field_validator, model_validator

from app.api.errors import finite_json
from app.experiments.report import EXPERIMENTS
from app.io.demos import DemonstrationIn, DemonstrationsIn
from app.io.trajectories import TrajectoryFormat
from app.jobs import STATUSES, JobView
from app.limits import (
    GENERALIZER_BOUNDS,
    MAX_ABS_POSITION,
    MAX_DURATION,
    MAX_OUTPUT_NUMBERS,
    MAX_SIGMA,
    MAX_TRAINING_PAIRS,
)
from app.service.exports import MAX_RATE, ExportFormat, MotionKind
from app.service.improving import BATCH, STARTS, UPDATES
from app.service.skills import MAX_SAMPLES, MAX_STEPS, VelocityDomain
from app.service.views import DemonstrationData, QueryResult, ReplayResult
from app.sim.live_tasks import LiveTaskName
from app.sim.success import SUCCESS_CHECKS
from app.skills import DemoSource, ElementaryKind, SkillKind, Source
from vmp.generalize.registry import KINDS
from vmp.improve import METHODS
from vmp.viapoint import INSERTION_MODES

#: Largest id SQLite stores (a larger one would overflow before the lookup).
MAX_ID = 2**63 - 1
#: Largest random seed accepted.
MAX_SEED = 2**63 - 1

Id = Annotated[int, Field(ge=1, le=MAX_ID)]
Phase = Annotated[
    float, Field(ge=0.0, le=1.0, allow_inf_nan=False, description="Phase x: 1 = start, 0 = goal")
]
Sigma = Annotated[
    float, Field(ge=0.0, le=MAX_SIGMA, allow_inf_nan=False, description="Tolerance (m or rad), 0 = hard")
]
Name = Annotated[str, Field(min_length=1, max_length=100, pattern=r"\S", description="Not blank")]
#: A bundled scene's or an arm's name (the API never takes a file path: it would read the server's disk).
Identifier = Annotated[str, Field(pattern=r"^[A-Za-z_][A-Za-z0-9_]*$", max_length=100)]
#: A bundled scene's name: ``reach`` (the humanoid's) or ``robot/task`` (``aloha/reach``).
SceneName = Annotated[
    str,
    Field(
        pattern=r"^(?:[a-z][a-z0-9_]*/)?[a-z][a-z0-9_]*$",
        max_length=100,
        description="A bundled scene: reach, pick_place, ... (the humanoid's) or robot/scene, e.g. aloha/reach",
    ),
]
Seed = Annotated[int, Field(ge=0, le=MAX_SEED, description="Seed of the random draws")]
NSamples = Annotated[int, Field(ge=0, le=MAX_SAMPLES, description="Number of sampled trajectories")]
NSteps = Annotated[int, Field(ge=2, le=MAX_STEPS, description="Number of phases from 1 to 0")]
Quaternion = tuple[FiniteFloat, FiniteFloat, FiniteFloat, FiniteFloat]
Position3 = tuple[FiniteFloat, FiniteFloat, FiniteFloat]
#: A via-point coordinate in [m] (or the skill's units).
Coordinate = Annotated[float, Field(ge=-MAX_ABS_POSITION, le=MAX_ABS_POSITION, allow_inf_nan=False)]
Matrix = list[list[FiniteFloat]]

Mode = Literal[INSERTION_MODES]  # type: ignore[valid-type]
GeneralizerKind = Literal[tuple(KINDS)]  # type: ignore[valid-type]
SuccessCheckName = Literal[tuple(SUCCESS_CHECKS)]  # type: ignore[valid-type]
ExperimentName = Literal[tuple(EXPERIMENTS)]  # type: ignore[valid-type]
JobStatus = Literal[STATUSES]  # type: ignore[valid-type]
ImproveStart = Literal[STARTS]  # type: ignore[valid-type]
ImproveMethod = Literal[tuple(METHODS)]  # type: ignore[valid-type]

__all__ = ["DemonstrationIn", "DemonstrationsIn"]  # the JSON format of demonstration files


class OutBody(BaseModel):
    """Base of response bodies: read from the service's views."""

    model_config = ConfigDict(from_attributes=True)


class RequestBody(BaseModel):
    """Base of request bodies: unknown fields are errors."""

    model_config = ConfigDict(extra="forbid")


# ---------------------------------------------------------------------- errors and the studio
class ErrorOut(BaseModel):
    detail: str


#: OpenAPI entries of the errors a route may answer with (besides FastAPI's 422 of a bad request).
NOT_FOUND: dict[int | str, dict[str, Any]] = {404: {"model": ErrorOut, "description": "Unknown id"}}
CONFLICT: dict[int | str, dict[str, Any]] = {
    409: {"model": ErrorOut, "description": "Valid, but not now (e.g. not fitted, no simulation)"}
}
UNAUTHORIZED: dict[int | str, dict[str, Any]] = {
    401: {"model": ErrorOut, "description": "Missing or wrong bearer token"}
}


class Health(BaseModel):
    status: Literal["ok"] = "ok"


class StudioInfo(BaseModel):
    viser_url: str | None = Field(description="URL of the 3D studio, or null when it is not running")
    scene: str
    version: str


# ---------------------------------------------------------------------- skills
class SkillConfigIn(RequestBody):
    """How the skill's model is built; everything but ``kind`` has the service's default."""

    kind: SkillKind
    n_dims: int | None = Field(default=None, ge=1, le=32, description="Position dimensions (3 for taskspace)")
    n_kernels: int | None = Field(default=None, ge=2, le=200)
    elementary: ElementaryKind | None = None
    duration: float | None = Field(
        default=None, gt=0, le=MAX_DURATION, allow_inf_nan=False, description="[s] before fitting"
    )
    regularization: float | None = Field(default=None, ge=0, allow_inf_nan=False)


class SkillCreate(RequestBody):
    name: Name
    config: SkillConfigIn
    scene: SceneName | None = None
    arm: Identifier | None = Field(default=None, description="right or left")


class SkillUpdate(RequestBody):
    name: Name | None = None
    scene: SceneName | None = None
    arm: Identifier | None = Field(default=None, description="right or left")


class SkillDuplicate(RequestBody):
    name: Name = Field(description="The copy's name")


class SkillConfigOut(OutBody):
    kind: SkillKind
    n_dims: int
    n_kernels: int
    elementary: ElementaryKind
    duration: float = Field(description="[s] before fitting")
    regularization: float


class SkillOut(OutBody):
    id: int
    name: str
    kind: SkillKind
    scene: str | None
    arm: str | None
    config: SkillConfigOut
    fitted: bool
    duration: float | None
    n_demonstrations: int
    n_via_points: int
    revision: int
    can_undo: bool = Field(description="Whether undo has a via-point revision to return to")
    can_redo: bool = Field(description="Whether redo has an undone revision to re-apply")
    created_at: str
    updated_at: str


class ExecutionOut(OutBody):
    id: int
    kind: str
    outcome: str
    details: dict[str, Any]
    started_at: str
    finished_at: str | None


# ---------------------------------------------------------------------- demonstrations
class DemonstrationOut(OutBody):
    id: int
    name: str
    source: DemoSource
    n_steps: int
    duration: float
    excluded: bool = Field(description="Kept, but left out of fitting")
    created_at: str


class DemonstrationUpdate(RequestBody):
    excluded: bool = Field(description="Leave the demonstration out of fitting (true) or take it in (false)")


class DemonstrationDetail(DemonstrationOut):
    times: list[float]
    values: list[list[float]]

    @classmethod
    def of(cls, data: DemonstrationData) -> DemonstrationDetail:
        """The body of a demonstration with its arrays."""
        summary = DemonstrationOut.model_validate(data.summary).model_dump()
        return cls(**summary, times=data.times.tolist(), values=data.values.tolist())


# ---------------------------------------------------------------------- via-points
class ViaPointIn(RequestBody):
    phase: Phase
    position: list[Coordinate] | None = Field(default=None, min_length=1, max_length=32)
    orientation: Quaternion | None = Field(default=None, description="Unit quaternion (w, x, y, z)")
    position_sigma: Sigma = 0.0
    orientation_sigma: Sigma = 0.0
    mode: Mode = "auto"
    source: Source = "api"


class ViaPointUpdate(RequestBody):
    """Fields to change; ``position`` or ``orientation`` may be set to null to free them."""

    phase: Phase | None = None
    position: list[Coordinate] | None = Field(default=None, min_length=1, max_length=32)
    orientation: Quaternion | None = None
    position_sigma: Sigma | None = None
    orientation_sigma: Sigma | None = None
    mode: Mode | None = None

    @field_validator("phase", "position_sigma", "orientation_sigma", "mode")
    @classmethod
    def _not_null(cls, value: Any) -> Any:
        if value is None:
            raise ValueError("may be left out but not null")
        return value

    @model_validator(mode="after")
    def _something(self) -> ViaPointUpdate:
        if not self.model_fields_set:
            raise ValueError("give at least one field to change")
        return self


class ViaPointOut(OutBody):
    id: int
    phase: float
    position: list[float] | None
    orientation: list[float] | None
    position_sigma: float
    orientation_sigma: float
    mode: Mode
    source: Source


class AvoidanceIn(RequestBody):
    margin: float = Field(
        default=0.03,
        ge=0.0,
        le=0.5,
        allow_inf_nan=False,
        description="Distance [m] to keep from every obstacle",
    )


class ReachOut(OutBody):
    within_tolerance: bool = Field(description="Whether the arm's IK reaches every checked pose")
    summary: str = Field(description="Worst IK errors and out-of-reach spans")
    min_manipulability: float = Field(description="Lowest Yoshikawa manipulability of the hand position")
    manipulability_phase: float


class AvoidanceOut(OutBody):
    via_points: list[ViaPointOut] = Field(description="The via-points placed (none if the motion was clear)")
    clear: bool = Field(description="Whether the motion now keeps the margin from every obstacle")
    gap_before: float = Field(description="Closest approach [m] to an obstacle before (< 0: inside)")
    gap_after: float = Field(description="Closest approach [m] after the placed via-points")
    margin: float
    reach: ReachOut | None = Field(
        description="How the skill's arm follows the new motion (task-space skills)"
    )


# ---------------------------------------------------------------------- trajectories
class GenerateIn(RequestBody):
    """A trajectory request (its size is bounded: see the schema's description)."""

    n_steps: NSteps = 100
    n_samples: NSamples = 0
    seed: Seed = 0
    velocity: bool = False
    domain: VelocityDomain = Field(
        default="phase",
        description='Derivative of "velocity": per unit phase (dy/dx, "phase") or per second ("time")',
    )

    model_config = ConfigDict(
        extra="forbid",
        json_schema_extra={
            "description": f"At most n_steps * (n_samples + 1) * d = {MAX_OUTPUT_NUMBERS} numbers per request "
            "(d = 7 for a taskspace skill, else n_dims); larger requests are refused with 422."
        },
    )


class ExportIn(RequestBody):
    """The query of an export: which motion, at which rate, in which format."""

    format: ExportFormat = Field(
        default="csv",
        description="csv, npz, json: task-space poses; joints-csv, joints-npz, joints-json: the arm's joint "
        "trajectory with its IK report; mcap: ROS 2 messages of the poses and joints",
    )
    rate: float = Field(
        default=100.0,
        gt=0.0,
        le=MAX_RATE,
        allow_inf_nan=False,
        description=f"Samples per second [Hz] over the skill's duration; rate * duration may give at most "
        f"{MAX_STEPS} poses",
    )
    kind: MotionKind = Field(default="mean", description="The skill's mean, or one sample drawn with `seed`")
    seed: Seed = 0


class DepartureOut(BaseModel):
    peak_sigma: float = Field(
        description="Largest deviation of the mean from the demonstrated band (same start and goal, no "
        "via-points), in the band's standard deviations"
    )
    phase: float = Field(description="Phase of that peak")
    outside_share: float = Field(description="Share of the motion outside the +-2 sigma band, in [0, 1]")
    threshold: float = Field(description="Peak from which a new demonstration is asked for")
    ask_for_demonstration: bool = Field(
        description="peak_sigma >= threshold: the via-points bend the skill beyond what was demonstrated; "
        "record a demonstration at these task parameters and refit"
    )


class TrajectoryOut(BaseModel):
    phase: list[float] = Field(description="(n,) phases from 1 to 0")
    time: list[float] = Field(description="(n,) times in [s]")
    mean: list[list[float]] = Field(description="(n, d) mean (poses x, y, z, qw, qx, qy, qz for taskspace)")
    std: list[list[float]] = Field(description="(n, d') standard deviation (position m, orientation rad)")
    samples: list[list[list[float]]] = Field(description="(n_samples, n, d) sampled trajectories")
    velocity: list[list[float]] | None = Field(default=None, description="(n, d') mean velocity, if asked")
    positions: list[list[float]] = Field(description="(n, n_dims) the position part of mean")
    poses: list[list[float]] | None = Field(default=None, description="(n, 7) poses (taskspace skills)")
    departure: DepartureOut = Field(
        description="How far the via-points bend the skill from its demonstrations"
    )


# ---------------------------------------------------------------------- generalizers
class GeneralizerCreate(RequestBody):
    name: Name
    skill_id: Id
    kind: GeneralizerKind
    parameter_names: list[Annotated[str, Field(min_length=1, max_length=100)]] = Field(
        min_length=1, max_length=100
    )
    config: dict[str, Any] | None = Field(
        default=None,
        description="Keyword arguments of the model; numeric ones within these bounds: "
        + ", ".join(f"{name} [{low:g}, {high:g}]" for name, (low, high) in GENERALIZER_BOUNDS.items()),
    )
    task: SuccessCheckName | None = Field(default=None, description="Task whose success check a replay runs")
    weight_scale: float = Field(default=1.0, gt=0, allow_inf_nan=False)


class GeneralizerOut(OutBody):
    id: int
    name: str
    skill_id: int | None
    kind: GeneralizerKind
    parameter_names: list[str]
    config: dict[str, Any]
    status: str
    progress: float
    error: str | None
    metrics: dict[str, Any]
    trained: bool


class TrainIn(RequestBody):
    queries: Matrix = Field(
        min_length=1, max_length=MAX_TRAINING_PAIRS, description="(n, n_parameters) task parameters"
    )
    weights: Matrix | None = Field(
        default=None,
        max_length=MAX_TRAINING_PAIRS,
        description="(n, n_weights) skill weights, one row per query",
    )
    demonstration_ids: list[Id] | None = Field(
        default=None, description="Instead of weights: the skill's demonstrations, one per query"
    )


class QueryIn(RequestBody):
    query: list[FiniteFloat] = Field(min_length=1, max_length=100)
    n_samples: NSamples = 0
    seed: Seed = 0
    n_steps: NSteps = 100
    rank: bool = Field(
        default=False, description="Add each mode's and sample's predicted success (needs a trained ranker)"
    )


class RankerIn(RequestBody):
    """What "Rank samples" checks: the K modes and n_samples draws at n_tasks tasks."""

    n_tasks: int = Field(default=30, ge=1, le=200, description="Tasks near the training queries")
    n_samples: int = Field(default=4, ge=0, le=20, description="Draws checked per task beside the K modes")
    seed: Seed = 0


class ImproveIn(RequestBody):
    """What "Improve" runs: a search over the skill's weights at one task parameter."""

    query: list[FiniteFloat] = Field(
        min_length=1, max_length=100, description="The task parameters, e.g. where the ball should stop [m]"
    )
    start: ImproveStart = Field(
        default="mode",
        description="mode: the generalizer's mode at the query; skill: the skill's own weight distribution",
    )
    mode: int = Field(
        default=0, ge=0, le=100, description="Index of the start mode by weight (0: the most probable)"
    )
    method: ImproveMethod = Field(default="cmaes", description="cmaes (CMA-ES) or pibb (PI^BB)")
    n_updates: int = Field(default=20, ge=UPDATES[0], le=UPDATES[1], description="Updates of the search")
    batch_size: int = Field(default=10, ge=BATCH[0], le=BATCH[1], description="Rollouts per update")
    seed: Seed = 0


class ModeExportIn(RequestBody):
    """A generalized mode to export: the query, which mode, the format and the rate."""

    query: list[FiniteFloat] = Field(min_length=1, max_length=100, description="The task parameters")
    mode: int = Field(
        default=0, ge=0, le=100, description="Index of the mode by weight (0: the most probable)"
    )
    format: TrajectoryFormat = Field(
        default="csv", description="csv, npz, json: the position skill run with the mode's weights"
    )
    rate: float = Field(
        default=100.0,
        gt=0.0,
        le=MAX_RATE,
        allow_inf_nan=False,
        description=f"Samples per second [Hz] over the skill's duration (at most {MAX_STEPS} samples)",
    )


class ModeOut(BaseModel):
    weight: float
    weights: list[float]
    variances: list[float]
    path: list[list[float]]
    predicted_success: float | None = None


class QueryOut(BaseModel):
    query: list[float]
    modes: list[ModeOut]
    most_probable: int
    samples: list[list[list[float]]]
    phase: list[float]
    sample_success: list[float] | None = Field(default=None, description="(n_samples,) if ranked")

    @classmethod
    def of(cls, result: QueryResult) -> QueryOut:
        """The body of a query's result."""
        modes = [
            ModeOut(
                weight=m.weight,
                weights=m.weights.tolist(),
                variances=m.variances.tolist(),
                path=m.path.tolist(),
                predicted_success=m.predicted_success,
            )
            for m in result.modes
        ]
        return cls(
            query=result.query.tolist(),
            modes=modes,
            most_probable=result.most_probable,
            samples=result.samples.tolist(),
            phase=result.phase.tolist(),
            sample_success=None if result.sample_success is None else result.sample_success.tolist(),
        )


class ReplayIn(RequestBody):
    query: list[FiniteFloat] = Field(min_length=1, max_length=100)
    n_samples: NSamples = 0
    seed: Seed = 0
    rank: bool | None = Field(
        default=None,
        description="Try the best-ranked candidates first: null if the generalizer has a ranker, "
        "true requires one, false never",
    )


class ReplayOut(BaseModel):
    success: bool
    tries: int
    details: dict[str, Any]
    weights: list[float]
    execution_id: int

    @classmethod
    def of(cls, result: ReplayResult) -> ReplayOut:
        """The body of a replay's result (without its frames)."""
        return cls(
            success=result.success,
            tries=result.tries,
            details=result.details,
            weights=np.asarray(result.weights).tolist(),
            execution_id=result.execution_id,
        )


class JobOut(OutBody):
    id: int
    kind: str
    name: str
    status: JobStatus
    progress: float
    result: Any = None
    error: str | None
    started: float
    finished: float | None

    @classmethod
    def of(cls, view: JobView) -> JobOut:
        """The body of a job (non-finite numbers in its result as null)."""
        return cls.model_validate(view).model_copy(update={"result": finite_json(view.result)})


# ---------------------------------------------------------------------- simulation
class SimState(BaseModel):
    """What the simulation does now (the service's :class:`app.service.simulation.SimState`)."""

    model_config = ConfigDict(from_attributes=True)

    scene: str
    skill_id: int | None
    task: LiveTaskName | None = Field(
        None, description="The chapter-5 task running instead of a skill, if any"
    )
    arm: str | None = Field(None, description="The skill runner's arm (None while a task runs)")
    state: str = Field(description="Stage: idle, playing, paused, holding, finished, reset, or a task's")
    phase: float = Field(description="Phase of the motion (a periodic task: the stroke angle in rad)")
    time: float = Field(description="Simulation time [s]")
    hand_pose: list[float] | None = Field(
        None, description="Runner's hand pose [x, y, z in m, qw, qx, qy, qz]"
    )
    leader_pose: list[float] | None = Field(None, description="A task's leader pose, same layout")
    readout: dict[str, float] = Field(default_factory=dict, description="The controller's figures by name")
    resets: int = Field(0, description="Automatic resets to home")
    recording: bool = False
    out_of_reach: str | None = Field(
        None,
        description="Where the active skill's motion is beyond its arm's reach (IK of its mean), or null",
    )


class TaskStartIn(RequestBody):
    name: LiveTaskName
    robot: Identifier | None = Field(
        default=None, description="Robot to run it on (its scene of the task); default the humanoid"
    )


class SceneIn(RequestBody):
    scene: SceneName


class RobotOut(BaseModel):
    """A robot the studio has scenes for (the service's :class:`app.sim.robots.RobotEntry`)."""

    model_config = ConfigDict(from_attributes=True)

    name: str
    scenes: list[str] = Field(description="Its scenes, e.g. aloha/reach")
    arms: list[str]
    missing: str | None = Field(description="Why it cannot load here (and how to install it), or null")


class LeaderChoiceOut(OutBody):
    """Which of a task's two moving things leads (:class:`vmp.leader.LeaderChoice`)."""

    names: list[str] = Field(min_length=2, max_length=2, description="The two things, A and B")
    spreads: list[float] = Field(
        min_length=2,
        max_length=2,
        description="RMS spread [m] across demonstrations of B in A's frame and of A in B's frame",
    )
    ratio: float = Field(description="Larger spread over smaller (>= 1)")
    factor: float = Field(description="The ratio from which the choice is decided")
    leader: str | None = Field(
        description="The thing in whose frame the other varies least, or null if undecided"
    )
    follower: str | None
    decided: bool
    orientation_spread: float | None = Field(
        description="RMS angle [rad] of the relative orientation across demonstrations (the same in both frames)"
    )
    n_demos: int
    summary: str = Field(description="One line, as the studio shows it")


class LeaderPoseIn(RequestBody):
    pose: tuple[FiniteFloat, FiniteFloat, FiniteFloat, FiniteFloat, FiniteFloat, FiniteFloat, FiniteFloat] = (
        Field(description="Leader pose [x, y, z in m, qw, qx, qy, qz] (docking target, board, left hand)")
    )


class LeaderViaPointIn(RequestBody):
    phase: Phase
    position: Position3 | None = Field(None, description="Leader hand position [m]")
    orientation: Quaternion | None = Field(None, description="Leader hand orientation (w, x, y, z)")

    @model_validator(mode="after")
    def _something(self) -> LeaderViaPointIn:
        if self.position is None and self.orientation is None:
            raise ValueError("give a position, an orientation or both")
        return self


class PushIn(RequestBody):
    body: Identifier = Field(description="Body of the scene to push, e.g. right_forearm")
    force: Position3 = Field(description="Force [N] in the world frame, at most 200 N")
    duration: float = Field(0.5, gt=0, le=10, allow_inf_nan=False, description="Seconds")


class SelectIn(RequestBody):
    skill_id: Id
    scene: SceneName | None = Field(
        default=None, description="Play it in another scene (another robot) than it was taught in"
    )
    arm: Identifier | None = Field(default=None, description="Play it with another arm")


class SeekIn(RequestBody):
    phase: Phase


class SpeedIn(RequestBody):
    factor: float = Field(gt=0, le=10, allow_inf_nan=False, description="2 plays twice as fast")


class CorrectIn(RequestBody):
    position: Position3 = Field(description="Hand position [m]")
    orientation: Quaternion = Field(description="Hand orientation (w, x, y, z)")


class AcceptIn(RequestBody):
    tolerance: Sigma = Field(default=0.0, description="Position tolerance [m] of the new via-point (0: hard)")


class TeachStartIn(RequestBody):
    skill_id: Id


class TeachStopIn(RequestBody):
    name: Name | None = None


# ---------------------------------------------------------------------- experiments
class ExperimentIn(RequestBody):
    seed: Seed = 0
    quick: bool = True
