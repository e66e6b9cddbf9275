"""Conditioning the orientation VMP on soft via-points: the posterior mode by Newton's method.

The knot geometry shared with :class:`vmp.orientation.OrientationVMP` (virtual via-points
q_k = y_k * f_k^-1 and SLERP arcs), the constraint map t of the conditioning
(:class:`_SoftMap`), its finite differences (:class:`_Stencil`), what the via-points' phases
fix (:class:`_Plan`) and the solver of the posterior mode (:class:`_Conditioning`); see the
module docstring of :mod:`vmp.orientation` for the model.
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
import scipy.linalg.lapack

from vmp import quaternion as quat
from vmp.elementary import minimum_jerk
from vmp.exceptions import ViaPointError
from vmp.viapoint import ViaPoint

_STEP = 1e-5  # central-difference step on the vector part of f (error ~1e-11 at the knots)
_HESSIAN_STEP = 1e-4  # second-difference step for the curvature (error ~1e-8: only the rate depends on it)
_CURVED = 1e-3  # knot directions with less spread than this (relative) count as straight
_MAX_STEPS = 50  # Newton steps of one solve from the prior, all stages together
_WARM_STEPS = 8  # Newton steps allowed from a warm start before the solve starts from the prior
_DIRECT_STEPS = 12  # Newton steps allowed straight to the targets before continuation takes over
_STAGE_STEPS = 8  # Newton steps allowed per continuation stage
_STAGE_TOLERANCE = 1e-3  # relative step that ends an intermediate stage
_TOLERANCE = 1e-10  # relative step that ends the last stage (and a warm-started solve)
_MIN_STAGE = 1.0 / 64.0  # smallest continuation stage, in fractions of the way to the targets
# A converged step this small (relative) leaves t and J where it started valid to below the
# finite differences' own error: the result takes them instead of evaluating them again.
_SETTLED = 1e-12


def _product_tensor() -> np.ndarray:
    """(4, 4, 4) T with (p * q)_k = sum_ij p_i q_j T_ijk (Hamilton product)."""
    basis = np.eye(4)
    return quat.multiply(basis[:, None, :], basis[None, :, :])


_PRODUCT = _product_tensor()
_RIGHT_PRODUCT = _PRODUCT.transpose(1, 0, 2).reshape(4, 16)  # y @ this: M^T (flattened) for q * y = M q
_CONJUGATE = np.array([1.0, -1.0, -1.0, -1.0])  # q^-1 = conj(q) for unit q, as a column scaling
_TINY = np.finfo(float).tiny


# Coefficients (c_0..c_5) of the quintic alpha(s) with alpha(0) = 0, alpha(1) = 1 and the boundary
# terms b = (alpha'(0), alpha''(0), alpha'(1), alpha''(1)): b @ _QUINTIC + _QUINTIC_REST.
_QUINTIC = np.array(
    [
        [0.0, 1.0, 0.0, -6.0, 8.0, -3.0],
        [0.0, 0.0, 0.5, -1.5, 1.5, -0.5],
        [0.0, 0.0, 0.0, -4.0, 7.0, -3.0],
        [0.0, 0.0, 0.0, 0.5, -1.0, 0.5],
    ]
)
_QUINTIC_REST = np.array([0.0, 0.0, 0.0, 10.0, -15.0, 6.0])


@functools.lru_cache(maxsize=64)
def _reference_boundary(xs: tuple[float, ...]) -> np.ndarray:
    """(K - 1, 4) boundary terms of the segments between knots at ``xs`` for the quintic reference.

    Rate and acceleration of the minimum-jerk start-goal progress at both ends of each segment,
    in its local parameter s (times delta_k and delta_k^2), per unit of the reference's arc:
    a segment's terms are these times beta_ref / beta_k (read-only, cached by phases).
    """
    x = np.array(xs)
    rate, acceleration = minimum_jerk(1.0 - x, 1), minimum_jerk(1.0 - x, 2)
    delta = x[:-1] - x[1:]
    terms = np.stack(
        [rate[:-1] * delta, acceleration[:-1] * delta**2, rate[1:] * delta, acceleration[1:] * delta**2],
        axis=-1,
    )
    terms.setflags(write=False)
    return terms


def _virtual_matrices(points: Sequence[ViaPoint]) -> np.ndarray:
    """(K, 4, 4) matrices L_k with y_k * q^-1 = L_k q for unit q (y_k the points' orientations)."""
    left = (np.stack([p.y for p in points]) @ _PRODUCT.reshape(4, 16)).reshape(
        -1, 4, 4
    )  # M_k^T, y_k * q = M_k q
    return left.transpose(0, 2, 1) * _CONJUGATE


def _unit(v: np.ndarray) -> np.ndarray:
    """(..., 4) offsets f = (sqrt(max(0, 1 - |v|^2)), v), or (0, v / |v|) where |v| > 1, for v (..., 3)."""
    squared = np.einsum("...i,...i->...", v, v)[..., None]
    f = np.concatenate([np.sqrt(np.maximum(1.0 - squared, 0.0)), v], axis=-1)
    if squared.max() > 1.0:
        f /= np.sqrt(np.maximum(squared, 1.0))  # as orientation._unit_offset
    return f


def _virtual(matrices: np.ndarray, v: np.ndarray) -> np.ndarray:
    """(..., K, 4) virtual via-points q_k = y_k * f_k^-1 (eq. 3.23) for vector parts v (..., K, 3) of f."""
    return (matrices @ _unit(v)[..., None])[..., 0]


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
      progress, the start and the goal: one batch of arcs takes them all;
    * the quintic progress (``_QUINTIC``) is affine in its four boundary terms, which all scale
      with beta_ref / beta_k (:func:`_reference_boundary`), so alpha(s*) = p(s*) +
      (beta_ref / beta_k) b(s*) with p and b fixed per via-point.

    The phases fix all but the block matrices of the orientations; :meth:`orient` swaps those.
    """

    def __init__(self, progress: str, knots: list[ViaPoint], soft: list[ViaPoint]) -> None:
        xs = np.array([p.x for p in knots])
        x = np.array([p.x for p in soft])
        k = np.clip(np.searchsorted(-xs, -x, side="right") - 1, 0, len(xs) - 2)
        delta = xs[k] - xs[k + 1]
        s = (xs[k] - x) / delta
        self.size = len(soft)  # m
        self.quintic = progress == "quintic"
        # arcs from knot left[i] to right[i]: the soft via-points' segments, then start to goal
        left, right = [*k], [*(k + 1)]
        if self.quintic:
            left, right = [*left, 0], [*right, len(xs) - 1]
        self.left, self.right = np.array(left, dtype=np.intp), np.array(right, dtype=np.intp)
        if self.quintic:  # alpha = p(s) + (beta_ref / beta_k) b(s), the reference's boundary terms in b
            powers = s[:, None] ** np.arange(6)
            self.base = powers @ _QUINTIC_REST
            self.slope = np.sum((_reference_boundary(tuple(xs))[k] @ _QUINTIC) * powers, axis=1)
        else:
            self.base, self.slope = s, np.zeros_like(s)
        self._ends = np.eye(len(xs))[:, self.left], np.eye(len(xs))[:, self.right]  # (K, arcs) one-hot
        self._oriented = np.empty(0), np.empty(0)  # the orientations of knots and soft via-points
        self.orient(knots, soft)

    def orient(self, knots: list[ViaPoint], soft: list[ViaPoint]) -> None:
        """Take the orientations of ``knots`` and ``soft`` (at the phases the map was made for).

        Sets the block matrices (those of orientations that changed): f at the knots (n, 4K)
        -> the arcs' ends (n, 4 arcs), and h (n, 4m) -> h^-1 q*, component-major ((n, 4, m)
        flattened) as t.
        """
        knot_y, soft_y = (np.stack([p.y for p in points]) for points in (knots, soft))
        if not np.array_equal(knot_y, self._oriented[0]):
            blocks = _virtual_matrices(knots).transpose(0, 2, 1)  # L_k^T
            self.to_left, self.to_right = (
                np.einsum("ka,kji->kjai", ends, blocks).reshape(4 * len(knots), -1) for ends in self._ends
            )
        if not np.array_equal(soft_y, self._oriented[1]):
            # R_j^T for R_j q = q^-1 * q*_j (unit q)
            right = (soft_y @ _RIGHT_PRODUCT).reshape(-1, 4, 4) * _CONJUGATE[:, None]
            self.to_offset = np.einsum("jl,jdc->jdcl", np.eye(len(soft)), right).reshape(4 * len(soft), -1)
        self._oriented = knot_y, soft_y

    def __call__(self, v: np.ndarray) -> np.ndarray:
        """(..., 3m) t for the vector parts v (..., K, 3) of f at the knots."""
        m, batch = self.size, v.shape[:-2]
        f = _unit(v).reshape(-1, self.to_left.shape[0])  # (n, 4K)
        n = len(f)
        q0 = (f @ self.to_left).reshape(n, -1, 4)
        # slerp(q_k, q_k+1, alpha) (eq. 3.22) as quat.slerp, towards -q1 where q0 . q1 < 0 (at
        # q0 . q1 = 0 either way is as short)
        dot, perp, sin_beta, beta = _arc(q0, (f @ self.to_right).reshape(n, -1, 4))
        angle = self.base * beta[:, :m]  # alpha beta
        if self.quintic:  # as OrientationVMP._elementary; the last arc is the reference's
            angle = angle + np.where(beta[:, :m] > 1e-12, beta[:, m:], 0.0) * self.slope
        # sin_beta = 0 means perp = 0, so any positive divisor does
        across = np.copysign(1.0, dot[:, :m]) * np.sin(angle) / np.maximum(sin_beta[:, :m], _TINY)
        h = np.cos(angle)[..., None] * q0[:, :m] + across[..., None] * perp[:, :m]
        offset = (h.reshape(n, -1) @ self.to_offset).reshape(n, 4, m)  # h^-1 q*
        vector = offset[:, 1:] * np.copysign(1.0, offset[:, :1])  # the sign with q_w >= 0
        return vector.reshape(*batch, -1)


class _Stencil:
    """Finite-difference points around the knot vector parts a (3K,), evaluated in one batch.

    a is component-major (entry j K + k: component j at knot k). The Jacobian of a map t is by
    central differences (step ``_STEP``) along every entry; the curvature of ``weights . t`` by
    second differences (step ``_HESSIAN_STEP``) along the orthonormal ``directions`` (3K, p),
    the knot directions with spread, in their coordinates: (p, p) D^T (d2 weights.t / da2) D.
    """

    def __init__(self, directions: np.ndarray) -> None:
        size, p = directions.shape
        e = _HESSIAN_STEP * directions.T  # (p, 3K)
        i, j = np.array([[1.0, 1.0, -1.0, -1.0], [1.0, -1.0, 1.0, -1.0]])[:, :, None, None, None]
        corners = (i * e[:, None] + j * e[None, :]).reshape(4 * p * p, size)  # +-d_i +-d_j: ++, +-, -+, --
        offsets = np.concatenate([np.zeros((1, size)), _STEP * np.eye(size), -_STEP * np.eye(size), corners])
        self.offsets = np.ascontiguousarray(offsets.reshape(-1, 3, size // 3).swapaxes(1, 2))  # (n, K, 3)
        self.size, self.curved = size, p

    def __call__(
        self, function: Callable[[np.ndarray], np.ndarray], a: np.ndarray, weights: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
        """t(a), its Jacobian (3m, 3K) and, for non-zero ``weights`` (3m,), the curvature (p, p) or None.

        ``function`` is t for batches of knot vector parts (n, K, 3) -> (n, 3m).
        """
        n = self.size
        curved = self.curved and weights is not None and bool(np.any(weights))
        points = self.offsets if curved else self.offsets[: 2 * n + 1]
        values = function(a.reshape(3, -1).T + points)
        jacobian = ((values[1 : n + 1] - values[n + 1 : 2 * n + 1]) / (2.0 * _STEP)).T
        if not curved:
            return values[0], jacobian, None
        p = self.curved
        pp, pm, mp, mm = (values[2 * n + 1 :] @ weights).reshape(4, p, p)
        second = (pp - pm - mp + mm) / (4.0 * _HESSIAN_STEP**2)
        return values[0], jacobian, 0.5 * (second + second.T)


@dataclass
class _Plan:
    """What a conditioning solve takes from the via-points' phases and sigmas, and its last mode.

    Moving via-points without changing their phases (a drag, a remove and re-add) keeps the
    plan: the model reuses it (``OrientationVMP._conditioning_plan`` turns ``wanted`` to the new
    orientations), and the next solve starts from ``warm``, the mode found last with it. The
    weights are w = mu + F z (F F^T the prior covariance, rank r); the knot directions D
    (3K, p) are those with spread (see :class:`_Conditioning`).
    """

    key: tuple[object, ...]  # what the plan was made for: the model's basis, progress, phases, sigmas
    factor: np.ndarray  # F (3N, r)
    observation: np.ndarray  # O (3m, 3N): v at the soft via-points, component-major
    rows: np.ndarray  # R (3K, 3N): v at the knots
    noise: np.ndarray  # (3m,) diagonal of the noise N, (sigma / 2)^2 per component
    wanted: _SoftMap  # t, for the orientations of the via-points last solved for
    knot_rows: np.ndarray  # R F (3K, r)
    soft_rows: np.ndarray  # O F (3m, r)
    curved: np.ndarray  # D^T R F (p, r): the curved knot directions in z
    stencil: _Stencil
    matrix: np.ndarray  # (r + 3m, r + 3m) the Newton matrix's fixed part [I, 0; 0, N]
    warm: tuple[np.ndarray, np.ndarray] | None = None  # (z, multipliers) of the last mode found

    @classmethod
    def make(
        cls,
        key: tuple[object, ...],
        factor: np.ndarray,
        observation: np.ndarray,
        rows: np.ndarray,
        noise: np.ndarray,
        wanted: _SoftMap,
    ) -> _Plan:
        """The plan of O, R, the noise's diagonal and the map t, for the prior factor F."""
        knot_rows, soft_rows = rows @ factor, observation @ factor
        u, spread, _ = np.linalg.svd(knot_rows, full_matrices=False)
        scale = max(float(np.max(spread, initial=0.0)), float(np.sqrt(np.max(np.sum(soft_rows**2, axis=1)))))
        directions = u[:, spread > _CURVED * scale]  # knot directions whose curvature counts
        r = factor.shape[1]
        matrix = np.zeros((r + noise.size, r + noise.size))
        matrix[:r, :r] = np.eye(r)
        matrix[r:, r:] = np.diag(noise)
        return cls(
            key=key,
            factor=factor,
            observation=observation,
            rows=rows,
            noise=noise,
            wanted=wanted,
            knot_rows=knot_rows,
            soft_rows=soft_rows,
            curved=directions.T @ knot_rows,
            stencil=_Stencil(directions),
            matrix=matrix,
        )


_Linearised = tuple[np.ndarray, np.ndarray, np.ndarray]  # z, t(z), J(z)


class _Mode(NamedTuple):
    """A solve's result: the mode z (r,) and its multipliers (3m,); t (3m,) and J (3m, 3K) at ``at``."""

    z: np.ndarray
    multipliers: np.ndarray
    at: np.ndarray  # where t and J are taken: z, or the iterate before it (straight knots, a settled step)
    t: np.ndarray
    jacobian: np.ndarray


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
    knot directions D with spread carry (start and goal have next to none):

        [I + F^T R^T T R F, -G^T; G, N] [dz; dlambda] = -[z - G^T lambda; c + N lambda].

    It converges quadratically near the mode, where Gauss-Newton converges linearly at the
    rate that curvature sets and stalls or cycles when it is large (a far elementary via-point
    moves h far, a short segment makes the quintic progress sensitive to its arc). Where
    Newton's method does not contract straight away, the targets are approached by
    continuation, c_tau(z) = c(z) - (1 - tau) c(0) for tau from 0 (solved by z = 0, lambda = 0)
    to 1: the path of modes as the targets move from the prior's prediction to theirs.

    A warm start (the last mode of the same plan, for other orientations) is taken straight to
    the targets for at most ``_WARM_STEPS`` steps; if it does not get there (a step grows, or
    the root is no minimum), the solve starts again from the prior's mode. Where the targets'
    mode near the last one is the one connected to the prior's, both find it to round-off;
    where several modes compete, a warm start follows the one it started from, as a drag
    would. ``steps`` counts the evaluations of t and its derivatives, all attempts together.
    """

    def __init__(self, plan: _Plan, mean: np.ndarray) -> None:
        self.plan, self.wanted, self.mean = plan, plan.wanted, mean
        self.knot_mean, self.soft_mean = plan.rows @ mean, plan.observation @ mean
        self.offset = np.zeros(plan.noise.size)  # c(0), set by the first Newton step at z = 0
        self.origin: tuple[np.ndarray, np.ndarray, _Linearised] | None = None  # that step, matrix, t, J
        self.steps = 0  # Newton steps taken (evaluations of t and its derivatives)
        self.limit = _MAX_STEPS  # the value of ``steps`` at which the solve gives up
        self.linearised: _Linearised | None = None  # at the last step
        self.settled = False  # whether the last step moved w by less than _SETTLED (relative)

    def solve(self, warm: tuple[np.ndarray, np.ndarray] | None = None) -> _Mode:
        """The mode, from the ``warm`` start (z, multipliers) if it gets there, else from the prior's.

        Raises:
            ViaPointError: No convergence in ``_MAX_STEPS`` Newton steps from the prior, or
                continuation stages shrank below ``_MIN_STAGE`` (no mode connected to the prior's).
        """
        if warm is not None:
            result = self._correct(*warm, 1.0, _WARM_STEPS, _TOLERANCE)
            if result is not None:
                return self._mode(result[0], result[1])
        self.limit = self.steps + _MAX_STEPS
        r = self.plan.factor.shape[1]
        z, multipliers, tau, stage = np.zeros(r), np.zeros(self.plan.noise.size), 0.0, 1.0
        matrix: np.ndarray | None = None
        while True:
            target = min(1.0, tau + stage)
            start = (z, multipliers)
            if matrix is not None:  # tangent predictor: the conditions change by [0; c(0)] dtau
                slope = _solve(matrix, -np.concatenate([np.zeros(r), self.offset]))
                start = (z + stage * slope[:r], multipliers + stage * slope[r:])
            limit = _DIRECT_STEPS if tau == 0.0 and target == 1.0 else _STAGE_STEPS
            tolerance = _TOLERANCE if target == 1.0 else _STAGE_TOLERANCE
            result = self._correct(*start, target, limit, tolerance)
            if result is not None:
                z, multipliers, matrix, used = result
                tau = target
                if tau == 1.0:
                    return self._mode(z, multipliers)
                stage = min(2.0 * stage if used <= 2 else stage, 1.0 - tau)
            else:
                stage *= 0.5
                if stage < _MIN_STAGE:
                    raise ViaPointError(
                        "conditioning on the orientation via-points found no solution connected to "
                        f"the learned distribution (continuation stalled {tau:.3g} of the way to the "
                        "targets); insert them with mode='elementary' or give them a larger sigma"
                    )

    def _mode(self, z: np.ndarray, multipliers: np.ndarray) -> _Mode:
        """The result at a converged z, with t and J there or at the iterate before it.

        The last linearisation serves where the knots are straight (Gauss-Newton = Newton:
        conditioning there lands on z) and where the last step was below ``_SETTLED``.
        """
        if self.linearised is not None and (self.settled or not self.plan.curved.shape[0]):
            return _Mode(z, multipliers, *self.linearised)
        t, jacobian, _ = self.plan.stencil(self.wanted, self.knot_mean + self.plan.knot_rows @ z)
        return _Mode(z, multipliers, z, t, jacobian)

    def _correct(
        self, z: np.ndarray, multipliers: np.ndarray, tau: float, limit: int, tolerance: float
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, int] | None:
        """Newton steps at ``tau`` while they contract; None unless they reach a minimum.

        Converged when a step moves w by at most ``tolerance`` (relative), or when the next
        one would at the rate of the last two (Newton's rate is quadratic: this is safe).
        """
        r, previous, moved_before = self.plan.factor.shape[1], np.inf, 0.0
        factor = self.plan.factor
        for used in range(1, limit + 1):
            if self.steps == self.limit:
                raise ViaPointError(
                    f"conditioning on the orientation via-points did not converge in {_MAX_STEPS} "
                    "Newton steps; insert them with mode='elementary' or give them a larger sigma"
                )
            step, matrix = self._newton(z, multipliers, tau)
            size = float(np.max(np.abs(step[:r])))
            if not size <= previous:  # growing (or not finite): beyond the reach of Newton's method
                return None
            previous = size
            z, multipliers = z + step[:r], multipliers + step[r:]
            moved = float(np.max(np.abs(factor @ step[:r])))
            scale = 1.0 + float(np.max(np.abs(self.mean + factor @ z)))
            allowed = tolerance * scale
            if moved <= allowed or moved * moved <= allowed * moved_before:
                self.settled = moved <= _SETTLED * scale
                straight = not self.plan.curved.shape[0]  # H = I: every root is the minimum
                return (z, multipliers, matrix, used) if straight or _is_minimum(matrix, r) else None
            moved_before = moved
        return None

    def _newton(self, z: np.ndarray, multipliers: np.ndarray, tau: float) -> tuple[np.ndarray, np.ndarray]:
        """The Newton step (dz, dlambda) stacked and the Newton matrix.

        From the prior's mode (z = 0, lambda = 0) the step to tau is tau times the one to 1,
        with the same matrix: it is evaluated once.
        """
        at_origin = not (z.any() or multipliers.any())
        if at_origin and self.origin is not None:
            step, matrix, self.linearised = self.origin
            return tau * step, matrix
        self.steps += 1
        plan = self.plan
        t, jacobian, curvature = plan.stencil(self.wanted, self.knot_mean + plan.knot_rows @ z, multipliers)
        if at_origin:
            self.offset = self.soft_mean - t
        self.linearised = (z, t, jacobian)
        gain = plan.soft_rows - jacobian @ plan.knot_rows  # G
        constraint = self.soft_mean + plan.soft_rows @ z - t - (1.0 - tau) * self.offset
        r = z.size
        matrix = plan.matrix.copy()
        if curvature is not None:
            matrix[:r, :r] += plan.curved.T @ curvature @ plan.curved
        matrix[:r, r:], matrix[r:, :r] = -gain.T, gain
        residual = np.concatenate([z - gain.T @ multipliers, constraint + plan.noise * multipliers])
        step = _solve(matrix, -residual)
        if at_origin and tau == 1.0:
            self.origin = (step, matrix, self.linearised)
        return step, matrix


def _is_minimum(matrix: np.ndarray, r: int) -> bool:
    """Whether the Newton matrix [H, -G^T; G, N] (N diagonal) is that of a minimum, not a saddle.

    Second-order condition: H + G_s^T N_s^-1 G_s (soft rows s, N > 0) is positive definite
    on the null space of G_h (hard rows h, N = 0); it is if it is on the whole space.
    """
    hessian, gain, noise = matrix[:r, :r], matrix[r:, :r], np.diag(matrix[r:, r:])
    soft = noise > 0.0
    reduced = hessian + gain[soft].T @ (gain[soft] / noise[soft, None])
    if _positive_definite(reduced):
        return True
    hard = gain[~soft]
    if not hard.shape[0]:
        return False
    _, spread, vt = np.linalg.svd(hard)
    rank = int(np.sum(spread > 1e-12 * float(spread[0]))) if spread.size and spread[0] > 0 else 0
    return _positive_definite(vt[rank:] @ reduced @ vt[rank:].T)


def _positive_definite(matrix: np.ndarray) -> bool:
    return scipy.linalg.lapack.dpotrf(matrix)[1] == 0  # Cholesky succeeds


def _solve(matrix: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    """matrix^-1 rhs, or the least-squares solution when the matrix is singular."""
    *_, solution, info = scipy.linalg.lapack.dgesv(matrix, rhs)
    return solution if info == 0 else np.linalg.lstsq(matrix, rhs, rcond=None)[0]
