"""Conditioning the orientation VMP on soft via-points: the posterior mode by Newton's method.

The knot geometry shared with :class:`vmp.orientation.OrientationVMP` (virtual via-points
q_k = y_k * f_k^-1 and SLERP arcs), the constraint map t of the conditioning
(:class:`_SoftMap`) and the solver of its posterior mode (:class:`_Conditioning`); see the
module docstring of :mod:`vmp.orientation` for the model.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from vmp import quaternion as quat
from vmp.exceptions import ViaPointError
from vmp.viapoint import ViaPoint

if TYPE_CHECKING:
    from vmp.orientation import OrientationVMP

_STEP = 1e-5  # central-difference step on the vector part of f (error ~1e-11 at the knots)
_HESSIAN_STEP = 1e-4  # second-difference step for the curvature (error ~1e-8: only the rate depends on it)
_CURVED = 1e-3  # knot directions with less spread than this (relative) count as straight
_MAX_STEPS = 50  # Newton steps of one conditioning, all stages together
_DIRECT_STEPS = 12  # Newton steps allowed straight to the targets before continuation takes over
_STAGE_STEPS = 8  # Newton steps allowed per continuation stage
_STAGE_TOLERANCE = 1e-3  # relative step that ends an intermediate stage (the last one: 1e-10)
_MIN_STAGE = 1.0 / 64.0  # smallest continuation stage, in fractions of the way to the targets


def _product_tensor() -> np.ndarray:
    """(4, 4, 4) T with (p * q)_k = sum_ij p_i q_j T_ijk (Hamilton product)."""
    basis = np.eye(4)
    return quat.multiply(basis[:, None, :], basis[None, :, :])


_PRODUCT = _product_tensor()
_CONJUGATE = np.array([1.0, -1.0, -1.0, -1.0])  # q^-1 = conj(q) for unit q, as a column scaling


def _virtual_matrices(points: Sequence[ViaPoint]) -> np.ndarray:
    """(K, 4, 4) matrices L_k with y_k * q^-1 = L_k q for unit q (y_k the points' orientations)."""
    return np.einsum("ni,ijk->nkj", np.stack([p.y for p in points]), _PRODUCT) * _CONJUGATE


def _virtual(matrices: np.ndarray, v: np.ndarray) -> np.ndarray:
    """(..., K, 4) virtual via-points q_k = y_k * f_k^-1 (eq. 3.23) for vector parts v (..., K, 3) of f."""
    squared = np.einsum("...i,...i->...", v, v)[..., None]
    f = np.concatenate([np.sqrt(np.maximum(1.0 - squared, 0.0)), v], axis=-1)
    f /= np.sqrt(np.maximum(squared, 1.0))  # as _unit_offset
    return (matrices @ f[..., None])[..., 0]


def _arc(q0: np.ndarray, q1: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The shortest arc from q0 to q1 (..., 4), as :func:`vmp.quaternion.slerp` takes it.

    Returns q0 . q1, the part of q1 orthogonal to q0, its norm sin(beta), and beta (...), half
    the rotation angle (half the geodesic distance).
    """
    dot = np.einsum("...i,...i->...", q0, q1)
    perp = q1 - dot[..., None] * q0
    sin_beta = np.sqrt(np.einsum("...i,...i->...", perp, perp))
    return dot, perp, sin_beta, np.arctan2(sin_beta, np.abs(dot))


class _SoftMap:
    """t(v): vector parts of h(x*)^-1 q* at the soft via-points for the vector parts v of f at the knots.

    The constraint map of the conditioning: ``OrientationVMP._elementary`` at the soft
    via-points composed with their targets, for batches (..., K, 3) -> (..., 3m),
    component-major like ``OrientationVMP._observation``. Written lean because the solver
    evaluates it for every Newton step:

    * t does not depend on the signs of h (the offset's sign is fixed by q_w >= 0), so the
      knots' sign chaining is left out;
    * a soft via-point in segment k needs only the knots k and k + 1 and, for the quintic
      progress, the start and the goal;
    * the quintic progress (``_quintic``) is affine in its four boundary terms, which all
      scale with beta_ref / beta_k, so alpha(s*) = p(s*) + (beta_ref / beta_k) b(s*) with p and
      b fixed per via-point (b from the reference's rates, the derivatives of
      :func:`vmp.elementary.minimum_jerk`, written out).
    """

    def __init__(self, model: OrientationVMP, knots: list[ViaPoint], soft: list[ViaPoint]) -> None:
        xs = np.array([p.x for p in knots])
        x = np.array([p.x for p in soft])
        k = np.clip(np.searchsorted(-xs, -x, side="right") - 1, 0, len(xs) - 2)
        self.segment = k
        delta = xs[k] - xs[k + 1]
        s = (xs[k] - x) / delta
        self.knot_left = _virtual_matrices(knots)
        # q^-1 * q*_j = R_j q for unit q
        self.soft_right = np.einsum("nj,ijk->nki", np.stack([p.y for p in soft]), _PRODUCT) * _CONJUGATE
        self.quintic = model.progress == "quintic"
        if self.quintic:
            # alpha = p(s) + v0 A(s) + a0 B(s) + v1 C(s) + a1 D(s) for the quintic of _quintic,
            # with the boundary rates v = rate delta / beta_k and accelerations
            # a = acceleration delta^2 / beta_k of the minimum-jerk reference (per beta_ref).
            u = 1.0 - xs
            rate = 30.0 * u**2 * (1.0 - u) ** 2  # minimum_jerk(u, 1)
            acceleration = 60.0 * u * (1.0 - u) * (1.0 - 2.0 * u)  # minimum_jerk(u, 2)
            self.base = s**3 * (10.0 + s * (-15.0 + 6.0 * s))
            self.slope = (
                rate[k] * delta * s * (1.0 + s**2 * (-6.0 + s * (8.0 - 3.0 * s)))
                + acceleration[k] * delta**2 * s**2 * (0.5 + s * (-1.5 + s * (1.5 - 0.5 * s)))
                + rate[k + 1] * delta * s**3 * (-4.0 + s * (7.0 - 3.0 * s))
                + acceleration[k + 1] * delta**2 * s**3 * (0.5 + s * (-1.0 + 0.5 * s))
            )
        else:
            self.base, self.slope = s, np.zeros_like(s)

    def __call__(self, v: np.ndarray) -> np.ndarray:
        """(..., 3m) t for the vector parts v (..., K, 3) of f at the knots."""
        virtual = _virtual(self.knot_left, v)
        q0, q1 = virtual[..., self.segment, :], virtual[..., self.segment + 1, :]
        # slerp(q_k, q_k+1, alpha) (eq. 3.22) as quat.slerp: towards -q1 where q0 . q1 < 0
        dot, perp, sin_beta, beta = _arc(q0, q1)
        alpha = self.base
        if self.quintic:  # as OrientationVMP._elementary
            beta_ref = _arc(virtual[..., 0, :], virtual[..., -1, :])[3][..., None]
            ratio = np.divide(beta_ref, beta, out=np.zeros_like(beta), where=beta > 1e-12)
            alpha = alpha + ratio * self.slope
        angle = alpha * beta
        across = np.where(dot < 0.0, -1.0, 1.0) * np.sin(angle) / np.where(sin_beta > 0.0, sin_beta, 1.0)
        h = np.cos(angle)[..., None] * q0 + across[..., None] * perp
        offset = (self.soft_right @ h[..., None])[..., 0]  # h^-1 q*
        vector = offset[..., 1:] * np.where(offset[..., :1] < 0.0, -1.0, 1.0)
        return np.swapaxes(vector, -1, -2).reshape(*vector.shape[:-2], -1)

    def at(self, a: np.ndarray) -> np.ndarray:
        """t for knot vector parts a (..., 3K), component-major (entry j K + k: component j at knot k)."""
        return self(np.swapaxes(a.reshape(*a.shape[:-1], 3, -1), -1, -2))

    def derivatives(
        self, a: np.ndarray, weights: np.ndarray | None = None, directions: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
        """t, its Jacobian and the curvature of ``weights . t`` at the knot vector parts a (3K,).

        a is component-major (entry j K + k is component j at knot k). The Jacobian (3m, 3K)
        is by central differences (step ``_STEP``). The curvature (3K, 3K) is the second
        derivative of weights . t along the orthonormal ``directions`` (3K, p), by second
        differences (step ``_HESSIAN_STEP``), projected back: D (D^T T D) D^T. All points go
        through one batched evaluation.
        """
        n = a.size
        points = [a[None], a + _STEP * np.eye(n), a - _STEP * np.eye(n)]
        p = 0 if directions is None or weights is None or not np.any(weights) else directions.shape[1]
        if p:
            e = _HESSIAN_STEP * np.asarray(directions).T  # (p, n)
            points += [(a + e[:, None] + sign * e[None, :]).reshape(p * p, n) for sign in (1.0, -1.0)]
            points += [(a - e[:, None] + sign * e[None, :]).reshape(p * p, n) for sign in (1.0, -1.0)]
        batch = np.concatenate(points)
        values = self.at(batch)
        jacobian = ((values[1 : n + 1] - values[n + 1 : 2 * n + 1]) / (2.0 * _STEP)).T
        if not p:
            return values[0], jacobian, None
        assert directions is not None and weights is not None
        pp, pm, mp, mm = (values[2 * n + 1 :] @ weights).reshape(4, p, p)
        second = (pp - pm - mp + mm) / (4.0 * _HESSIAN_STEP**2)
        return values[0], jacobian, directions @ (0.5 * (second + second.T)) @ directions.T


class _Conditioning:
    """Newton's method on the optimality conditions of the conditioning, in the prior's coordinates.

    The weights are w = mu + F z with F F^T the prior covariance (rank r), z ~ N(0, I). The m
    soft via-points observe c(z) = O w - t(R w) = N^(1/2) e, e ~ N(0, I): O w are the vector
    parts of f at the via-points, R w those at the knots, t the knot map (:class:`_SoftMap`),
    N the noise (zero rows for hard via-points). The posterior mode minimises
    |z|^2 / 2 + c^T N^-1 c / 2 (hard rows: subject to c = 0); with G = dc/dz = (O - J R) F,
    J = dt/da at a = R w, and multipliers lambda it is the root of

        z - G^T lambda = 0,    c(z) + N lambda = 0,

    the fixed point of the iterated (Gauss-Newton) conditioning used before. Newton's method
    on it needs the curvature T = sum_i lambda_i d2 t_i / da2 of the knot map, which only the
    knot directions with spread carry (start and goal have next to none):

        [I + F^T R^T T R F, -G^T; G, N] [dz; dlambda] = -[z - G^T lambda; c + N lambda].

    It converges quadratically near the mode, where Gauss-Newton converges linearly at the
    rate that curvature sets and stalls or cycles when it is large (a far elementary via-point
    moves h far, a short segment makes the quintic progress sensitive to its arc). Where
    Newton's method does not contract straight away, the targets are approached by
    continuation, c_tau(z) = c(z) - (1 - tau) c(0) for tau from 0 (solved by z = 0, lambda = 0)
    to 1: the path of modes as the targets move from the prior's prediction to theirs.
    """

    def __init__(
        self,
        wanted: _SoftMap,
        factor: np.ndarray,
        rows: np.ndarray,
        observation: np.ndarray,
        noise: np.ndarray,
        mean: np.ndarray,
    ) -> None:
        self.wanted, self.factor, self.noise, self.mean = wanted, factor, noise, mean
        self.knot_rows, self.soft_rows = rows @ factor, observation @ factor  # R F, O F
        self.knot_mean, self.soft_mean = rows @ mean, observation @ mean
        u, spread, _ = np.linalg.svd(self.knot_rows, full_matrices=False)
        scale = max(float(spread[0]), float(np.sqrt(np.max(np.sum(self.soft_rows**2, axis=1)))))
        self.directions = u[:, spread > _CURVED * scale]  # knot directions whose curvature counts
        self.offset = np.zeros(noise.shape[0])  # c(0), set by the first Newton step (at z = 0)
        self.steps = 0  # Newton steps taken
        self.linearised: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None  # z, t, J

    def solve(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The mode z, with t and J there (to within the last step where the knots are straight).

        Raises:
            ViaPointError: No convergence in ``_MAX_STEPS`` Newton steps, or continuation
                stages shrank below ``_MIN_STAGE`` (no mode connected to the prior's).
        """
        r = self.factor.shape[1]
        z, multipliers, tau, stage = np.zeros(r), np.zeros(self.noise.shape[0]), 0.0, 1.0
        matrix: np.ndarray | None = None
        while True:
            target = min(1.0, tau + stage)
            start = (z, multipliers)
            if matrix is not None:  # tangent predictor: the conditions change by [0; c(0)] dtau
                slope = _solve(matrix, -np.concatenate([np.zeros(r), self.offset]))
                start = (z + stage * slope[:r], multipliers + stage * slope[r:])
            limit = _DIRECT_STEPS if tau == 0.0 and target == 1.0 else _STAGE_STEPS
            tolerance = 1e-10 if target == 1.0 else _STAGE_TOLERANCE
            result = self._correct(*start, target, limit, tolerance)
            if result is not None:
                z, multipliers, matrix, used = result
                tau = target
                if tau == 1.0:
                    if not self.directions.shape[1] and self.linearised is not None:
                        return self.linearised  # Gauss-Newton = Newton: conditioning there lands on z
                    t, jacobian, _ = self.wanted.derivatives(self.knot_mean + self.knot_rows @ z)
                    return z, t, jacobian
                stage = min(2.0 * stage if used <= 2 else stage, 1.0 - tau)
            else:
                stage *= 0.5
                if stage < _MIN_STAGE:
                    raise ViaPointError(
                        "conditioning on the orientation via-points found no solution connected to "
                        f"the learned distribution (continuation stalled {tau:.3g} of the way to the "
                        "targets); insert them with mode='elementary' or give them a larger sigma"
                    )

    def _correct(
        self, z: np.ndarray, multipliers: np.ndarray, tau: float, limit: int, tolerance: float
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, int] | None:
        """Newton steps at ``tau`` while they contract; None unless they reach a minimum.

        Converged when a step moves w by at most ``tolerance`` (relative), or when the next
        one would at the rate of the last two (Newton's rate is quadratic: this is safe).
        """
        r, previous, moved_before = self.factor.shape[1], np.inf, 0.0
        for used in range(1, limit + 1):
            if self.steps == _MAX_STEPS:
                raise ViaPointError(
                    f"conditioning on the orientation via-points did not converge in {_MAX_STEPS} "
                    "Newton steps; insert them with mode='elementary' or give them a larger sigma"
                )
            self.steps += 1
            step, matrix = self._newton(z, multipliers, tau)
            size = float(np.max(np.abs(step[:r])))
            if not size <= previous:  # growing (or not finite): beyond the reach of Newton's method
                return None
            previous = size
            z, multipliers = z + step[:r], multipliers + step[r:]
            moved = float(np.max(np.abs(self.factor @ step[:r])))
            allowed = tolerance * (1.0 + float(np.max(np.abs(self.mean + self.factor @ z))))
            if moved <= allowed or moved * moved <= allowed * moved_before:
                straight = not self.directions.shape[1]  # H = I: every root is the minimum
                return (z, multipliers, matrix, used) if straight or _is_minimum(matrix, r) else None
            moved_before = moved
        return None

    def _newton(self, z: np.ndarray, multipliers: np.ndarray, tau: float) -> tuple[np.ndarray, np.ndarray]:
        """The Newton step (dz, dlambda) stacked and the Newton matrix."""
        t, jacobian, curvature = self.wanted.derivatives(
            self.knot_mean + self.knot_rows @ z, multipliers, self.directions
        )
        if self.linearised is None:  # the first step, at z = 0
            self.offset = self.soft_mean - t
        self.linearised = (z, t, jacobian)
        gain = self.soft_rows - jacobian @ self.knot_rows  # G
        constraint = self.soft_mean + self.soft_rows @ z - t - (1.0 - tau) * self.offset
        r = z.size
        matrix = np.zeros((r + gain.shape[0], r + gain.shape[0]))
        matrix[:r, :r] = (
            np.eye(r) if curvature is None else np.eye(r) + self.knot_rows.T @ curvature @ self.knot_rows
        )
        matrix[:r, r:], matrix[r:, :r], matrix[r:, r:] = -gain.T, gain, self.noise
        residual = np.concatenate([z - gain.T @ multipliers, constraint + self.noise @ multipliers])
        return _solve(matrix, -residual), matrix


def _is_minimum(matrix: np.ndarray, r: int) -> bool:
    """Whether the Newton matrix [H, -G^T; G, N] (N diagonal) is that of a minimum, not a saddle.

    Second-order condition: H + G_s^T N_s^-1 G_s (soft rows s, N > 0) is positive definite
    on the null space of G_h (hard rows h, N = 0).
    """
    hessian, gain, noise = matrix[:r, :r], matrix[r:, :r], np.diag(matrix[r:, r:])
    soft = noise > 0.0
    reduced = hessian + gain[soft].T @ (gain[soft] / noise[soft, None])
    hard = gain[~soft]
    if hard.shape[0]:
        _, spread, vt = np.linalg.svd(hard)
        rank = int(np.sum(spread > 1e-12 * float(spread[0]))) if spread.size and spread[0] > 0 else 0
        reduced = vt[rank:] @ reduced @ vt[rank:].T
    try:
        np.linalg.cholesky(reduced)
    except np.linalg.LinAlgError:
        return False
    return True


def _solve(matrix: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    """matrix^-1 rhs, or the least-squares solution when the matrix is singular."""
    try:
        return np.linalg.solve(matrix, rhs)
    except np.linalg.LinAlgError:
        return np.linalg.lstsq(matrix, rhs, rcond=None)[0]
