"""Via-points Movement Primitives (VMP): the engine.

Position, orientation, task-space and periodic VMPs, their via-points, the Coordinate Change MP,
the wiping decomposition (ch. 5) and the choice of its leader (sec. 6.2.3), and the baselines
the thesis compares against. numpy and scipy only; learned generalizers live in submodules that
import torch where they need it.
"""

from vmp.basis import CosineExponentialBasis, SquaredExponentialBasis
from vmp.ccmp import CoordinateChangeMP, chain_world, to_leader_frame, to_world
from vmp.config import VMPConfig
from vmp.exceptions import (
    ConfigError,
    DemonstrationError,
    NonFiniteError,
    NotFittedError,
    PhaseRangeError,
    QuaternionError,
    SerializationError,
    ShapeError,
    ViaPointError,
    VmpError,
)
from vmp.leader import LeaderChoice, decide_leader
from vmp.orientation import OrientationVMP
from vmp.periodic import PeriodicVMP
from vmp.phase import LinearPhase
from vmp.taskspace import PoseViaPoint, TaskSpaceVMP
from vmp.viapoint import ViaPoint
from vmp.vmp import VMP
from vmp.wiping import WipingDecomposition, decompose

__all__ = [
    "VMP",
    "ConfigError",
    "CoordinateChangeMP",
    "CosineExponentialBasis",
    "DemonstrationError",
    "LeaderChoice",
    "LinearPhase",
    "NonFiniteError",
    "NotFittedError",
    "OrientationVMP",
    "PeriodicVMP",
    "PhaseRangeError",
    "PoseViaPoint",
    "QuaternionError",
    "SerializationError",
    "ShapeError",
    "SquaredExponentialBasis",
    "TaskSpaceVMP",
    "VMPConfig",
    "ViaPoint",
    "ViaPointError",
    "VmpError",
    "WipingDecomposition",
    "chain_world",
    "decide_leader",
    "decompose",
    "to_leader_frame",
    "to_world",
]
