"""Bad input raises a VmpError subclass whose message names the value and what is allowed."""

from __future__ import annotations

import numpy as np
import pytest

from vmp import (
    VMP,
    ConfigError,
    DemonstrationError,
    NonFiniteError,
    NotFittedError,
    PhaseRangeError,
    ShapeError,
    ViaPoint,
    ViaPointError,
    VmpError,
)


@pytest.fixture
def vmp(demos: list) -> VMP:
    return VMP(2, n_kernels=10).fit(demos)


def test_every_engine_error_is_a_vmp_error() -> None:
    for error in (
        ConfigError,
        DemonstrationError,
        NonFiniteError,
        NotFittedError,
        PhaseRangeError,
        ShapeError,
    ):
        assert issubclass(error, VmpError)


@pytest.mark.parametrize("x", [-0.1, 1.5, [0.2, 1.01]])
def test_phases_outside_unit_interval(vmp: VMP, x: object) -> None:
    with pytest.raises(PhaseRangeError, match=r"x must lie in \[0.0, 1.0\], got (-0.1|1.5|1.01)"):
        vmp.mean(x)  # type: ignore[arg-type]


def test_via_point_phase_outside_unit_interval() -> None:
    with pytest.raises(PhaseRangeError, match="via-point phase x must lie in"):
        ViaPoint(1.2, [0.0, 0.0])


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_values(vmp: VMP, bad: float) -> None:
    with pytest.raises(
        NonFiniteError, match=r"via-point y must be finite, got (nan|inf|-inf) at index \(1,\)"
    ):
        vmp.add_via_point(ViaPoint(0.5, [0.0, bad]))
    t = np.linspace(0, 1, 20)
    y = np.zeros((20, 2))
    y[3, 0] = bad
    with pytest.raises(NonFiniteError, match=r"demo 0 y must be finite.*index \(3, 0\)"):
        VMP(2).fit([(t, y)])


def test_wrong_shapes_and_dimension_counts(vmp: VMP) -> None:
    with pytest.raises(ShapeError, match="via-point y must have 2 dimension"):
        vmp.add_via_point(ViaPoint(0.5, [1.0, 2.0, 3.0]))
    with pytest.raises(ShapeError, match=r"goal must have shape \(2,\), got \(3,\)"):
        vmp.set_goal([1.0, 2.0, 3.0])
    t = np.linspace(0, 1, 20)
    with pytest.raises(ShapeError, match=r"demo 0 y must have shape \(n_steps, 2\), got \(20, 3\)"):
        VMP(2).fit([(t, np.zeros((20, 3)))])
    with pytest.raises(ShapeError, match="demo 1: t has 20 samples but y has 19"):
        VMP(2).fit([(t, np.zeros((20, 2))), (t, np.zeros((19, 2)))])


def test_bad_demonstrations() -> None:
    with pytest.raises(DemonstrationError, match="at least 2 samples, got 1"):
        VMP(1).fit([(np.array([0.0]), np.array([[1.0]]))])
    with pytest.raises(DemonstrationError, match=r"strictly increasing, got t\[1\]=0.5 then t\[2\]=0.5"):
        VMP(1).fit([(np.array([0.0, 0.5, 0.5]), np.zeros((3, 1)))])
    with pytest.raises(DemonstrationError, match="at least one"):
        VMP(1).fit([])
    with pytest.raises(DemonstrationError, match=r"wrap a single demo as \[\(t, y\)\]"):
        VMP(1).fit((np.linspace(0, 1, 5), np.zeros((5, 1))))  # type: ignore[arg-type]


def test_conditioning_before_fitting() -> None:
    vmp = VMP(2)
    with pytest.raises(NotFittedError, match="conditioning needs a learned distribution: call fit"):
        vmp.add_via_point(ViaPoint(0.5, [0.0, 0.0]), mode="conditioning")
    with pytest.raises(NotFittedError, match="no start: call fit"):
        vmp.mean([0.5])


def test_conditioning_where_there_is_no_variance(one_demo: list) -> None:
    vmp = VMP(2).fit(one_demo)
    before = vmp.mean(np.linspace(1, 0, 11))
    with pytest.raises(ViaPointError, match="no variance there"):
        vmp.add_via_point(ViaPoint(0.5, [3.0, 3.0]), mode="conditioning")
    assert vmp.via_points == []  # a rejected via-point changes nothing
    np.testing.assert_array_equal(vmp.mean(np.linspace(1, 0, 11)), before)
    assert vmp.add_via_point(ViaPoint(0.5, [3.0, 3.0])) == "elementary"  # auto routes it


def test_bad_configuration() -> None:
    with pytest.raises(
        ConfigError, match=r"elementary must be one of \['linear', 'minjerk', 'optimized', 'zero'\]"
    ):
        VMP(2, elementary="spline")
    with pytest.raises(ConfigError, match="n_kernels must be an integer >= 1, got 0"):
        VMP(2, n_kernels=0)
    with pytest.raises(ConfigError, match="n_dims must be an integer >= 1, got -1"):
        VMP(-1)
    with pytest.raises(ConfigError, match="regularization must be finite and >= 0, got -1"):
        VMP(2, regularization=-1)
    with pytest.raises(ConfigError, match="duration must be finite and > 0, got 0"):
        VMP(2, duration=0)
    with pytest.raises(
        ConfigError, match=r"via-point mode must be one of \['auto', 'elementary', 'conditioning'\]"
    ):
        VMP(2).add_via_point(ViaPoint(0.5, [0, 0]), mode="magic")
    with pytest.raises(ConfigError, match="via-point sigma must be >= 0"):
        ViaPoint(0.5, [0.0, 0.0], sigma=-1.0)
    with pytest.raises(ConfigError, match="derivative order must be 0, 1 or 2, got 3"):
        VMP(1).fit([(np.linspace(0, 1, 9), np.zeros(9))]).mean([0.5], order=3)


def test_start_and_goal_are_never_conditioned(vmp: VMP) -> None:
    with pytest.raises(ViaPointError, match="always go through the elementary trajectory"):
        vmp.add_via_point(ViaPoint(0.0, [1.0, 1.0]), mode="conditioning")


def test_removing_a_missing_via_point(vmp: VMP) -> None:
    with pytest.raises(ViaPointError, match=r"no via-point at phase 0\.3"):
        vmp.remove_via_point(0.3)


def test_linear_elementary_cannot_fix_velocities(vmp: VMP) -> None:
    line = VMP(2, elementary="linear").fit([(np.linspace(0, 1, 30), np.zeros((30, 2)))])
    with pytest.raises(ConfigError, match="'linear' elementary trajectory cannot fix velocities"):
        line.add_via_point(ViaPoint(0.5, [1.0, 1.0], phase_velocity=[0.0, 0.0]))
