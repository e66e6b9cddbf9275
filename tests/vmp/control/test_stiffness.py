"""The adaptive strategy: stiffness ramps (eq. 5.10-5.11) and the abnormal score's integral."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vmp import ConfigError, NonFiniteError, ShapeError
from vmp.control import AbnormalScore, StiffnessSchedule


def schedule(**kwargs: float) -> StiffnessSchedule:
    """K_p,max 100, K_d,max 10, K_i,max 4, beta_p 50 / s, alpha_p 200 / s."""
    return StiffnessSchedule(100.0, 10.0, 4.0, rise_rate=50.0, fall_rate=200.0, **kwargs)


def test_ramps_follow_eq_5_10_and_5_11_and_switches_continue_from_the_current_value() -> None:
    gains = schedule()
    assert gains.gains == (100.0, 10.0, 4.0)  # starts stiff
    # adaptive from t_0 = 0, K_p(t_0) = 100: max(100 - 200 t, 0)
    assert gains.step(0.1, "adaptive").kp == pytest.approx(80.0)
    assert gains.step(0.2, "adaptive").kp == pytest.approx(40.0)  # t = 0.3
    # normal from t_0 = 0.3, K_p(t_0) = 40: min(40 + 50 (t - 0.3), 100)
    assert gains.step(0.1, "normal").kp == pytest.approx(45.0)
    assert gains.switch_time == pytest.approx(0.3)
    assert gains.step(0.5, "normal").kp == pytest.approx(70.0)  # t = 0.9
    # adaptive from t_0 = 0.9, K_p(t_0) = 70
    assert gains.step(0.2, "adaptive").kp == pytest.approx(30.0)  # t = 1.1
    assert gains.step(0.25, "adaptive").kp == 0.0  # 70 - 200 * 0.45 < 0: saturates at 0
    assert gains.compliant
    assert gains.step(1.0, "adaptive").kp == 0.0
    # normal from t_0 = 2.35, K_p(t_0) = 0
    assert gains.step(1.0, "normal").kp == pytest.approx(50.0)
    assert gains.step(1.5, "normal").kp == 100.0  # 0 + 50 * 2.5 > 100: saturates at K_p,max
    assert gains.time == pytest.approx(4.85)
    assert not gains.compliant


def test_derivative_and_integral_gains_scale_with_kp_over_kp_max() -> None:
    gains = schedule()
    kp, kd, ki = gains.step(0.15, "adaptive")  # K_p = 70, factor 0.7
    assert (kp, kd, ki) == pytest.approx((70.0, 7.0, 2.8))
    assert gains.factor == pytest.approx(0.7)


def test_initial_stiffness_and_mode() -> None:
    gains = schedule(initial=0.0, mode="adaptive")
    assert gains.compliant and gains.gains == (0.0, 0.0, 0.0)
    assert gains.step(0.0, "normal").kp == 0.0  # a zero step switches but does not ramp
    assert gains.step(0.4, "normal").kp == pytest.approx(20.0)


@pytest.mark.parametrize(
    "kwargs",
    [
        {"kp_max": 0.0},
        {"kd_max": -1.0},
        {"rise_rate": 0.0},
        {"fall_rate": math.inf},
        {"initial": 101.0},
        {"mode": "stiff"},
    ],
)
def test_bad_configuration_raises_config_error(kwargs: dict[str, object]) -> None:
    options: dict[str, object] = {"kp_max": 100.0, "kd_max": 10.0, "ki_max": 4.0, "rise_rate": 50.0}
    options |= {"fall_rate": 200.0, **kwargs}
    with pytest.raises(ConfigError):
        StiffnessSchedule(**options)  # type: ignore[arg-type]


def test_bad_step_raises_config_error() -> None:
    with pytest.raises(ConfigError, match="mode"):
        schedule().step(0.1, "compliant")  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match="dt"):
        schedule().step(-0.1, "normal")


# -------------------------------------------------------------------------------- abnormal score
def test_abnormal_score_integrates_over_the_horizon() -> None:
    detector = AbnormalScore(threshold=0.5, horizon=0.3)
    values = detector.run([1.0, 2.0, 3.0, 4.0, -10.0], dt=0.1)
    # sums of score * dt over the last three steps
    assert values == pytest.approx([0.1, 0.3, 0.6, 0.9, -0.3])
    assert detector.ready and detector.abnormal and detector.mode == "adaptive"


def test_abnormal_score_is_never_abnormal_before_the_horizon_is_filled() -> None:
    detector = AbnormalScore(threshold=5.0, horizon=0.3)
    detector.update(1.0, 0.1)
    detector.update(1.0, 0.1)
    assert not detector.ready and not detector.abnormal and detector.mode == "normal"
    detector.update(1.0, 0.1)
    assert detector.ready and detector.abnormal
    detector.reset()
    assert detector.value == 0.0 and not detector.ready


def test_abnormal_score_floor_bounds_a_spike() -> None:
    clipped = AbnormalScore(threshold=-5.0, horizon=0.5, floor=-20.0)
    literal = AbnormalScore(threshold=-5.0, horizon=0.5)
    scores = [10.0] * 5 + [-1e6] + [10.0] * 4
    assert clipped.run(scores, 0.1)[-1] == pytest.approx(0.1 * (4 * 10.0 - 20.0))
    assert not clipped.abnormal
    assert literal.run(scores, 0.1)[-1] == pytest.approx(0.1 * (4 * 10.0 - 1e6))
    assert literal.abnormal


def test_threshold_from_normal_scores() -> None:
    scores = 10.0 + np.sin(np.arange(100))
    detector = AbnormalScore.from_normal(scores, dt=0.01, horizon=0.1, margin=0.2)
    values = AbnormalScore(-math.inf, 0.1).run(scores, 0.01)[9:]
    assert detector.threshold == pytest.approx(values.min() - 0.2)
    with pytest.raises(ShapeError, match="horizon"):
        AbnormalScore.from_normal(scores[:5], dt=0.01, horizon=0.1, margin=0.2)


def test_abnormal_score_bad_inputs_raise() -> None:
    with pytest.raises(ConfigError, match="horizon"):
        AbnormalScore(0.0, horizon=0.0)
    with pytest.raises(NonFiniteError):
        AbnormalScore(0.0, 1.0).update(math.nan, 0.1)
    with pytest.raises(ConfigError, match="dt"):
        AbnormalScore(0.0, 1.0).update(1.0, 0.0)
    with pytest.raises(ShapeError):
        AbnormalScore(0.0, 1.0).run(np.zeros((2, 2)), 0.1)


def test_a_zero_probability_window_makes_the_score_abnormal_until_it_leaves_the_horizon() -> None:
    detector = AbnormalScore(threshold=0.0, horizon=0.2)
    detector.run([1.0, -math.inf], 0.1)
    assert detector.value == -math.inf and detector.abnormal
    detector.run([1.0, 1.0], 0.1)
    assert detector.value == pytest.approx(0.2) and not detector.abnormal
