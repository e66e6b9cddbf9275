"""Success checks of generalized motions: one rollout each, judged against the task parameter.

A :class:`SuccessCheck` turns MP weights and a task parameter into an :class:`Outcome`: success
or failure, what was measured, and the rollout's frames so that a viewer can replay it. Checks
are registered by name in :data:`SUCCESS_CHECKS` so that a stored generalizer can say which one
it was trained for. (The live chapter-5 tasks are another thing: :mod:`app.sim.live_tasks`.)
"""

from __future__ import annotations

import threading
from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from app.errors import NotFoundError
from app.sim.rollout import HitBallSetup, HitBallSim, rollout_many
from vmp._validate import vector
from vmp.exceptions import ShapeError


@dataclass
class Outcome:
    """One rollout's result.

    Attributes:
        success: Whether the task succeeded.
        details: What was measured (JSON-ready).
        frames: (time in s, (nbody, 7) body poses) every 1/30 s of simulated time.
    """

    success: bool
    details: dict[str, Any]
    frames: list[tuple[float, np.ndarray]] = field(default_factory=list, repr=False)


class SuccessCheck(ABC):
    """What a generalizer's replay needs: a scene, the parameter names and judged rollouts.

    A check measures how far each rollout's outcome lands from its task parameter
    (:meth:`distances`); success is a distance within ``radius``.

    Attributes:
        name: Registry name. scene: Scene the rollout runs in.
        parameter_names: Names of the task parameter's entries.
        radius: Largest distance that counts as success, in the task parameter's units.
    """

    name: str
    scene: str
    parameter_names: tuple[str, ...]
    radius: float

    @abstractmethod
    def run(self, weights: npt.ArrayLike, target: npt.ArrayLike) -> Outcome:
        """Roll out ``weights`` and judge the result against the task parameter ``target``."""

    @abstractmethod
    def distances(
        self,
        weights: npt.ArrayLike,
        targets: npt.ArrayLike,
        workers: int = 1,
        progress: Callable[[int], None] | None = None,
    ) -> np.ndarray:
        """(n,) distance of each row of ``weights``' outcome from its row of ``targets``, in
        ``workers`` processes, without frames; ``progress(1)`` per rollout."""

    def run_many(
        self,
        weights: npt.ArrayLike,
        targets: npt.ArrayLike,
        workers: int = 1,
        progress: Callable[[int], None] | None = None,
    ) -> np.ndarray:
        """(n,) success of each row of ``weights`` at its row of ``targets``: :meth:`distances` within ``radius``."""
        return self.distances(weights, targets, workers, progress) <= self.radius


class HitBallCheck(SuccessCheck):
    """Hit the ball so that it stops at the target (thesis fig. 4.8).

    Task parameter: the (x, y) in [m] where the ball should stop; success when it stops
    within ``radius`` [m] of it. Weights are the hand's (x, y) VMP weights in [m].
    """

    name = "hit_ball"
    scene = "hit_ball"
    parameter_names: tuple[str, ...] = ("stop_x", "stop_y")

    def __init__(self, radius: float = 0.10, setup: HitBallSetup | None = None) -> None:
        self.radius, self.setup = radius, setup or HitBallSetup()
        self._sim: HitBallSim | None = None
        self._lock = threading.Lock()

    @property
    def sim(self) -> HitBallSim:
        """The headless scene (loaded on first use)."""
        if self._sim is None:
            self._sim = HitBallSim(self.setup)
        return self._sim

    def run(self, weights: npt.ArrayLike, target: npt.ArrayLike) -> Outcome:
        """Roll out ``weights`` (2 n_kernels,) and check the stop against ``target`` (2,)."""
        target = vector("hit-ball target", target, 2)
        frames: list[tuple[float, np.ndarray]] = []
        with self._lock:
            stop = self.sim.rollout(weights, on_frame=lambda t, poses: frames.append((t, poses)))
        distance = float(np.linalg.norm(stop - target))
        details = {
            "stop": stop.tolist(),
            "target": target.tolist(),
            "distance": distance,
            "radius": self.radius,
        }
        return Outcome(distance <= self.radius, details, frames)

    def distances(
        self,
        weights: npt.ArrayLike,
        targets: npt.ArrayLike,
        workers: int = 1,
        progress: Callable[[int], None] | None = None,
    ) -> np.ndarray:
        """(n,) distance in [m] from each of the (n, 2) targets to where the ball stopped for its row
        of the (n, 2 n_kernels) ``weights``, in ``workers`` processes; ``progress(1)`` per rollout."""
        targets = np.asarray(targets, dtype=float)
        stops = rollout_many(weights, self.setup, workers, progress)
        if targets.shape != stops.shape:
            raise ShapeError(f"targets must have shape {stops.shape}, one (x, y) per weight vector")
        return np.linalg.norm(stops - targets, axis=1)


#: Success checks by name.
SUCCESS_CHECKS: dict[str, type[SuccessCheck]] = {"hit_ball": HitBallCheck}


def success_check(name: str) -> SuccessCheck:
    """A new success check by name.

    Raises:
        NotFoundError: No check of that name.
    """
    if name not in SUCCESS_CHECKS:
        raise NotFoundError(f"unknown success check {name!r}; known: {sorted(SUCCESS_CHECKS)}")
    return SUCCESS_CHECKS[name]()
