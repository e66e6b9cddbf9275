"""The position VMP: exact via-points, reproduction, return property, continuity, outputs."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tests.vmp.conftest import wavy_demos
from vmp.exceptions import ViaPointError
from vmp.viapoint import ViaPoint
from vmp.vmp import VMP

KINDS = ["linear", "minjerk", "optimized"]
X = np.linspace(1.0, 0.0, 501)


def fitted(kind: str, demos: list, **options: object) -> VMP:
    return VMP(2, n_kernels=20, elementary=kind, **options).fit(demos)


@pytest.mark.parametrize("kind", KINDS)
def test_hard_via_points_are_met_exactly_by_mean_and_samples(kind: str, demos: list) -> None:
    vmp = fitted(kind, demos)
    vmp.set_start([0.5, -0.5])
    vmp.set_goal([4.0, 6.0])
    points = [
        ViaPoint(0.8, [1.0, 2.0]),
        ViaPoint(0.5, [40.0, -30.0]),  # far outside the demonstrated range
        ViaPoint(0.2, [2.0, 2.5]),
    ]
    for point in points:
        vmp.add_via_point(point, mode="elementary")
    every = [ViaPoint(1.0, [0.5, -0.5]), ViaPoint(0.0, [4.0, 6.0]), *points]
    x = np.array([p.x for p in every])
    y = np.stack([p.y for p in every])
    np.testing.assert_allclose(vmp.mean(x), y, atol=1e-9, rtol=0)
    samples = vmp.sample(x, 50, rng=3)
    np.testing.assert_allclose(samples, np.broadcast_to(y, samples.shape), atol=1e-9, rtol=0)
    np.testing.assert_allclose(vmp.std(x), 0.0, atol=1e-9)


@pytest.mark.parametrize("kind", KINDS)
def test_conditioning_and_elementary_via_points_are_met_together(kind: str, demos: list) -> None:
    vmp = fitted(kind, demos)
    inside = ViaPoint(0.6, vmp.mean([0.6])[0] + 0.5 * vmp.std([0.6])[0])
    assert vmp.add_via_point(inside) == "conditioning"
    outside = ViaPoint(0.3, vmp.mean([0.3])[0] + [5.0, -5.0])
    assert vmp.add_via_point(outside) == "elementary"
    vmp.set_goal([3.0, 1.0])
    for point in (inside, outside, ViaPoint(0.0, [3.0, 1.0]), ViaPoint(1.0, vmp.start)):
        np.testing.assert_allclose(vmp.mean([point.x])[0], point.y, atol=1e-9, rtol=0)
        np.testing.assert_allclose(vmp.std([point.x])[0], 0.0, atol=1e-6)  # variance < 1e-12


@settings(max_examples=25, deadline=None)
@given(
    kind=st.sampled_from(KINDS),
    phases=st.lists(st.floats(0.02, 0.98), min_size=1, max_size=4, unique=True),
    values=st.lists(st.floats(-100.0, 100.0), min_size=8, max_size=8),
)
def test_any_hard_via_points_are_met(kind: str, phases: list[float], values: list[float]) -> None:
    """Property: wherever hard via-points are put, the mean passes through them (1e-9)."""
    if min(np.diff(sorted([0.0, *phases, 1.0]))) < 1e-3:
        return
    vmp = fitted(kind, wavy_demos(3))
    points = [ViaPoint(x, values[2 * i : 2 * i + 2]) for i, x in enumerate(phases)]
    for point in points:
        vmp.add_via_point(point)
    for point in points:
        scale = 1.0 + np.abs(point.y).max()
        np.testing.assert_allclose(vmp.mean([point.x])[0], point.y, atol=1e-9 * scale, rtol=0)


@pytest.mark.parametrize("kind", KINDS)
def test_one_demo_is_reproduced(kind: str, one_demo: list) -> None:
    t, y = one_demo[0]
    vmp = VMP(2, n_kernels=20, elementary=kind).fit(one_demo)
    error = np.abs(vmp.mean(1.0 - t / t[-1]) - y).max()
    assert error < 1e-3  # measured 1.3e-4 with 20 kernels
    np.testing.assert_array_equal(vmp.std(X), 0.0)  # one demo: no variance


def test_line_elementary_with_new_goal_is_the_dmp_virtual_trajectory(one_demo: list) -> None:
    """Sec. 3.2.2: y = (y0 - g) x + g + f(x), up to the fitted f at the ends (closed form)."""
    vmp = VMP(2, n_kernels=20, elementary="linear").fit(one_demo)
    y0, goal = vmp.start, np.array([2.0, -1.0])
    vmp.set_goal(goal)
    weights = vmp.weight_mean.reshape(2, -1).T
    f = vmp.basis(X) @ weights
    f_start, f_goal = f[0], f[-1]
    dmp_virtual = (y0 - goal) * X[:, None] + goal + f
    # The virtual via-points h* = y* - f(x*) remove f(1) at the start and f(0) at the goal.
    correction = -f_start * X[:, None] - f_goal * (1 - X[:, None])
    np.testing.assert_allclose(vmp.mean(X), dmp_virtual + correction, atol=1e-12)
    assert np.abs([f_start, f_goal]).max() < 1e-3
    np.testing.assert_allclose(vmp.mean(X), dmp_virtual, atol=1e-3)


@pytest.mark.parametrize("kind", KINDS)
def test_return_property(kind: str, demos: list) -> None:
    """Sec. 3.3.2: a via-point on the demonstrated mean leaves the whole trajectory unchanged."""
    vmp = fitted(kind, demos)
    before = vmp.mean(X)
    for x in (0.37, 0.61):
        vmp.add_via_point(ViaPoint(x, vmp.mean([x])[0]), mode="elementary")
    np.testing.assert_allclose(vmp.mean(X), before, atol=1e-9)
    np.testing.assert_allclose(vmp.mean(X, 1), VMP.from_dict(vmp.to_dict()).mean(X, 1), atol=0)


def test_return_property_by_conditioning(demos: list) -> None:
    vmp = fitted("minjerk", demos)
    before = vmp.mean(X)
    vmp.add_via_point(ViaPoint(0.5, vmp.mean([0.5])[0]), mode="conditioning")
    np.testing.assert_allclose(vmp.mean(X), before, atol=1e-12)


def _jump(vmp: VMP, x: float, order: int, eps: float = 1e-9) -> float:
    """Difference of the order-th derivative just before and just after phase x."""
    return float(np.abs(vmp.mean([x - eps], order) - vmp.mean([x + eps], order)).max())


def test_minjerk_is_continuous_in_position_velocity_acceleration(demos: list) -> None:
    vmp = fitted("minjerk", demos)
    vmp.set_goal([5.0, 0.0])
    for x, y in ((0.7, [3.0, 3.0]), (0.4, [-2.0, 1.0]), (0.15, [4.0, 4.0])):
        vmp.add_via_point(ViaPoint(x, y), mode="elementary")
    for x in (0.7, 0.4, 0.15):
        # Over 2e-9 in phase a continuous derivative changes by about 2e-9 times the next one.
        assert _jump(vmp, x, 0) < 1e-7
        assert _jump(vmp, x, 1) < 1e-5
        assert _jump(vmp, x, 2) < 1e-3
    # The analytic derivatives are those of the positions (central differences).
    h = 1e-5
    inner = np.linspace(0.98, 0.02, 97)
    fd1 = (vmp.mean(inner - h) - vmp.mean(inner + h)) / (-2 * h)
    np.testing.assert_allclose(vmp.mean(inner, 1), fd1, atol=1e-4)
    h = 1e-7
    fd2 = (vmp.mean(inner + h, 1) - vmp.mean(inner - h, 1)) / (2 * h)
    np.testing.assert_allclose(vmp.mean(inner, 2), fd2, atol=1e-3 * np.abs(fd2).max())


def test_line_elementary_kinks_at_via_points(demos: list) -> None:
    """The constant-velocity line has a velocity jump at a via-point (why minjerk exists)."""
    vmp = fitted("linear", demos)
    vmp.add_via_point(ViaPoint(0.5, [5.0, 5.0]), mode="elementary")
    assert _jump(vmp, 0.5, 0) < 1e-7
    assert _jump(vmp, 0.5, 1) > 1.0


def test_optimized_order_one_is_the_piecewise_line(demos: list) -> None:
    """A-norm with first differences gives exactly the constant-velocity segments (sec. 3.2.2)."""
    line, optimized = fitted("linear", demos), fitted("optimized", demos, optimize_order=1)
    for vmp in (line, optimized):
        vmp.add_via_point(ViaPoint(0.45, [6.0, -2.0]), mode="elementary")
    np.testing.assert_allclose(optimized.mean(X), line.mean(X), atol=1e-9)
    smooth = fitted("optimized", demos)
    smooth.add_via_point(ViaPoint(0.45, [6.0, -2.0]), mode="elementary")
    assert _jump(smooth, 0.45, 1) < 1e-4  # second differences: the smooth turn of fig. 3.4


@pytest.mark.parametrize("kind", KINDS)
def test_result_does_not_depend_on_insertion_order(kind: str, demos: list) -> None:
    points = [ViaPoint(0.75, [1.0, 1.0]), ViaPoint(0.5, [3.0, -1.0]), ViaPoint(0.25, [2.0, 2.0])]
    results = []
    for order in itertools.permutations(points):
        vmp = fitted(kind, demos)
        for point in order:
            vmp.add_via_point(point, mode="elementary")
        results.append(vmp.mean(X))
    for result in results[1:]:
        np.testing.assert_allclose(result, results[0], atol=1e-11)


def test_same_phase_replaces_and_removal_restores(demos: list) -> None:
    vmp = fitted("minjerk", demos)
    before = vmp.mean(X)
    vmp.add_via_point(ViaPoint(0.5, [9.0, 9.0]))
    vmp.add_via_point(ViaPoint(0.5, [-3.0, 2.0]))
    assert len(vmp.via_points) == 1
    np.testing.assert_allclose(vmp.mean([0.5])[0], [-3.0, 2.0], atol=1e-9)
    vmp.remove_via_point(0.5)
    np.testing.assert_allclose(vmp.mean(X), before, atol=1e-12)


def test_mean_and_std_match_the_demonstrations(demos: list) -> None:
    vmp = VMP(2, n_kernels=25).fit(demos)
    x = np.linspace(0.9, 0.1, 9)
    resampled = np.stack(
        [np.stack([np.interp(x, 1 - t[::-1] / t[-1], y[::-1, d]) for d in range(2)], 1) for t, y in demos]
    )
    np.testing.assert_allclose(vmp.mean(x), resampled.mean(axis=0), atol=0.03)
    np.testing.assert_allclose(vmp.std(x), resampled.std(axis=0), atol=0.03)


def test_samples_follow_mean_and_std_and_are_seeded(demos: list) -> None:
    vmp = fitted("minjerk", demos)
    drawn = vmp.sample([0.5], 1, rng=5)[0, 0]  # a value the learned distribution can explain
    vmp.add_via_point(ViaPoint(0.5, drawn), mode="conditioning")
    samples = vmp.sample(X, 4000, rng=np.random.default_rng(7))
    assert samples.shape == (4000, X.size, 2)
    np.testing.assert_allclose(samples.mean(axis=0), vmp.mean(X), atol=0.02)
    np.testing.assert_allclose(samples.std(axis=0), vmp.std(X), atol=0.02)
    np.testing.assert_array_equal(vmp.sample(X, 3, rng=11), vmp.sample(X, 3, rng=11))


def test_time_derivatives_scale_with_the_temporal_factor(demos: list) -> None:
    vmp = fitted("minjerk", demos)
    np.testing.assert_allclose(vmp.velocity(X), -vmp.mean(X, 1) / vmp.duration, atol=1e-14)
    slow = VMP.from_dict(vmp.to_dict())
    slow.duration = 2 * vmp.duration
    np.testing.assert_allclose(slow.velocity(X), vmp.velocity(X) / 2, atol=1e-14)
    np.testing.assert_allclose(slow.acceleration(X), vmp.acceleration(X) / 4, atol=1e-14)
    t, y, v, _ = vmp.trajectory(200)
    np.testing.assert_allclose(np.gradient(y, t, axis=0)[5:-5], v[5:-5], atol=2e-2 * np.abs(v).max())


def test_untrained_vmp_gives_a_minimum_jerk_line() -> None:
    vmp = VMP(3)
    vmp.set_start([0.0, 0.0, 0.0])
    vmp.set_goal([1.0, 2.0, 3.0])
    s = 1 - X
    profile = 10 * s**3 - 15 * s**4 + 6 * s**5
    np.testing.assert_allclose(vmp.mean(X), profile[:, None] * [1.0, 2.0, 3.0], atol=1e-12)


def test_weights_for_generalization(demos: list) -> None:
    """Per-demo weights reproduce each demo; trajectories from many weights meet start and goal."""
    vmp = VMP(2, n_kernels=20, elementary="linear").fit(demos)
    weights = vmp.demo_weights(demos)
    assert weights.shape == (len(demos), 40)
    np.testing.assert_allclose(weights.mean(axis=0), vmp.weight_mean, atol=1e-12)
    t, y = demos[2]
    vmp.set_start(y[0])
    vmp.set_goal(y[-1])
    x = 1.0 - t / t[-1]
    batch = vmp.mean_for_weights(weights, x)
    assert batch.shape == (len(demos), x.size, 2)
    assert np.abs(batch[2] - y).max() < 0.05  # the demo itself, from its own weights
    np.testing.assert_allclose(batch[:, 0], np.broadcast_to(y[0], (len(demos), 2)), atol=1e-12)
    np.testing.assert_allclose(batch[:, -1], np.broadcast_to(y[-1], (len(demos), 2)), atol=1e-12)
    vmp.set_weight_distribution(weights[2])
    np.testing.assert_allclose(vmp.mean(x), batch[2], atol=1e-12)


def test_add_via_points_is_one_solve_and_all_or_nothing(one_demo: list) -> None:
    demos = wavy_demos(independent=True)  # a 2-D band: the second via-point can be conditioned
    vmp = fitted("minjerk", demos)
    points = [ViaPoint(0.3, [9.0, 9.0]), ViaPoint(0.6, vmp.mean([0.6])[0])]
    single = fitted("minjerk", demos)
    modes = [single.add_via_point(point) for point in points]
    assert modes == ["elementary", "conditioning"]
    assert vmp.add_via_points(points) == modes
    np.testing.assert_allclose(vmp.mean(X), single.mean(X), atol=1e-12)
    lonely = VMP(2).fit(one_demo)  # one demo: nothing can be conditioned
    with pytest.raises(ViaPointError, match="no variance"):
        lonely.add_via_points([ViaPoint(0.3, [1.0, 1.0]), ViaPoint(0.6, [2.0, 0.0])], mode="conditioning")
    assert lonely.via_points == []


def test_fit_holds_the_shape_at_zero_at_start_and_goal(demos: list) -> None:
    """f(1) = f(0) = 0: the mean is the demos' line plus psi w, whatever the elementary kind.

    Unpinned, f's regression errors at the ends move the elementary's knots, and the linear and
    minjerk elementary trajectories spread them differently over the motion.
    """
    means = {}
    for kind in ("linear", "minjerk", "optimized"):
        vmp = VMP(2, n_kernels=15, elementary=kind).fit(demos)
        shape = vmp.basis(np.array([1.0, 0.0])) @ vmp.weight_mean.reshape(2, -1).T
        np.testing.assert_allclose(shape, 0.0, atol=1e-12)
        means[kind] = vmp.mean(X)
    np.testing.assert_allclose(means["minjerk"], means["linear"], atol=1e-10)
    np.testing.assert_allclose(means["optimized"], means["linear"], atol=1e-6)  # a spline on a grid
