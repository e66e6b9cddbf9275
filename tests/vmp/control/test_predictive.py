"""Force predictive models (sec. 5.2.2, eq. 5.12), their mixture, and the abnormal score."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import torch

from vmp import ConfigError, NotFittedError, SerializationError, ShapeError
from vmp.control import AbnormalScore
from vmp.control.predictive import ForcePredictiveModel, PredictiveMixture, sliding_windows

torch.set_num_threads(1)

DT = 0.01  # [s]
L = 10  # window [samples]
PUSH = slice(400, 500)  # samples of the planted external push


def wiping(n: int, regime: str, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Tangential velocities (n, 2) [m/s] of a circular wiping and the forces (n, 2) [N].

    The speed varies slowly; the force is a smooth function of the velocity history (friction
    plus a lagged viscous term, time constant 3 samples) and 0.05 N of noise. Regime "B" is another
    surface: a different friction law and a constant offset.
    """
    rng = np.random.default_rng(seed)
    t = np.arange(n) * DT
    omega = np.pi * (1.0 + 0.3 * np.sin(0.5 * t + rng.uniform(0.0, 2 * np.pi)))  # [rad/s]
    phase = np.cumsum(omega) * DT
    velocity = 0.1 * omega[:, None] * np.stack([-np.sin(phase), np.cos(phase)], axis=1)
    lagged = np.zeros_like(velocity)
    for i in range(1, n):
        lagged[i] = lagged[i - 1] + (velocity[i] - lagged[i - 1]) * DT / 0.03
    if regime == "A":
        force = -4.0 * np.tanh(velocity / 0.2) - 5.0 * lagged
    else:
        force = -2.0 * np.tanh(velocity / 0.2) + 6.0 * lagged + np.array([1.0, -1.0])
    return velocity, force + 0.05 * rng.standard_normal(force.shape)


def windows(velocity: np.ndarray, force: np.ndarray, stride: int = 1) -> tuple[np.ndarray, np.ndarray]:
    return sliding_windows(velocity, L)[::stride], sliding_windows(force, L)[::stride]


def train(regime: str) -> ForcePredictiveModel:
    model = ForcePredictiveModel(L, 2, 2, hidden=16, n_components=2, n_steps=300, learning_rate=5e-3)
    return model.fit(*windows(*wiping(1200, regime, seed=0 if regime == "A" else 1), stride=4))


@pytest.fixture(scope="module")
def model_a() -> ForcePredictiveModel:
    return train("A")


@pytest.fixture(scope="module")
def model_b() -> ForcePredictiveModel:
    return train("B")


def pushed() -> tuple[np.ndarray, np.ndarray]:
    """A held-out regime-A run with an external push of 1.5 N along x over PUSH."""
    velocity, force = wiping(800, "A", seed=5)
    force[PUSH] += np.array([1.5, 0.0])
    return velocity, force


def test_normal_windows_score_higher_than_pushed_ones(model_a: ForcePredictiveModel) -> None:
    normal = model_a.log_prob(*windows(*wiping(800, "A", seed=5)))
    pushed_scores = model_a.log_prob(*windows(*pushed()))
    inside = pushed_scores[PUSH.start : PUSH.stop - L + 1]  # windows entirely in the push
    # measured: normal median 23.2, 5th percentile 17.2; inside the push at most -681
    assert np.median(normal) > 10.0
    assert inside.max() < np.percentile(normal, 5) - 100.0
    assert model_a.history[-1] < model_a.history[0]


def test_score_of_one_window_equals_log_prob(model_a: ForcePredictiveModel) -> None:
    v, f = windows(*wiping(100, "A", seed=7))
    assert model_a.score(v[3], f[3]) == pytest.approx(model_a.log_prob(v, f)[3], rel=1e-5)


def test_log_prob_is_the_predicted_mixture_density(model_a: ForcePredictiveModel) -> None:
    v, f = windows(*wiping(60, "A", seed=8))
    mixture = model_a.predict(v)
    assert mixture.means.shape == (v.shape[0], 2, L * 2)
    assert mixture.weights.sum(axis=1) == pytest.approx(np.ones(v.shape[0]), rel=1e-5)
    by_numpy = mixture.log_density(f.reshape(f.shape[0], -1))  # time-major flattening
    assert model_a.log_prob(v, f) == pytest.approx(by_numpy, rel=1e-4, abs=1e-3)


def test_abnormal_score_crosses_the_threshold_only_during_the_push(model_a: ForcePredictiveModel) -> None:
    horizon = 0.1
    calibration = model_a.log_prob(*windows(*wiping(800, "A", seed=6)))
    detector = AbnormalScore.from_normal(calibration, DT, horizon, margin=1.0)
    abnormal = []
    for score in model_a.log_prob(*windows(*pushed())):
        detector.update(score, DT)
        abnormal.append(detector.abnormal)
    # window j covers samples j .. j + L - 1; it overlaps the push for j in [PUSH.start - L + 1, PUSH.stop)
    alarms = np.flatnonzero(abnormal)  # measured: 393 .. 507
    first_overlap, last_affected = PUSH.start - L + 1, PUSH.stop - 1 + round(horizon / DT)
    assert alarms.size > 0.8 * (PUSH.stop - PUSH.start)
    assert alarms.min() >= first_overlap and alarms.max() <= last_affected
    assert detector.mode == "normal"  # recovered at the end of the run


def test_a_mixture_accepts_both_regimes_and_each_model_alone_rejects_the_other(
    model_a: ForcePredictiveModel, model_b: ForcePredictiveModel
) -> None:
    mixture = PredictiveMixture([model_a])
    mixture.add(model_b)  # trained on the data of the "failed recovery"
    held_out = {"A": windows(*wiping(400, "A", seed=11)), "B": windows(*wiping(400, "B", seed=12))}
    for regime, data in held_out.items():
        mixed = mixture.log_prob(*data)
        alone = {"A": model_a, "B": model_b}
        own, other = alone[regime].log_prob(*data), alone["B" if regime == "A" else "A"].log_prob(*data)
        assert np.all(mixed >= np.maximum(own, other) - 1e-6)  # log of a sum of probabilities
        assert np.median(mixed) > 10.0 and np.percentile(mixed, 5) > 0.0
        # measured: the other model's best window scores -54 (A's data) and -2494 (B's data)
        assert other.max() < np.percentile(mixed, 5) - 50.0


def test_save_and_load_give_identical_scores(
    tmp_path: Path, model_a: ForcePredictiveModel, model_b: ForcePredictiveModel
) -> None:
    data = windows(*pushed(), stride=7)
    model_a.save(tmp_path / "a")
    assert json.loads((tmp_path / "a" / "config.json").read_text())["window"] == L
    loaded = ForcePredictiveModel.load(tmp_path / "a")
    assert np.array_equal(loaded.log_prob(*data), model_a.log_prob(*data))
    mixture = PredictiveMixture([model_a, model_b])
    mixture.save(tmp_path / "mix")
    assert np.array_equal(PredictiveMixture.load(tmp_path / "mix").log_prob(*data), mixture.log_prob(*data))


def test_loading_something_else_raises(tmp_path: Path, model_a: ForcePredictiveModel) -> None:
    with pytest.raises(SerializationError, match=r"config\.json"):
        ForcePredictiveModel.load(tmp_path)
    model_a.save(tmp_path / "a")
    with pytest.raises(SerializationError, match="predictive_mixture"):
        PredictiveMixture.load(tmp_path / "a")
    (tmp_path / "a" / "network.pt").write_bytes(b"not a state dict")
    with pytest.raises(SerializationError):
        ForcePredictiveModel.load(tmp_path / "a")


def test_training_is_seeded() -> None:
    data = windows(*wiping(120, "A", seed=3), stride=3)
    first, second = (ForcePredictiveModel(L, 2, 2, hidden=4, n_steps=5, seed=1).fit(*data) for _ in range(2))
    assert first.history == second.history
    assert np.array_equal(first.log_prob(*data), second.log_prob(*data))
    batched = ForcePredictiveModel(L, 2, 2, hidden=4, n_steps=5, batch_size=8).fit(*data)
    assert len(batched.history) == 5


def test_bad_shapes_raise_shape_error(model_a: ForcePredictiveModel) -> None:
    v, f = windows(*wiping(40, "A", seed=9))
    with pytest.raises(ShapeError, match=r"\(m, 10, 2\)"):
        model_a.log_prob(v[:, :5], f)
    with pytest.raises(ShapeError, match="force_windows"):
        model_a.log_prob(v, f[..., :1])
    with pytest.raises(ShapeError, match="as many windows"):
        model_a.log_prob(v, f[:3])
    with pytest.raises(ShapeError, match="one window"):
        model_a.score(v, f)
    with pytest.raises(ShapeError, match="velocity_windows"):
        ForcePredictiveModel(L, 3, 2).fit(v, f)
    with pytest.raises(ShapeError, match="window"):
        sliding_windows(np.zeros((5, 2)), L)


def test_bad_configuration_and_unfitted_use_raise() -> None:
    with pytest.raises(ConfigError, match="window"):
        ForcePredictiveModel(0, 2, 2)
    with pytest.raises(ConfigError, match="log_variance_range"):
        ForcePredictiveModel(L, 2, 2, log_variance_range=(1.0, 0.0))
    with pytest.raises(NotFittedError):
        ForcePredictiveModel(L, 2, 2).predict(np.zeros((1, L, 2)))
    with pytest.raises(NotFittedError):
        PredictiveMixture().score(np.zeros((L, 2)), np.zeros((L, 2)))


def test_a_mixture_rejects_models_of_other_shapes(model_a: ForcePredictiveModel) -> None:
    other = ForcePredictiveModel(L, 2, 1, hidden=4, n_steps=2).fit(np.zeros((3, L, 2)), np.zeros((3, L, 1)))
    with pytest.raises(ConfigError, match="window, n_inputs, n_outputs"):
        PredictiveMixture([model_a, other])


def test_sliding_windows_layout() -> None:
    series = np.arange(12.0).reshape(6, 2)
    result = sliding_windows(series, 3)
    assert result.shape == (4, 3, 2)
    assert np.array_equal(result[1], series[1:4])
