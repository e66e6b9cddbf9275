"""How far via-points bend a primitive from what was demonstrated (thesis sec. 6.2.1).

The thesis proposes asking the user for a new demonstration once via-points take the motion
too far from the demonstrated ones, where the learned distribution says little. The measure
here compares the mean through the via-points with the *demonstrated band*: the same primitive
with only its start and goal (so a moved goal is a new task, not a bend), its mean and standard
deviation per dimension at a phase grid. The departure is the largest deviation in those
standard deviations:

    peak = max_x max_d |y_d(x) - m_d(x)| / s_d(x),

with s the band's standard deviation (observation noise sigma_f included) and, for a
task-space primitive, the orientation's rotation vector log(q_m(x)^-1 q(x)) against its
standard deviation in [rad]. A single conditioning via-point on one dimension moves that
dimension's mean by corr(x, x_v) times its own shift, so the peak is the via-point's distance
from the band's mean in standard deviations, at its phase (coupled dimensions add a little
elsewhere). A via-point through the elementary trajectory (outside the band, sec. 3.2.6) bends
the motion more than conditioning would, so moving a via-point outwards raises the peak across
the change of mode. The share of phases where some dimension leaves the +-n_sigma band is
reported beside it.

Where the demonstrations never vary (one demonstration, or the hard start and goal) the
standard deviation is floored at :data:`STD_FLOOR` of the motion's extent (positions) or at
:data:`ORIENTATION_STD_FLOOR` [rad], so any bend there reads as far.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from vmp import quaternion as quat
from vmp._validate import finite_array, phases, positive
from vmp.exceptions import ShapeError
from vmp.taskspace import TaskSpaceVMP
from vmp.vmp import VMP

#: Floor of a position's standard deviation, as a share of the motion's largest extent.
STD_FLOOR = 1e-3
#: Floor of an orientation's standard deviation [rad].
ORIENTATION_STD_FLOOR = 1e-3
#: Phases of the default grid, from 1 to 0.
N_PHASES = 101

Primitive = VMP | TaskSpaceVMP


@dataclass(frozen=True)
class Band:
    """The demonstrated distribution at a primitive's start and goal, on a phase grid.

    Attributes:
        x: (n,) phases from 1 to 0.
        mean: (n, d) mean (task space: 3 positions, then a (w, x, y, z) quaternion).
        std: (n, d') standard deviation, floored (task space: 3 positions, 3 rotation-vector axes [rad]).
        taskspace: Whether the mean holds poses (positions, then quaternions).
    """

    x: np.ndarray
    mean: np.ndarray
    std: np.ndarray
    taskspace: bool = False


@dataclass(frozen=True)
class Departure:
    """How far the mean through the via-points lies from the demonstrated band.

    Attributes:
        peak: Largest deviation in standard deviations of the band (0 without via-points).
        phase: Phase of the peak.
        outside: Share of the grid's phases where some dimension leaves the +-n_sigma band, in [0, 1].
        n_sigma: Half-width of that band in standard deviations.
    """

    peak: float
    phase: float
    outside: float
    n_sigma: float


def demonstrated_band(model: Primitive, x: npt.ArrayLike | None = None) -> Band:
    """The band of ``model`` without its intermediate via-points (start and goal kept) at phases x.

    Args:
        model: A fitted position or task-space VMP (not changed: a copy drops the via-points).
        x: (n,) phases; default :data:`N_PHASES` from 1 to 0.
    """
    grid = np.linspace(1.0, 0.0, N_PHASES) if x is None else phases("x", x)
    reference = copy.deepcopy(model)
    taskspace = isinstance(reference, TaskSpaceVMP)
    if isinstance(reference, TaskSpaceVMP):
        inner = [point.x for point in reference.via_points]
    else:
        inner = [point.x for point, _ in reference.via_points]
    for x_inner in inner:
        if 0.0 < x_inner < 1.0:
            reference.remove_via_point(x_inner)
    mean, std = reference.mean(grid), reference.std(grid)
    if taskspace:
        floor = np.concatenate([_position_floor(mean[:, :3]), np.full(3, ORIENTATION_STD_FLOOR)])
    else:
        floor = _position_floor(mean)
    return Band(grid, mean, np.maximum(std, floor), taskspace)


def departure(model: Primitive, band: Band | None = None, n_sigma: float = 2.0) -> Departure:
    """The departure of ``model``'s mean from its demonstrated ``band`` (default: computed here).

    Args:
        model: A fitted position or task-space VMP with its via-points.
        band: Its :func:`demonstrated_band` (pass it to reuse one across via-point edits that
            keep start and goal).
        n_sigma: Half-width of the band the ``outside`` share counts against (> 0).
    """
    positive("n_sigma", n_sigma)
    band = demonstrated_band(model) if band is None else band
    return measure(model.mean(band.x), band, n_sigma)


def measure(mean: npt.ArrayLike, band: Band, n_sigma: float = 2.0) -> Departure:
    """The departure of a mean (n, d) at the band's phases (e.g. a drag's preview) from the band."""
    mean = finite_array("mean", mean, ndim=2)
    if mean.shape != band.mean.shape:
        raise ShapeError(f"mean must have the band's shape {band.mean.shape}, got {mean.shape}")
    if band.taskspace:  # positions, then the turn from the band's orientation (body frame)
        turn = quat.log(quat.multiply(quat.conjugate(band.mean[:, 3:]), mean[:, 3:]))
        deviation = np.concatenate([mean[:, :3] - band.mean[:, :3], turn], axis=1)
    else:
        deviation = mean - band.mean
    ratio = np.abs(deviation) / band.std  # (n, d')
    worst = ratio.max(axis=1)
    at = int(np.argmax(worst))
    return Departure(
        peak=float(worst[at]),
        phase=float(band.x[at]),
        outside=float(np.mean(worst > n_sigma)),
        n_sigma=float(n_sigma),
    )


def _position_floor(mean: np.ndarray) -> np.ndarray:
    """(d,) the floor of the standard deviations of positions (n, d): STD_FLOOR of the largest extent."""
    extent = float(np.max(np.ptp(mean, axis=0), initial=0.0))
    return np.full(mean.shape[1], STD_FLOOR * max(extent, np.finfo(float).tiny))
