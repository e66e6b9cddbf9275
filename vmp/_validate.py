"""Validation helpers used at the engine's public boundary.

Arrays are checked once where they enter; inner code trusts them.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from vmp.exceptions import NonFiniteError, PhaseRangeError, ShapeError

_PHASE_TOLERANCE = 1e-12

#: A random generator, a seed, or None for fresh entropy.
SeedLike = np.random.Generator | int | None


def as_generator(rng: SeedLike) -> np.random.Generator:
    """A numpy Generator from a Generator (returned as is), a seed or None."""
    return rng if isinstance(rng, np.random.Generator) else np.random.default_rng(rng)


def finite_array(name: str, value: npt.ArrayLike, ndim: int | None = None) -> np.ndarray:
    """Return ``value`` as a float array, checking dimensionality and finiteness.

    Args:
        name: Name of the argument, used in error messages.
        value: Array-like input.
        ndim: Required number of dimensions, or None for any.

    Raises:
        ShapeError: If ``ndim`` is given and does not match.
        NonFiniteError: If any element is NaN or infinite.
    """
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as error:
        raise ShapeError(f"{name} must be a numeric array, got {type(value).__name__}") from error
    if ndim is not None and array.ndim != ndim:
        raise ShapeError(f"{name} must have {ndim} dimension(s), got shape {array.shape}")
    if not np.isfinite(array).all():
        bad = np.argwhere(~np.isfinite(array))[0]
        raise NonFiniteError(
            f"{name} must be finite, got {array[tuple(bad)]} at index {tuple(int(i) for i in bad)}"
        )
    return array


def vector(name: str, value: npt.ArrayLike, size: int) -> np.ndarray:
    """Return ``value`` as a finite float vector of shape ``(size,)``.

    A scalar is accepted when ``size`` is 1.
    """
    array = finite_array(name, value)
    if array.ndim == 0 and size == 1:
        array = array.reshape(1)
    if array.shape != (size,):
        raise ShapeError(f"{name} must have shape ({size},), got {array.shape}")
    return array


def phases(name: str, value: npt.ArrayLike, low: float = 0.0, high: float = 1.0) -> np.ndarray:
    """Return phases as a new 1-D float array inside ``[low, high]``.

    A scalar becomes an array of one element. Values within 1e-12 of a bound are clipped to it.

    Raises:
        PhaseRangeError: If a phase lies outside ``[low, high]``.
    """
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        array = finite_array(name, value)  # raises, naming the argument
    if array.ndim == 0:
        array = array.reshape(1)
    elif array.ndim != 1:
        raise ShapeError(f"{name} must be a scalar or a 1-D array, got shape {array.shape}")
    if not array.size:
        return array.copy()
    smallest, largest = float(array.min()), float(array.max())  # NaN and infinities reach both
    if not (math.isfinite(smallest) and math.isfinite(largest)):
        finite_array(name, array)  # raises, naming the first entry that is not finite
    if smallest < low - _PHASE_TOLERANCE or largest > high + _PHASE_TOLERANCE:
        offender = array[np.argmax((array < low - _PHASE_TOLERANCE) | (array > high + _PHASE_TOLERANCE))]
        raise PhaseRangeError(f"{name} must lie in [{low}, {high}], got {offender}")
    return np.clip(array, low, high) if smallest < low or largest > high else array.copy()


def phase(name: str, value: npt.ArrayLike, low: float = 0.0, high: float = 1.0) -> float:
    """One phase as a float inside ``[low, high]`` (within 1e-12 of a bound: clipped to it).

    Raises:
        PhaseRangeError: If it lies outside ``[low, high]``.
    """
    if isinstance(value, (float, int, np.floating, np.integer)) and not isinstance(value, bool):
        number = float(value)
        if math.isfinite(number) and low <= number <= high:
            return number
    return float(phases(name, value, low, high)[0])


def positive(name: str, value: float, allow_zero: bool = False) -> float:
    """Return ``value`` as a float, checking it is positive (or non-negative)."""
    from vmp.exceptions import ConfigError

    try:
        number = float(value)
    except (TypeError, ValueError) as error:
        raise ConfigError(f"{name} must be a number, got {value!r}") from error
    if not np.isfinite(number) or number < 0 or (number == 0 and not allow_zero):
        allowed = ">= 0" if allow_zero else "> 0"
        raise ConfigError(f"{name} must be finite and {allowed}, got {value!r}")
    return number


def choice(name: str, value: object, options: tuple[str, ...]) -> str:
    """Return ``value`` if it is one of ``options``, else raise ConfigError naming them."""
    from vmp.exceptions import ConfigError

    if value not in options:
        raise ConfigError(f"{name} must be one of {list(options)}, got {value!r}")
    return str(value)


def count(name: str, value: object, minimum: int = 1, maximum: int | None = None) -> int:
    """Return ``value`` as an int if it is an integer in [``minimum``, ``maximum``] (no upper
    bound for None; bools rejected)."""
    from vmp.exceptions import ConfigError

    number = int(value) if isinstance(value, (int, np.integer)) and not isinstance(value, bool) else None
    if number is None or number < minimum or (maximum is not None and number > maximum):
        allowed = f">= {minimum}" if maximum is None else f"in [{minimum}, {maximum}]"
        raise ConfigError(f"{name} must be an integer {allowed}, got {value!r}")
    return number
