"""Exception hierarchy of the engine.

Every error the engine raises on bad input is a :class:`VmpError`; the subclasses say which
kind of input was wrong, and each message names the offending value and what is allowed.
The studio maps them to HTTP 4xx responses in one place.
"""

from __future__ import annotations


class VmpError(Exception):
    """Base class of all engine errors."""


class ShapeError(VmpError, ValueError):
    """An array has the wrong shape or dimension count."""


class NonFiniteError(VmpError, ValueError):
    """An array holds NaN or infinite values."""


class PhaseRangeError(VmpError, ValueError):
    """A phase value lies outside the allowed interval."""


class ConfigError(VmpError, ValueError):
    """A configuration parameter is out of its valid range or not one of the options."""


class DemonstrationError(VmpError, ValueError):
    """A demonstration cannot be learned from (too short, non-increasing time, ...)."""


class NotFittedError(VmpError, RuntimeError):
    """A model was used before it was fitted."""


class ViaPointError(VmpError, ValueError):
    """A via-point cannot be inserted, found or met."""


class QuaternionError(VmpError, ValueError):
    """A quaternion is not of unit norm or not of shape (4,) in (w, x, y, z) order."""


class SerializationError(VmpError, ValueError):
    """A stored model cannot be read back (missing keys, wrong version)."""
