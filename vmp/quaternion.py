"""Unit quaternions in (w, x, y, z) order (as MuJoCo), vectorised over (..., 4) arrays.

A unit quaternion q and -q are the same rotation (antipodal symmetry). Rotation vectors are
r = theta * u in [rad] (axis u, angle theta in [0, pi]), so ``exp(log(q))`` is q or -q. Angular
velocities are in the world (spatial) frame: omega = 2 vec(q_dot q^-1).
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from vmp._validate import finite_array
from vmp.exceptions import QuaternionError

UNIT_TOLERANCE = 1e-6
IDENTITY = np.array([1.0, 0.0, 0.0, 0.0])
IDENTITY.setflags(write=False)


def check_unit(q: npt.ArrayLike, name: str = "quaternion", tolerance: float = UNIT_TOLERANCE) -> np.ndarray:
    """Return ``q`` as a float array of shape (..., 4), checking that every entry has unit norm.

    Raises:
        QuaternionError: If the last axis is not of size 4, or a norm differs from 1 by more
            than ``tolerance`` (the message names the norm found).
        NonFiniteError: If ``q`` holds NaN or infinite values.
    """
    array = finite_array(name, q)
    if array.ndim == 0 or array.shape[-1] != 4:
        raise QuaternionError(
            f"{name} must have shape (..., 4) in (w, x, y, z) order, got shape {array.shape}"
        )
    norm = np.linalg.norm(array, axis=-1)
    bad = np.abs(norm - 1.0) > tolerance
    if np.any(bad):
        index = tuple(int(i) for i in np.argwhere(bad)[0]) if norm.ndim else ()
        where = f" at index {index}" if index else ""
        raise QuaternionError(
            f"{name} must be a unit quaternion (norm 1 within {tolerance:g}), "
            f"got norm {norm[index]:.9g}{where}"
        )
    return array


def multiply(p: npt.ArrayLike, q: npt.ArrayLike) -> np.ndarray:
    """Hamilton product p * q (rotation q first, then p), broadcast over leading axes."""
    pw, px, py, pz = np.moveaxis(np.asarray(p, dtype=float), -1, 0)
    qw, qx, qy, qz = np.moveaxis(np.asarray(q, dtype=float), -1, 0)
    return np.stack(
        [
            pw * qw - px * qx - py * qy - pz * qz,
            pw * qx + px * qw + py * qz - pz * qy,
            pw * qy - px * qz + py * qw + pz * qx,
            pw * qz + px * qy - py * qx + pz * qw,
        ],
        axis=-1,
    )


def conjugate(q: npt.ArrayLike) -> np.ndarray:
    """(w, -x, -y, -z): the inverse of a unit quaternion."""
    return np.asarray(q, dtype=float) * np.array([1.0, -1.0, -1.0, -1.0])


def inverse(q: npt.ArrayLike) -> np.ndarray:
    """q^-1 = conj(q) / |q|^2 for any non-zero quaternion."""
    q = np.asarray(q, dtype=float)
    return conjugate(q) / np.sum(q * q, axis=-1, keepdims=True)


def normalize(q: npt.ArrayLike) -> np.ndarray:
    """q / |q|; raises QuaternionError for a zero quaternion."""
    q = np.asarray(q, dtype=float)
    norm = np.linalg.norm(q, axis=-1, keepdims=True)
    if np.any(norm == 0.0):
        raise QuaternionError("cannot normalise a zero quaternion")
    return q / norm


def make_continuous(q: npt.ArrayLike) -> np.ndarray:
    """Flip signs along the second-to-last axis so consecutive quaternions have dot products >= 0.

    Args:
        q: (..., n, 4) sequences of quaternions; the first of each sequence keeps its sign.

    Returns:
        (..., n, 4) copy with the same rotations and no sign jumps.
    """
    q = np.array(q, dtype=float)
    dots = np.einsum("...i,...i->...", q[..., 1:, :], q[..., :-1, :])  # (..., n-1)
    flips = np.cumprod(np.where(dots < 0.0, -1.0, 1.0), axis=-1)
    q[..., 1:, :] *= flips[..., None]
    return q


def average(q: npt.ArrayLike) -> np.ndarray:
    """(4,) mean rotation of (m, 4) unit quaternions: the normalised sum after aligning signs to q[0].

    Exact for m = 1 and accurate for rotations that lie close together (chordal L2 mean).
    """
    q = np.asarray(q, dtype=float)
    signs = np.where(q @ q[0] < 0.0, -1.0, 1.0)
    return normalize(np.sum(signs[:, None] * q, axis=0))


def slerp(q0: npt.ArrayLike, q1: npt.ArrayLike, alpha: npt.ArrayLike, order: int = 0) -> np.ndarray:
    """Spherical linear interpolation along the shortest arc (thesis eq. 3.22) or its derivatives.

    q(alpha) = cos(alpha beta) q0 + sin(alpha beta) t with cos(beta) = |q0 . q1| and t the unit
    tangent at q0 towards q1 (q1 is negated first when q0 . q1 < 0). Alpha outside [0, 1]
    continues along the same great circle.

    Args:
        q0: (..., 4) unit quaternion at alpha = 0.
        q1: (..., 4) unit quaternion at alpha = 1 (reached as q1 or -q1).
        alpha: (...) interpolation parameters, broadcast against the quaternions' leading axes.
        order: 0 for q(alpha), 1 for dq/dalpha, 2 for d2q/dalpha2.

    Returns:
        (..., 4) interpolated quaternions or their derivatives with respect to alpha.
    """
    if order not in (0, 1, 2):
        raise QuaternionError(f"slerp derivative order must be 0, 1 or 2, got {order!r}")
    q0 = np.asarray(q0, dtype=float)
    q1 = np.asarray(q1, dtype=float)
    dot = np.sum(q0 * q1, axis=-1, keepdims=True)
    q1 = np.where(dot < 0.0, -q1, q1)
    dot = np.abs(dot)
    perp = q1 - dot * q0  # (..., 4) component of q1 orthogonal to q0
    sin_beta = np.linalg.norm(perp, axis=-1, keepdims=True)
    beta = np.arctan2(sin_beta, dot)
    tangent = np.divide(perp, sin_beta, out=np.zeros_like(perp), where=sin_beta > 0.0)
    angle = np.asarray(alpha, dtype=float)[..., None] * beta
    if order == 1:
        return beta * (np.cos(angle) * tangent - np.sin(angle) * q0)
    value = np.cos(angle) * q0 + np.sin(angle) * tangent
    return value if order == 0 else -(beta**2) * value


def log(q: npt.ArrayLike) -> np.ndarray:
    """(..., 3) rotation vectors theta * u in [rad], theta in [0, pi], of unit quaternions (..., 4)."""
    q = np.asarray(q, dtype=float)
    q = np.where(q[..., :1] < 0.0, -q, q)
    vec = q[..., 1:]
    vec_norm = np.linalg.norm(vec, axis=-1, keepdims=True)
    angle = 2.0 * np.arctan2(vec_norm, q[..., :1])
    # angle / |v| tends to 2 / w for small |v| (relative error below 1e-16 under 1e-8).
    small = vec_norm < 1e-8
    scale = np.where(small, 2.0 / q[..., :1], angle / np.where(small, 1.0, vec_norm))
    return scale * vec


def exp(rotvec: npt.ArrayLike) -> np.ndarray:
    """(..., 4) unit quaternions (w >= 0 for angles up to pi) of rotation vectors (..., 3) in [rad]."""
    rotvec = np.asarray(rotvec, dtype=float)
    angle = np.linalg.norm(rotvec, axis=-1, keepdims=True)
    # sin(angle / 2) / angle = 0.5 sinc(angle / (2 pi)) with numpy's normalised sinc.
    return np.concatenate([np.cos(0.5 * angle), 0.5 * np.sinc(angle / (2.0 * np.pi)) * rotvec], axis=-1)


def angular_velocity(q: npt.ArrayLike, q_dot: npt.ArrayLike) -> np.ndarray:
    """(..., 3) world-frame angular velocity omega = 2 vec(q_dot * q^-1) of unit quaternions.

    Args:
        q: (..., 4) unit quaternions.
        q_dot: (..., 4) their derivatives with respect to some variable (time in [s] gives
            omega in [rad/s]; the phase gives [rad] per unit phase).
    """
    return 2.0 * multiply(q_dot, conjugate(q))[..., 1:]


def geodesic_distance(p: npt.ArrayLike, q: npt.ArrayLike) -> np.ndarray:
    """(...) rotation angle in [rad], in [0, pi], between unit quaternions p and q (sign-invariant)."""
    relative = multiply(conjugate(p), q)
    return 2.0 * np.arctan2(np.linalg.norm(relative[..., 1:], axis=-1), np.abs(relative[..., 0]))


def to_matrix(q: npt.ArrayLike) -> np.ndarray:
    """(..., 3, 3) rotation matrices of unit quaternions (..., 4) in (w, x, y, z) order."""
    w, x, y, z = np.moveaxis(np.asarray(q, dtype=float), -1, 0)
    rows = [
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ]
    return np.stack([np.stack(row, axis=-1) for row in rows], axis=-2)
