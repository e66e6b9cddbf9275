"""The wiping stroke in the board's frame, learned from a generated demonstration (sec. 5.1.1):
the demonstration is brought into the board's frame (CC-MP, eq. 5.1), decomposed into its drift
and one averaged period, and the period learned by a 2-D periodic VMP.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from app.sim.wiping.board import BOARD_POSE, SURFACE_Z, pose_rotation
from vmp.basis import CosineExponentialBasis
from vmp.ccmp import to_leader_frame
from vmp.datasets.wiping import wiping_demo
from vmp.periodic import PeriodicVMP
from vmp.wiping import decompose


@dataclass(frozen=True)
class WipingPattern:
    """A periodic stroke in the board's (x, y), learned from a generated demonstration.

    Attributes:
        vmp: 2-D periodic VMP of the stroke's board coordinates [m], anchored at the centre.
        demo_error: RMS error [m] of the decomposition's reproduction of the demonstration.
    """

    vmp: PeriodicVMP
    demo_error: float

    @classmethod
    def learn(
        cls,
        seed: int = 0,
        amplitude: float = 0.07,
        period: float = 2.0,
        centre: tuple[float, float] = (0.0, 0.0),
        duration: float = 12.0,
        board_pose: npt.ArrayLike = BOARD_POSE,
    ) -> WipingPattern:
        """Generate a demonstration on the board, bring it into the board frame and learn one period.

        Args:
            seed: Seed of the demonstration (stroke orientation, drift, noise).
            amplitude: Long semi-axis of the elliptic stroke [m] (the short one is 0.7 of it).
            period: Stroke period [s].
            centre: Where the stroke is anchored, in board (x, y) [m].
            duration: Length of the demonstration [s] (several periods).
            board_pose: (7,) board pose in the world during the demonstration.
        """
        board = np.asarray(board_pose, dtype=float)
        normal = pose_rotation(board)[:, 2]
        surface = board[:3] + SURFACE_Z * normal
        t, y, _ = wiping_demo(
            seed,
            duration=duration,
            frequency=1.0 / period,
            amplitude=amplitude,
            drift=0.1,
            plane=(surface, normal),
        )
        local = to_leader_frame(board, y)  # eq. 5.1: the board is the leader
        split = decompose(t, local)
        stroke = split.one_period @ split.basis[:, :2]  # (m, 2) board (x, y) offsets
        times = np.arange(len(stroke)) * split.period / len(stroke)
        n_kernels = split.follower.basis.n_kernels
        vmp = PeriodicVMP(CosineExponentialBasis(n_kernels, (n_kernels / (2.0 * np.pi)) ** 2))
        vmp.fit([(times, stroke)], period=split.period)
        vmp.set_anchor(np.asarray(centre, dtype=float))
        return cls(vmp, split.reproduction_error)

    @property
    def period(self) -> float:
        """Stroke period [s]."""
        return self.vmp.period

    def local(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """Board (x, y) position [m] and velocity [m/s] of the stroke at time t [s] since its start."""
        times = np.array([float(t)])
        return self.vmp.mean_at_time(times)[0], self.vmp.mean_at_time(times, 1)[0]
