"""What the wiping controller measures and logs: sensor noise, one record per control step, the
log of a run and its sliding windows (the force predictive models' training data).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from vmp.control.predictive import sliding_windows

#: The logged signal names the predictive models learn from: input and output.
INPUT, OUTPUT = "velocity", "force"


@dataclass(frozen=True)
class SensorNoise:
    """White noise on the measured force and velocity (what a real F/T sensor and encoders give).

    Attributes:
        force: Standard deviation per axis of the force [N].
        velocity: Standard deviation per axis of the hand velocity [m/s].
    """

    force: float = 0.1
    velocity: float = 0.002


@dataclass
class StepRecord:
    """What one control step measured and commanded; ``time`` is the step's start.

    Attributes:
        time: Controller time [s] since the wiping started.
        mode: "normal" or "adaptive" (the schedule's mode at this step).
        stiffness: Stiffness factor K_p / K_p,max in [0, 1].
        kp: The schedule's K_p at this step (the force PID's) [m/(N s)].
        score: Log-probability of the last force window (nan before L steps or without a model).
        abnormal_score: The detector's A after this step (nan without a detector).
        normal_force: Measured normal force [N] (pressing > 0).
        target_force: F_d [N].
        force: (3,) measured force of the board on the sponge, board frame [N].
        velocity: (3,) measured hand velocity, board frame [m/s].
        hand: (3,) hand-site position, board frame [m].
        desired: (2,) the stroke's board (x, y) [m].
        tracking_error: In-plane distance [m] between hand and stroke, board coordinates.
        offset: Commanded depth of the sponge face below the surface [m].
        tilt: Angle [rad] between the tool axis and the board's inward normal.
        push: (3,) external force on the arm, world frame [N].
        coupling: The force coupling's part c(s) [m] of ``offset`` (0 without a coupling).
    """

    time: float
    mode: str
    stiffness: float
    kp: float
    score: float
    abnormal_score: float
    normal_force: float
    target_force: float
    force: np.ndarray
    velocity: np.ndarray
    hand: np.ndarray
    desired: np.ndarray
    tracking_error: float
    offset: float
    tilt: float
    push: np.ndarray
    coupling: float = 0.0


@dataclass
class WipingLog:
    """The records of a run; :meth:`array` stacks one field over the steps."""

    records: list[StepRecord] = field(default_factory=list)

    def __len__(self) -> int:
        return len(self.records)

    def array(self, name: str) -> np.ndarray:
        """Field ``name`` over the steps: (n,) for scalars, (n, 3) for vectors; "mode" gives strings."""
        if name == "mode":
            return np.array([r.mode for r in self.records])
        return np.array([getattr(r, name) for r in self.records], dtype=float)

    def between(self, start: float, end: float) -> WipingLog:
        """The records with start <= time < end [s]."""
        return WipingLog([r for r in self.records if start <= r.time < end])

    def windows(self, length: int) -> tuple[np.ndarray, np.ndarray]:
        """(m, L, 3) velocity and (m, L, 3) force sliding windows, the predictive models' data."""
        return sliding_windows(self.array(INPUT), length), sliding_windows(self.array(OUTPUT), length)
