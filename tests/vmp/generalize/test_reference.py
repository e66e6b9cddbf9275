"""The calibration references: nearest demonstration and zero weights."""

from pathlib import Path

import numpy as np
import pytest

from vmp.generalize import Generalizer
from vmp.generalize.reference import NearestDemonstration, ZeroWeights


def test_nearest_answers_the_training_weights_at_the_training_queries() -> None:
    rng = np.random.default_rng(0)
    q, w = rng.normal(size=(30, 3)), rng.normal(size=(30, 8))
    np.testing.assert_array_equal(NearestDemonstration().fit(q, w).most_probable(q), w)


def test_nearest_measures_distance_in_standardised_units() -> None:
    # the second parameter spans 1000 times the first: in raw units it would decide alone
    q = np.array([[0.0, 0.0], [0.0, 1000.0], [1.0, 500.0]])
    w = np.arange(3.0)[:, None] * np.ones((1, 2))
    query = np.array([[1.0, 100.0]])  # raw: row 0 is nearest (400 closer); standardised: row 2
    assert np.argmin(((q - query) ** 2).sum(axis=1)) == 0
    assert NearestDemonstration().fit(q, w).most_probable(query)[0, 0] == 2.0


def test_zero_weights_answer_zeros_of_the_trained_width() -> None:
    rng = np.random.default_rng(1)
    model = ZeroWeights(variance=0.5).fit(rng.normal(size=(5, 2)), rng.normal(size=(5, 6)))
    mixture = model.predict(rng.normal(size=(4, 2)))
    np.testing.assert_array_equal(mixture.means, np.zeros((4, 1, 6)))
    np.testing.assert_array_equal(mixture.variances, np.full((4, 1, 6), 0.5))


def test_samples_spread_with_the_given_variance() -> None:
    rng = np.random.default_rng(2)
    q, w = rng.normal(size=(10, 2)), rng.normal(size=(10, 3))
    samples = NearestDemonstration(variance=4.0).fit(q, w).sample(q[0], 20000, rng)
    np.testing.assert_allclose(samples.mean(axis=0), w[0], atol=0.05)
    np.testing.assert_allclose(samples.std(axis=0), 2.0, rtol=0.03)


@pytest.mark.parametrize("model", [NearestDemonstration(variance=0.2), ZeroWeights()])
def test_save_load_round_trip(model: Generalizer, tmp_path: Path) -> None:
    rng = np.random.default_rng(3)
    q, w = rng.normal(size=(12, 2)), rng.normal(size=(12, 4))
    model.fit(q, w).save(tmp_path)
    loaded = Generalizer.load(tmp_path)
    assert type(loaded) is type(model)
    np.testing.assert_array_equal(loaded.most_probable(q + 0.1), model.most_probable(q + 0.1))
