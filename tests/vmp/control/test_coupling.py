"""The force coupling term c(s) (eq. 5.6-5.9) and its incremental learning (eq. 2.19-2.22)."""

from __future__ import annotations

import numpy as np
import pytest

from vmp import ConfigError, NonFiniteError, ShapeError
from vmp.control import ForceCoupling
from vmp.control.coupling import SurfaceKernels
from vmp.lwr import IncrementalLWR

K_ENV = 2000.0  # environment stiffness [N/m]
F_TARGET = 10.0  # desired normal force [N]
DT = 0.01  # control step [s]
PERIOD = 2.0  # wiping period [s]
RADIUS = 0.1  # circle radius [m]


def surface(s: np.ndarray) -> float:
    """Height of a tilted, wavy board along its normal at s [m] (millimetres of relief)."""
    return 0.05 * s[0] + 0.03 * s[1] + 0.004 * np.sin(25 * s[0]) * np.cos(20 * s[1])


def wipe(coupling: ForceCoupling | None, n_periods: int = 6) -> np.ndarray:
    """RMS force error [N] per period of a circular wiping under a PI force controller.

    1-D contact along the normal: F = K_ENV * max(offset - surface(s), 0). The PI controller
    turns the last force error into an offset u (Kp K_ENV = 0.5, Ki K_ENV = 20 / s); the
    commanded normal offset is c(s) + u, and u is fed back into the coupling every step.
    """
    kp, ki = 0.5 / K_ENV, 20.0 / K_ENV
    integral, error = 0.0, F_TARGET
    rms = []
    steps = round(PERIOD / DT)
    for period in range(n_periods):
        errors = []
        for i in range(steps):
            angle = 2 * np.pi * (period * steps + i) * DT / PERIOD
            s = RADIUS * np.array([np.cos(angle), np.sin(angle)])
            u = kp * error + integral
            c = 0.0 if coupling is None else float(coupling(s)[0])
            force = K_ENV * max(c + u - surface(s), 0.0)
            error = F_TARGET - force
            integral += ki * error * DT
            errors.append(error)
            if coupling is not None:
                coupling.update(s, u)
        rms.append(float(np.sqrt(np.mean(np.square(errors)))))
    return np.array(rms)


def board_coupling() -> ForceCoupling:
    return ForceCoupling(low=(-0.15, -0.15), high=(0.15, 0.15), n_per_axis=13)


def test_coupling_reduces_the_force_error_over_the_periods() -> None:
    # measured: with coupling 1.56, 0.44, 0.35, 0.34, 0.33, 0.33 N; without 2.72, then 1.74 N
    coupled, uncoupled = wipe(board_coupling()), wipe(None)
    assert coupled[4] < 0.3 * coupled[0]
    assert np.all(np.diff(coupled[:4]) < 0)
    assert uncoupled[1:] == pytest.approx(uncoupled[1], rel=0.02)  # the controller's own level
    assert coupled[4] < 0.3 * uncoupled[4]


def test_kernels_follow_eq_5_9() -> None:
    coupling = ForceCoupling(low=(0.0, 0.0), high=(1.0, 2.0), n_per_axis=(2, 3), h=3.0)
    s = np.array([0.3, 0.4])
    corners = [(x, y) for x in (0.0, 1.0) for y in (0.0, 1.0, 2.0)]
    expected = [np.exp(-3.0 * np.hypot(0.3 - x, 0.4 - y)) for x, y in corners]
    assert coupling.centres.tolist() == [list(c) for c in corners]
    assert coupling.kernels(s)[0] == pytest.approx(expected, rel=1e-12)


def test_default_h_is_two_over_the_larger_spacing() -> None:
    coupling = ForceCoupling(low=(0.0, 0.0), high=(1.0, 0.5), n_per_axis=(5, 3))
    assert coupling.h == pytest.approx(2.0 / 0.25)
    assert coupling.n_kernels == 15


def test_one_update_follows_eq_2_19_and_the_offset_eq_5_8() -> None:
    coupling = ForceCoupling(low=(0.0, 0.0), high=(1.0, 1.0), n_per_axis=2, h=2.0, prior=1.0)
    s = np.array([0.2, 0.1])
    psi = coupling.kernels(s)[0]
    coupling.update(s, 0.01)  # c(s) = 0 before, so the target is the controller's offset
    weights = psi / (1.0 + psi) * 0.01  # eq. 2.19 with P_0 = 1: w = 0 + psi P_1 (f - 0)
    assert coupling.weights == pytest.approx(weights, rel=1e-12)
    assert coupling.kernel_mass == pytest.approx(1.0 + psi, rel=1e-12)
    query = np.array([[0.5, 0.5], [0.9, 0.2]])
    psi_q = coupling.kernels(query)
    assert coupling(query) == pytest.approx(psi_q @ weights / psi_q.sum(axis=1), rel=1e-12)


def test_the_target_is_the_executed_offset_and_batches_equal_eq_2_18() -> None:
    rng = np.random.default_rng(0)
    s, u = rng.uniform(0.0, 1.0, (30, 2)), rng.normal(0.0, 0.01, 30)
    one_by_one = ForceCoupling(low=(0.0, 0.0), high=(1.0, 1.0), n_per_axis=3)
    targets = []
    for s_j, u_j in zip(s, u, strict=True):
        targets.append(float(one_by_one(s_j)[0]) + u_j)
        one_by_one.update(s_j, u_j)
    psi = one_by_one.kernels(s)
    batch_solution = psi.T @ np.array(targets) / psi.sum(axis=0)  # eq. 2.18
    assert one_by_one.weights == pytest.approx(batch_solution, rel=1e-10)
    batched = ForceCoupling(low=(0.0, 0.0), high=(1.0, 1.0), n_per_axis=3)
    batched.update(s, u)  # c = 0 everywhere before: targets are u
    assert batched.weights == pytest.approx(psi.T @ u / psi.sum(axis=0), rel=1e-10)


def test_an_untrained_coupling_is_zero() -> None:
    coupling = board_coupling()
    assert coupling(np.zeros((4, 2))) == pytest.approx(np.zeros(4))


@pytest.mark.parametrize(
    ("kwargs", "error"),
    [
        ({"low": (0.0,), "high": (1.0, 1.0)}, ShapeError),
        ({"low": (0.0, 1.0), "high": (1.0, 1.0)}, ConfigError),
        ({"low": (0.0, 0.0), "high": (1.0, 1.0), "n_per_axis": 1}, ConfigError),
        ({"low": (0.0, 0.0), "high": (1.0, 1.0), "n_per_axis": (3, 3, 3)}, ShapeError),
        ({"low": (0.0, 0.0), "high": (1.0, 1.0), "h": 0.0}, ConfigError),
        ({"low": (0.0, 0.0), "high": (1.0, 1.0), "prior": -1.0}, ConfigError),
        ({"low": (0.0, np.nan), "high": (1.0, 1.0)}, NonFiniteError),
    ],
)
def test_bad_configuration_raises(kwargs: dict[str, object], error: type[Exception]) -> None:
    with pytest.raises(error):
        ForceCoupling(**kwargs)  # type: ignore[arg-type]


def test_bad_inputs_raise_shape_errors_naming_the_shape() -> None:
    coupling = board_coupling()
    with pytest.raises(ShapeError, match=r"\(2,\) or \(m, 2\)"):
        coupling(np.zeros(3))
    with pytest.raises(ShapeError, match=r"controller_offset"):
        coupling.update(np.zeros((4, 2)), np.zeros(3))
    with pytest.raises(NonFiniteError):
        coupling.update(np.zeros(2), np.inf)


def test_incremental_lwr_over_surface_kernels_gives_the_batch_solution_eq_2_18() -> None:
    centres = np.stack(np.meshgrid(np.linspace(-0.1, 0.1, 4), np.linspace(-0.1, 0.1, 4)), -1).reshape(-1, 2)
    kernels = SurfaceKernels(centres, h=20.0)
    lwr = IncrementalLWR(kernels, n_dims=1)
    rng = np.random.default_rng(3)
    points, targets = rng.uniform(-0.12, 0.12, (40, 2)), rng.normal(0.0, 0.01, 40)
    for chunk in np.array_split(np.arange(40), 7):  # uneven batches, one sample at a time in some
        lwr.update(points[chunk], targets[chunk])
    psi = np.exp(-20.0 * np.linalg.norm(points[:, None] - centres[None], axis=2))  # (40, 16), eq. 5.9
    np.testing.assert_allclose(lwr.weights[:, 0], psi.T @ targets / psi.sum(axis=0), rtol=1e-12)
    with pytest.raises(ShapeError, match=r"\(m, d\) points, got shape \(2, 2, 2\)"):
        lwr.update(np.zeros((2, 2, 2)), [0.0, 0.0])
