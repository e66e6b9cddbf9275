"""Seeded, human-like 3-D wiping demonstrations (thesis sec. 5.1.1, fig. 5.2).

The thesis learns from a person's wiping recorded in the KIT motion database. These
demonstrations are *generated*, not recorded from a person: a periodic stroke (a circle, a
figure-eight or a zig-zag) on a tilted plane whose centre drifts slowly along a gently bent
path (the discrete part), with a slowly changing stroke size, a small jitter of the stroke
frequency, and isotropic measurement noise.

In plane coordinates (u, v) of the plane's orthonormal in-plane axes, with s = t / duration:

* discrete path c(s) = drift ((s - 1/2) d + 0.2 b sin(pi s) d_perp), d a random in-plane
  direction, b = +-1 the side it bends to;
* stroke phase theta(t) = 2 pi f t + (jitter f duration) sin(2 pi s + phi): the instantaneous
  frequency is f (1 + jitter cos(2 pi s + phi)), whose mean over the record is exactly f;
* stroke size a(s) = amplitude (1 + amplitude_change sin(2 pi s + phi_a));
* stroke: "circle" (a cos theta, 0.7 a sin theta) turned by a random angle; "figure_eight"
  (a sin theta, 0.5 a sin 2 theta) along d; "zigzag" a sin theta across d.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from vmp._validate import SeedLike, as_generator, choice, positive, vector
from vmp.exceptions import ConfigError

PATTERNS = ("circle", "figure_eight", "zigzag")


@dataclass(frozen=True, eq=False)
class WipingTruth:
    """What generated a wiping demonstration.

    Attributes:
        frequency: Mean stroke frequency in [Hz] (strokes per second).
        discrete: (n, 3) the drifting centre of the strokes in [m], without noise.
        normal: (3,) unit normal of the wiping plane (z component >= 0).
    """

    frequency: float
    discrete: np.ndarray
    normal: np.ndarray


def plane_axes(normal: np.ndarray) -> np.ndarray:
    """(2, 3) orthonormal in-plane axes u, v with (u, v, normal) right-handed, for a unit normal (3,)."""
    helper = np.eye(3)[int(np.argmin(np.abs(normal)))]
    u = np.cross(helper, normal)
    u /= np.linalg.norm(u)
    return np.stack([u, np.cross(normal, u)])


def wiping_demo(
    rng: SeedLike = None,
    duration: float = 20.0,
    rate: float = 100.0,
    frequency: float = 0.5,
    amplitude: float = 0.08,
    drift: float = 0.3,
    noise: float = 0.001,
    plane: tuple[npt.ArrayLike, npt.ArrayLike] | None = None,
    pattern: str = "circle",
    amplitude_change: float = 0.1,
    jitter: float = 0.01,
) -> tuple[np.ndarray, np.ndarray, WipingTruth]:
    """One generated wiping demonstration (not recorded from a person; see the module docstring).

    Args:
        rng: Generator or seed: drift direction and bend, stroke orientation, modulation
            phases, noise, and the plane when ``plane`` is None.
        duration: Length of the record in [s].
        rate: Sampling rate in [Hz].
        frequency: Mean stroke frequency f in [Hz].
        amplitude: Stroke size a in [m] (radius of the circle's long axis).
        drift: Distance in [m] the centre drifts over the record.
        noise: Standard deviation in [m] of the measurement noise on each coordinate.
        plane: (origin (3,) in [m], normal (3,), any length > 0), or None for a plane through
            (0.6, 0, 0.8) tilted 10-30 degrees from horizontal towards a random azimuth.
        pattern: "circle", "figure_eight" or "zigzag".
        amplitude_change: Relative change of the stroke size over the record, in [0, 1).
        jitter: Relative deviation of the instantaneous frequency, in [0, 1).

    Returns:
        t (n,) in [s] from 0, y (n, 3) positions in [m], and the :class:`WipingTruth`.

    Raises:
        ConfigError: A parameter out of range or an unknown pattern.
        ShapeError: ``plane`` vectors not of shape (3,).
    """
    generator = as_generator(rng)
    duration, rate = positive("duration", duration), positive("rate", rate)
    frequency, amplitude = positive("frequency", frequency), positive("amplitude", amplitude)
    drift, noise = positive("drift", drift, allow_zero=True), positive("noise", noise, allow_zero=True)
    choice("pattern", pattern, PATTERNS)
    for name, value in (("amplitude_change", amplitude_change), ("jitter", jitter)):
        if not 0.0 <= positive(name, value, allow_zero=True) < 1.0:
            raise ConfigError(f"{name} must lie in [0, 1), got {value!r}")
    n = round(duration * rate) + 1
    if n < 3:
        raise ConfigError(f"duration * rate must give at least 3 samples, got {n}")
    origin, normal = _plane(plane, generator)
    axes = plane_axes(normal)  # (2, 3)

    t = np.arange(n) / rate
    s = t / t[-1]
    heading = generator.uniform(0.0, 2.0 * np.pi)
    along = np.array([np.cos(heading), np.sin(heading)])
    across = np.array([-along[1], along[0]])
    bend = generator.choice([-1.0, 1.0])
    centre = drift * ((s - 0.5)[:, None] * along + (0.2 * bend * np.sin(np.pi * s))[:, None] * across)

    phi, phi_a, turn = generator.uniform(0.0, 2.0 * np.pi, 3)
    theta = 2.0 * np.pi * frequency * t + jitter * frequency * t[-1] * (
        np.sin(2.0 * np.pi * s + phi) - np.sin(phi)
    )
    size = amplitude * (1.0 + amplitude_change * np.sin(2.0 * np.pi * s + phi_a))
    if pattern == "circle":
        frame = np.array([[np.cos(turn), np.sin(turn)], [-np.sin(turn), np.cos(turn)]])
        stroke = np.column_stack([np.cos(theta), 0.7 * np.sin(theta)]) @ frame
    elif pattern == "figure_eight":
        stroke = np.sin(theta)[:, None] * along + (0.5 * np.sin(2.0 * theta))[:, None] * across
    else:
        stroke = np.sin(theta)[:, None] * across
    plane_xy = centre + size[:, None] * stroke  # (n, 2)

    discrete = origin + centre @ axes
    y = origin + plane_xy @ axes + noise * generator.standard_normal((n, 3))
    return t, y, WipingTruth(frequency, discrete, normal)


def _plane(
    plane: tuple[npt.ArrayLike, npt.ArrayLike] | None, rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray]:
    """Origin (3,) and unit normal (3,) with z >= 0, given or drawn."""
    if plane is None:
        tilt, azimuth = rng.uniform(np.radians(10.0), np.radians(30.0)), rng.uniform(0.0, 2.0 * np.pi)
        normal = np.array([np.sin(tilt) * np.cos(azimuth), np.sin(tilt) * np.sin(azimuth), np.cos(tilt)])
        return np.array([0.6, 0.0, 0.8]), normal
    if not isinstance(plane, (tuple, list)) or len(plane) != 2:
        raise ConfigError(f"plane must be an (origin, normal) pair, got {plane!r:.80}")
    origin, normal = vector("plane origin", plane[0], 3), vector("plane normal", plane[1], 3)
    length = float(np.linalg.norm(normal))
    if length == 0.0:
        raise ConfigError("plane normal must not be zero")
    normal = normal / length
    return origin, normal if normal[2] >= 0 else -normal
