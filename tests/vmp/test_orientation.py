"""The orientation VMP: reproduction, exact via-points, continuity, conditioning, serialisation."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from vmp import quaternion as quat
from vmp.exceptions import (
    ConfigError,
    DemonstrationError,
    NotFittedError,
    PhaseRangeError,
    QuaternionError,
    SerializationError,
    ShapeError,
    ViaPointError,
)
from vmp.orientation import OrientationVMP
from vmp.viapoint import ViaPoint

PROGRESS = ["quintic", "linear"]
X = np.linspace(1.0, 0.0, 1001)
BASE = quat.exp([0.3, -0.2, 0.1])


def orientation_demos(
    n_demos: int = 8, seed: int = 0, wobble: float = 0.3
) -> list[tuple[np.ndarray, np.ndarray]]:
    """Rotations away from BASE with random sinusoidal wobbles, own durations and lengths."""
    rng = np.random.default_rng(seed)
    demos = []
    for i in range(n_demos):
        duration = 1.5 + rng.random()
        t = np.linspace(0.0, duration, 150 + 13 * i)
        s = t / duration
        amplitude = wobble * rng.standard_normal((2, 3))  # [rad]
        rotvec = (
            np.outer(s, [1.2, 0.4, -0.8])
            + np.outer(np.sin(np.pi * s), amplitude[0])
            + np.outer(np.sin(2 * np.pi * s), amplitude[1])
        )
        demos.append((t, quat.multiply(BASE, quat.exp(rotvec))))
    return demos


def distance(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    return quat.geodesic_distance(p, q)


def assert_unit_and_continuous(q: np.ndarray) -> None:
    np.testing.assert_allclose(np.linalg.norm(q, axis=-1), 1.0, atol=1e-12, rtol=0)
    assert np.all(np.sum(q[..., 1:, :] * q[..., :-1, :], axis=-1) > 0)


def finite_difference_omega(model: OrientationVMP, x: np.ndarray, step: float) -> np.ndarray:
    """World-frame omega in phase from y(x + step) y(x - step)^-1 = exp(2 step omega)."""
    relative = quat.multiply(model.mean(x + step), quat.conjugate(model.mean(x - step)))
    return quat.log(relative) / (2 * step)


@pytest.mark.parametrize("progress", PROGRESS)
def test_one_demo_is_reproduced(progress: str) -> None:
    t, q = orientation_demos(1)[0]
    model = OrientationVMP(progress=progress).fit([(t, q)])
    error = distance(model.mean(1 - t / t[-1]), q)
    assert error.max() < 2e-4  # measured 8.8e-5 (quintic), 1.1e-4 rad (linear), 20 kernels
    assert error[0] < 1e-12 and error[-1] < 1e-12
    assert model.duration == pytest.approx(t[-1])
    np.testing.assert_allclose(model.std(X), 0.0, atol=1e-12)
    samples = model.sample(X, 3, rng=0)
    np.testing.assert_allclose(distance(samples, model.mean(X)[None]), 0.0, atol=1e-12)


def test_antipodal_input_gives_the_same_result() -> None:
    demos = orientation_demos(4)
    flipped = [(t, np.where((np.arange(len(t)) // 7 % 2 == 1)[:, None], -q, q)) for t, q in demos]
    negated = [(t, -q) for t, q in demos]
    reference = OrientationVMP().fit(demos)
    np.testing.assert_array_equal(OrientationVMP().fit(flipped).mean(X), reference.mean(X))
    np.testing.assert_array_equal(OrientationVMP().fit(flipped).std(X), reference.std(X))
    assert distance(OrientationVMP().fit(negated).mean(X), reference.mean(X)).max() < 1e-12


@pytest.mark.parametrize("progress", PROGRESS)
def test_via_points_are_met_exactly_by_mean_and_samples(progress: str) -> None:
    model = OrientationVMP(progress=progress).fit(orientation_demos())
    far = quat.multiply(model.mean([0.5])[0], quat.exp(np.deg2rad(150) * np.array([0.0, 0.6, 0.8])))
    points = [ViaPoint(0.8, quat.exp([0.1, 0.2, 0.3])), ViaPoint(0.5, far), ViaPoint(0.2, -BASE)]
    start, goal = quat.exp([1.0, 0.0, 0.5]), quat.exp([0.0, -2.0, 0.0])
    model.set_start(start)
    model.set_goal(goal)
    for point in points:
        assert model.add_via_point(point) == "elementary"
    x = np.array([1.0, 0.8, 0.5, 0.2, 0.0])
    wanted = np.stack([start, points[0].y, far, -BASE, goal])
    assert distance(model.mean(x), wanted).max() < 1e-9  # measured 7e-15 (quintic), 2e-16 (linear)
    samples = model.sample(x, 40, rng=1)
    assert distance(samples, wanted[None]).max() < 1e-9
    np.testing.assert_allclose(model.std(x), 0.0, atol=1e-9)
    assert model.std(np.array([0.65, 0.35])).min() > 1e-3  # the band is kept between via-points
    assert_unit_and_continuous(model.mean(X))
    assert_unit_and_continuous(model.sample(X, 20, rng=2))


@settings(max_examples=30, deadline=None)
@given(
    progress=st.sampled_from(PROGRESS),
    phases=st.lists(st.floats(0.02, 0.98), min_size=1, max_size=4, unique=True),
    seed=st.integers(0, 2**16),
)
def test_random_via_points_are_met_in_any_insertion_order(progress: str, phases: list, seed: int) -> None:
    rng = np.random.default_rng(seed)
    points = [ViaPoint(x, quat.normalize(rng.standard_normal(4))) for x in phases]
    forward = OrientationVMP(progress=progress).fit(orientation_demos(3))
    backward = OrientationVMP(progress=progress).fit(orientation_demos(3))
    for point in points:
        forward.add_via_point(point)
    for point in points[::-1]:
        backward.add_via_point(point)
    x = np.array([p.x for p in points])
    assert distance(forward.mean(x), np.stack([p.y for p in points])).max() < 1e-9
    np.testing.assert_array_equal(forward.mean(X), backward.mean(X))
    assert_unit_and_continuous(forward.mean(X))


def test_same_phase_replaces_and_removal_restores() -> None:
    model = OrientationVMP().fit(orientation_demos())
    before = model.mean(X)
    model.add_via_point(ViaPoint(0.4, quat.exp([1.0, 0.0, 0.0])))
    model.add_via_point(ViaPoint(0.4, quat.exp([0.0, 1.0, 0.0])))
    assert len(model.via_points) == 1
    assert distance(model.mean([0.4])[0], quat.exp([0.0, 1.0, 0.0])) < 1e-12
    model.remove_via_point(0.4)
    np.testing.assert_array_equal(model.mean(X), before)
    model.set_goal(quat.IDENTITY)
    model.clear_via_points()
    np.testing.assert_array_equal(model.mean(X), before)


@pytest.mark.parametrize("progress", PROGRESS)
def test_via_points_on_the_mean_leave_the_trajectory_unchanged(progress: str) -> None:
    model = OrientationVMP(progress=progress).fit(orientation_demos())
    before = model.mean(X)
    for x in (0.75, 0.4, 0.1):
        model.add_via_point(ViaPoint(x, model.mean([x])[0]))
    assert distance(model.mean(X), before).max() < 1e-12  # measured ~4e-15 rad


def test_quintic_angular_velocity_is_continuous_at_via_points() -> None:
    model = OrientationVMP(progress="quintic").fit(orientation_demos())
    model.add_via_point(ViaPoint(0.6, model.mean([0.6])[0]))
    model.add_via_point(ViaPoint(0.3, model.mean([0.3])[0]))
    for x in (0.6, 0.3):
        for step in (1e-4, 1e-6):
            left, right = model.angular_velocity([x + step, x - step], time=False)
            assert np.linalg.norm(left - right) < 50 * step  # Lipschitz: no jump


@pytest.mark.parametrize("progress", PROGRESS)
def test_angular_speed_at_off_arc_via_points(progress: str) -> None:
    """Piecewise SLERP turns its axis at a via-point off the arc; quintic keeps the speed continuous."""
    model = OrientationVMP(progress=progress)
    model.set_start(quat.IDENTITY)
    model.set_goal(quat.exp([0.0, 0.0, 1.0]))  # no demos: f = identity, y = h
    model.add_via_point(ViaPoint(0.6, quat.exp([0.5, 0.2, 0.3])))
    model.add_via_point(ViaPoint(0.3, quat.exp([-0.5, 0.2, 0.8])))
    for x in (0.6, 0.3):
        speed = np.linalg.norm(model.angular_velocity([x + 1e-7, x - 1e-7], time=False), axis=1)
        jump = abs(speed[0] - speed[1])
        if progress == "quintic":
            assert jump < 1e-5  # measured 6e-7 and 1e-6 for a step of 1e-7
        else:
            assert jump > 0.3  # measured 2.1 and 1.8 rad per unit phase


@pytest.mark.parametrize("progress", PROGRESS)
def test_angular_velocity_matches_finite_differences(progress: str) -> None:
    model = OrientationVMP(progress=progress).fit(orientation_demos())
    model.add_via_point(ViaPoint(0.5, quat.exp([0.0, 2.0, 0.0])))
    x = np.array([0.9, 0.7, 0.55, 0.45, 0.2, 0.05])
    omega = model.angular_velocity(x, time=False)
    np.testing.assert_allclose(omega, finite_difference_omega(model, x, 1e-6), atol=1e-6)
    np.testing.assert_allclose(model.angular_velocity(x), -omega / model.duration, rtol=1e-15)


def test_without_demos_the_trajectory_is_the_slerp_between_start_and_goal() -> None:
    model = OrientationVMP(progress="quintic")
    goal = quat.exp([0.4, -1.0, 2.0])
    model.set_start(BASE)
    model.set_goal(goal)
    s = 1.0 - X
    expected = quat.slerp(BASE, goal, 10 * s**3 - 15 * s**4 + 6 * s**5)
    np.testing.assert_allclose(model.mean(X), expected, atol=1e-15)


@pytest.mark.parametrize(("wobble", "rtol"), [(0.05, 0.02), (0.3, 0.06)])
def test_std_matches_the_spread_of_samples(wobble: float, rtol: float) -> None:
    """First order: measured within 0.4 % for 0.05 rad demo wobbles, 4.5 % for 0.3 rad."""
    model = OrientationVMP().fit(orientation_demos(wobble=wobble))
    model.add_via_point(ViaPoint(0.5, quat.exp([0.0, 1.0, 0.0])))
    x = np.linspace(0.9, 0.1, 9)
    samples = model.sample(x, 20000, rng=4)
    spread = quat.log(quat.multiply(quat.conjugate(model.mean(x))[None], samples)).std(axis=0)
    np.testing.assert_allclose(spread, model.std(x), rtol=rtol, atol=1e-4)
    np.testing.assert_allclose(model.std([1.0, 0.5, 0.0]), 0.0, atol=1e-9)


def test_conditioning_meets_the_via_point_together_with_elementary_ones() -> None:
    model = OrientationVMP().fit(orientation_demos())
    before_std = model.std([0.55])[0]
    target = quat.multiply(model.mean([0.55])[0], quat.exp(before_std))
    assert model.add_via_point(ViaPoint(0.55, target), mode="conditioning") == "conditioning"
    assert distance(model.mean([0.55])[0], target) < 1e-9  # measured ~1e-16
    # variance at round-off (measured 1e-17, i.e. std 3e-9): the std is its square root
    np.testing.assert_allclose(model.std([0.55]), 0.0, atol=1e-7)
    assert distance(model.sample([0.55], 30, rng=5), target).max() < 1e-8  # measured 3e-11
    elementary = ViaPoint(0.3, quat.exp([0.2, 0.3, 0.4]))  # about 80 degrees off the mean
    model.add_via_point(elementary)
    x = np.array([1.0, 0.55, 0.3, 0.0])
    wanted = np.stack([model.start, target, elementary.y, model.goal])
    assert distance(model.mean(x), wanted).max() < 1e-9
    samples = model.sample(x, 30, rng=5)
    assert distance(samples[:, [0, 2, 3]], wanted[None, [0, 2, 3]]).max() < 1e-9
    # With h moved by a far via-point, samples meet conditioning ones to first order only.
    assert distance(samples[:, 1], target).max() < 0.1  # measured 0.03 rad (std 0.2 rad nearby)
    assert_unit_and_continuous(model.sample(X, 10, rng=6))
    assert model.via_points[0][1] == "conditioning"


def test_soft_conditioning_pulls_towards_the_via_point() -> None:
    model = OrientationVMP().fit(orientation_demos())
    std = model.std([0.5])[0]
    target = quat.multiply(model.mean([0.5])[0], quat.exp(2 * std))
    before = distance(model.mean([0.5])[0], target)
    model.add_via_point(ViaPoint(0.5, target, sigma=float(np.linalg.norm(std))), mode="conditioning")
    after = distance(model.mean([0.5])[0], target)
    assert 1e-3 < after < 0.9 * before
    assert np.all(model.std([0.5])[0] < std)


def test_conditioning_needs_variance() -> None:
    model = OrientationVMP().fit(orientation_demos(1))
    with pytest.raises(ViaPointError, match="no variance"):
        model.add_via_point(ViaPoint(0.5, quat.exp([0.0, 0.3, 0.0])), mode="conditioning")
    assert model.via_points == []


@pytest.mark.parametrize("progress", PROGRESS)
def test_serialization_round_trip_is_exact(progress: str, tmp_path: Path) -> None:
    model = OrientationVMP(progress=progress).fit(orientation_demos())
    model.set_goal(quat.exp([0.0, 1.0, 1.0]))
    model.add_via_point(ViaPoint(0.7, quat.exp([0.3, 0.0, 0.0])))
    model.add_via_point(ViaPoint(0.4, model.mean([0.4])[0], sigma=0.0), mode="conditioning")
    data = model.to_dict()
    copies = [
        OrientationVMP.from_dict(data),
        OrientationVMP.from_dict(json.loads(json.dumps(data))),
    ]
    model.save(tmp_path / "orientation.npz")
    copies.append(OrientationVMP.load(tmp_path / "orientation.npz"))
    for copy in copies:
        assert copy.to_dict() == data
        np.testing.assert_array_equal(copy.mean(X), model.mean(X))
        np.testing.assert_array_equal(copy.std(X), model.std(X))
        np.testing.assert_array_equal(copy.angular_velocity(X), model.angular_velocity(X))
        np.testing.assert_array_equal(copy.sample(X, 3, rng=7), model.sample(X, 3, rng=7))
    with pytest.raises(SerializationError, match=r"expected format 'vmp\.OrientationVMP'"):
        OrientationVMP.from_dict({**data, "format": "vmp.VMP"})


def test_bad_inputs_raise_with_clear_messages() -> None:
    t, q = orientation_demos(1)[0]
    with pytest.raises(
        QuaternionError, match=r"demo 0 q must be a unit quaternion .* got norm 2 at index \(5,\)"
    ):
        OrientationVMP().fit([(t, np.where(np.arange(len(t))[:, None] == 5, 2 * q, q))])
    with pytest.raises(ShapeError, match=r"demo 0 q must have shape \(n_steps, 4\), got \(150, 3\)"):
        OrientationVMP().fit([(t, q[:, :3])])
    spin = quat.exp(np.outer(np.linspace(0, 1, 50), [0.0, 0.0, np.deg2rad(200)]))
    with pytest.raises(DemonstrationError, match="demo 0 turns 180 degrees or more"):
        OrientationVMP().fit([(np.linspace(0, 1, 50), spin)])
    with pytest.raises(ConfigError, match=r"progress must be one of \['linear', 'quintic'\], got 'cubic'"):
        OrientationVMP(progress="cubic")
    with pytest.raises(NotFittedError, match="no start: call fit"):
        OrientationVMP().mean(X)
    model = OrientationVMP().fit([(t, q)])
    with pytest.raises(QuaternionError, match=r"goal must be a unit quaternion .* got norm 1\.1"):
        model.set_goal([1.1, 0.0, 0.0, 0.0])
    with pytest.raises(QuaternionError, match=r"via-point orientation .* got norm 0\.5"):
        model.add_via_point(ViaPoint(0.5, [0.5, 0.0, 0.0, 0.0]))
    with pytest.raises(ViaPointError, match=r"sigma must be 0, got 0\.1"):
        model.add_via_point(ViaPoint(0.5, quat.IDENTITY, sigma=0.1))
    with pytest.raises(ViaPointError, match="one value in"):
        model.add_via_point(ViaPoint(0.5, quat.IDENTITY, sigma=[0, 0.1, 0, 0]), mode="conditioning")
    with pytest.raises(ViaPointError, match="always go through the elementary"):
        model.add_via_point(ViaPoint(1.0, quat.IDENTITY), mode="conditioning")
    with pytest.raises(ConfigError, match="via-point mode must be one of"):
        model.add_via_point(ViaPoint(0.5, quat.IDENTITY), mode="spline")
    with pytest.raises(ViaPointError, match=r"no via-point at phase 0\.3"):
        model.remove_via_point(0.3)
    with pytest.raises(PhaseRangeError, match=r"x must lie in \[0\.0, 1\.0\], got 1\.5"):
        model.mean([0.5, 1.5])
    with pytest.raises(ConfigError, match="n must be an integer >= 1, got 0"):
        model.sample(X, 0)


# Conditioning beside elementary via-points (issue 14): the mode of a nonlinear constraint.


def split_points(model: OrientationVMP) -> tuple[list[ViaPoint], list[ViaPoint]]:
    """The knots (start, elementary via-points, goal; x from 1 to 0) and the conditioning via-points."""
    knots = {p.x: p for p in (model._end_point(1.0), model._end_point(0.0))}
    knots.update({p.x: p for p, mode in model.via_points if mode == "elementary"})
    soft = [p for p, mode in model.via_points if mode == "conditioning"]
    return [knots[x] for x in sorted(knots, reverse=True)], soft


def wanted(model: OrientationVMP, knots: list[ViaPoint], soft: list[ViaPoint], w: np.ndarray) -> np.ndarray:
    """vec(h(x*)^-1 q*) (q_w >= 0) at the soft via-points, component-major, for weights (..., 3N).

    Through the whole elementary trajectory (``_elementary``), not the solver's own map.
    """
    xs = np.array([p.x for p in knots])
    h = model._elementary(knots, model._vector(xs, w))(np.array([p.x for p in soft]))
    offset = quat.multiply(quat.conjugate(h), np.stack([p.y for p in soft]))
    vector = np.where(offset[..., :1] < 0.0, -1.0, 1.0) * offset[..., 1:]
    return np.swapaxes(vector, -1, -2).reshape(*vector.shape[:-2], -1)


def constraint(model: OrientationVMP, w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """c(w) = O w - t(w) of the conditioning via-points and its Jacobian dc/dw.

    t depends on w through v at the knots, R w: dc/dw = O - (dt/dv) R, dt/dv by central
    differences along the rows of R (the directions in w that move one knot component).
    """
    knots, soft = split_points(model)
    observation = model._observation(np.array([p.x for p in soft]))
    rows = model._observation(np.array([p.x for p in knots]))  # (3K, 3N)
    step = 1e-6 * np.linalg.pinv(rows).T  # (3K, 3N): R step_i = 1e-6 e_i
    t_of = wanted(model, knots, soft, np.concatenate([w[None], w + step, w - step]))
    jacobian = (t_of[1 : len(rows) + 1] - t_of[len(rows) + 1 :]).T / 2e-6  # (3m, 3K)
    return observation @ w - t_of[0], observation - jacobian @ rows


def iterated_linearisation(model: OrientationVMP, iterations: int = 300) -> np.ndarray:
    """The earlier solver: condition the prior on c linearised at the last mean, again and again."""
    from vmp.gaussian import condition

    _, soft = split_points(model)
    noise = np.tile([(0.5 * float(np.asarray(p.sigma)[0])) ** 2 for p in soft], 3)
    mean = model.weight_mean
    for _ in range(iterations):
        value, linear = constraint(model, mean)
        updated = condition(model.weight_mean, model.weight_cov, linear, linear @ mean - value, noise)[0]
        mean, moved = updated, np.max(np.abs(updated - mean))
        if moved < 1e-14:
            break
    return mean


def assert_conditioned_mode(model: OrientationVMP, rtol: float = 1e-7) -> None:
    """The defining equations: hard via-points met, and w - mu = Sigma L^T lambda (stationarity).

    With hard via-points only, the mode of the prior restricted to c(w) = 0 is where w - mu
    lies in the range of Sigma L^T, L = dc/dw there (Lagrange); a root of c that is not the
    mode leaves a residual.
    """
    fitted = model._compiled()
    points = [p for p, _ in model.via_points]
    x = np.array([p.x for p in points])
    assert distance(model.mean(x), np.stack([p.y for p in points])).max() < 1e-9
    value, linear = constraint(model, fitted.mean)
    np.testing.assert_allclose(value, 0.0, atol=1e-12)
    deviation = fitted.mean - model.weight_mean
    span = model.weight_cov @ linear.T
    multipliers = np.linalg.lstsq(span, deviation, rcond=None)[0]
    assert np.linalg.norm(span @ multipliers - deviation) <= rtol * np.linalg.norm(deviation)


def far_with_conditioning(progress: str, angle: float, soft_phases: tuple[float, ...]) -> OrientationVMP:
    """12 demos, an elementary via-point ``angle`` [rad] off the mean at x = 0.5, hard conditioning
    via-points on a sample of that model (inside its distribution) at ``soft_phases``."""
    model = OrientationVMP(progress=progress).fit(orientation_demos(12))
    axis = np.array([0.3, 0.8, -0.52]) / np.linalg.norm([0.3, 0.8, -0.52])
    model.add_via_point(ViaPoint(0.5, quat.multiply(model.mean([0.5])[0], quat.exp(angle * axis))))
    x = np.array(soft_phases)
    targets = model.sample(x, 1, rng=3)[0]
    for phase, target in zip(x, targets, strict=True):
        model.add_via_point(ViaPoint(phase, target), mode="conditioning")
    return model


@pytest.mark.parametrize("progress", PROGRESS)
@pytest.mark.parametrize("angle", [0.8, 1.5, 2.5])
@pytest.mark.parametrize("soft_phases", [(0.7, 0.3), (0.55, 0.3)], ids=["apart", "beside"])
def test_conditioning_beside_a_far_elementary_via_point_converges(
    progress: str, angle: float, soft_phases: tuple[float, ...]
) -> None:
    model = far_with_conditioning(progress, angle, soft_phases)  # the last insertion: a cold solve
    assert [mode for _, mode in model.via_points] == ["conditioning", "elementary", "conditioning"]
    assert 0 < model.conditioning_steps <= 25  # measured 4-16; the quintic 0.8 rad cases take the most
    assert_conditioned_mode(model)  # stationarity measured to 5e-12 relative
    knots = np.array([1.0, 0.5, 0.0])
    wanted_knots = model.mean(knots)
    assert distance(model.sample(knots, 20, rng=8), wanted_knots[None]).max() < 1e-9
    assert_unit_and_continuous(model.mean(X))
    assert np.all(np.isfinite(model.std(X))) and model.std(X).max() < 0.5


@pytest.mark.parametrize("progress", PROGRESS)
def test_conditioning_equals_the_iterated_linearisation_where_that_converges(progress: str) -> None:
    model = OrientationVMP(progress=progress).fit(orientation_demos())
    model.add_via_point(ViaPoint(0.3, quat.exp([0.2, 0.3, 0.4])))  # about 80 degrees off the mean
    x = np.array([0.8, 0.55])
    targets = quat.multiply(model.mean(x), quat.exp(0.5 * model.std(x)))
    model.add_via_point(ViaPoint(0.8, targets[0]), mode="conditioning")
    model.add_via_point(ViaPoint(0.55, targets[1], sigma=0.05), mode="conditioning")
    reference = iterated_linearisation(model)
    np.testing.assert_allclose(model._compiled().mean, reference, rtol=0, atol=1e-9)  # measured 4e-12
    assert distance(model.mean([0.8])[0], targets[0]) < 1e-9


def test_conditioning_reaches_unlikely_targets_beside_a_far_elementary_via_point() -> None:
    """Each target inside the one-sigma band per axis, but jointly far out: continuation gets there.

    The iterated linearisation cycled here for its 200 iterations (0.3 s) and gave up.
    """
    model = OrientationVMP().fit(orientation_demos(12))
    axis = np.array([0.3, 0.8, -0.52]) / np.linalg.norm([0.3, 0.8, -0.52])
    model.add_via_point(ViaPoint(0.5, quat.multiply(model.mean([0.5])[0], quat.exp(0.8 * axis))))
    x = np.array([0.7, 0.3])
    targets = quat.multiply(model.mean(x), quat.exp(model.std(x) * [1.0, -0.5, 0.7]))
    for phase, target in zip(x, targets, strict=True):
        model.add_via_point(ViaPoint(phase, target), mode="conditioning")
    assert model.conditioning_steps <= 50  # the cap; measured 29
    assert_conditioned_mode(model, rtol=1e-5)


def test_conditioning_that_cannot_be_met_raises_and_leaves_the_model() -> None:
    """Three hard orientation via-points are 9 constraints; 8 demos span 7 directions of weights."""
    model = OrientationVMP().fit(orientation_demos())
    rng = np.random.default_rng(11)
    model.add_via_point(ViaPoint(0.75, quat.normalize(rng.standard_normal(4))), mode="conditioning")
    model.add_via_point(ViaPoint(0.5, quat.normalize(rng.standard_normal(4))), mode="conditioning")
    before = model.mean(X)
    with pytest.raises(ViaPointError, match="the learned distribution has no variance there"):
        model.add_via_point(ViaPoint(0.25, quat.normalize(rng.standard_normal(4))), mode="conditioning")
    assert [p.x for p, _ in model.via_points] == [0.75, 0.5]
    np.testing.assert_array_equal(model.mean(X), before)


def test_conditioning_that_continuation_cannot_reach_raises_within_the_step_cap() -> None:
    """Jointly unlikely targets beside a 2.5 rad elementary via-point: no mode connected to the prior's."""
    model = OrientationVMP().fit(orientation_demos(12))
    axis = np.array([0.3, 0.8, -0.52]) / np.linalg.norm([0.3, 0.8, -0.52])
    model.add_via_point(ViaPoint(0.5, quat.multiply(model.mean([0.5])[0], quat.exp(2.5 * axis))))
    x = np.array([0.7, 0.3])
    targets = quat.multiply(model.mean(x), quat.exp(model.std(x) * [1.0, -0.5, 0.7]))
    model.add_via_point(ViaPoint(0.7, targets[0]), mode="conditioning")
    with pytest.raises(ViaPointError, match="found no solution connected to the learned distribution"):
        model.add_via_point(ViaPoint(0.3, targets[1]), mode="conditioning")
    # continuation stalls well before the cap of 50 (the iterated linearisation ran 200, 0.3 s)
    assert model.conditioning_steps <= 20  # measured 16
    assert [p.x for p, _ in model.via_points] == [0.7, 0.5]


@pytest.mark.parametrize("progress", PROGRESS)
def test_a_warm_started_conditioning_finds_the_mode_of_a_cold_one(progress: str) -> None:
    """Same phases, other targets: the solve starts from the last mode, a fresh model's from the prior's."""
    model = far_with_conditioning(progress, 0.8, (0.7, 0.3))
    before = model._compiled()
    model.add_via_point(model.remove_via_point(0.3), mode="conditioning")
    assert model.conditioning_steps == 1  # the last mode solves it: one step checks that
    np.testing.assert_allclose(model._compiled().mean, before.mean, rtol=0, atol=1e-12)
    moved = quat.multiply(model.via_points[0][0].y, quat.exp([0.03, -0.02, 0.04]))  # a 0.05 rad drag
    model.add_via_point(ViaPoint(0.7, moved), mode="conditioning")
    fresh = OrientationVMP.from_dict(model.to_dict())  # the same via-points, no last mode
    warm, cold = model._compiled(), fresh._compiled()
    assert model.conditioning_steps < fresh.conditioning_steps  # measured 4 < 8 (quintic), 3 < 4
    np.testing.assert_allclose(warm.mean, cold.mean, rtol=0, atol=1e-10)  # measured 1.4e-14
    np.testing.assert_allclose(warm.cov, cold.cov, rtol=0, atol=1e-10)
    assert distance(model.mean(X), fresh.mean(X)).max() < 1e-10
    elementary = model.via_points[1][0]  # a drag of the elementary one: the same plan, other knots
    model.add_via_point(ViaPoint(0.5, quat.multiply(elementary.y, quat.exp([0.0, 0.03, 0.02]))))
    fresh = OrientationVMP.from_dict(model.to_dict())
    np.testing.assert_allclose(model._compiled().mean, fresh._compiled().mean, rtol=0, atol=1e-10)
    assert distance(model.mean(X), fresh.mean(X)).max() < 1e-10


def test_a_warm_start_that_does_not_get_there_falls_back_to_the_solve_from_the_prior() -> None:
    """A 0.3 rad jump beside a 2.5 rad elementary via-point: Newton from the last mode grows."""
    model = far_with_conditioning("linear", 2.5, (0.7, 0.3))
    target = model.via_points[-1][0].y
    model.add_via_point(
        ViaPoint(0.3, quat.multiply(target, quat.exp([0.18, -0.24, 0.0]))), mode="conditioning"
    )
    fresh = OrientationVMP.from_dict(model.to_dict())
    np.testing.assert_array_equal(model._compiled().mean, fresh._compiled().mean)  # the same solve
    assert model.conditioning_steps > fresh.conditioning_steps  # measured 8: 2 from the last mode, then 6


@pytest.mark.parametrize("progress", PROGRESS)
def test_conditioning_does_not_depend_on_the_insertion_order(progress: str) -> None:
    reference = far_with_conditioning(progress, 1.5, (0.75, 0.6, 0.3))
    points = reference.via_points
    forward, backward = (OrientationVMP(progress=progress).fit(orientation_demos(12)) for _ in range(2))
    for point, mode in points:
        forward.add_via_point(point, mode=mode)
    for point, mode in points[::-1]:
        backward.add_via_point(point, mode=mode)
    np.testing.assert_array_equal(forward._compiled().mean, backward._compiled().mean)
    np.testing.assert_array_equal(forward._compiled().cov, backward._compiled().cov)
    np.testing.assert_array_equal(forward.mean(X), reference.mean(X))


@pytest.mark.parametrize("progress", PROGRESS)
def test_solver_map_is_the_elementary_trajectory_at_the_via_points(progress: str) -> None:
    from vmp.orientation import _SoftMap

    model = far_with_conditioning(progress, 1.5, (0.7, 0.3))
    knots, soft = split_points(model)
    xs = np.array([p.x for p in knots])
    weights = model.weight_mean + 0.3 * np.random.default_rng(5).standard_normal((7, model.weight_mean.size))
    v = model._vector(xs, weights)  # (7, K, 3)
    np.testing.assert_allclose(
        _SoftMap(model.progress, knots, soft)(v), wanted(model, knots, soft, weights), atol=1e-12
    )
