"""CMA-ES and PI^BB on a known function, PI^BB's update by hand, reproducibility and argument errors."""

from __future__ import annotations

import numpy as np
import pytest

from vmp.exceptions import ConfigError, NonFiniteError, ShapeError
from vmp.improve import CMAES, PIBB, improve, improve_all, make_search, pibb_weights

GOAL = np.linspace(-1.0, 2.0, 10)
CURVATURE = np.diag(np.linspace(1.0, 4.0, 10))


def quadratic(weights: np.ndarray) -> np.ndarray:
    """(B,) cost (w - goal)^T A (w - goal) of (B, 10) weights; 0 at the goal."""
    error = weights - GOAL
    return np.einsum("bi,ij,bj->b", error, CURVATURE, error)


@pytest.mark.parametrize("method", ["cmaes", "pibb"])
def test_both_methods_converge_on_a_quadratic_in_10d(method: str) -> None:
    start = quadratic(np.zeros((1, 10)))[0]  # 22.5
    result = improve(np.zeros(10), np.eye(10), quadratic, method, n_updates=80, batch_size=10, rng=1)
    # CMA-ES adapts its step size down to the optimum; PI^BB's exploration stops at its floor
    # (0.1 of the initial standard deviation), so its mean settles within that noise of the goal
    tolerance, distance = (1e-4, 0.05) if method == "cmaes" else (5e-3, 0.35)
    assert result.best_cost < tolerance * start
    assert quadratic(result.final_mean[None])[0] < 10 * tolerance * start
    assert np.linalg.norm(result.final_mean - GOAL) < distance
    best = [update.best_cost for update in result.history]
    assert best == sorted(best, reverse=True)  # best so far never gets worse
    assert result.best_cost == pytest.approx(quadratic(result.best_weights[None])[0])
    assert [update.rollouts for update in result.history] == list(range(10, 810, 10))
    assert result.rollouts == 800 and result.costs.shape == (80, 10)


def test_pibb_update_is_the_weighted_average_for_two_samples() -> None:
    search = PIBB(np.zeros(2), np.eye(2), batch_size=2, eliteness=2.0, decay=0.5, floor=0.2, rng=3)
    samples = search.ask()
    search.tell([1.0, 3.0])
    # weights exp(0) = 1 and exp(-2 (3 - 1) / (3 - 1)) = e^-2, normalised
    expected = (samples[0] + np.exp(-2.0) * samples[1]) / (1.0 + np.exp(-2.0))
    np.testing.assert_allclose(search.mean, expected)
    np.testing.assert_allclose(search.covariance, 0.25 * np.eye(2))  # decay^2
    for _ in range(3):
        search.ask()
        search.tell([0.0, 0.0])
    np.testing.assert_allclose(search.covariance, 0.04 * np.eye(2))  # 0.5^4 < floor^2
    np.testing.assert_allclose(pibb_weights([5.0, 5.0, 5.0], 10.0), np.full(3, 1 / 3))


def test_pibb_samples_follow_the_given_covariance() -> None:
    covariance = np.array([[2.0, 0.6], [0.6, 0.5]])
    search = PIBB([1.0, -1.0], covariance, batch_size=20000, rng=0)
    samples = search.ask()
    np.testing.assert_allclose(samples.mean(axis=0), [1.0, -1.0], atol=0.03)
    np.testing.assert_allclose(np.cov(samples.T), covariance, atol=0.04)


def test_cmaes_starts_at_the_given_gaussian() -> None:
    covariance = np.array([[2.0, 0.6], [0.6, 0.5]])
    search = CMAES([1.0, -1.0], covariance, batch_size=10, sigma=0.5, rng=0)
    np.testing.assert_allclose(search.mean, [1.0, -1.0])
    np.testing.assert_allclose(search.covariance, 0.25 * covariance, rtol=1e-4)  # cma's C carries ~1e-5


@pytest.mark.parametrize("method", ["cmaes", "pibb"])
def test_a_seed_reproduces_a_run_whatever_numpys_global_state(method: str) -> None:
    runs = []
    for global_seed in (0, 1):
        np.random.seed(global_seed)  # noqa: NPY002 - the global state cma would draw from by default
        runs.append(improve(np.zeros(10), np.eye(10), quadratic, method, n_updates=5, batch_size=6, rng=7))
    np.testing.assert_array_equal(runs[0].costs, runs[1].costs)
    np.testing.assert_array_equal(runs[0].final_mean, runs[1].final_mean)
    other = improve(np.zeros(10), np.eye(10), quadratic, method, n_updates=5, batch_size=6, rng=8)
    assert not np.array_equal(runs[0].costs, other.costs)


def test_lockstep_searches_match_their_single_runs_and_evaluate_once_per_update() -> None:
    calls = []

    def evaluate(batch: np.ndarray) -> np.ndarray:
        calls.append(batch.shape)
        return np.stack([quadratic(b) for b in batch])

    searches = [make_search(m, np.zeros(10), np.eye(10), 6, rng=5) for m in ("cmaes", "pibb")]
    together = improve_all(searches, evaluate, n_updates=4)
    assert calls == [(2, 6, 10)] * 4
    for method, result in zip(("cmaes", "pibb"), together, strict=True):
        alone = improve(np.zeros(10), np.eye(10), quadratic, method, n_updates=4, batch_size=6, rng=5)
        np.testing.assert_array_equal(result.costs, alone.costs)


def test_the_callback_stops_the_run() -> None:
    seen = []

    def stop_after_three(k: int, updates: list) -> bool:
        seen.append((k, updates[0].rollouts))
        return k == 2

    result = improve(
        np.zeros(10), np.eye(10), quadratic, "pibb", n_updates=50, batch_size=4, callback=stop_after_three
    )
    assert seen == [(0, 4), (1, 8), (2, 12)]
    assert len(result.history) == 3 and result.rollouts == 12


def test_bad_arguments_raise_errors_naming_the_value() -> None:
    with pytest.raises(ConfigError, match="unknown method 'adam'"):
        improve(np.zeros(2), np.eye(2), quadratic, "adam")
    with pytest.raises(ShapeError, match=r"covariance must have shape \(2, 2\).*\(3, 3\)"):
        PIBB(np.zeros(2), np.eye(3))
    with pytest.raises(ConfigError, match="positive definite, got smallest eigenvalue -1"):
        CMAES(np.zeros(2), np.diag([1.0, -1.0]))
    with pytest.raises(ConfigError, match="symmetric"):
        PIBB(np.zeros(2), [[1.0, 0.5], [0.0, 1.0]])
    with pytest.raises(NonFiniteError, match="mean must be finite, got nan"):
        PIBB([0.0, np.nan], np.eye(2))
    with pytest.raises(ConfigError, match="batch_size must be an integer >= 2, got 1"):
        PIBB(np.zeros(2), np.eye(2), batch_size=1)
    with pytest.raises(ConfigError, match=r"decay must lie in \(0, 1\], got 1.5"):
        PIBB(np.zeros(2), np.eye(2), decay=1.5)
    with pytest.raises(ConfigError, match="eliteness must be > 0, got 0"):
        PIBB(np.zeros(2), np.eye(2), eliteness=0)
    with pytest.raises(ConfigError, match="sigma must be > 0, got -1"):
        CMAES(np.zeros(2), np.eye(2), sigma=-1.0)
    with pytest.raises(ConfigError, match="n_updates must be an integer >= 1, got 0"):
        improve(np.zeros(2), np.eye(2), quadratic, n_updates=0)
    search = PIBB(np.zeros(2), np.eye(2), batch_size=3)
    with pytest.raises(ConfigError, match="call ask"):
        search.tell([1.0, 2.0, 3.0])
    search.ask()
    with pytest.raises(ShapeError, match=r"costs must have shape \(3,\), got \(2,\)"):
        search.tell([1.0, 2.0])
    with pytest.raises(NonFiniteError, match="costs must be finite, got inf"):
        search.tell([1.0, np.inf, 3.0])
    with pytest.raises(ShapeError, match=r"evaluate must return costs of shape \(1, 4\)"):
        improve(np.zeros(2), np.eye(2), lambda w: np.zeros(3), batch_size=4)
