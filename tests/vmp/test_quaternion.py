"""Quaternion utilities against scipy.spatial.transform.Rotation (which orders (x, y, z, w))."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation, Slerp

from vmp import quaternion as quat
from vmp.exceptions import NonFiniteError, QuaternionError


def to_scipy(q: np.ndarray) -> Rotation:
    return Rotation.from_quat(np.roll(q, -1, axis=-1))


def from_scipy(rotation: Rotation) -> np.ndarray:
    return np.roll(rotation.as_quat(), 1, axis=-1)


def random_quaternions(n: int, seed: int = 0) -> np.ndarray:
    return quat.normalize(np.random.default_rng(seed).standard_normal((n, 4)))


def same_rotation(p: np.ndarray, q: np.ndarray, atol: float = 1e-12) -> None:
    """p == q or p == -q row by row."""
    signs = np.where(np.sum(p * q, axis=-1) < 0, -1.0, 1.0)
    np.testing.assert_allclose(p, signs[..., None] * q, atol=atol, rtol=0)


def test_multiply_composes_rotations_like_scipy() -> None:
    p, q = random_quaternions(50, 1), random_quaternions(50, 2)
    same_rotation(quat.multiply(p, q), from_scipy(to_scipy(p) * to_scipy(q)))
    points = np.random.default_rng(3).standard_normal((50, 3))
    rotated = quat.multiply(
        quat.multiply(p, np.concatenate([np.zeros((50, 1)), points], 1)), quat.conjugate(p)
    )
    np.testing.assert_allclose(rotated[:, 1:], to_scipy(p).apply(points), atol=1e-12)


def test_inverse_conjugate_and_normalize() -> None:
    q = random_quaternions(20)
    same_rotation(quat.multiply(q, quat.conjugate(q)), np.tile(quat.IDENTITY, (20, 1)))
    scaled = 3.0 * q
    np.testing.assert_allclose(
        quat.multiply(scaled, quat.inverse(scaled)), np.tile(quat.IDENTITY, (20, 1)), atol=1e-12
    )
    np.testing.assert_allclose(np.linalg.norm(quat.normalize(scaled), axis=1), 1.0, atol=1e-15)
    with pytest.raises(QuaternionError, match="zero quaternion"):
        quat.normalize([0.0, 0.0, 0.0, 0.0])


def test_check_unit_names_the_norm_and_shape() -> None:
    quat.check_unit(random_quaternions(5))
    with pytest.raises(QuaternionError, match=r"got norm 2 at index \(1,\)"):
        quat.check_unit([[1.0, 0, 0, 0], [2.0, 0, 0, 0]])
    with pytest.raises(QuaternionError, match=r"got norm 0\.5"):
        quat.check_unit([0.5, 0, 0, 0], name="goal")
    with pytest.raises(QuaternionError, match=r"shape \(\.\.\., 4\).*got shape \(3,\)"):
        quat.check_unit([1.0, 0, 0])
    with pytest.raises(NonFiniteError, match="must be finite"):
        quat.check_unit([np.nan, 0, 0, 1])


def test_log_exp_match_scipy_rotation_vectors() -> None:
    q = random_quaternions(100, 4)
    np.testing.assert_allclose(quat.log(q), to_scipy(q).as_rotvec(), atol=1e-12)
    np.testing.assert_allclose(quat.log(-q), quat.log(q), atol=1e-12)
    rotvec = np.random.default_rng(5).uniform(-1.8, 1.8, (100, 3))
    same_rotation(quat.exp(rotvec), from_scipy(Rotation.from_rotvec(rotvec)))
    tiny = np.array([[1e-12, -2e-12, 3e-13], [0.0, 0.0, 0.0]])
    np.testing.assert_allclose(quat.log(quat.exp(tiny)), tiny, atol=1e-24, rtol=1e-10)


def test_geodesic_distance_matches_scipy_and_is_sign_invariant() -> None:
    p, q = random_quaternions(100, 6), random_quaternions(100, 7)
    expected = (to_scipy(p).inv() * to_scipy(q)).magnitude()
    np.testing.assert_allclose(quat.geodesic_distance(p, q), expected, atol=1e-12)
    np.testing.assert_allclose(quat.geodesic_distance(p, -q), expected, atol=1e-12)
    small = quat.exp(np.array([1e-10, 0.0, 0.0]))
    assert abs(quat.geodesic_distance(quat.IDENTITY, small) - 1e-10) < 1e-22


def test_slerp_matches_scipy_and_takes_the_short_arc() -> None:
    q0, q1 = random_quaternions(2, 8)
    alpha = np.linspace(0.0, 1.0, 41)
    expected = from_scipy(Slerp([0.0, 1.0], to_scipy(np.stack([q0, q1])))(alpha))
    same_rotation(quat.slerp(q0, q1, alpha), expected)
    same_rotation(quat.slerp(q0, -q1, alpha), expected)
    path = quat.slerp(q0, q1, alpha)
    np.testing.assert_allclose(path[0], q0, atol=1e-15)
    assert quat.geodesic_distance(path[-1], q1) < 1e-12
    np.testing.assert_allclose(np.linalg.norm(path, axis=1), 1.0, atol=1e-14)
    assert np.all(np.sum(path[1:] * path[:-1], axis=1) > 0)


@pytest.mark.parametrize("angle", [1e-9, 1e-3, 1.0, 3.0])
def test_slerp_derivatives_match_finite_differences(angle: float) -> None:
    q0 = random_quaternions(1, 9)[0]
    q1 = quat.multiply(q0, quat.exp(angle * np.array([0.6, 0.0, 0.8])))
    alpha = np.linspace(-0.2, 1.2, 15)
    step = 1e-5
    central = (quat.slerp(q0, q1, alpha + step) - quat.slerp(q0, q1, alpha - step)) / (2 * step)
    np.testing.assert_allclose(quat.slerp(q0, q1, alpha, order=1), central, atol=1e-8)
    second = (quat.slerp(q0, q1, alpha + step, 1) - quat.slerp(q0, q1, alpha - step, 1)) / (2 * step)
    np.testing.assert_allclose(quat.slerp(q0, q1, alpha, order=2), second, atol=1e-8)
    with pytest.raises(QuaternionError, match="order must be 0, 1 or 2, got 3"):
        quat.slerp(q0, q1, alpha, order=3)


def test_angular_velocity_matches_finite_rotation_differences() -> None:
    t = np.linspace(0.0, 1.0, 11)
    rotvec = np.stack([np.sin(2 * t), 0.5 * t**2, np.cos(t) - 1], axis=1)

    def q_of(time: np.ndarray) -> np.ndarray:
        return quat.exp(np.stack([np.sin(2 * time), 0.5 * time**2, np.cos(time) - 1], axis=1))

    step = 1e-6
    q_dot = (q_of(t + step) - q_of(t - step)) / (2 * step)
    omega = quat.angular_velocity(quat.exp(rotvec), q_dot)
    # World frame: R(t + dt) R(t)^-1 ~ exp(omega dt).
    forward = (to_scipy(q_of(t + step)) * to_scipy(q_of(t - step)).inv()).as_rotvec() / (2 * step)
    np.testing.assert_allclose(omega, forward, atol=1e-7)


def test_make_continuous_removes_sign_jumps_and_keeps_rotations() -> None:
    path = quat.slerp(quat.IDENTITY, quat.exp([0.0, 0.0, 2.5]), np.linspace(0, 1, 30))
    signs = np.where(np.arange(30) % 3 == 1, -1.0, 1.0)
    flipped = signs[:, None] * path
    np.testing.assert_array_equal(quat.make_continuous(flipped), path)
    batch = quat.make_continuous(np.stack([flipped, -flipped]))
    np.testing.assert_array_equal(batch[0], path)
    np.testing.assert_array_equal(batch[1], -path)


def test_average_of_one_and_of_antipodal_copies() -> None:
    q = random_quaternions(1, 10)[0]
    np.testing.assert_allclose(quat.average(q[None]), q, atol=1e-15)
    np.testing.assert_allclose(quat.average(np.stack([q, -q, q])), q, atol=1e-15)
    spread = quat.multiply(q, quat.exp(np.array([[0.1, 0, 0], [-0.1, 0, 0]])))
    assert quat.geodesic_distance(quat.average(spread), q) < 1e-12


def test_to_matrix_matches_mujoco_for_a_batch():
    mujoco = pytest.importorskip("mujoco")
    q = quat.normalize(np.random.default_rng(3).normal(size=(5, 4)))
    expected = np.empty((5, 9))
    for row, quaternion in zip(expected, q, strict=True):
        mujoco.mju_quat2Mat(row, quaternion)
    np.testing.assert_allclose(quat.to_matrix(q), expected.reshape(5, 3, 3), atol=1e-15)
