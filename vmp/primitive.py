"""State shared by the discrete primitives: phase, learned start and goal, via-points by phase."""

from __future__ import annotations

import numpy as np

from vmp._validate import positive
from vmp.exceptions import NotFittedError
from vmp.phase import LinearPhase
from vmp.viapoint import ViaPoint


class DiscretePrimitive:
    """Base of :class:`~vmp.vmp.VMP` and :class:`~vmp.orientation.OrientationVMP`.

    Holds the linear phase (duration T), the demonstrations' mean start and goal, and the
    user's via-points keyed by phase with the mode each was inserted by. Start (x = 1) and goal
    (x = 0) fall back to the demonstrated ones until set.
    """

    label = "primitive"

    def __init__(self, duration: float) -> None:
        self.phase = LinearPhase(positive("duration", duration))
        self.demo_start: np.ndarray | None = None
        self.demo_goal: np.ndarray | None = None
        self.n_demos = 0
        self._points: dict[float, tuple[ViaPoint, str]] = {}
        # demonstrated start and goal as via-points, with the array and bytes they were made of
        self._demo_ends: dict[float, tuple[np.ndarray, bytes, ViaPoint]] = {}

    @property
    def duration(self) -> float:
        """Duration T in [s]; the temporal factor that scales speed."""
        return self.phase.duration

    @duration.setter
    def duration(self, value: float) -> None:
        self.phase = LinearPhase(positive("duration", value))

    @property
    def is_fitted(self) -> bool:
        return self.n_demos > 0

    @property
    def via_points(self) -> list[tuple[ViaPoint, str]]:
        """User via-points (start and goal when set) with the mode used, by phase from 1 to 0."""
        return [self._points[x] for x in sorted(self._points, reverse=True)]

    @property
    def start(self) -> np.ndarray:
        """Start value in use."""
        return self._end_point(1.0).y.copy()

    @property
    def goal(self) -> np.ndarray:
        """Goal value in use."""
        return self._end_point(0.0).y.copy()

    def _end_point(self, x: float) -> ViaPoint:
        """The via-point at x = 1 (start) or x = 0 (goal): the user's, else the demonstrated one."""
        if x in self._points:
            return self._points[x][0]
        demo = self.demo_start if x == 1.0 else self.demo_goal
        if demo is None:
            name = "start" if x == 1.0 else "goal"
            raise NotFittedError(f"the {self.label} has no {name}: call fit() or set_{name}() first")
        cached = self._demo_ends.get(x)
        if cached is None or cached[0] is not demo or cached[1] != demo.tobytes():
            point = ViaPoint(x, demo)
            self._demo_ends[x] = (demo, demo.tobytes(), point)
            return point
        return cached[2]
