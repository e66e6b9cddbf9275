"""The outcome model: a GP of where weights send the outcome, and the success probability it implies."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.stats

from vmp.exceptions import ConfigError, NotFittedError, ShapeError
from vmp.generalize.base import Mixture
from vmp.generalize.outcome import OutcomeModel

RADIUS = 0.1
MAP = np.array([[0.3, -0.1, 0.0, 0.2], [0.05, 0.25, -0.2, 0.0]])  # y = MAP w, (2, 4)


def rollouts(n: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    w = rng.normal(0.0, 1.0, (n, 4))
    return w, w @ MAP.T + rng.normal(0.0, 0.01, (n, 2))


@pytest.fixture(scope="module")
def model() -> OutcomeModel:
    return OutcomeModel(RADIUS, seed=0).fit(*rollouts(200))


def test_the_model_predicts_the_outcome_and_a_narrow_spread_where_it_has_seen_rollouts(model) -> None:
    w, y = rollouts(50, seed=1)
    mean, spread = model.predict(w)
    assert mean.shape == (50, 2) and spread.shape == (50,)
    assert np.abs(mean - y).max() < 0.05 and np.all(spread < 0.05)
    _, far = model.predict(np.full((1, 4), 8.0))  # 8 standard deviations from every rollout
    assert far[0] > 3 * spread.max()


def test_the_probability_is_the_noncentral_chi_square_of_the_predicted_stop(model) -> None:
    w = rollouts(6, seed=2)[0].reshape(2, 3, 4)
    queries = np.array([[0.0, 0.0], [0.2, -0.1]])
    p = model.probability(queries, w)
    mean, spread = model.predict(w)
    draws = np.random.default_rng(3).standard_normal((20000, 2))
    for i in range(2):
        for j in range(3):
            stops = mean[i, j] + spread[i, j] * draws
            inside = np.mean(np.linalg.norm(stops - queries[i], axis=1) < RADIUS)
            assert p[i, j] == pytest.approx(inside, abs=0.01)
            offset = float(np.sum((mean[i, j] - queries[i]) ** 2))
            assert p[i, j] == pytest.approx(
                scipy.stats.ncx2.cdf(RADIUS**2 / spread[i, j] ** 2, 2, offset / spread[i, j] ** 2)
            )


def test_choose_takes_the_candidate_whose_outcome_lands_nearest_the_target(model) -> None:
    target = np.array([[0.3, 0.05]])  # MAP @ e_0
    means = np.stack([np.zeros(4), np.eye(4)[0], -np.eye(4)[0]])[
        None
    ]  # (1, 3, 4): only the second lands there
    mixture = Mixture(np.array([[0.6, 0.2, 0.2]]), means, np.full((1, 3, 4), 1e-6))
    chosen, p = model.choose(mixture, target, 0)
    np.testing.assert_allclose(chosen[0], np.eye(4)[0])
    assert p[0] > 0.9


def test_bad_inputs_raise_named_errors(model) -> None:
    with pytest.raises(ConfigError, match="radius"):
        OutcomeModel(0.0)
    with pytest.raises(ConfigError, match="max_points"):
        OutcomeModel(0.1, max_points=1)
    with pytest.raises(NotFittedError):
        OutcomeModel(0.1).predict(np.zeros((1, 4)))
    with pytest.raises(ShapeError, match="as many rows"):
        OutcomeModel(0.1).fit(np.zeros((3, 4)), np.zeros((2, 2)))
    with pytest.raises(ShapeError, match="end in 4 values"):
        model.predict(np.zeros((2, 3)))
    with pytest.raises(ShapeError, match="for 2 queries"):
        model.probability(np.zeros((2, 2)), np.zeros((3, 1, 4)))
