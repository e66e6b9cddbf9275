"""Tests of the periodic VMP (thesis eq. 5.5) and the FFT period estimate."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from vmp.exceptions import (
    ConfigError,
    DemonstrationError,
    NonFiniteError,
    NotFittedError,
    SerializationError,
    ShapeError,
    ViaPointError,
)
from vmp.periodic import PeriodicVMP, estimate_period
from vmp.viapoint import ViaPoint

PERIOD = 1.7  # [s]
CENTRE = np.array([0.4, -1.0])


def pattern(x: np.ndarray, a: float = 1.0, b: float = 0.3, c: float = 1.0, d: float = 0.0) -> np.ndarray:
    """(n, 2) smooth periodic pattern with harmonics up to the third, at angles x (n,)."""
    first = a * np.sin(x) + b * np.sin(2 * x + 1) + 0.1 * np.cos(3 * x)
    second = c * (0.5 * np.cos(x) + 0.2 * np.sin(2 * x)) + d * np.sin(x)
    return CENTRE + np.column_stack([first, second])


def demos(n: int = 8, seed: int = 1) -> tuple[list[tuple[np.ndarray, np.ndarray]], list[np.ndarray]]:
    """n demos of varying shape, length (1.5-3 periods) and irregular time stamps."""
    rng = np.random.default_rng(seed)
    data, params = [], []
    for _ in range(n):
        t = np.sort(rng.uniform(0.0, rng.uniform(1.5, 3.0) * PERIOD, 300))
        t[0] = 0.0
        params.append(rng.uniform([0.7, 0.0, 0.7, -0.3], [1.3, 0.5, 1.3, 0.3]))
        data.append((t + 5.0, pattern(2 * np.pi * t / PERIOD, *params[-1])))  # own clock
    return data, params


@pytest.fixture
def model() -> PeriodicVMP:
    return PeriodicVMP().fit(demos()[0], period=PERIOD)


def test_reproduces_one_demonstration() -> None:
    t = np.linspace(0.0, 3 * PERIOD, 400)
    y = pattern(2 * np.pi * t / PERIOD)
    vmp = PeriodicVMP().fit([(t, y)], period=PERIOD)
    # Model error of 20 kernels for this 3-harmonic pattern: about 1.1e-6 (amplitude ~1).
    assert np.max(np.abs(vmp.mean_at_time(t) - y)) < 5e-6
    np.testing.assert_allclose(vmp.anchor, y.mean(axis=0))
    assert np.all(vmp.std(np.linspace(-10, 10, 50)) == 0.0)
    draws = vmp.sample(vmp.phase(t[:7]), 3, np.random.default_rng(0))
    np.testing.assert_allclose(draws, np.tile(vmp.mean(vmp.phase(t[:7])), (3, 1, 1)), rtol=0, atol=1e-14)


def test_mean_and_std_match_the_demonstrations(model: PeriodicVMP) -> None:
    x = np.linspace(-7.0, 20.0, 61)  # any real phase
    curves = np.array([pattern(x, *p) for p in demos()[1]])  # (M, n, 2)
    np.testing.assert_allclose(model.mean(x), curves.mean(axis=0), atol=5e-6)  # measured 1e-6
    np.testing.assert_allclose(model.std(x), curves.std(axis=0), atol=5e-6)  # 1/M covariance
    draws = model.sample(x, 4000, np.random.default_rng(3))
    assert draws.shape == (4000, 61, 2)
    np.testing.assert_allclose(draws.std(axis=0), model.std(x), atol=0.01)


def test_estimates_the_period_of_a_noisy_drifting_signal() -> None:
    rng = np.random.default_rng(7)
    t = np.sort(rng.uniform(0.0, 5 * PERIOD, 500))  # irregular stamps, 5 periods
    y = pattern(2 * np.pi * t / PERIOD + 0.8) + np.outer(t, [0.3, -0.2]) + 0.03 * t[:, None] ** 2
    y += rng.normal(0.0, 0.1, y.shape)
    assert abs(estimate_period(t, y) / PERIOD - 1) < 0.005  # measured 0.11 %
    vmp = PeriodicVMP().fit([(t, y)])
    assert vmp.estimated_period == vmp.period == estimate_period(t, y)


def test_period_of_a_figure_eight_is_not_its_dominant_harmonic() -> None:
    t = np.linspace(0.0, 4 * PERIOD, 600)
    x = 2 * np.pi * t / PERIOD
    y = np.column_stack([0.3 * np.sin(x), np.sin(2 * x)])  # the y-axis swing dominates the FFT
    assert abs(estimate_period(t, y) / PERIOD - 1) < 0.005


def test_amplitude_scales_the_offset_around_the_anchor(model: PeriodicVMP) -> None:
    x = np.linspace(0.0, 9.0, 31)
    offset, spread = model.mean(x) - model.anchor, model.std(x)
    model.set_amplitude(2.5)
    np.testing.assert_allclose(model.mean(x) - model.anchor, 2.5 * offset, rtol=1e-13, atol=1e-15)
    np.testing.assert_allclose(model.std(x), 2.5 * spread, rtol=1e-13)
    model.set_amplitude([0.5, 0.0])
    model.set_anchor([3.0, 4.0])
    np.testing.assert_allclose(model.mean(x) - [3.0, 4.0], [0.5, 0.0] * offset, rtol=1e-13, atol=1e-15)


def test_period_scales_time_derivatives_by_the_exact_factor(model: PeriodicVMP) -> None:
    t = np.linspace(0.0, 4.0, 23)
    before = [model.mean_at_time(t, order) for order in (0, 1, 2)]
    model.set_period(2 * PERIOD)  # half the speed
    for order in (0, 1, 2):
        np.testing.assert_allclose(model.mean_at_time(2 * t, order), before[order] / 2**order, rtol=1e-13)
    model.set_phase_offset(1.2)
    np.testing.assert_allclose(model.phase(t), 1.2 + np.pi * t / PERIOD, rtol=1e-15)


def test_continuous_across_the_wrap(model: PeriodicVMP) -> None:
    x = np.array([0.0, 1e-9, 2.0, np.pi, 2 * np.pi - 1e-9])
    for order in (0, 1, 2):
        for turns in (1, 2, -3):
            shifted = model.mean(x + 2 * np.pi * turns, order)
            np.testing.assert_allclose(shifted, model.mean(x, order), rtol=0, atol=1e-12)


def test_derivatives_match_finite_differences(model: PeriodicVMP) -> None:
    x, step = np.linspace(-1.0, 8.0, 37), 1e-5
    d1 = (model.mean(x + step) - model.mean(x - step)) / (2 * step)
    d2 = (model.mean(x + step, 1) - model.mean(x - step, 1)) / (2 * step)
    np.testing.assert_allclose(model.mean(x, 1), d1, atol=1e-7)
    np.testing.assert_allclose(model.mean(x, 2), d2, atol=1e-6)
    t = np.linspace(0.0, 3.0, 19)
    velocity = (model.mean_at_time(t + step) - model.mean_at_time(t - step)) / (2 * step)
    np.testing.assert_allclose(model.mean_at_time(t, 1), velocity, atol=1e-6)


def test_via_points_are_met_in_every_period(model: PeriodicVMP) -> None:
    targets = {0.3: np.array([1.5, -0.6]), 0.8: np.array([0.2, -1.4])}
    for fraction, y in targets.items():
        model.add_via_point(ViaPoint(fraction, y))
    model.set_anchor([0.5, -0.9])  # via-points are absolute: they stay met
    model.set_amplitude(1.3)
    for fraction, y in targets.items():
        x = 2 * np.pi * (fraction + np.array([0, 1, 4, -2]))
        np.testing.assert_allclose(model.mean(x), np.tile(y, (4, 1)), atol=1e-9)
        assert np.max(model.std(x)) < 1e-6
        np.testing.assert_allclose(
            model.sample(x, 5, np.random.default_rng(0)), np.tile(y, (5, 4, 1)), atol=1e-6
        )
    model.add_via_point(ViaPoint(0.3, [1.0, -1.0]))  # same place: replaces
    assert len(model.via_points) == 2
    np.testing.assert_allclose(model.mean(0.6 * np.pi), [[1.0, -1.0]], atol=1e-9)
    model.remove_via_point(0.8)
    assert [p.x for p in model.via_points] == [0.3]
    model.clear_via_points()
    assert model.via_points == ()


def test_clearing_via_points_restores_the_prior_exactly(model: PeriodicVMP) -> None:
    x = np.linspace(0, 7, 20)
    prior, spread = model.mean(x), model.std(x)
    model.add_via_point(ViaPoint(0.0, [1.5, -0.6]))
    target = np.array([2.0, 0.5])
    model.add_via_point(ViaPoint(1.0, target, sigma=0.1))  # 1.0 is the same point as 0.0: replaces
    assert len(model.via_points) == 1
    soft, soft_spread = model.mean(0.0)[0], model.std(0.0)[0]
    assert np.linalg.norm(soft - target) < np.linalg.norm(prior[0] - target)  # pulled, not met
    assert np.all(soft_spread < spread[0]) and np.all(soft_spread > 0.0)
    model.clear_via_points()
    assert np.array_equal(model.mean(x), prior) and np.array_equal(model.std(x), spread)


def test_one_demonstration_cannot_be_conditioned() -> None:
    t = np.linspace(0.0, 2 * PERIOD, 200)
    vmp = PeriodicVMP().fit([(t, pattern(2 * np.pi * t / PERIOD))], period=PERIOD)
    with pytest.raises(ViaPointError, match="no variance"):
        vmp.add_via_point(ViaPoint(0.25, [3.0, 3.0]))
    assert vmp.via_points == ()


def test_serialization_is_bit_for_bit(model: PeriodicVMP, tmp_path: Path) -> None:
    model.add_via_point(ViaPoint(0.4, [1.1, -0.8], sigma=[0.0, 0.05]))
    model.set_amplitude([1.2, 0.7])
    model.set_period(2.3)
    model.set_phase_offset(0.3)
    data = model.to_dict()
    json.dumps(data)  # plain types only
    model.save(tmp_path / "periodic.npz")
    x, t = np.linspace(-4, 15, 41), np.linspace(0, 5, 17)
    for copy in (PeriodicVMP.from_dict(data), PeriodicVMP.load(tmp_path / "periodic.npz")):
        assert copy.to_dict() == data
        for order in (0, 1, 2):
            assert np.array_equal(copy.mean(x, order), model.mean(x, order))
            assert np.array_equal(copy.mean_at_time(t, order), model.mean_at_time(t, order))
        assert np.array_equal(copy.std(x), model.std(x))
        rng_a, rng_b = np.random.default_rng(5), np.random.default_rng(5)
        assert np.array_equal(copy.sample(x, 3, rng_a), model.sample(x, 3, rng_b))


def test_estimated_period_survives_serialization() -> None:
    t = np.linspace(0.0, 4 * PERIOD, 500)
    vmp = PeriodicVMP().fit([(t, pattern(2 * np.pi * t / PERIOD))])
    assert PeriodicVMP.from_dict(vmp.to_dict()).estimated_period == vmp.estimated_period


def test_bad_stored_models_are_rejected(model: PeriodicVMP, tmp_path: Path) -> None:
    with pytest.raises(SerializationError, match="version"):
        PeriodicVMP.from_dict({**model.to_dict(), "version": 99})
    data = model.to_dict()
    del data["cov"]
    with pytest.raises(SerializationError, match="incomplete"):
        PeriodicVMP.from_dict(data)
    with pytest.raises(SerializationError, match="shapes"):
        PeriodicVMP.from_dict({**model.to_dict(), "mean": [0.0, 1.0]})
    np.savez(tmp_path / "other.npz", a=np.zeros(3))
    with pytest.raises(SerializationError, match="no periodic VMP config"):
        PeriodicVMP.load(tmp_path / "other.npz")
    (tmp_path / "text.npz").write_text("not numpy")
    with pytest.raises(SerializationError, match=r"not an \.npz file"):
        PeriodicVMP.load(tmp_path / "text.npz")
    with pytest.raises(SerializationError, match="estimated_period must be finite and > 0"):
        PeriodicVMP.from_dict({**model.to_dict(), "estimated_period": -2.0})


def test_used_before_fit() -> None:
    vmp = PeriodicVMP()
    for call in (lambda: vmp.mean(0.0), vmp.to_dict, lambda: vmp.set_period(1.0), lambda: vmp.n_dims):
        with pytest.raises(NotFittedError, match="call fit"):
            call()


@pytest.mark.parametrize(
    ("demo", "error", "message"),
    [
        ((np.array([0.0]), np.zeros((1, 2))), DemonstrationError, "at least 2 samples, got 1"),
        ((np.array([0.0, 1.0, 1.0]), np.zeros((3, 2))), DemonstrationError, r"increase strictly, got t\[1\]"),
        ((np.array([0.0, 1.0, 2.0]), np.zeros((4, 2))), ShapeError, r"shape \(3, n_dims\)"),
        ((np.array([0.0, 1.0]), np.array([[0.0, np.nan], [0.0, 0.0]])), NonFiniteError, "nan at index"),
        ((np.zeros((2, 2)), np.zeros((2, 2))), ShapeError, "must have 1 dimension"),
    ],
)
def test_bad_demonstrations(
    demo: tuple[np.ndarray, np.ndarray], error: type[Exception], message: str
) -> None:
    with pytest.raises(error, match=message):
        PeriodicVMP().fit([demo], period=1.0)


def test_bad_arguments(model: PeriodicVMP) -> None:
    t = np.linspace(0, 3, 50)
    with pytest.raises(DemonstrationError, match="non-empty list of"):
        PeriodicVMP().fit([], period=1.0)
    with pytest.raises(DemonstrationError, match="non-empty list of"):
        PeriodicVMP().fit((t, np.sin(t)), period=1.0)  # type: ignore[arg-type]
    with pytest.raises(ShapeError, match="demo 1 has 1 dimensions, demo 0 has 2"):
        PeriodicVMP().fit([(t, np.zeros((50, 2))), (t, np.zeros(50))], period=1.0)
    with pytest.raises(DemonstrationError, match="no periodic motion"):
        PeriodicVMP().fit([(t, np.ones((50, 2)))])
    with pytest.raises(ConfigError, match=r"period must be finite and > 0, got -1"):
        PeriodicVMP().fit(demos()[0], period=-1)
    with pytest.raises(ConfigError, match="period must be finite and > 0, got 0"):
        model.set_period(0)
    with pytest.raises(ConfigError, match="ridge must be finite and >= 0"):
        PeriodicVMP(ridge=-1.0)
    with pytest.raises(ConfigError, match="CosineExponentialBasis"):
        PeriodicVMP(basis="wide")  # type: ignore[arg-type]
    with pytest.raises(NonFiniteError, match="x must be finite, got nan"):
        model.mean([0.0, np.nan])
    with pytest.raises(ShapeError, match="x must be a scalar or a 1-D array"):
        model.std(np.zeros((2, 2)))
    with pytest.raises(ConfigError, match="derivative order must be 0, 1 or 2, got 3"):
        model.mean(0.0, order=3)
    with pytest.raises(NonFiniteError, match="t must be finite, got inf"):
        model.mean_at_time(np.inf)
    with pytest.raises(ShapeError, match=r"anchor g must have shape \(2,\)"):
        model.set_anchor([1.0, 2.0, 3.0])
    with pytest.raises(ConfigError, match="amplitude r must be >= 0"):
        model.set_amplitude(-1.0)
    with pytest.raises(ShapeError, match=r"amplitude r must have shape \(2,\)"):
        model.set_amplitude([1.0, 2.0, 3.0])
    with pytest.raises(NonFiniteError, match="phase offset x0 must be finite"):
        model.set_phase_offset(np.nan)
    with pytest.raises(ConfigError, match="n must be an integer >= 1, got 0"):
        model.sample(0.0, 0, np.random.default_rng())
    with pytest.raises(ConfigError, match=r"rng must be a numpy\.random\.Generator, got int"):
        model.sample(0.0, 2, 42)  # type: ignore[arg-type]
    with pytest.raises(ShapeError, match="via-point y must have 2 dimensions, got 3"):
        model.add_via_point(ViaPoint(0.5, [1.0, 2.0, 3.0]))
    with pytest.raises(ViaPointError, match="not its phase derivatives"):
        model.add_via_point(ViaPoint(0.5, [1.0, 2.0], phase_velocity=np.zeros(2)))
    with pytest.raises(ViaPointError, match=r"no via-point at x=0.5; via-points at \[\]"):
        model.remove_via_point(0.5)
    with pytest.raises(ViaPointError, match="must be a ViaPoint, got tuple"):
        model.add_via_point((0.5, [1.0, 2.0]))  # type: ignore[arg-type]
