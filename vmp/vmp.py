"""The Via-points Movement Primitive for positions (thesis ch. 3).

y(x) = h(x) + f(x) (eq. 3.3): an elementary trajectory h through the virtual via-points plus a
probabilistic shape modulation f(x) = psi(x)^T w, w ~ N(mu, Sigma) (eq. 3.4-3.5). Via-points
are inserted either through the elementary trajectory (sec. 3.2.2) or by conditioning the
weights (sec. 3.2.3), chosen per via-point by the rule of sec. 3.2.6 or explicitly. All
via-points are resolved together (see :mod:`vmp.affine`), so the result does not depend on the
order of insertion, and start, goal and every hard via-point are met exactly.

Weights of all dimensions are stacked dimension-major with a full covariance across
dimensions.
"""

from __future__ import annotations

import copy
from collections.abc import Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

from vmp._cache import LRU
from vmp._validate import SeedLike, as_generator, finite_array, phases, vector
from vmp.affine import AffineTrajectory, Design, Frame, KernelRows, Prior
from vmp.config import VMPConfig
from vmp.demos import (
    Demonstration,
    PhaseDemo,
    line_through_ends,
    regress_weights,
    to_phase,
    weight_statistics,
)
from vmp.elementary import (
    Elementary,
    Knot,
    LinearElementary,
    MinJerkElementary,
    OptimizedElementary,
    ZeroElementary,
)
from vmp.exceptions import ConfigError, NotFittedError, ShapeError, ViaPointError
from vmp.phase import LinearPhase
from vmp.primitive import DiscretePrimitive
from vmp.serialization import read_npz, write_npz
from vmp.viapoint import ViaPoint, check_mode

_CACHED = 8  # kernel matrices, designs, priors and frames kept (see VMP._frame)
_SHARED = ("_kernel_rows", "_frames", "_priors", "_designs")  # caches a copy shares (VMP.__deepcopy__)
#: Relative difference below which the auto rule counts a via-point value as equal to the mean.
_ROUNDING = 1e-9
_PER_MODEL = ("_model", "_planned", "_base", "_base_key", "_base_count", "_bands")  # what a copy starts anew


class VMP(DiscretePrimitive):
    """Position VMP over ``n_dims`` dimensions.

    Args:
        n_dims: Number of dimensions.
        n_kernels: Kernels per dimension.
        elementary: "linear" | "minjerk" | "optimized" | "zero".
        duration: Duration T in [s] used for time derivatives (fit() sets the demos' mean).
        **options: Further :class:`~vmp.config.VMPConfig` fields.

    Example:
        >>> vmp = VMP(2, n_kernels=20).fit([(t, y)])
        >>> vmp.add_via_point(ViaPoint(0.5, [0.3, 0.1]))
        >>> y = vmp.mean(np.linspace(1, 0, 100))
    """

    label = "VMP"
    _model: AffineTrajectory | None
    _planned: tuple[Frame, list[ViaPoint], list[ViaPoint]] | None

    def __init__(
        self,
        n_dims: int,
        n_kernels: int = 20,
        elementary: str = "minjerk",
        *,
        duration: float = 1.0,
        **options: Any,
    ) -> None:
        self.config = VMPConfig(n_dims=n_dims, n_kernels=n_kernels, elementary=elementary, **options)
        self.basis = self.config.basis()
        super().__init__(duration)
        size = self.n_dims * self.config.n_kernels
        self.weight_mean = np.zeros(size)
        self.weight_cov = np.zeros((size, size))
        self._automatic: dict[float, None] = {}  # phases whose mode "auto" chose, in insertion order
        self._state_x: float | None = None
        self._weights_version = 0
        self._start_per_model()
        self._kernel_rows = KernelRows(self.basis)
        self._new_caches()

    # ------------------------------------------------------------------ properties
    @property
    def n_dims(self) -> int:
        return int(self.config.n_dims)

    # ------------------------------------------------------------------ learning
    def fit(self, demos: Sequence[Demonstration]) -> VMP:
        """Learn the weight distribution from demonstrations (eq. 3.6-3.8).

        Args:
            demos: List of ``(t, y)`` pairs, t (n_steps,) in [s], y (n_steps, n_dims); each with
                its own time stamps and length.

        Returns:
            self. The duration becomes the demos' mean duration; start and goal default to the
            demos' mean start and goal. Via-points already added are kept.
        """
        phase_demos = to_phase(demos, self.n_dims)
        self.weight_mean, self.weight_cov = weight_statistics([self._shape_weights(d) for d in phase_demos])
        self.demo_start = np.mean([d.y[0] for d in phase_demos], axis=0)
        self.demo_goal = np.mean([d.y[-1] for d in phase_demos], axis=0)
        self.n_demos = len(phase_demos)
        self.phase = LinearPhase(float(np.mean([d.duration for d in phase_demos])))
        self._new_weights()
        return self

    def demo_weights(self, demos: Sequence[Demonstration]) -> np.ndarray:
        """Per-demonstration weights w_i (eq. 3.7 / 4.10), without changing the model.

        The training data of the generalizers of ch. 4: each demo's weights relative to its own
        straight line from start to goal (or h = 0 for the "zero" elementary).

        Returns:
            (n_demos, n_dims * n_kernels) weights, dimension-major.
        """
        return np.stack([self._shape_weights(d).T.ravel() for d in to_phase(demos, self.n_dims)])

    def _shape_weights(self, demo: PhaseDemo) -> np.ndarray:
        """(N, n_dims) weights of one demo's shape modulation (eq. 3.7).

        Fitted to the demo minus its straight line, with f held at zero at the start and the
        goal: the virtual via-points of eq. 3.9 are then the demo's own ends, and the mean
        reproduces line + psi w (which the minjerk elementary with the line's slopes is).
        Unpinned, f's errors at the ends move the elementary's knots, and the minimum-jerk
        segment spreads them over the whole motion. The "zero" elementary (a ProMP) fits y.
        """
        if self.config.elementary == "zero":
            return regress_weights(self.basis, demo.x, demo.y, self.config.regularization)
        return regress_weights(
            self.basis,
            demo.x,
            demo.y - line_through_ends(demo),
            self.config.regularization,
            pinned=(1.0, 0.0),
        )

    def set_weight_distribution(self, mean: npt.ArrayLike, cov: npt.ArrayLike | None = None) -> None:
        """Replace the learned weight distribution (e.g. by a generalizer's prediction).

        Args:
            mean: (n_dims * n_kernels,) weight mean, dimension-major.
            cov: (n_dims * n_kernels,)^2 covariance, or None for zero (a deterministic f).
        """
        size = self.n_dims * self.config.n_kernels
        mean = vector("weight mean", mean, size)
        cov = np.zeros((size, size)) if cov is None else finite_array("weight covariance", cov, ndim=2)
        if cov.shape != (size, size):
            raise ShapeError(f"weight covariance must have shape ({size}, {size}), got {cov.shape}")
        self.weight_mean, self.weight_cov = mean, 0.5 * (cov + cov.T)
        self.n_demos = max(self.n_demos, 1)
        self._new_weights()
        self._solve()

    def mean_for_weights(self, weights: npt.ArrayLike, x: npt.ArrayLike, order: int = 0) -> np.ndarray:
        """Trajectories for many weight vectors at once, through the current via-points.

        Elementary via-points (start and goal included) are met exactly for every weight
        vector; conditioning via-points are ignored (they act on the distribution).

        Args:
            weights: (m, n_dims * n_kernels) weight vectors, dimension-major.
            x: (n,) phases.
            order: Phase derivative order 0, 1 or 2.

        Returns:
            (m, n, n_dims) trajectories.
        """
        w = finite_array("weights", weights)
        w = w[None, :] if w.ndim == 1 else w
        n_kernels = self.config.n_kernels
        if w.ndim != 2 or w.shape[1] != self.n_dims * n_kernels:
            raise ShapeError(f"weights must have shape (m, {self.n_dims * n_kernels}), got {w.shape}")
        offset, rows = self._compiled().rows(phases("x", x), self._order(order))
        phi = rows[:, :n_kernels]  # (n, N)
        stacked = w.reshape(w.shape[0], self.n_dims, n_kernels)  # (m, D, N)
        return offset[None] + np.einsum("xk,mdk->mxd", phi, stacked)

    # ------------------------------------------------------------------ via-points
    def set_start(self, y: npt.ArrayLike, sigma: npt.ArrayLike = 0.0) -> str:
        """Set the start (the via-point at x = 1). Returns the insertion mode used."""
        point = ViaPoint(1.0, vector("start", y, self.n_dims), np.asarray(sigma, dtype=float))
        return self.add_via_point(point)

    def set_goal(self, y: npt.ArrayLike, sigma: npt.ArrayLike = 0.0) -> str:
        """Set the goal (the via-point at x = 0). Returns the insertion mode used."""
        point = ViaPoint(0.0, vector("goal", y, self.n_dims), np.asarray(sigma, dtype=float))
        return self.add_via_point(point)

    def add_via_point(self, point: ViaPoint, mode: str = "auto") -> str:
        """Insert a via-point; one at the phase of an existing via-point replaces it.

        Args:
            point: The via-point, with ``point.y`` of shape (n_dims,).
            mode: "auto" (rule of sec. 3.2.6, see ``VMPConfig.auto_rule``; see :meth:`_solve`
                for via-points the joint distribution cannot explain), "elementary" or
                "conditioning".

        Returns:
            The mode used, "elementary" or "conditioning".

        Raises:
            ShapeError: ``point.y`` has the wrong dimension count.
            NotFittedError: Conditioning before fit().
            ViaPointError: The via-point cannot be met (e.g. conditioning where the learned
                distribution has no variance); the VMP is left unchanged.
        """
        return self.add_via_points([point], mode)[0]

    def add_via_points(self, points: Sequence[ViaPoint], mode: str = "auto") -> list[str]:
        """Insert several via-points with one solve; all or none are inserted.

        Returns:
            The mode used for each via-point, in the order given.
        """
        check_mode(mode)
        resolved = []
        for point in points:
            if not isinstance(point, ViaPoint):
                raise ViaPointError(f"point must be a ViaPoint, got {type(point).__name__}")
            if point.n_dims != self.n_dims:
                raise ShapeError(f"via-point y must have {self.n_dims} dimension(s), got {point.n_dims}")
            resolved.append(self._resolve_mode(point, mode))
        undecided = [i for i, used in enumerate(resolved) if used == "auto"]
        for i, used in zip(undecided, self._decide([points[i] for i in undecided]), strict=True):
            resolved[i] = used
        previous = dict(self._points), dict(self._automatic)
        for point, used in zip(points, resolved, strict=True):
            self._points[point.x] = (point, used)
            self._automatic.pop(point.x, None)
            if mode == "auto":
                self._automatic[point.x] = None
        try:
            self._solve()
        except Exception:
            self._points, self._automatic = previous
            self._invalidate()
            raise
        return [self._points[point.x][1] for point in points]

    def _solve(self) -> None:
        """Re-solve all via-points together.

        A via-point that "auto" sent to conditioning may no longer be explained by the learned
        distribution once another via-point reshapes the elementary trajectory (or when it lies
        inside every dimension's band but not on the joint distribution of correlated
        dimensions). Such via-points move to the elementary trajectory, the most recent first.
        """
        movable = [x for x in self._automatic if self._points[x][1] == "conditioning"]
        while True:
            self._invalidate()
            if not self._has_end_points() or all(mode == "elementary" for _, mode in self._points.values()):
                return  # nothing can fail: the model is built on the first query
            try:
                self._check_solvable()
                return
            except ViaPointError:
                if not movable:
                    raise
                x = movable.pop()
                self._points[x] = (self._points[x][0], "elementary")

    def remove_via_point(self, x: float) -> ViaPoint:
        """Remove and return the via-point at phase ``x`` (start/goal fall back to the demos')."""
        key = self._find(x)
        if key is None:
            raise ViaPointError(
                f"no via-point at phase {x}; via-points are at {sorted(self._points, reverse=True)}"
            )
        point, _ = self._points.pop(key)
        self._automatic.pop(key, None)
        if self._state_x == key:
            self._state_x = None
        self._invalidate()
        return point

    def clear_via_points(self) -> None:
        """Remove every via-point, start and goal included."""
        self._points.clear()
        self._automatic.clear()
        self._state_x = None
        self._invalidate()

    def replan(
        self,
        x_now: float,
        y_now: npt.ArrayLike,
        velocity_now: npt.ArrayLike | None = None,
        via_points: Sequence[ViaPoint] = (),
        mode: str = "auto",
    ) -> None:
        """Online re-planning (sec. 3.3.4): continue from the current state through new via-points.

        The current position (and, for "minjerk" and "optimized", the current velocity) become
        a via-point at ``x_now``, so the remaining trajectory starts there without a jump.
        A previous re-planning state is replaced. Via-points later than ``x_now`` (x > x_now)
        are kept but no longer influence the remainder.

        Args:
            x_now: Current phase in (0, 1].
            y_now: (n_dims,) current position.
            velocity_now: (n_dims,) current velocity in time [units/s], or None.
            via_points: New via-points for the remainder (phases < x_now).
            mode: Insertion mode of the new via-points.
        """
        x_now = float(phases("x_now", x_now)[0])
        if x_now <= 0.0:
            raise ViaPointError("x_now must be > 0: nothing remains to re-plan at the goal")
        for point in via_points:
            if point.x >= x_now:
                raise ViaPointError(f"new via-points must lie ahead of x_now={x_now}, got x={point.x}")
        velocity = None
        if velocity_now is not None and self.config.elementary in ("minjerk", "optimized"):
            velocity = vector("velocity_now", velocity_now, self.n_dims) / self.phase.rate  # dy/dx
        state = ViaPoint(x_now, vector("y_now", y_now, self.n_dims), phase_velocity=velocity)
        previous = dict(self._points), dict(self._automatic), self._state_x
        try:
            if self._state_x is not None:
                self._points.pop(self._state_x, None)
            self._points[x_now] = (state, "elementary")
            self._automatic.pop(x_now, None)
            self._state_x = x_now
            self._solve()
            for point in via_points:
                self.add_via_point(point, mode)
        except Exception:
            self._points, self._automatic, self._state_x = previous
            self._invalidate()
            raise

    def insertion_mode(self, point: ViaPoint) -> str:
        """The mode "auto" would choose for ``point`` (rule of sec. 3.2.6)."""
        mode = self._resolve_mode(point, "auto")
        return self._decide([point])[0] if mode == "auto" else mode

    # ------------------------------------------------------------------ outputs
    def mean(self, x: npt.ArrayLike, order: int = 0) -> np.ndarray:
        """(len(x), n_dims) mean of y (order 0) or of its phase derivatives (1, 2) at phases x."""
        return self._compiled().mean(phases("x", x), self._order(order))

    def std(self, x: npt.ArrayLike, order: int = 0) -> np.ndarray:
        """(len(x), n_dims) standard deviation (observation noise sigma_f included for order 0)."""
        variance = self._compiled().variance(phases("x", x), self._order(order))
        return np.sqrt(variance + (self.config.sigma_f**2 if order == 0 else 0.0))

    def sample(self, x: npt.ArrayLike, n: int, rng: SeedLike = None, order: int = 0) -> np.ndarray:
        """(n, len(x), n_dims) sampled trajectories (seeded by ``rng``)."""
        if not isinstance(n, (int, np.integer)) or n < 1:
            raise ConfigError(f"number of samples n must be an integer >= 1, got {n!r}")
        return self._compiled().sample(phases("x", x), int(n), as_generator(rng), self._order(order))

    def velocity(self, x: npt.ArrayLike, time: bool = True) -> np.ndarray:
        """(len(x), n_dims) mean velocity, in time [units/s] or in phase (dy/dx)."""
        d1 = self.mean(x, 1)
        return self.phase.to_time_derivative(d1, 1) if time else d1

    def acceleration(self, x: npt.ArrayLike, time: bool = True) -> np.ndarray:
        """(len(x), n_dims) mean acceleration, in time [units/s^2] or in phase (d2y/dx2)."""
        d2 = self.mean(x, 2)
        return self.phase.to_time_derivative(d2, 2) if time else d2

    def trajectory(self, n_steps: int = 100) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Mean trajectory in time: t (n,), positions, velocities, accelerations (n, n_dims)."""
        if not isinstance(n_steps, (int, np.integer)) or n_steps < 2:
            raise ConfigError(f"n_steps must be an integer >= 2, got {n_steps!r}")
        t = np.linspace(0.0, self.duration, int(n_steps))
        x = self.phase.phase(t)
        return t, self.mean(x), self.velocity(x), self.acceleration(x)

    # ------------------------------------------------------------------ serialisation
    def to_dict(self) -> dict[str, Any]:
        """Plain dict of lists: config, learned distribution, via-points (exact round trip)."""
        return {
            "format": "vmp.VMP",
            "version": 1,
            "config": self.config.to_dict(),
            "duration": self.duration,
            "n_demos": self.n_demos,
            "weight_mean": self.weight_mean.tolist(),
            "weight_cov": self.weight_cov.tolist(),
            "demo_start": None if self.demo_start is None else self.demo_start.tolist(),
            "demo_goal": None if self.demo_goal is None else self.demo_goal.tolist(),
            "via_points": [
                {"point": p.to_dict(), "mode": m, "automatic": p.x in self._automatic}
                for p, m in self.via_points
            ],
            "state_x": self._state_x,
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> VMP:
        """Rebuild a VMP written by :meth:`to_dict`."""
        from vmp.serialization import check_format

        check_format(data, "vmp.VMP", 1)
        config = VMPConfig.from_dict(data["config"])
        vmp = cls(**config.to_dict(), duration=data["duration"])
        vmp.n_demos = int(data["n_demos"])
        vmp.weight_mean = np.asarray(data["weight_mean"], dtype=float).reshape(vmp.weight_mean.shape)
        vmp.weight_cov = np.asarray(data["weight_cov"], dtype=float).reshape(vmp.weight_cov.shape)
        for name in ("demo_start", "demo_goal"):
            setattr(vmp, name, None if data[name] is None else np.asarray(data[name], dtype=float))
        for entry in data["via_points"]:
            point = ViaPoint.from_dict(entry["point"])
            vmp._points[point.x] = (point, check_mode(entry["mode"]))
            if entry.get("automatic"):
                vmp._automatic[point.x] = None
        vmp._state_x = data.get("state_x")
        vmp._new_weights()
        return vmp

    def save(self, path: str) -> None:
        """Write the VMP to an ``.npz`` file (no pickle)."""
        write_npz(path, self.to_dict())

    @classmethod
    def load(cls, path: str) -> VMP:
        """Read a VMP written by :meth:`save`."""
        return cls.from_dict(read_npz(path))

    # ------------------------------------------------------------------ internals
    @staticmethod
    def _order(order: int) -> int:
        if order not in (0, 1, 2):
            raise ConfigError(f"derivative order must be 0, 1 or 2, got {order!r}")
        return order

    def _find(self, x: float) -> float | None:
        x = float(phases("x", x)[0])
        for key in self._points:
            if abs(key - x) <= 1e-12:
                return key
        return None

    def _invalidate(self) -> None:
        self._model = None
        self._planned = None

    def _new_weights(self) -> None:
        """Call after the weight distribution changed: drops every cached model."""
        self._weights_version += 1
        self._invalidate()
        self._bands.clear()
        self._new_caches()

    def _start_per_model(self) -> None:
        """Empty compiled model and base (a new VMP, a copy, one received from another process)."""
        self._invalidate()
        self._base: AffineTrajectory | None = None  # start and goal only, see _base_model
        self._base_key: tuple[Any, ...] = ()
        self._base_count = 0  # bases built so far: the auto rule's bands are cached per base
        # mean, variance, rounding and the band's half width at via-point phases
        self._bands: LRU[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]] = LRU(_CACHED)

    def _new_caches(self) -> None:
        """Fresh caches of the value-independent parts; copies made before keep sharing the old ones."""
        self._frames: LRU[Frame] = LRU(_CACHED)
        self._priors: LRU[Prior] = LRU(_CACHED)
        self._designs: LRU[Design] = LRU(_CACHED)

    def __deepcopy__(self, memo: dict[int, Any]) -> VMP:
        """An independent copy that shares the caches of what does not depend on via-point values.

        Kernel rows, designs, priors and frames depend only on the basis, the learned
        distribution and the via-points' phases and modes, so a copy (a skill's snapshot, a
        drag's scratch model, a re-plan) re-plans without computing them again. The copy's own
        compiled model starts empty; learning a new distribution gives it caches of its own.
        """
        clone = object.__new__(type(self))
        memo[id(self)] = clone
        for name, value in self.__dict__.items():
            if name in _SHARED:
                clone.__dict__[name] = value
            elif name not in _PER_MODEL:
                clone.__dict__[name] = copy.deepcopy(value, memo)
        clone._start_per_model()
        return clone

    def __getstate__(self) -> dict[str, Any]:
        """Pickled (to worker processes) without caches: they rebuild on first use."""
        return {name: value for name, value in self.__dict__.items() if name not in _SHARED + _PER_MODEL}

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        self._start_per_model()
        self._kernel_rows = KernelRows(self.basis)
        self._new_caches()

    def _resolve_mode(self, point: ViaPoint, mode: str) -> str:
        kind = self.config.elementary
        if point.phase_velocity is not None and kind in ("linear", "zero"):
            raise ConfigError(
                f"the {kind!r} elementary trajectory cannot fix velocities or accelerations at "
                "via-points; use 'minjerk' or 'optimized'"
            )
        if point.phase_acceleration is not None and kind != "minjerk":
            raise ConfigError(f"the {kind!r} elementary trajectory cannot fix accelerations; use 'minjerk'")
        is_end = point.x in (0.0, 1.0)
        if self.config.elementary == "zero":
            if mode == "elementary":
                raise ViaPointError("the 'zero' elementary trajectory takes via-points by conditioning only")
            mode = "conditioning"
        elif is_end:
            if mode == "conditioning":
                raise ViaPointError("start (x=1) and goal (x=0) always go through the elementary trajectory")
            return "elementary"
        if point.phase_velocity is not None or point.phase_acceleration is not None:
            if mode == "conditioning":
                raise ViaPointError("via-points that fix derivatives go through the elementary trajectory")
            return "elementary"
        if mode == "conditioning" and not self.is_fitted:
            raise NotFittedError("conditioning needs a learned distribution: call fit() first")
        if mode != "auto":
            return mode
        return "auto" if self.is_fitted else "elementary"

    def _decide(self, points: list[ViaPoint]) -> list[str]:
        """The rule of sec. 3.2.6 for several via-points at once, against start and goal only."""
        if not points:
            return []
        base = self._base_model()
        x = np.array([p.x for p in points])
        key = (self._base_count, x.tobytes())
        band = self._bands.get(key)
        if band is None:  # a drag asks again at the same phases
            observation = base.frame.prior.observation(x)  # shared with the conditioning solve
            means = observation.predicted + observation.inputs @ base.u
            variances = observation.variance + self.config.sigma_f**2
            # rounding: where the band has no width (a dimension the demonstrations never vary), a
            # via-point on the mean differs from this mean only by the arithmetic of another path
            rounding = _ROUNDING * np.maximum(1.0, np.abs(means))
            band = (means, variances, rounding, self.config.n_sigma * np.sqrt(variances) + rounding)
            self._bands.put(key, band)
        means, variances, rounding, width = band
        if self.config.auto_rule == "band":
            inside_band = (np.abs(np.array([p.y for p in points]) - means) <= width).all(axis=1)
            return ["conditioning" if inside else "elementary" for inside in inside_band.tolist()]
        modes = []
        for point, mean, variance, tolerance in zip(points, means, variances, rounding, strict=True):
            total = variance + np.asarray(point.sigma) ** 2
            if np.any(total == 0):
                inside = bool(np.all(np.abs(point.y - mean) <= tolerance))
            else:
                log_density = -0.5 * np.sum((point.y - mean) ** 2 / total + np.log(2 * np.pi * total))
                inside = bool(log_density > np.log(self.config.density_threshold))
            modes.append("conditioning" if inside else "elementary")
        return modes

    def _elementary(self, knots: list[Knot]) -> Elementary:
        """The elementary trajectory through ``knots`` (sorted from x = 1 to x = 0)."""
        kind = self.config.elementary
        if kind == "zero":
            return ZeroElementary([], self.n_dims)
        if kind == "linear":
            return LinearElementary(knots, self.n_dims)
        if kind == "optimized":
            return OptimizedElementary(
                knots,
                self.n_dims,
                demonstrated=self._demonstrated_elementary,
                order=self.config.optimize_order,
                n_grid=self.config.optimize_grid,
            )
        return MinJerkElementary(knots, self.n_dims)

    def _knots(self, points: list[ViaPoint]) -> list[Knot]:
        """The elementary's knots at ``points`` (sorted from x = 1 to x = 0)."""
        kind = self.config.elementary
        if kind == "zero":
            return []
        if kind == "minjerk":
            return self._minjerk_knots(points)
        return [
            Knot(p.x, p.phase_velocity is not None, kind == "linear" and p.phase_acceleration is not None)
            for p in points
        ]

    def _frame(self, points: list[ViaPoint], conditioning: list[ViaPoint]) -> Frame:
        """The shared value-independent part for these knot points and conditioning via-points.

        Cached by everything it depends on but the via-points' values: a drag that moves a
        via-point (keeping its phase and mode) reuses the frame, its rows and its gain. The
        knots' reference derivatives follow the start and goal values where intermediate
        minjerk knots take them from the start-goal trajectory, and "optimized" follows H_D.
        """
        knot_key = self._knot_key(points)
        key = (knot_key, tuple(p.structure for p in conditioning))
        frame = self._frames.get(key)
        if frame is None:
            x = np.array([p.x for p in conditioning])
            prior = self._prior(points, knot_key)
            frame = self._frames.put(key, Frame(prior, x, np.array([p.sigma for p in conditioning])))
        return frame

    def _knot_key(self, points: list[ViaPoint]) -> tuple[Any, ...]:
        """What the prior of the knots at ``points`` depends on, but their values."""
        key: tuple[Any, ...] = (self._weights_version, tuple(p.structure for p in points))
        kind = self.config.elementary
        if kind == "optimized" or (kind == "minjerk" and len(points) > 2):
            key += (points[0].y.tobytes(), points[-1].y.tobytes())  # start and goal: points are sorted
        return key

    def _prior(self, points: list[ViaPoint], key: tuple[Any, ...]) -> Prior:
        """The prior of z for the knots at ``points`` (shared by every conditioning on them); key: their _knot_key."""
        prior = self._priors.get(key)
        if prior is None:
            knots = self._knots(points)
            design_key: tuple[Any, ...] = tuple(
                (
                    k.x,
                    k.velocity,
                    k.acceleration,
                    None if k.reference_velocity is None else k.reference_velocity.tobytes(),
                    None if k.reference_acceleration is None else k.reference_acceleration.tobytes(),
                )
                for k in knots
            )
            if self.config.elementary == "optimized":  # its constant part follows H_D
                design_key += (self._demonstrated_elementary(np.array([1.0, 0.0])).tobytes(),)
            design = self._designs.get(design_key)
            if design is None:
                design = self._designs.put(
                    design_key, Design(self.basis, self._elementary(knots), self._kernel_rows)
                )
            sigma = np.array([p.sigma for p in points])
            prior = self._priors.put(key, Prior(design, sigma, self.weight_mean, self.weight_cov))
        return prior

    def _minjerk_knots(self, points: list[ViaPoint]) -> list[Knot]:
        """Knots whose unfixed derivatives follow the trajectory before their via-point was added.

        Start and goal take the demonstrated mean's velocity and acceleration (which gives
        h' = y_0 - g of the demonstrated line and h'' = 0; zero without demonstrations).
        Intermediate via-points take those of the start-goal elementary trajectory at their
        phase, so the result does not depend on the order of insertion and a via-point on the
        demonstrated mean leaves the trajectory unchanged (return property).
        """
        slope = np.zeros(self.n_dims) if self.demo_start is None else self.demo_start - self.demo_goal
        references = {p.x: (slope, np.zeros(self.n_dims)) for p in points if p.x in (0.0, 1.0)}
        inner = np.array([p.x for p in points if p.x not in references])
        if inner.size:
            base = self._base_model()
            velocity = base.elementary_mean(inner, 1)  # h_sg'(x_k)
            acceleration = base.elementary_mean(inner, 2)  # h_sg''(x_k)
            references.update({x: (v, a) for x, v, a in zip(inner, velocity, acceleration, strict=True)})
        return [
            Knot(
                p.x,
                velocity=p.phase_velocity is not None,
                acceleration=p.phase_acceleration is not None,
                reference_velocity=references[p.x][0],
                reference_acceleration=references[p.x][1],
            )
            for p in points
        ]

    def _demonstrated_elementary(self, x: np.ndarray) -> np.ndarray:
        """H_D: the straight line between the demonstrated mean start and goal, (n, n_dims)."""
        start = self.demo_start if self.demo_start is not None else self._end_point(1.0).y
        goal = self.demo_goal if self.demo_goal is not None else self._end_point(0.0).y
        return goal[None, :] + (start - goal)[None, :] * x[:, None]

    def _has_end_points(self) -> bool:
        return self.config.elementary == "zero" or self.is_fitted or {0.0, 1.0} <= set(self._points)

    def _end_points(self) -> list[ViaPoint]:
        if self.config.elementary == "zero":
            return []
        return [self._end_point(1.0), self._end_point(0.0)]

    def _base_model(self) -> AffineTrajectory:
        """Start and goal only, prior weights: the reference for "auto" and for minjerk slopes.

        Cached while start, goal and the weights stay the same (via-points come and go).
        """
        ends = self._end_points()
        previous = self._base_key  # (weight version, start, goal); via-points are immutable: the same
        if (  # objects, the same base
            self._base is None
            or previous[0] != self._weights_version
            or any(a is not b for a, b in zip(ends, previous[1:], strict=True))
        ):
            self._base, self._base_key = (
                AffineTrajectory(self._frame(ends, []), ends),
                (self._weights_version, *ends),
            )
            self._base_count += 1
        return self._base

    def _parts(self) -> tuple[list[ViaPoint], list[ViaPoint]]:
        """The knot points (start, goal and elementary via-points, from x = 1 to 0) and the conditioning ones."""
        knots = {p.x: p for p in self._end_points()}
        conditioning = []
        for point, mode in self._points.values():
            if mode == "elementary":
                knots[point.x] = point
            else:
                conditioning.append(point)
        return [knots[x] for x in sorted(knots, reverse=True)], conditioning

    def _check_solvable(self) -> None:
        """Raise ViaPointError now if the via-points cannot all be met.

        The frame tells when every target can be met (the conditioning's innovation is positive
        definite); only otherwise are the values solved here, else on the first query.
        """
        if self._model is None and not self._plan()[0].meets_any_targets:
            self._compiled()

    def _plan(self) -> tuple[Frame, list[ViaPoint], list[ViaPoint]]:
        """The frame, knot points and conditioning via-points of the current via-points (kept until they change)."""
        if self._planned is None:
            ordered, conditioning = self._parts()
            self._planned = (self._frame(ordered, conditioning), ordered, conditioning)
        return self._planned

    def _compiled(self) -> AffineTrajectory:
        if self._model is None:
            self._model = AffineTrajectory(*self._plan())
        return self._model
