"""Mixture of experts: LOO-EM against EM (fig. 4.2), batched LOO training, GP LOO, save/load, errors."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
import torch
from sklearn.gaussian_process import GaussianProcessRegressor

from vmp.exceptions import ConfigError, NonFiniteError, NotFittedError, ShapeError
from vmp.generalize.base import Generalizer
from vmp.generalize.batched_mlp import BatchedMLP, train_masked
from vmp.generalize.experts import GPExperts, MLPExperts
from vmp.generalize.moe import MixtureOfExperts

pytestmark = pytest.mark.filterwarnings("ignore::sklearn.exceptions.ConvergenceWarning")


@pytest.fixture(autouse=True, scope="module")
def one_torch_thread() -> Iterator[None]:
    """Tiny batched matrix products: threads only contend on the 2 shared cores."""
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(threads)


def two_models(n: int = 16) -> tuple[np.ndarray, np.ndarray]:
    """Eq. 4.6 at n evenly spaced x in [-1, 1]: (n, 1) queries and (n, 1) weights."""
    x = np.linspace(-1.0, 1.0, n)
    return x[:, None], np.where(x <= 0, 1 / x + 1, 1 / x - 1)[:, None]


def two_lines(n: int = 24) -> tuple[np.ndarray, np.ndarray]:
    """Two linear models on either side of q = 0 (jump of 3 at the border), 2-D weights."""
    q = np.linspace(-1.0, 1.0, n)[:, None]
    w = np.where(q < 0, np.hstack([2 * q, -q]), np.hstack([3 - q, 2 + 0.5 * q]))
    return q, w


def test_loo_em_beats_em_on_a_small_fig_4_2() -> None:
    """Same random initial associations; LOO-EM separates the branches, EM stays stuck."""
    q, w = two_models()
    test = np.concatenate([np.linspace(-1, -1 / 15, 100), np.linspace(1 / 15, 1, 100)])[:, None]
    truth = np.where(test <= 0, 1 / test + 1, 1 / test - 1)
    errors: dict[str, list[float]] = {"em": [], "loo": []}
    separated = 0
    for seed in range(3):
        for em in ("em", "loo"):
            model = MixtureOfExperts(
                2,
                em=em,
                init="random",
                n_iterations=5,
                n_steps=300,
                loo_steps=150,  # the quick fig. 4.2's
                learning_rate=0.03,
                seed=seed,
            ).fit(q, w)
            errors[em].append(float(np.abs(model.most_probable(test) - truth).mean()))
            if em == "loo":
                labels = model.labels_  # type: ignore[attr-defined]
                separated += len(set(labels[:8])) == 1 and len(set(labels[8:])) == 1
    # measured (numpy 2.4, torch 2.13): EM 0.360 / 0.656 / 0.301, LOO-EM 0.115 / 0.256 / 0.111;
    # seed 1's LOO-EM has not converged after its 5 rounds: 3 right-branch samples are in the left expert
    assert np.mean(errors["loo"]) < 0.5 * np.mean(errors["em"])
    assert max(errors["loo"]) < min(errors["em"])
    assert separated >= 2


def test_loo_em_is_deterministic_for_a_seed() -> None:
    q, w = two_models()
    fits = [
        MixtureOfExperts(2, init="random", n_iterations=3, n_steps=60, loo_steps=20, seed=7).fit(q, w)
        for _ in range(2)
    ]
    first, second = (fit.labels_ for fit in fits)  # type: ignore[attr-defined]
    assert np.array_equal(first, second)
    query = np.linspace(-1.0, 1.0, 7)[:, None]
    assert np.array_equal(fits[0].predict(query).means, fits[1].predict(query).means)


def test_batched_training_equals_separate_trainings() -> None:
    """Adam is elementwise: model b of a batch trains exactly as it would alone."""
    rng = np.random.default_rng(0)
    x, y = rng.normal(size=(10, 2)), rng.normal(size=(10, 3))
    masks = rng.random((3, 10)) < 0.6
    batch = BatchedMLP(3, 2, 3, 8, torch.Generator().manual_seed(0))
    alone = batch.take(np.arange(3))
    with torch.no_grad():
        for parameter in alone.parameters():
            parameter[[0, 2]] = 0.0
    single = BatchedMLP(1, 2, 3, 8, torch.Generator())
    with torch.no_grad():
        for mine, source in zip(single.parameters(), batch.parameters(), strict=True):
            mine.copy_(source[1:2])
    train_masked(batch, x, y, masks, 50, 0.01)
    train_masked(single, x, y, masks[1:2], 50, 0.01)
    for trained, reference in zip(batch.parameters(), single.parameters(), strict=True):
        torch.testing.assert_close(trained[1:2], reference, rtol=1e-5, atol=1e-6)


def test_mlp_leave_one_out_predictions_equal_training_each_model_alone() -> None:
    """Expert e (n_steps) and the leave-one-out model of sample i (loo_steps; models e and K + i of
    the initial batch), trained in batches, equal each network trained alone on its own samples,
    to float rounding (the batch sums its gradients in the order of all n samples)."""
    rng = np.random.default_rng(5)
    n, k, hidden, steps, loo_steps = 12, 3, 40, 40, 15
    x, y = rng.normal(size=(n, 2)), rng.normal(size=(n, 3))
    labels = np.array([0, 1, 0, 0, 1, 0, 2, 1, 0, 0, 1, 0])  # 7, 4 and 1 samples
    experts = MLPExperts(k, 2, 3, hidden, steps, 0.02, loo_steps)
    loo = experts.fit(x, y, labels, True, 11)
    initial = BatchedMLP(k + n, 2, 3, hidden, torch.Generator().manual_seed(11))

    def alone(model: int, samples: np.ndarray, query: np.ndarray, n_steps: int) -> np.ndarray:
        single = initial.take(np.array([model]))
        train_masked(
            single, x[samples], y[samples], np.ones((1, int(samples.sum())), dtype=bool), n_steps, 0.02
        )
        return single.evaluate(query)[0]

    predictions = experts.predict(x)  # (K, n, 3)
    for e in range(k):
        np.testing.assert_allclose(predictions[e], alone(e, labels == e, x, steps), rtol=1e-5, atol=1e-6)
    for i in range(n):
        mine = (labels == labels[i]) & (np.arange(n) != i)
        # alone in its expert: the mean
        expected = alone(k + i, mine, x[i : i + 1], loo_steps)[0] if mine.any() else np.zeros(3)
        np.testing.assert_allclose(loo[i], expected, rtol=1e-5, atol=1e-6)


def test_gp_leave_one_out_closed_form_equals_refitting_without_the_sample() -> None:
    rng = np.random.default_rng(3)
    x, y = rng.uniform(-1, 1, (9, 1)), rng.normal(size=(9, 2))
    labels = np.array([0, 0, 0, 0, 1, 1, 1, 1, 1])
    experts = GPExperts(2, 1, 2)
    loo = experts.fit(x, y, labels, True, 0)
    for i in range(9):
        mine = (labels == labels[i]) & (np.arange(9) != i)
        kernel = experts.models[labels[i]].kernel_  # type: ignore[union-attr]
        refit = GaussianProcessRegressor(kernel, optimizer=None).fit(x[mine], y[mine])
        np.testing.assert_allclose(loo[i], refit.predict(x[i : i + 1])[0], rtol=1e-6, atol=1e-9)


@pytest.mark.parametrize("selector", ["nearest", "classifier"])
def test_gp_experts_recover_two_linear_models(selector: str) -> None:
    q, w = two_lines()
    model = MixtureOfExperts(2, expert="gpr", em="loo", selector=selector, init="random", seed=1).fit(q, w)
    labels = model.labels_  # type: ignore[attr-defined]
    assert len(set(labels[:12])) == 1 and len(set(labels[12:])) == 1 and labels[0] != labels[-1]
    query = np.array([[-0.5], [0.55]])
    np.testing.assert_allclose(model.most_probable(query), [[-1.0, 0.5], [2.45, 2.275]], atol=1e-3)
    mixture = model.predict(query)
    assert mixture.weights.shape == (2, 2) and mixture.means.shape == (2, 2, 2)
    np.testing.assert_allclose(mixture.weights.sum(axis=1), 1.0)
    assert np.all(mixture.variances == 0.01)


def test_a_single_expert_is_a_plain_regressor() -> None:
    q, w = two_lines()
    model = MixtureOfExperts(1, expert="gpr", em="em").fit(q[:12], w[:12])
    np.testing.assert_allclose(model.most_probable([-0.3]), [-0.6, 0.3], atol=1e-3)


@pytest.mark.parametrize(
    ("expert", "selector"), [("mlp", "nearest"), ("mlp", "classifier"), ("gpr", "classifier")]
)
def test_save_load_round_trip_is_identical(expert: str, selector: str, tmp_path: Path) -> None:
    q, w = two_lines(12)
    model = MixtureOfExperts(2, expert=expert, selector=selector, n_iterations=2, n_steps=30, seed=4)
    model.fit(q, w)
    query = np.linspace(-1.2, 1.2, 9)[:, None]
    before = model.predict(query)
    model.save(tmp_path)
    loaded = Generalizer.load(tmp_path)
    after = loaded.predict(query)
    assert isinstance(loaded, MixtureOfExperts) and loaded.selector == selector
    for field in ("weights", "means", "variances"):
        assert np.array_equal(getattr(before, field), getattr(after, field))
    assert sorted(p.name for p in tmp_path.iterdir())[0] == "config.json"


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"n_experts": 0}, r"n_experts \(K\) must be an integer >= 1, got 0"),
        ({"expert": "svm"}, r"expert must be one of \['mlp', 'gpr'\], got 'svm'"),
        ({"em": "soft"}, r"em must be one of \['em', 'loo'\], got 'soft'"),
        ({"selector": "vote"}, r"selector must be one of \['nearest', 'classifier'\]"),
        ({"learning_rate": 0.0}, r"learning_rate must be finite and > 0, got 0.0"),
    ],
)
def test_bad_configuration(kwargs: dict, message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        MixtureOfExperts(**kwargs)


def test_bad_data_and_queries() -> None:
    q, w = two_lines(6)
    model = MixtureOfExperts(2, expert="gpr")
    with pytest.raises(NotFittedError, match="MixtureOfExperts must be fitted before it is queried"):
        model.most_probable([0.0])
    with pytest.raises(ConfigError, match=r"n_experts \(K\) = 7 needs at least 7 demonstrations, got 6"):
        MixtureOfExperts(7).fit(q, w)
    with pytest.raises(ShapeError, match="queries have 6 rows but weights have 5"):
        model.fit(q, w[:5])
    bad = w.copy()
    bad[2, 0] = np.inf
    with pytest.raises(NonFiniteError, match=r"weights must be finite, got inf at index \(2, 0\)"):
        model.fit(q, bad)
    model.fit(q, w)
    with pytest.raises(
        ShapeError, match=r"query must have 1 task parameter\(s\) per row, got shape \(1, 2\)"
    ):
        model.predict([0.0, 1.0])
