"""The task-space VMP (thesis sec. 3.2.5): a 3-D position VMP and an orientation VMP on one phase.

A pose is [x, y, z, qw, qx, qy, qz]: position in [m] (or the demonstrations' unit) and a unit
quaternion in (w, x, y, z) order. Both parts share the phase x (1 at the start, 0 at the goal)
and the duration T, and are learned and sampled independently of each other (the thesis
couples them only through the phase). A :class:`PoseViaPoint` constrains the position, the
orientation or both; a part it leaves free is not touched at all.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from vmp import quaternion as quat
from vmp._validate import SeedLike, as_generator, finite_array, phases, vector
from vmp.demos import Demonstration, to_phase
from vmp.exceptions import ConfigError, QuaternionError, ViaPointError
from vmp.orientation import OrientationVMP
from vmp.serialization import check_format, read_npz, write_npz
from vmp.viapoint import ViaPoint
from vmp.vmp import VMP

_FORMAT = "vmp.TaskSpaceVMP"


@dataclass(frozen=True)
class PoseViaPoint:
    """A via-point on the position, the orientation, or both.

    Attributes:
        x: Phase in [0, 1] (1 = start, 0 = goal).
        position: (3,) position, or None to leave the position free.
        orientation: (4,) unit quaternion (w, x, y, z), or None to leave the orientation free.
        position_sigma: Standard deviation of the position, a scalar or (3,), >= 0 (0 = hard).
        orientation_sigma: Standard deviation of the orientation in [rad], >= 0 (0 = hard; a
            soft orientation via-point needs mode="conditioning").
    """

    x: float
    position: np.ndarray | None = None
    orientation: np.ndarray | None = None
    position_sigma: np.ndarray | float = 0.0
    orientation_sigma: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "x", float(phases("via-point phase x", self.x)[0]))
        if self.position is None and self.orientation is None:
            raise ViaPointError("a pose via-point must constrain the position, the orientation or both")
        if self.position is not None:
            object.__setattr__(self, "position", vector("via-point position", self.position, 3))
        if self.orientation is not None:
            object.__setattr__(
                self, "orientation", quat.check_unit(self.orientation, "via-point orientation")
            )
            if np.shape(self.orientation) != (4,):
                raise QuaternionError(
                    f"via-point orientation must have shape (4,), got {np.shape(self.orientation)}"
                )
        object.__setattr__(self, "position_sigma", finite_array("position_sigma", self.position_sigma))
        object.__setattr__(
            self, "orientation_sigma", float(finite_array("orientation_sigma", self.orientation_sigma))
        )

    def position_point(self) -> ViaPoint | None:
        """The position part as a :class:`ViaPoint`, or None."""
        return None if self.position is None else ViaPoint(self.x, self.position, self.position_sigma)

    def orientation_point(self) -> ViaPoint | None:
        """The orientation part as a :class:`ViaPoint` (one sigma for all entries), or None."""
        return (
            None if self.orientation is None else ViaPoint(self.x, self.orientation, self.orientation_sigma)
        )

    def to_dict(self) -> dict[str, Any]:
        """Plain dict with lists of floats (exact round trip)."""
        return {
            "x": self.x,
            "position": None if self.position is None else self.position.tolist(),
            "orientation": None if self.orientation is None else self.orientation.tolist(),
            "position_sigma": np.asarray(self.position_sigma).tolist(),
            "orientation_sigma": self.orientation_sigma,
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> PoseViaPoint:
        """Rebuild a pose via-point written by :meth:`to_dict`."""
        return cls(**data)


class TaskSpaceVMP:
    """Pose trajectories: ``position`` (a 3-D :class:`~vmp.vmp.VMP`) and ``orientation``
    (an :class:`~vmp.orientation.OrientationVMP`), both reachable for their own options.

    Args:
        n_kernels: Kernels per dimension of both parts.
        elementary: Elementary trajectory of the position: "linear", "minjerk" or "optimized".
        progress: SLERP progress of the orientation: "quintic" or "linear".
        duration: Duration T in [s]; fit() sets the demos' mean duration.
        regularization: Ridge lambda of both weight regressions.
    """

    def __init__(
        self,
        n_kernels: int = 20,
        elementary: str = "minjerk",
        progress: str = "quintic",
        *,
        duration: float = 1.0,
        regularization: float = 1e-6,
    ) -> None:
        self.position = VMP(3, n_kernels, elementary, duration=duration, regularization=regularization)
        self.orientation = OrientationVMP(
            n_kernels, progress, regularization=regularization, duration=duration
        )

    @property
    def duration(self) -> float:
        """Duration T in [s], shared by both parts."""
        return self.position.duration

    @duration.setter
    def duration(self, value: float) -> None:
        self.position.duration = value
        self.orientation.duration = value

    @property
    def via_points(self) -> list[PoseViaPoint]:
        """Via-points of both parts (start and goal when set), merged by phase from 1 to 0."""
        merged: dict[float, dict[str, Any]] = {}
        for point, _ in self.position.via_points:
            merged.setdefault(point.x, {})
            merged[point.x].update(position=point.y, position_sigma=point.sigma)
        for point, _ in self.orientation.via_points:
            merged.setdefault(point.x, {})
            merged[point.x].update(orientation=point.y, orientation_sigma=float(np.asarray(point.sigma)[0]))
        return [PoseViaPoint(x, **merged[x]) for x in sorted(merged, reverse=True)]

    def fit(self, demos: Sequence[Demonstration]) -> TaskSpaceVMP:
        """Learn both parts from ``(t, poses)`` pairs, t (n_steps,) in [s], poses (n_steps, 7).

        Returns:
            self; start and goal default to the demos' mean poses, the duration to their mean.
        """
        to_phase(demos, 7, value_name="poses")  # validates shapes and time stamps once
        split = [(np.asarray(t, dtype=float), np.asarray(poses, dtype=float)) for t, poses in demos]
        self.position.fit([(t, poses[:, :3]) for t, poses in split])
        self.orientation.fit([(t, poses[:, 3:]) for t, poses in split])
        return self

    def set_start_pose(self, pose: npt.ArrayLike) -> dict[str, str]:
        """Set the start pose (7,) (the via-point at x = 1). Returns the modes used."""
        return self.add_via_point(self._pose_point(1.0, pose, "start pose"))

    def set_goal_pose(self, pose: npt.ArrayLike) -> dict[str, str]:
        """Set the goal pose (7,) (the via-point at x = 0). Returns the modes used."""
        return self.add_via_point(self._pose_point(0.0, pose, "goal pose"))

    def add_via_point(self, point: PoseViaPoint, mode: str = "auto") -> dict[str, str]:
        """Insert a pose via-point; each part replaces its own via-point at the same phase.

        Args:
            point: The via-point; a part it leaves free (None) is not changed.
            mode: "auto", "elementary" or "conditioning", applied to both parts ("auto" is the
                position VMP's rule of sec. 3.2.6 and "elementary" for the orientation).

        Returns:
            The mode used per constrained part, e.g. {"position": "conditioning",
            "orientation": "elementary"}.

        Raises:
            ViaPointError: A part cannot be met; then neither part is changed.
        """
        if not isinstance(point, PoseViaPoint):
            raise ViaPointError(f"point must be a PoseViaPoint, got {type(point).__name__}")
        used: dict[str, str] = {}
        position, orientation = point.position_point(), point.orientation_point()
        previous = [entry for entry in self.position.via_points if entry[0].x == point.x]
        if position is not None:
            used["position"] = self.position.add_via_point(position, mode)
        if orientation is not None:
            try:
                used["orientation"] = self.orientation.add_via_point(orientation, mode)
            except Exception:
                if position is not None:
                    self.position.remove_via_point(point.x)
                    for old, old_mode in previous:
                        self.position.add_via_point(old, old_mode)
                raise
        return used

    def replan(
        self,
        x_now: float,
        position_now: npt.ArrayLike,
        velocity_now: npt.ArrayLike | None,
        points: Sequence[PoseViaPoint],
        mode: str = "auto",
    ) -> None:
        """Online re-planning from the measured state through new via-points (sec. 3.3.4).

        The position part continues from ``position_now`` (and ``velocity_now``) at ``x_now``
        (:meth:`vmp.vmp.VMP.replan`: no jump in position at ``x_now``, and none in velocity for
        the "minjerk" and "optimized" elementary trajectories) and passes exactly through the
        position of every point; the orientation part of a point is inserted into the
        orientation VMP. Either everything is applied or, on an error, nothing changes.

        Args:
            x_now: Current phase in (0, 1].
            position_now: (3,) measured position [m].
            velocity_now: (3,) measured linear velocity [m/s] in the skill's nominal time, or
                None (re-plan from rest in phase terms: only the position is matched).
            points: New via-points, each with x < ``x_now``.
            mode: Insertion mode of the new via-points ("auto", "elementary", "conditioning").

        Raises:
            ViaPointError: A point is not a PoseViaPoint or not ahead of ``x_now``, ``x_now`` is
                0, or a point cannot be met.
        """
        x_now = float(phases("x_now", x_now)[0])
        for point in points:
            if not isinstance(point, PoseViaPoint):
                raise ViaPointError(f"points must be PoseViaPoints, got {type(point).__name__}")
            if point.x >= x_now:
                raise ViaPointError(
                    f"a re-planned via-point must lie ahead of x_now={x_now}, got x={point.x}"
                )
        saved = self.to_dict()
        try:
            positions = [p for p in (point.position_point() for point in points) if p is not None]
            self.position.replan(x_now, position_now, velocity_now, positions, mode)
            for point in points:
                orientation = point.orientation_point()
                if orientation is not None:
                    self.orientation.add_via_point(orientation, mode)
        except Exception:
            restored = TaskSpaceVMP.from_dict(saved)
            self.position, self.orientation = restored.position, restored.orientation
            raise

    def remove_via_point(self, x: float) -> PoseViaPoint:
        """Remove and return the via-point of either or both parts at phase ``x``."""
        x = float(phases("x", x)[0])
        matches = [p for p in self.via_points if abs(p.x - x) <= 1e-12]
        if not matches:
            raise ViaPointError(f"no pose via-point at phase {x}")
        point = matches[0]
        if point.position is not None:
            self.position.remove_via_point(point.x)
        if point.orientation is not None:
            self.orientation.remove_via_point(point.x)
        return point

    def clear_via_points(self) -> None:
        """Remove every via-point of both parts, start and goal included."""
        self.position.clear_via_points()
        self.orientation.clear_via_points()

    def mean(self, x: npt.ArrayLike) -> np.ndarray:
        """(len(x), 7) mean poses [position, quaternion (w, x, y, z)]."""
        return np.hstack([self.position.mean(x), self.orientation.mean(x)])

    def velocity(self, x: npt.ArrayLike, time: bool = True) -> np.ndarray:
        """(len(x), 6) mean linear and world-frame angular velocity.

        In [units/s] and [rad/s] (``time=True``), or per unit phase (``time=False``).
        """
        return np.hstack([self.position.velocity(x, time), self.orientation.angular_velocity(x, time)])

    def std(self, x: npt.ArrayLike) -> np.ndarray:
        """(len(x), 6) standard deviation of the position and of the orientation in [rad]."""
        return np.hstack([self.position.std(x), self.orientation.std(x)])

    def sample(self, x: npt.ArrayLike, n: int, rng: SeedLike = None) -> np.ndarray:
        """(n, len(x), 7) sampled pose trajectories (positions and orientations drawn independently)."""
        if not isinstance(n, (int, np.integer)) or n < 1:
            raise ConfigError(f"number of samples n must be an integer >= 1, got {n!r}")
        generator = as_generator(rng)
        positions = self.position.sample(x, n, generator)
        poses = np.empty((*positions.shape[:2], 7))
        poses[..., :3] = positions
        del positions
        self.orientation.sample(x, n, generator, out=poses[..., 3:])
        return poses

    def to_dict(self) -> dict[str, Any]:
        """Plain dict of both parts (exact round trip through :meth:`from_dict`)."""
        return {
            "format": _FORMAT,
            "version": 1,
            "position": self.position.to_dict(),
            "orientation": self.orientation.to_dict(),
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> TaskSpaceVMP:
        """Rebuild a model written by :meth:`to_dict`."""
        check_format(data, _FORMAT, 1)
        model = cls()
        model.position = VMP.from_dict(data["position"])
        model.orientation = OrientationVMP.from_dict(data["orientation"])
        return model

    def save(self, path: str | Path) -> None:
        """Write the model to an ``.npz`` file (arrays plus a JSON string, no pickle)."""
        write_npz(path, self.to_dict())

    @classmethod
    def load(cls, path: str | Path) -> TaskSpaceVMP:
        """Read a model written by :meth:`save`."""
        return cls.from_dict(read_npz(path))

    @staticmethod
    def _pose_point(x: float, pose: npt.ArrayLike, name: str) -> PoseViaPoint:
        pose = vector(name, pose, 7)
        return PoseViaPoint(x, position=pose[:3], orientation=pose[3:])
