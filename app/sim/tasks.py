"""Task success checks the studio can run for a generalized motion (one rollout each).

A task turns MP weights and a task parameter into an outcome: success or failure, what was
measured, and the rollout's frames so that a viewer can replay it. Tasks are named so that a
stored generalizer can say which one it was trained for.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from app.errors import NotFoundError
from app.sim.rollout import HitBallSetup, HitBallSim
from vmp._validate import vector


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


class HitBallTask:
    """Hit the ball so that it stops at the target (thesis fig. 4.8).

    Task parameter: the (x, y) in [m] where the ball should stop; success when it stops
    within ``radius`` of it. Weights are the hand's (x, y) VMP weights in [m].
    """

    name = "hit_ball"
    scene = "hit_ball"
    parameter_names = ("stop_x", "stop_y")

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


TASKS = {"hit_ball": HitBallTask}


def task(name: str) -> HitBallTask:
    """A new task object by name."""
    if name not in TASKS:
        raise NotFoundError(f"unknown task {name!r}; known tasks: {sorted(TASKS)}")
    return TASKS[name]()
