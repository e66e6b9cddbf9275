"""Tests of the wiping generator and the leader/follower wiping decomposition (thesis sec. 5.1.1)."""

from __future__ import annotations

import numpy as np
import pytest

from vmp.datasets.wiping import PATTERNS, plane_axes, wiping_demo
from vmp.exceptions import ConfigError, DemonstrationError, NonFiniteError, ShapeError
from vmp.wiping import decompose

SEEDS = (0, 1, 2)


def angle_between_normals(a: np.ndarray, b: np.ndarray) -> float:
    """Angle in [deg] between two plane normals (sign-free)."""
    return float(np.degrees(np.arccos(min(1.0, abs(float(a @ b))))))


def test_generator_is_seeded_and_lies_on_its_plane() -> None:
    t, y, truth = wiping_demo(3)
    _, y2, truth2 = wiping_demo(3)
    np.testing.assert_array_equal(y, y2)
    np.testing.assert_array_equal(truth.discrete, truth2.discrete)
    assert not np.array_equal(y, wiping_demo(4)[1])
    assert t.shape == (2001,) and y.shape == (2001, 3) and truth.discrete.shape == (2001, 3)
    assert t[0] == 0.0 and t[-1] == pytest.approx(20.0) and truth.frequency == 0.5
    assert np.linalg.norm(truth.normal) == pytest.approx(1.0) and truth.normal[2] >= 0
    origin = np.array([0.1, 0.2, 0.3])
    t, y, truth = wiping_demo(3, plane=(origin, [0.0, -2.0, -2.0]), noise=0.0, pattern="zigzag")
    np.testing.assert_allclose(truth.normal, [0.0, np.sqrt(0.5), np.sqrt(0.5)])  # flipped up, unit
    np.testing.assert_allclose((y - origin) @ truth.normal, 0.0, atol=1e-15)
    np.testing.assert_allclose((truth.discrete - origin) @ truth.normal, 0.0, atol=1e-15)
    axes = plane_axes(truth.normal)
    np.testing.assert_allclose(axes @ axes.T, np.eye(2), atol=1e-15)
    np.testing.assert_allclose(np.cross(axes[0], axes[1]), truth.normal, atol=1e-15)


def test_generator_rejects_bad_parameters() -> None:
    with pytest.raises(
        ConfigError, match=r"pattern must be one of \['circle', 'figure_eight', 'zigzag'\], got 'spiral'"
    ):
        wiping_demo(0, pattern="spiral")
    with pytest.raises(ConfigError, match=r"jitter must lie in \[0, 1\), got 1.0"):
        wiping_demo(0, jitter=1.0)
    with pytest.raises(ConfigError, match=r"frequency must be finite and > 0, got -0.5"):
        wiping_demo(0, frequency=-0.5)
    with pytest.raises(ConfigError, match="plane normal must not be zero"):
        wiping_demo(0, plane=([0, 0, 0], [0, 0, 0]))
    with pytest.raises(ShapeError, match=r"plane origin must have shape \(3,\), got \(2,\)"):
        wiping_demo(0, plane=([0, 0], [0, 0, 1]))
    with pytest.raises(ConfigError, match="at least 3 samples"):
        wiping_demo(0, duration=0.01)


@pytest.mark.parametrize("pattern", PATTERNS)
@pytest.mark.parametrize("seed", SEEDS)
def test_recovers_frequency_plane_and_discrete_path(pattern: str, seed: int) -> None:
    """Measured on seeds 0-4: frequency within 0.54%, normal within 0.1 deg, discrete path 0.4-0.85 mm RMS.

    The frequency error comes from the generator's 1% frequency jitter (without it: < 0.005%).
    """
    t, y, truth = wiping_demo(seed, pattern=pattern)
    result = decompose(t, y)
    assert abs(result.frequency / truth.frequency - 1.0) < 0.02
    assert angle_between_normals(result.normal, truth.normal) < 2.0
    assert result.window == pytest.approx(1.0 / truth.frequency, rel=0.02)
    discrete_rms = np.sqrt(np.mean(np.sum((result.discrete(t) - truth.discrete) ** 2, axis=1)))
    assert discrete_rms < 1.5e-3
    np.testing.assert_allclose(result.basis @ result.basis.T, np.eye(2), atol=1e-12)
    np.testing.assert_allclose(np.cross(*result.basis), result.normal, atol=1e-12)


@pytest.mark.parametrize("pattern", PATTERNS)
def test_reproduction_error(pattern: str) -> None:
    """RMS 3-D reproduction error, measured on seeds 0-4: circle 6.7-7.3 mm, figure-eight 7.1-7.5 mm,
    zigzag 5.8-5.9 mm (1.7 mm of it is the 1 mm noise per axis; the rest the demonstration's
    +-10% stroke size change and +-1% frequency jitter, which one averaged period cannot follow).
    Bound: 11 mm, 1.5x the largest. Without noise, size change and jitter: 0.17 mm (bound 0.25 mm).
    """
    for seed in SEEDS:
        t, y, _ = wiping_demo(seed, pattern=pattern)
        result = decompose(t, y)
        assert result.reproduction_error < 11e-3
        rms = np.sqrt(np.mean(np.sum((result.reproduce(t) - y) ** 2, axis=1)))
        assert result.reproduction_error == pytest.approx(rms)
    t, y, _ = wiping_demo(0, pattern=pattern, noise=0.0, amplitude_change=0.0, jitter=0.0)
    assert decompose(t, y).reproduction_error < 0.25e-3


def test_irregular_sampling_and_a_given_window() -> None:
    t, y, truth = wiping_demo(1)
    keep = np.sort(np.random.default_rng(0).choice(t.size, 1500, replace=False))
    result = decompose(t[keep], y[keep], window=2.0)
    assert result.window == 2.0
    assert abs(result.frequency / truth.frequency - 1.0) < 0.02
    assert result.coords.shape == (1500, 2) and result.discrete_path.shape == (1500, 2)
    assert result.reproduction_error < 11e-3


def test_temporal_factor_ratio_scales_the_number_of_strokes() -> None:
    t, y, truth = wiping_demo(2, pattern="circle")
    result = decompose(t, y)
    np.testing.assert_array_equal(result.pattern(t, 1.0), result.reproduce(t))
    for ratio in (0.5, 1.0, 2.0, 3.0):
        motion = result.pattern(t, ratio)
        stroke = (motion - result.discrete(t)) @ result.basis[0]  # the follower's part along u
        crossings = np.count_nonzero(np.diff(np.sign(stroke - stroke.mean())) != 0)
        cycles = truth.frequency * (t[-1] - t[0]) / ratio  # 20, 10, 5, 3.3 strokes in 20 s
        assert abs(crossings - 2 * cycles) <= 1, (ratio, crossings)
    # The leader keeps its own clock and holds its goal after the record.
    np.testing.assert_allclose(
        result.discrete([t[-1], t[-1] + 5.0]), result.discrete([t[-1]] * 2), atol=1e-12
    )


def test_decompose_rejects_bad_input() -> None:
    t, y, _ = wiping_demo(0)
    with pytest.raises(ShapeError, match=r"y must have shape \(2001, 3\) to match t, got \(2001, 2\)"):
        decompose(t, y[:, :2])
    with pytest.raises(ShapeError, match=r"y must have shape \(2001, 3\) to match t, got \(2000, 3\)"):
        decompose(t, y[1:])
    with pytest.raises(
        DemonstrationError, match=r"t must increase strictly, got t\[4\]=0.04 then t\[5\]=0.04"
    ):
        decompose(np.r_[t[:5], t[4:-1]], y)
    bad = y.copy()
    bad[7, 1] = np.nan
    with pytest.raises(NonFiniteError, match=r"y must be finite, got nan at index \(7, 1\)"):
        decompose(t, bad)
    with pytest.raises(DemonstrationError, match="need at least 2"):
        decompose(t[:300], y[:300])  # 1.5 periods
    with pytest.raises(DemonstrationError, match="no periodic motion"):
        decompose(t, np.outer(t, [0.1, 0.2, 0.0]))
    with pytest.raises(ConfigError, match=r"window must be at most half the record \(10 s\), got 12.0"):
        decompose(t, y, window=12.0)
    with pytest.raises(ConfigError, match="n_kernels must be an integer >= 1, got 0"):
        decompose(t, y, n_kernels=0)
    result = decompose(t, y)
    with pytest.raises(ConfigError, match=r"ratio must be finite and > 0, got 0.0"):
        result.pattern(t, 0.0)
    with pytest.raises(ShapeError, match=r"t must be a scalar or a 1-D array, got shape \(2, 2\)"):
        result.reproduce(np.zeros((2, 2)))
