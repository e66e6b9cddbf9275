"""The orientation VMP (thesis sec. 3.2.4): unit-quaternion trajectories y(x) = h(x) * f(x).

Quaternions are (w, x, y, z); y, h and f are unit quaternions and * is the Hamilton product
(eq. 3.21).

Shape modulation f. Three linear models v(x) = psi(x)^T W, W (N, 3), give the vector part
(q_x, q_y, q_z) of f; q_w = sqrt(max(0, 1 - |v|^2)) follows from the unit norm (eq. 3.25). Every
demonstration has f(1) = identity, and fit() rejects demonstrations whose offset turns 180
degrees or more (q_w <= 0), so q_w stays positive and continuous: the sign of f never jumps.
Where a model or a sample overshoots |v| > 1, f = (0, v / |v|). The weights follow a Gaussian
with the empirical mean and 1/M covariance of the demonstrations (one demo: zero covariance),
stacked component-major (entry j N + i is kernel i of component j) with a full covariance
across the three components (the thesis assumes them independent; the full one keeps the
correlations between axes and reduces to it when there are none).

Elementary trajectory h. SLERP segments (eq. 3.22) between adjacent virtual via-points
q_k = y_k * f(x_k)^-1 (eq. 3.23) - start (x = 1), elementary via-points, goal (x = 0) - with
their signs chained so that h never jumps. The progress alpha over a segment is a function
of the local parameter s = (x_k - x) / (x_k - x_k+1) in [0, 1]:

* "linear": alpha = s, constant angular speed.
* "quintic" (eq. 3.24): a quintic with alpha(0) = 0, alpha(1) = 1 whose rotation rate along
  the arc and its derivative at both ends equal those of the reference, the start-goal
  elementary trajectory at that phase (the trajectory before any intermediate via-point, so
  the result does not depend on the insertion order). The reference is the rest-to-rest
  quintic 10 s^3 - 15 s^4 + 6 s^5 (zero rate and acceleration at x = 1 and x = 0: the demos'
  own start and end velocities are carried by f). The thesis allows zero acceleration at
  via-points; matching the reference's acceleration instead gives the return property
  exactly: a via-point on the mean leaves the trajectory unchanged. The angular speed of h is
  continuous at every via-point; its rotation axis turns there unless the via-point lies on
  the arc of its neighbours, which piecewise SLERP cannot avoid at a non-zero speed.

Via-points. mode "elementary" (the thesis's recommendation for orientation; "auto" picks it)
moves the virtual via-points of h: exact and hard. mode "conditioning" conditions the weights
on the vector part of h(x*)^-1 q* (eq. 3.19) with a noise of (sigma / 2)^2 per component
(sigma in [rad]; the vector part is half the rotation vector to first order). f at the knots
(start, goal, elementary via-points) defines h, so this constraint is nonlinear in the weights:
the conditioned mean is the posterior mode, found by Newton's method on its optimality
conditions with the curvature of the knot map (``_Conditioning``: a few steps near the prior,
continuation towards far targets, at most ``_MAX_STEPS`` steps or a ViaPointError; via-points
moved at unchanged phases, as by a drag, start from the last mode); it meets start, goal and
every hard via-point together, exactly. The covariance is the prior conditioned on the
constraint linearised at the mode. Conditioning via-points enter by phase, so the result does
not depend on the order of insertion.

Samples. Every sample of the weights has its own h through its own f at the knots (as the
position VMP's virtual via-points y* - f(x*)), so each sample passes exactly through start,
goal and the elementary via-points, and through hard conditioning via-points to first order in
its deviation from the mean. ``std`` is the matching first-order spread.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from vmp import quaternion as quat
from vmp._orientation_conditioning import (
    _QUINTIC,
    _QUINTIC_REST,
    _STEP,
    _arc,
    _Conditioning,
    _Plan,
    _reference_boundary,
    _SoftMap,
    _virtual,
    _virtual_matrices,
)
from vmp._validate import SeedLike, as_generator, phases, positive
from vmp.basis import Basis, SquaredExponentialBasis, basis_from_dict
from vmp.demos import Demonstration, regress_weights, to_phase, weight_statistics
from vmp.elementary import minimum_jerk
from vmp.exceptions import ConfigError, DemonstrationError, NotFittedError, ViaPointError
from vmp.gaussian import condition, condition_mean, low_rank_factor
from vmp.gaussian import sample as sample_gaussian
from vmp.phase import LinearPhase
from vmp.primitive import DiscretePrimitive
from vmp.serialization import check_format, read_npz, write_npz
from vmp.viapoint import ViaPoint, check_mode

PROGRESS_KINDS: tuple[str, ...] = ("linear", "quintic")
_LINEAR = np.array([0.0, 1.0, 0.0, 0.0, 0.0, 0.0])
_SAMPLE_NUMBERS = 20_000  # phases x samples evaluated at a time by sample()
_FORMAT = "vmp.OrientationVMP"


def _polynomial(coef: np.ndarray, s: np.ndarray, order: int) -> np.ndarray:
    """Value (order 0) or s-derivative (1, 2) of polynomials with coefficients (..., 6) at s (...)."""
    for _ in range(order):
        coef = coef[..., 1:] * np.arange(1, coef.shape[-1])
    return np.sum(coef * s[..., None] ** np.arange(coef.shape[-1]), axis=-1)


def _unit_offset(v: np.ndarray) -> np.ndarray:
    """(..., 4) offset quaternions f = (sqrt(max(0, 1 - |v|^2)), v), or (0, v / |v|) where |v| > 1."""
    squared = np.sum(v * v, axis=-1, keepdims=True)
    scalar = np.sqrt(np.clip(1.0 - squared, 0.0, None))
    return np.concatenate([scalar, v], axis=-1) / np.sqrt(np.maximum(squared, 1.0))


@dataclass(frozen=True)
class _Elementary:
    """SLERP segments between K virtual via-points ordered from x = 1 to x = 0 (batched over "...")."""

    xs: np.ndarray  # (K,) phases
    qs: np.ndarray  # (..., K, 4) virtual via-points, signs chained
    coef: np.ndarray  # (..., K - 1, 6) progress alpha(s) of each segment

    def __call__(self, x: np.ndarray, order: int = 0) -> np.ndarray:
        """(..., n, 4) h(x) (order 0) or dh/dx (order 1)."""
        k = np.clip(np.searchsorted(-self.xs, -x, side="right") - 1, 0, len(self.xs) - 2)
        delta = self.xs[k] - self.xs[k + 1]
        s = (self.xs[k] - x) / delta
        coef, q0, q1 = self.coef[..., k, :], self.qs[..., k, :], self.qs[..., k + 1, :]
        alpha = _polynomial(coef, s, 0)
        if order == 0:
            return quat.slerp(q0, q1, alpha)
        rate = -_polynomial(coef, s, 1) / delta  # d alpha / dx
        return quat.slerp(q0, q1, alpha, 1) * rate[..., None]


@dataclass(frozen=True)
class _Model:
    """A resolved trajectory: knots (start, elementary via-points, goal), h of the mean, weights of f.

    ``covariance`` gives the weights' covariance; :attr:`cov` calls it once, on first use (a
    mean needs none).
    """

    knots: list[ViaPoint]
    h: _Elementary
    mean: np.ndarray
    covariance: Callable[[], np.ndarray]

    @cached_property
    def cov(self) -> np.ndarray:
        """(3N, 3N) covariance of the weights of f."""
        return self.covariance()


class OrientationVMP(DiscretePrimitive):
    """Probabilistic orientation trajectory with exact orientation via-points.

    Args:
        n_kernels: Kernels per vector component of the default basis (unused if ``basis`` is given).
        progress: "quintic" (bell-shaped angular speed, default) or "linear" (constant speed).
        basis: Kernel basis; default squared-exponential with centres from -0.1 to 1.1 (as
            :class:`vmp.vmp.VMP`).
        regularization: Ridge lambda >= 0 of the weight regression (eq. 3.7).
        duration: Duration T in [s] for time derivatives; fit() sets the demos' mean duration.

    Attributes:
        conditioning_steps: Newton steps of the last conditioning solve (evaluations of the
            constraint map and its derivatives, warm-started attempt and the one from the prior
            together), also of one that raised; 0 if it needed none.
    """

    label = "orientation VMP"

    def __init__(
        self,
        n_kernels: int = 20,
        progress: str = "quintic",
        basis: Basis | None = None,
        regularization: float = 1e-6,
        duration: float = 1.0,
    ) -> None:
        if progress not in PROGRESS_KINDS:
            raise ConfigError(f"progress must be one of {list(PROGRESS_KINDS)}, got {progress!r}")
        self.progress = progress
        self.basis = basis if basis is not None else SquaredExponentialBasis(n_kernels, -0.1, 1.1)
        self.regularization = positive("regularization", regularization, allow_zero=True)
        super().__init__(duration)
        size = 3 * self.basis.n_kernels
        self.weight_mean = np.zeros(size)
        self.weight_cov = np.zeros((size, size))
        self._model: _Model | None = None
        self._factor: tuple[np.ndarray, np.ndarray] | None = None  # (weight_cov, its low-rank factor)
        self._plan: _Plan | None = None  # the last conditioning's, with its mode (the next one's warm start)
        self.conditioning_steps = 0

    def fit(self, demos: Sequence[Demonstration]) -> OrientationVMP:
        """Learn the weight distribution of f from demonstrations.

        Args:
            demos: List of ``(t, q)`` pairs, t (n_steps,) in [s] strictly increasing, q
                (n_steps, 4) unit quaternions (signs may jump: they are made continuous).

        Returns:
            self; start and goal default to the demos' mean start and goal, the duration to
            their mean duration. Via-points already added are kept.

        Raises:
            QuaternionError: A quaternion is not of unit norm.
            DemonstrationError: A demonstration turns 180 degrees or more away from the SLERP
                between its start and goal (f could not keep q_w > 0).
        """
        weights, starts, goals = [], [], []
        phase_demos = to_phase(demos, 4, value_name="q")
        for i, demo in enumerate(phase_demos):
            q = quat.make_continuous(quat.check_unit(demo.y, f"demo {i} q"))
            h = quat.slerp(q[0], q[-1], self._reference_progress(1.0 - demo.x))  # (n, 4)
            offset = quat.multiply(quat.conjugate(h), q)  # f_i: continuous as h and q are, f_i(1) = 1
            if offset[:, 0].min() <= 0.0:
                raise DemonstrationError(
                    f"demo {i} turns 180 degrees or more away from the SLERP between its start and goal "
                    f"(offset q_w falls to {offset[:, 0].min():.3g} at step {int(np.argmin(offset[:, 0]))}); "
                    "split it into shorter motions"
                )
            weights.append(regress_weights(self.basis, demo.x, offset[:, 1:], self.regularization))
            starts.append(q[0])
            goals.append(q[-1])
        self.weight_mean, self.weight_cov = weight_statistics(weights)
        self.demo_start, self.demo_goal = quat.average(starts), quat.average(goals)
        self.n_demos = len(phase_demos)
        self.phase = LinearPhase(float(np.mean([d.duration for d in phase_demos])))
        self._model, self._plan = None, None
        return self

    def set_start(self, q: npt.ArrayLike) -> str:
        """Set the start orientation (the via-point at x = 1). Returns the mode used."""
        return self.add_via_point(ViaPoint(1.0, quat.check_unit(q, "start")))

    def set_goal(self, q: npt.ArrayLike) -> str:
        """Set the goal orientation (the via-point at x = 0). Returns the mode used."""
        return self.add_via_point(ViaPoint(0.0, quat.check_unit(q, "goal")))

    def add_via_point(self, point: ViaPoint, mode: str = "elementary") -> str:
        """Insert an orientation via-point; one at the phase of an existing one replaces it.

        Args:
            point: ``ViaPoint(x, q)`` with q (4,) a unit quaternion. ``sigma`` is one standard
                deviation in [rad] (the same for all four entries), only for "conditioning".
            mode: "elementary" (default; "auto" means the same) or "conditioning".

        Returns:
            The mode used.

        Raises:
            QuaternionError: q is not a unit quaternion.
            ViaPointError: The via-point cannot be met as asked (e.g. conditioning where the
                learned distribution has no variance); the model is left unchanged.
        """
        if not isinstance(point, ViaPoint):
            raise ViaPointError(f"point must be a ViaPoint, got {type(point).__name__}")
        quat.check_unit(point.y, "via-point orientation")
        used = self._resolve_mode(point, check_mode(mode))
        previous = dict(self._points)
        self._points[point.x] = (point, used)
        try:
            self._model = None
            if self.is_fitted or {0.0, 1.0} <= self._points.keys():
                self._compiled()  # check now that the via-point can be met
        except Exception:
            self._points, self._model = previous, None
            raise
        return used

    def remove_via_point(self, x: float) -> ViaPoint:
        """Remove and return the via-point at phase ``x`` (start/goal fall back to the demos')."""
        x = float(phases("x", x)[0])
        key = next((k for k in self._points if abs(k - x) <= 1e-12), None)
        if key is None:
            raise ViaPointError(
                f"no via-point at phase {x}; via-points are at {sorted(self._points, reverse=True)}"
            )
        self._model = None
        return self._points.pop(key)[0]

    def clear_via_points(self) -> None:
        """Remove every via-point, start and goal included."""
        self._points.clear()
        self._model = None

    def mean(self, x: npt.ArrayLike) -> np.ndarray:
        """(len(x), 4) mean orientation h(x) * f_mean(x), unit quaternions without sign jumps."""
        x = phases("x", x)
        model = self._compiled()
        return quat.multiply(model.h(x), self._offset(x, model.mean))

    def angular_velocity(self, x: npt.ArrayLike, time: bool = True) -> np.ndarray:
        """(len(x), 3) world-frame angular velocity of the mean, in [rad/s] or in [rad] per unit phase.

        With ``time=False`` it is 2 vec(dy/dx y^-1); as x decreases in time, it points opposite
        to the motion's angular velocity, which is that times dx/dt = -1/T.
        """
        x = phases("x", x)
        model = self._compiled()
        h, f = model.h(x), self._offset(x, model.mean)
        dy = quat.multiply(model.h(x, 1), f) + quat.multiply(h, self._offset(x, model.mean, 1))
        omega = quat.angular_velocity(quat.multiply(h, f), dy)
        return self.phase.to_time_derivative(omega, 1) if time else omega

    def std(self, x: npt.ArrayLike) -> np.ndarray:
        """(len(x), 3) standard deviation in [rad] of the orientation about the mean.

        Per axis of the rotation vector log(y_mean^-1 y) (body frame of the mean), to first order
        in the weights; each sample has its own h through its own f at the knots. Zero at start,
        goal and elementary via-points.
        """
        x = phases("x", x)
        model = self._compiled()
        xs = model.h.xs
        f, y = self._offset(x, model.mean), self.mean(x)
        w, v = np.maximum(f[:, 0], 1e-12)[:, None, None], f[:, 1:]
        skew = np.zeros((len(x), 3, 3))
        skew[:, [2, 0, 1], [1, 2, 0]] = v
        skew -= skew.transpose(0, 2, 1)
        jac_f = 2.0 * (w * np.eye(3) + v[:, :, None] * v[:, None, :] / w - skew)  # d log / d v(x)
        rows = np.einsum("jk,na->njka", np.eye(3), self.basis(x)).reshape(len(x), 3, -1)  # (n, 3, 3N)

        def deviation(v_knots: np.ndarray) -> np.ndarray:
            h = self._elementary(model.knots, v_knots)(x)
            return quat.log(quat.multiply(quat.conjugate(y), quat.multiply(h, f)))  # (..., n, 3)

        jac_h = self._knot_jacobian(self._vector(xs, model.mean), deviation)  # (n, 3, 3K)
        gain = jac_f @ rows + jac_h @ self._observation(xs)  # d log / d w, (n, 3, 3N)
        cov = gain @ model.cov @ gain.transpose(0, 2, 1)
        return np.sqrt(np.clip(np.diagonal(cov, axis1=1, axis2=2), 0.0, None))

    def sample(
        self, x: npt.ArrayLike, n: int, rng: SeedLike = None, out: np.ndarray | None = None
    ) -> np.ndarray:
        """(n, len(x), 4) sampled orientation trajectories (unit, no sign jumps), seeded by ``rng``.

        Evaluated a few samples at a time, so the work arrays stay small beside the result;
        ``out`` (n, len(x), 4), if given, receives it (e.g. a view into a pose array).
        """
        if not isinstance(n, (int, np.integer)) or n < 1:
            raise ConfigError(f"number of samples n must be an integer >= 1, got {n!r}")
        x = phases("x", x)
        model = self._compiled()
        generator = as_generator(rng)
        weights = sample_gaussian(model.mean, model.cov, int(n), generator)  # (n, 3N)
        result = np.empty((int(n), x.size, 4)) if out is None else out
        chunk = max(1, _SAMPLE_NUMBERS // max(x.size, 1))
        for start in range(0, int(n), chunk):
            part = weights[start : start + chunk]
            h = self._elementary(model.knots, self._vector(model.h.xs, part))  # each sample's own h
            result[start : start + chunk] = quat.multiply(h(x), self._offset(x, part))
        return result

    def to_dict(self) -> dict[str, Any]:
        """Plain dict of lists and numbers (exact round trip through :meth:`from_dict`)."""
        return {
            "format": _FORMAT,
            "version": 1,
            "progress": self.progress,
            "basis": self.basis.to_dict(),
            "regularization": self.regularization,
            "duration": self.duration,
            "n_demos": self.n_demos,
            "weight_mean": self.weight_mean.tolist(),
            "weight_cov": self.weight_cov.tolist(),
            "demo_start": None if self.demo_start is None else self.demo_start.tolist(),
            "demo_goal": None if self.demo_goal is None else self.demo_goal.tolist(),
            "via_points": [{"point": p.to_dict(), "mode": m} for p, m in self.via_points],
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> OrientationVMP:
        """Rebuild a model written by :meth:`to_dict`."""
        check_format(data, _FORMAT, 1)
        model = cls(
            progress=data["progress"],
            basis=basis_from_dict(data["basis"]),
            regularization=data["regularization"],
            duration=data["duration"],
        )
        model.n_demos = int(data["n_demos"])
        model.weight_mean = np.asarray(data["weight_mean"], dtype=float).reshape(model.weight_mean.shape)
        model.weight_cov = np.asarray(data["weight_cov"], dtype=float).reshape(model.weight_cov.shape)
        for name in ("demo_start", "demo_goal"):
            setattr(model, name, None if data[name] is None else quat.check_unit(data[name], name))
        for entry in data["via_points"]:
            point = ViaPoint.from_dict(entry["point"])
            model._points[point.x] = (point, check_mode(entry["mode"]))
        return model

    def save(self, path: str | Path) -> None:
        """Write the model to an ``.npz`` file (arrays plus a JSON string, no pickle)."""
        write_npz(path, self.to_dict())

    @classmethod
    def load(cls, path: str | Path) -> OrientationVMP:
        """Read a model written by :meth:`save`."""
        return cls.from_dict(read_npz(path))

    def _reference_progress(self, s: np.ndarray) -> np.ndarray:
        """Progress of the start-goal elementary trajectory at s = 1 - x (rates: _reference_boundary)."""
        return minimum_jerk(s) if self.progress == "quintic" else s

    def _vector(self, x: np.ndarray, weights: np.ndarray, order: int = 0) -> np.ndarray:
        """(..., len(x), 3) vector part v(x) of f, or its x-derivative, for weights (..., 3N)."""
        coef = weights.reshape(*weights.shape[:-1], 3, self.basis.n_kernels)
        return np.einsum("na,...ja->...nj", self.basis(x, order), coef)

    def _offset(self, x: np.ndarray, weights: np.ndarray, order: int = 0) -> np.ndarray:
        """(..., len(x), 4) f(x) (order 0) or df/dx (order 1) for weights (..., 3N)."""
        v = self._vector(x, weights)
        if order == 0:
            return _unit_offset(v)
        scalar = np.sqrt(np.clip(1.0 - np.sum(v * v, axis=-1, keepdims=True), 0.0, None))
        dv = self._vector(x, weights, 1)
        dscalar = np.divide(
            -np.sum(v * dv, axis=-1, keepdims=True), scalar, out=np.zeros_like(scalar), where=scalar > 0
        )
        return np.concatenate([dscalar, dv], axis=-1)

    def _observation(self, x: np.ndarray) -> np.ndarray:
        """(3 len(x), 3N) map from the weights to v(x), component-major rows (kron(I_3, psi(x)))."""
        psi = self.basis(x)
        rows = np.zeros((3, len(x), 3, psi.shape[1]))
        for j in range(3):
            rows[j, :, j] = psi
        return rows.reshape(3 * len(x), -1)

    def _resolve_mode(self, point: ViaPoint, mode: str) -> str:
        if point.phase_velocity is not None or point.phase_acceleration is not None:
            raise ViaPointError("orientation via-points do not take phase derivatives")
        sigma = np.asarray(point.sigma)
        if np.ptp(sigma) > 0:
            raise ViaPointError(
                f"orientation via-point sigma must be one value in [rad], got {sigma.tolist()}"
            )
        mode = "elementary" if mode == "auto" else mode
        if mode == "conditioning":
            if point.x in (0.0, 1.0):
                raise ViaPointError("start (x=1) and goal (x=0) always go through the elementary trajectory")
            if not self.is_fitted:
                raise NotFittedError("conditioning needs a learned distribution: call fit() first")
        elif sigma[0] != 0.0:
            raise ViaPointError(
                f"elementary orientation via-points are met exactly, sigma must be 0, got {sigma[0]}; "
                "use mode='conditioning' for a soft via-point"
            )
        return mode

    def _elementary(self, knots: list[ViaPoint], v: np.ndarray) -> _Elementary:
        """SLERP segments through ``knots`` (x from 1 to 0) for the vector parts v (..., K, 3) of f there."""
        xs = np.array([p.x for p in knots])
        qs = quat.make_continuous(_virtual(_virtual_matrices(knots), v))  # (..., K, 4), eq. 3.23
        if self.progress == "linear":
            return _Elementary(xs, qs, np.broadcast_to(_LINEAR, (*qs.shape[:-2], len(xs) - 1, 6)))
        # Half-angles of the segments' arcs and, last, of the start-goal reference's.
        starts = np.concatenate([qs[..., :-1, :], qs[..., :1, :]], axis=-2)
        ends = np.concatenate([qs[..., 1:, :], qs[..., -1:, :]], axis=-2)
        beta = _arc(starts, ends)[3]
        beta, beta_ref = beta[..., :-1], beta[..., -1:]
        # A segment with (numerically) no arc stays put whatever its progress.
        ratio = np.divide(beta_ref, beta, out=np.zeros_like(beta), where=beta > 1e-12)
        coef = (ratio[..., None] * _reference_boundary(tuple(xs))) @ _QUINTIC + _QUINTIC_REST
        return _Elementary(xs, qs, coef)

    @staticmethod
    def _knot_jacobian(v: np.ndarray, function: Callable[[np.ndarray], np.ndarray]) -> np.ndarray:
        """(..., 3K) central-difference derivatives of ``function`` (values (...)) by v (K, 3) at the knots.

        Column j K + k is component j of knot k, like the rows of ``_observation``; ``function``
        takes a batch (..., K, 3).
        """
        size = v.size
        directions = _STEP * np.eye(size).reshape(size, 3, -1).swapaxes(1, 2)  # (3K, K, 3)
        values = function(np.stack([v + directions, v - directions]))  # (2, 3K, ...)
        return np.moveaxis((values[0] - values[1]) / (2.0 * _STEP), 0, -1)

    def _condition(
        self, knots: list[ViaPoint], soft: list[ViaPoint]
    ) -> tuple[np.ndarray, Callable[[], np.ndarray]]:
        """Weights conditioned on v(x*) = vec(h(x*)^-1 q*) for the ``soft`` via-points (eq. 3.19).

        h depends on f at the knots, so the constraint c(w) = O w - t(R w) is nonlinear. Its
        posterior mode is found by Newton's method (:class:`_Conditioning`: from the last mode
        of the same plan if it gets there in ``_WARM_STEPS`` steps, else from the prior's in at
        most ``_MAX_STEPS``; ``conditioning_steps`` tells how many); the covariance is the prior
        conditioned on the constraint linearised there, L = O - J R with J = dt/d(R w), so
        every sample meets a hard conditioning via-point to first order in its deviation from
        the mean.

        Raises:
            ViaPointError: A hard via-point falls where the distribution has no variance, or
                the solver does not converge.
        """
        factor = self._prior_factor()  # F F^T = Sigma_w
        plan = self._conditioning_plan(knots, soft, factor)
        wanted = plan.wanted
        observation, rows, noise = plan.observation, plan.rows, plan.noise
        mean = self.weight_mean
        self.conditioning_steps = 0
        if factor.shape[1]:
            solver = _Conditioning(plan, mean)
            try:
                mode = solver.solve(plan.warm)
            except ViaPointError:
                self.conditioning_steps = solver.steps
                # Out of reach already to first order (e.g. more hard constraints than the
                # distribution has directions): condition() below says so more precisely.
                t, jacobian, _ = plan.stencil(wanted, rows @ mean)
                linear = observation - jacobian @ rows
                condition(mean, self.weight_cov, linear, linear @ mean - observation @ mean + t, noise)
                raise
            self.conditioning_steps = solver.steps
            plan.warm = (mode.z, mode.multipliers)
            mean, t, jacobian = mean + factor @ mode.at, mode.t, mode.jacobian
        else:
            t, jacobian, _ = plan.stencil(wanted, rows @ mean)
        linear = observation - jacobian @ rows  # d c / d w at the mode, (3m, 3N)
        residual = observation @ mean - t
        prior = self.weight_cov
        posterior, observed = condition_mean(self.weight_mean, prior, linear, linear @ mean - residual, noise)
        return posterior, lambda: observed.posterior_cov(prior)

    def _conditioning_plan(self, knots: list[ViaPoint], soft: list[ViaPoint], factor: np.ndarray) -> _Plan:
        """The last :class:`_Plan` if made for these phases and sigmas (re-oriented), else a new one."""
        sigmas = tuple(float(np.asarray(p.sigma)[0]) for p in soft)
        key = (self.basis, self.progress, tuple(p.x for p in knots), tuple(p.x for p in soft), sigmas)
        plan = self._plan
        if plan is not None and plan.factor is factor and plan.key == key:
            plan.wanted.orient(knots, soft)
            return plan
        observation = self._observation(np.array([p.x for p in soft]))  # (3m, 3N)
        rows = self._observation(np.array([p.x for p in knots]))  # (3K, 3N)
        noise = np.tile([(0.5 * sigma) ** 2 for sigma in sigmas], 3)
        wanted = _SoftMap(self.progress, knots, soft)
        self._plan = _Plan.make(key, factor, observation, rows, noise, wanted)
        return self._plan

    def _prior_factor(self) -> np.ndarray:
        """(3N, r) factor F of ``weight_cov`` = F F^T (:func:`vmp.gaussian.low_rank_factor`), cached."""
        if self._factor is None or not np.array_equal(self._factor[0], self.weight_cov):
            self._factor = (self.weight_cov.copy(), low_rank_factor(self.weight_cov))
        return self._factor[1]

    def _compiled(self) -> _Model:
        if self._model is None:
            knots = {p.x: p for p in (self._end_point(1.0), self._end_point(0.0))}
            knots.update({p.x: p for p, m in self._points.values() if m == "elementary"})
            ordered = [knots[x] for x in sorted(knots, reverse=True)]
            soft = [p for x, (p, m) in sorted(self._points.items(), reverse=True) if m == "conditioning"]
            prior = self.weight_cov
            mean, cov = self._condition(ordered, soft) if soft else (self.weight_mean, lambda: prior)
            xs = np.array([p.x for p in ordered])
            self._model = _Model(ordered, self._elementary(ordered, self._vector(xs, mean)), mean, cov)
        return self._model
