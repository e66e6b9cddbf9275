"""Via-points Movement Primitives (VMP): the engine.

Position, orientation, task-space and periodic VMPs, their via-points, the Coordinate Change MP
and the wiping decomposition (ch. 5), and the baselines the thesis compares against. numpy and scipy only; learned generalizers live in submodules that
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
    "decompose",
    "to_leader_frame",
    "to_world",
]
