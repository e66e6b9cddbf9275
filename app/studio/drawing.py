"""What the 3D studio draws for a skill, computed from the service (pure data, no viser).

A skill's values become world positions: a task-space skill's poses give their first three
columns, a 2-D position skill (the hit-ball hand path) lies at :data:`PATH_HEIGHT`, a 3-D one is
drawn as it is, and other dimensions are not drawn in 3D (only plotted). :func:`skill_drawing`
collects the mean, the +-2 std band, samples and the draggable handles: start (phase 1), goal
(phase 0) and one per stored via-point in between, named ``via_0``, ``via_1``, ... from phase 1
to 0 (indices, not database ids, so a node keeps its name while the points around it change).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from app.service.skills import Skills
from app.service.views import ViaPointView

#: Height in [m] of the path of a 2-D position skill (the hit-ball hand height; table at 0.75 m).
PATH_HEIGHT = 0.805
#: Height in [m] of the hit-ball table top, where task-parameter markers lie.
TABLE_HEIGHT = 0.75
#: The band is the mean +- this many standard deviations.
BAND_SIGMAS = 2.0
#: Phases at which a skill is drawn (1 to 0 in steps of 0.01, so phases like 0.5 lie on the grid).
N_STEPS = 101
#: Samples drawn when "Show samples" is on.
N_SAMPLES = 5

_IDENTITY = np.array([1.0, 0.0, 0.0, 0.0])


def drawable(kind: str, n_dims: int) -> bool:
    """Whether a skill of this kind and dimension has a 3-D path (and gizmos)."""
    return kind == "taskspace" or n_dims in (2, 3)


def to_points(values: npt.ArrayLike, kind: str, height: float = PATH_HEIGHT) -> np.ndarray | None:
    """(n, 3) world positions of (n, d) skill values, or None when they have no 3-D path."""
    array = np.asarray(values, dtype=float)
    if array.ndim != 2:
        raise ValueError(f"values must be (n, d), got shape {array.shape}")
    if kind == "taskspace" or array.shape[1] == 3:
        return np.ascontiguousarray(array[:, :3])
    if array.shape[1] == 2:
        return np.column_stack([array, np.full(len(array), height)])
    return None


def band_points(mean: np.ndarray, std: np.ndarray, sigmas: float = BAND_SIGMAS) -> np.ndarray:
    """(6 n, 3) points at mean +- ``sigmas`` std along x, y and z (a tube of dots), positions only."""
    offsets = np.zeros((len(mean), 3))
    offsets[:, : std.shape[1]] = sigmas * std[:, :3]
    points = []
    for axis in range(3):
        step = np.zeros((len(mean), 3))
        step[:, axis] = offsets[:, axis]
        points += [mean + step, mean - step]
    return np.concatenate(points)


def drag_value(kind: str, n_dims: int, position: npt.ArrayLike) -> tuple[float, ...]:
    """The via-point position a gizmo at world ``position`` (3,) stands for ((x, y) for 2-D skills)."""
    p = np.asarray(position, dtype=float)
    dims = 3 if kind == "taskspace" else n_dims
    return tuple(float(v) for v in p[:dims])


@dataclass(frozen=True)
class Handle:
    """A draggable point of a skill.

    Attributes:
        key: "start", "goal" or "via_<k>" (k-th stored via-point strictly between, from phase 1).
        phase: Its phase (1 = start, 0 = goal).
        position: (3,) world position.
        wxyz: (4,) orientation (identity for position skills).
        record: The stored via-point at this phase, or None.
    """

    key: str
    phase: float
    position: np.ndarray
    wxyz: np.ndarray
    record: ViaPointView | None = None


@dataclass(frozen=True)
class SkillDrawing:
    """Everything drawn for one skill; ``mean``/``band``/``samples`` are None/empty if not drawable."""

    skill_id: int
    name: str
    kind: str
    n_dims: int
    duration: float
    phase: np.ndarray
    values: np.ndarray
    mean: np.ndarray | None
    band: np.ndarray | None
    samples: list[np.ndarray] = field(default_factory=list)
    handles: list[Handle] = field(default_factory=list)
    via_points: list[ViaPointView] = field(default_factory=list)

    def index(self, phase: float) -> int:
        """Index of the drawn step nearest to ``phase``."""
        return int(np.argmin(np.abs(self.phase - phase)))


def skill_drawing(skills: Skills, skill_id: int, n_steps: int = N_STEPS, n_samples: int = 0) -> SkillDrawing:
    """The drawing of a fitted skill (ConflictError from the service if it is not fitted)."""
    info = skills.get(skill_id)
    kind, n_dims = info.kind, info.config.n_dims
    trajectory = skills.generate(skill_id, n_steps=n_steps, n_samples=n_samples, seed=0)
    phase, values = trajectory.phase, trajectory.mean
    records = skills.via_points(skill_id)
    mean = to_points(values, kind) if drawable(kind, n_dims) else None
    band = samples = None
    handles: list[Handle] = []
    if mean is not None:
        band = band_points(mean, trajectory.std)
        samples = [to_points(s, kind) for s in trajectory.samples]
        stored = {
            float(x): np.asarray(v, dtype=float) for x, v in skills.end_points(skill_id)
        }  # every constrained phase, free parts filled from the mean
        by_phase = {float(r.phase): r for r in records}

        def handle(key: str, x: float, fallback: np.ndarray) -> Handle:
            value = stored.get(x, fallback)
            point = to_points(value[None], kind)
            assert point is not None
            wxyz = value[3:7] if kind == "taskspace" else _IDENTITY
            return Handle(key, x, point[0], np.array(wxyz, dtype=float), by_phase.get(x))

        handles.append(handle("start", 1.0, values[0]))
        inner = sorted((r for r in records if 0.0 < r.phase < 1.0), key=lambda r: -r.phase)
        for k, record in enumerate(inner):
            x = float(record.phase)
            handles.append(handle(f"via_{k}", x, values[int(np.argmin(np.abs(phase - x)))]))
        handles.append(handle("goal", 0.0, values[-1]))
    return SkillDrawing(
        skill_id=skill_id,
        name=info.name,
        kind=kind,
        n_dims=n_dims,
        duration=float(info.duration or 0.0),
        phase=phase,
        values=values,
        mean=mean,
        band=band,
        samples=[s for s in samples or [] if s is not None],
        handles=handles,
        via_points=sorted(records, key=lambda r: -r.phase),
    )
