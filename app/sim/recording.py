"""Recording a demonstration of the dragged hand: only the motion, not the waiting around it.

A :class:`Recorder` collects (time, hand pose) samples at the snapshot rate from the moment the
user asks to record. The demonstration starts at the hand's first motion, its first sample
farther than :data:`MOTION_THRESHOLD` (or turned more than :data:`TURN_THRESHOLD`) from the
pose at that moment, and ends where the hand came to rest: the samples after the last one
farther than the threshold from the final pose are idle and dropped (:func:`trim_idle`). One
resting sample is kept at each end, so the demonstration starts and ends still.
"""

from __future__ import annotations

import dataclasses
import math
import threading
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from app.errors import ConflictError
from app.limits import MAX_DEMO_STEPS
from vmp.exceptions import ShapeError

#: Displacement of the hand [m] that counts as motion.
MOTION_THRESHOLD = 0.002
#: Rotation of the hand [rad] that counts as motion (2 degrees).
TURN_THRESHOLD = math.radians(2.0)


@dataclass(frozen=True)
class TrimmedRecording:
    """The motion of a recording and what was trimmed around it.

    Attributes:
        times: (n,) times from 0 in [s].
        poses: (n, 7) hand poses [x, y, z in m, qw, qx, qy, qz].
        idle_before: Seconds of waiting dropped before the motion.
        idle_after: Seconds of waiting dropped after it.
    """

    times: np.ndarray
    poses: np.ndarray
    idle_before: float
    idle_after: float

    @property
    def duration(self) -> float:
        """Seconds kept."""
        return float(self.times[-1])

    @property
    def idle(self) -> float:
        """Seconds trimmed in all."""
        return self.idle_before + self.idle_after


def _moved(poses: np.ndarray, reference: np.ndarray, threshold: float, turn: float) -> np.ndarray:
    """(n,) whether each pose of ``poses`` (n, 7) lies beyond the thresholds from ``reference`` (7,)."""
    distance = np.linalg.norm(poses[:, :3] - reference[:3], axis=1)
    dots = np.abs(poses[:, 3:] @ reference[3:])  # |cos(angle / 2)| of unit quaternions
    angle = 2.0 * np.arccos(np.clip(dots, 0.0, 1.0))
    return (distance > threshold) | (angle > turn)


def trim_idle(
    times: npt.ArrayLike,
    poses: npt.ArrayLike,
    origin: npt.ArrayLike,
    threshold: float = MOTION_THRESHOLD,
    turn: float = TURN_THRESHOLD,
) -> TrimmedRecording:
    """The motion of a recording: from the hand's first motion to where it came to rest.

    Args:
        times: (n,) increasing times [s].
        poses: (n, 7) hand poses, unit quaternions.
        origin: (7,) the hand's pose when the recording was started.
        threshold: Displacement [m] that counts as motion.
        turn: Rotation [rad] that counts as motion.

    Returns:
        The samples from the last one at rest before the first motion to the first one at rest
        after the last motion, times from 0.

    Raises:
        ConflictError: The hand never moved beyond the thresholds, or the motion has fewer
            than two samples.
    """
    t = np.asarray(times, dtype=float)
    p = np.asarray(poses, dtype=float)
    if t.ndim != 1 or p.shape != (len(t), 7):
        raise ShapeError(f"times must be (n,) and poses (n, 7), got {t.shape} and {p.shape}")
    moved = _moved(p, np.asarray(origin, dtype=float), threshold, turn)
    if not moved.any():
        raise ConflictError(
            f"the hand did not move more than {1e3 * threshold:g} mm or {math.degrees(turn):g} degrees "
            "from where the recording started; drag the hand gizmo while recording"
        )
    first = int(np.argmax(moved))
    away = _moved(p, p[-1], threshold, turn)
    last = int(np.flatnonzero(away)[-1]) if away.any() else first
    begin, end = max(first - 1, 0), min(max(last, first) + 1, len(t) - 1)
    if end - begin < 1:
        raise ConflictError("the recorded motion has a single sample; drag the hand for longer")
    return TrimmedRecording(
        times=t[begin : end + 1] - t[begin],
        poses=p[begin : end + 1].copy(),
        idle_before=float(t[begin] - t[0]),
        idle_after=float(t[-1] - t[end]),
    )


@dataclass(frozen=True)
class RecordingStatus:
    """A running recording, for its indicator.

    Attributes:
        started: Whether the hand has moved yet (the demonstration has begun).
        seconds: Seconds of motion so far: from the first motion to the hand's last step of
            more than the thresholds (about what stopping now keeps).
        idle: Seconds since that last step (trimmed if the recording stopped now).
        displacement: Distance [m] of the hand from where the recording was started.
        n_samples: Samples collected since the first motion.
    """

    started: bool
    seconds: float
    idle: float
    displacement: float
    n_samples: int


class Recorder:
    """Collects hand poses from the pose at the start of a recording; thread-safe.

    Samples before the first motion are not kept (only the last one, the motion's start).
    At most :data:`MAX_DEMO_STEPS` samples are kept; later ones are dropped.

    Args:
        origin: (7,) the hand pose when recording started.
        threshold: Displacement [m] that counts as motion.
        turn: Rotation [rad] that counts as motion.
    """

    def __init__(
        self, origin: npt.ArrayLike, threshold: float = MOTION_THRESHOLD, turn: float = TURN_THRESHOLD
    ) -> None:
        self.origin = np.array(origin, dtype=float)
        self.threshold, self.turn = threshold, turn
        self._lock = threading.Lock()
        self._times: list[float] = []
        self._poses: list[np.ndarray] = []
        self._started = False
        self._anchor, self._moved_at = self.origin, 0.0  # the pose and time of the last step
        self._opened: float | None = None  # time of the first sample
        self._last = self.origin

    def add(self, time: float, pose: npt.ArrayLike) -> None:
        """Add the hand ``pose`` (7,) at ``time`` [s] (a time not after the last one is ignored)."""
        sample = np.array(pose, dtype=float)
        with self._lock:
            if self._times and time <= self._times[-1]:
                return
            self._last = sample
            if self._opened is None:
                self._opened = time
            if len(self._times) >= MAX_DEMO_STEPS:
                return
            if not self._started:
                if not _moved(sample[None], self.origin, self.threshold, self.turn)[0]:
                    self._times, self._poses = [time], [sample]  # the latest pose at rest
                    return
                self._started = True
            if _moved(sample[None], self._anchor, self.threshold, self.turn)[0]:
                self._anchor, self._moved_at = sample, time
            self._times.append(time)
            self._poses.append(sample)

    def status(self) -> RecordingStatus:
        """Where the recording stands."""
        with self._lock:
            displacement = float(np.linalg.norm(self._last[:3] - self.origin[:3]))
            if not self._started:
                return RecordingStatus(False, 0.0, 0.0, displacement, 0)
            first, last = self._times[0], self._times[-1]
            return RecordingStatus(
                True, self._moved_at - first, last - self._moved_at, displacement, len(self._times)
            )

    def positions(self) -> np.ndarray:
        """(n, 3) hand positions recorded since the motion began (empty before)."""
        with self._lock:
            if not self._started:
                return np.zeros((0, 3))
            return np.array([pose[:3] for pose in self._poses])

    def finish(self) -> TrimmedRecording:
        """The recorded motion, its idle ends trimmed (see :func:`trim_idle`)."""
        with self._lock:
            times, poses, opened = list(self._times), list(self._poses), self._opened
        if opened is None:
            raise ConflictError("the recording has no samples; drag the hand gizmo while recording")
        trimmed = trim_idle(np.array(times), np.stack(poses), self.origin, self.threshold, self.turn)
        waited = times[0] - opened  # the samples at rest before the last one were not kept
        return dataclasses.replace(trimmed, idle_before=trimmed.idle_before + waited)
