"""The success discriminator: its candidates, its inputs, and that it corrects a mixture's wrong preference."""

from pathlib import Path

import numpy as np
import pytest

from vmp.exceptions import ConfigError, NotFittedError, SerializationError, ShapeError
from vmp.generalize.base import Mixture
from vmp.generalize.discriminator import SuccessDiscriminator, candidates, checked_candidates


def _two_modes(queries: np.ndarray, preferred: float = 0.8) -> Mixture:
    """At every query: a mode at w = (+1, +1) with weight ``preferred`` and one at (-1, -1)."""
    m = len(queries)
    means = np.broadcast_to(np.array([[1.0, 1.0], [-1.0, -1.0]]), (m, 2, 2)).copy()
    weights = np.tile([preferred, 1 - preferred], (m, 1))
    return Mixture(weights, means, np.full((m, 2, 2), 0.01))


def _sign_check(queries: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """The task: the first weight must have the sign of the query."""
    return np.sign(weights[:, 0]) == np.sign(queries[:, 0])


def test_candidates_put_the_means_first_and_describe_every_draw_by_its_component() -> None:
    q = np.linspace(-1, 1, 5)[:, None]
    mixture = _two_modes(q)
    found = candidates(mixture, 50, rng=0)
    assert found.weights.shape == (5, 52, 2) and found.features.shape == (5, 52, 2)
    np.testing.assert_array_equal(found.weights[:, :2], mixture.means)
    np.testing.assert_allclose(found.log_pi[:, :2], np.log(mixture.weights))
    np.testing.assert_array_equal(found.distance[:, :2], 0.0)
    draws = found.weights[:, 2:]
    component = (draws[..., 0] < 0).astype(int)  # the modes are 20 standard deviations apart
    np.testing.assert_allclose(found.log_pi[:, 2:], np.log(mixture.weights[0, component]))
    deviation = (draws - mixture.means[0, component]) / 0.1
    np.testing.assert_allclose(found.distance[:, 2:], np.mean(deviation**2, axis=2))
    assert 0.6 < np.mean(component == 0) < 0.95  # drawn by the mixing coefficients (0.8)
    only_draws = candidates(mixture, 3, rng=0, modes=False)
    assert only_draws.weights.shape == (5, 3, 2)


def test_checked_candidates_label_each_candidate_with_the_task_check() -> None:
    q = np.array([[-0.5], [0.5]])
    queries, found, solved = checked_candidates(_two_modes(q), q, _sign_check, 2, rng=1)
    np.testing.assert_array_equal(queries, q)
    expected = np.sign(found.weights[..., 0]) == np.sign(q)
    np.testing.assert_array_equal(solved, expected)
    np.testing.assert_array_equal(solved[:, :2], [[False, True], [True, False]])


def test_it_picks_the_mode_the_mixture_does_not_prefer_where_that_one_fails() -> None:
    rng = np.random.default_rng(0)
    train_q = rng.uniform(-1, 1, (400, 1))
    q, found, solved = checked_candidates(_two_modes(train_q), train_q, _sign_check, 4, rng)
    judge = SuccessDiscriminator(hidden=(32,), n_steps=400, seed=0).fit(q, found, solved)
    test_q = np.linspace(-0.95, 0.95, 40)[:, None]
    mixture = _two_modes(test_q)
    assert _sign_check(test_q, mixture.most_probable()).mean() == 0.5  # the preferred mode solves q > 0 only
    chosen, p = judge.choose(mixture, test_q, 0)
    assert _sign_check(test_q, chosen).mean() >= 0.95
    assert p.shape == (40,) and np.all((p >= 0) & (p <= 1))
    picked_from_samples, _ = judge.choose(mixture, test_q, 10, rng=2, modes=False)
    assert _sign_check(test_q, picked_from_samples).mean() >= 0.95


def test_the_same_seed_gives_the_same_discriminator() -> None:
    rng = np.random.default_rng(3)
    q0 = rng.uniform(-1, 1, (100, 1))
    q, found, solved = checked_candidates(_two_modes(q0), q0, _sign_check, 2, rng)
    one, two = (
        SuccessDiscriminator(hidden=(8,), n_steps=50, batch_size=64, seed=5).fit(q, found, solved)
        for _ in range(2)
    )
    np.testing.assert_array_equal(one.probability(q, found), two.probability(q, found))


def test_a_saved_discriminator_loads_with_the_same_predictions(tmp_path: Path) -> None:
    rng = np.random.default_rng(4)
    q0 = rng.uniform(-1, 1, (60, 1))
    q, found, solved = checked_candidates(_two_modes(q0), q0, _sign_check, 2, rng)
    judge = SuccessDiscriminator(hidden=(8, 4), n_steps=60, seed=2).fit(q, found, solved)
    judge.save(tmp_path / "judge")
    loaded = SuccessDiscriminator.load(tmp_path / "judge")
    assert loaded.hidden == (8, 4) and loaded.losses == judge.losses
    np.testing.assert_array_equal(loaded.probability(q, found), judge.probability(q, found))
    (tmp_path / "judge" / "scaling.npz").unlink()
    with pytest.raises(SerializationError, match="cannot read a success discriminator"):
        SuccessDiscriminator.load(tmp_path / "judge")
    with pytest.raises(NotFittedError, match="before saving"):
        SuccessDiscriminator().save(tmp_path / "unfitted")


def test_bad_input_gets_a_specific_error() -> None:
    q = np.array([[0.5], [0.7]])
    mixture = _two_modes(q)
    found = candidates(mixture, 1, rng=0)
    with pytest.raises(NotFittedError, match="fitted"):
        SuccessDiscriminator().probability(q, found)
    with pytest.raises(ConfigError, match="all 6 candidates failed"):
        SuccessDiscriminator().fit(q, found, np.zeros((2, 3), dtype=bool))
    with pytest.raises(ShapeError, match=r"solved must have the candidates' shape \(2, 3\)"):
        SuccessDiscriminator().fit(q, found, np.zeros((2, 2), dtype=bool))
    with pytest.raises(ShapeError, match="one per mixture"):
        checked_candidates(mixture, q[:1], _sign_check, 1)
    with pytest.raises(ConfigError, match="no candidates"):
        candidates(mixture, 0, modes=False)
    with pytest.raises(ConfigError, match="n_samples must be an integer >= 0, got -1"):
        candidates(mixture, -1)
    with pytest.raises(ConfigError, match="hidden must be"):
        SuccessDiscriminator(hidden=())
    with pytest.raises(ConfigError, match="batch_size must be an integer >= 1, got 0"):
        SuccessDiscriminator(batch_size=0)
