"""What the studio accepts: the one definition of every numeric limit of its inputs.

The REST schemas build their field bounds from these constants and the service checks them
again, so a value outside a limit is refused at the door (with the value and the range in the
message) and never reaches the store. Units are SI: seconds, metres, radians.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

from vmp.exceptions import ConfigError, ShapeError, ViaPointError

#: Largest |time stamp| of a demonstration in [s].
MAX_ABS_TIME = 1e6
#: Smallest step between two time stamps of a demonstration in [s].
MIN_TIME_STEP = 1e-6
#: Longest demonstration in [s] (last minus first time stamp).
MAX_DURATION = 3600.0
#: Largest |value| of a demonstration or a via-point (m, rad or the skill's units).
MAX_ABS_VALUE = 1e6
#: Largest |coordinate| of a via-point's position in [m].
MAX_ABS_POSITION = 1e3
#: Largest via-point tolerance (position in [m], orientation in [rad]).
MAX_SIGMA = 1e3
#: Largest demonstration, in samples.
MAX_DEMO_STEPS = 100_000
#: Largest trajectory one request may produce: n_steps * (n_samples + 1) * value dimensions.
MAX_OUTPUT_NUMBERS = 2_000_000
#: Most (query, weights) pairs one training may use.
MAX_TRAINING_PAIRS = 5_000

#: Bounds (inclusive) of every numeric field of a generalizer's config, by field name, for all
#: kinds (an MDN's ``trunk`` fields included). A numeric field not listed here is refused.
GENERALIZER_BOUNDS: dict[str, tuple[float, float]] = {
    # sizes: hidden units, components, experts, kernels/centres, neighbours, branches
    "hidden": (1, 512),
    "features": (1, 512),
    "mixing_hidden": (1, 512),
    "n_components": (1, 20),
    "n_experts": (1, 20),
    "n_centres": (1, 1000),
    "n_neighbors": (1, 1000),
    "n_branches": (1, 100),
    "branch_inputs": (1, 100),
    # work: optimizer steps, EM rounds, restarts, samples
    "n_steps": (1, 20_000),
    "loo_steps": (1, 20_000),
    "n_iterations": (1, 100),
    "n_restarts": (0, 20),
    "failure_buffer": (0, 100_000),
    "failure_every": (1, 100_000),
    "failure_samples": (0, 1_000),
    "history_every": (1, 100_000),
    "seed": (0, 2**63 - 1),
    # real-valued settings
    "variance": (0.0, 1e6),
    "learning_rate": (0.0, 1.0),
    "ridge": (0.0, 1e6),
    "bandwidth": (0.0, 1e6),
    "width": (0.0, 1e6),
    "C": (0.0, 1e6),
    "epsilon": (0.0, 1e6),
    "entropy_weight": (0.0, 1e6),
    "failure_weight": (0.0, 1e6),
    "failure_sigma": (0.0, 1e6),
    "failure_radius": (0.0, 1e6),
    "log_variance_range": (-50.0, 50.0),
}


def check_demonstration(name: str, times: np.ndarray, values: np.ndarray) -> None:
    """Raises ShapeError unless (n,) ``times`` [s] and (n, d) ``values`` lie within the limits."""
    if len(times) > MAX_DEMO_STEPS:
        raise ShapeError(f"{name} must have at most {MAX_DEMO_STEPS} samples, got {len(times)}")
    worst = float(np.max(np.abs(times))) if len(times) else 0.0
    if worst > MAX_ABS_TIME:
        raise ShapeError(
            f"{name} times must lie within [-{MAX_ABS_TIME:g}, {MAX_ABS_TIME:g}] s, got {worst:g}"
        )
    if len(times) >= 2:
        step = float(np.min(np.diff(times)))
        if 0 < step < MIN_TIME_STEP:
            raise ShapeError(
                f"{name} times must increase by at least {MIN_TIME_STEP:g} s per sample, got a step of {step:g} s"
            )
        duration = float(times[-1] - times[0])
        if duration > MAX_DURATION:
            raise ShapeError(f"{name} may last at most {MAX_DURATION:g} s, it lasts {duration:g} s")
    largest = float(np.max(np.abs(values))) if values.size else 0.0
    if largest > MAX_ABS_VALUE:
        raise ShapeError(
            f"{name} values must lie within [-{MAX_ABS_VALUE:g}, {MAX_ABS_VALUE:g}], got {largest:g}"
        )


def check_via_point(position: tuple[float, ...] | None, sigmas: Mapping[str, float]) -> None:
    """Raises ViaPointError unless a via-point's position [m] and tolerances lie within the limits."""
    if position is not None:
        largest = max((abs(v) for v in position), default=0.0)
        if largest > MAX_ABS_POSITION:
            raise ViaPointError(
                f"via-point position must lie within [-{MAX_ABS_POSITION:g}, {MAX_ABS_POSITION:g}] m, "
                f"got {largest:g}"
            )
    for name, sigma in sigmas.items():
        if not 0.0 <= sigma <= MAX_SIGMA:
            raise ViaPointError(f"via-point {name} must lie in [0, {MAX_SIGMA:g}], got {sigma:g}")


def check_output_size(n_steps: int, n_samples: int, dims: int) -> None:
    """Raises ConfigError when a trajectory of n_steps * (n_samples + 1) * dims numbers is too large."""
    numbers = n_steps * (n_samples + 1) * dims
    if numbers > MAX_OUTPUT_NUMBERS:
        raise ConfigError(
            f"n_steps * (n_samples + 1) * dims = {n_steps} * {n_samples + 1} * {dims} = {numbers} numbers; "
            f"one request may produce at most {MAX_OUTPUT_NUMBERS}"
        )


def check_generalizer_config(kind: str, config: Mapping[str, object], where: str = "config") -> None:
    """Raises ConfigError if a numeric field of a ``kind`` generalizer's config lies out of bounds."""
    for name, value in config.items():
        path = f"{where}.{name}"
        if isinstance(value, Mapping):
            check_generalizer_config(kind, value, path)
            continue
        numbers = value if isinstance(value, list | tuple) else [value]
        for number in numbers:
            if isinstance(number, bool) or not isinstance(number, int | float):
                continue
            if name not in GENERALIZER_BOUNDS:
                raise ConfigError(f"{path} of a {kind!r} generalizer is not a known numeric setting")
            low, high = GENERALIZER_BOUNDS[name]
            if not (math.isfinite(number) and low <= number <= high):
                raise ConfigError(
                    f"{path} of a {kind!r} generalizer must lie in [{low:g}, {high:g}], got {number!r}"
                )
