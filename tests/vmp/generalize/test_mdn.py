"""The Mixture Density Network: costs (eq. 4.13-4.18), training, failures, persistence, errors."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import torch

from vmp import ConfigError, NonFiniteError, NotFittedError, SerializationError, ShapeError
from vmp.generalize.base import Generalizer
from vmp.generalize.mdn import MDN
from vmp.generalize.mdn_costs import FailureBuffer, failure_cost, model_entropy_cost
from vmp.generalize.mdn_network import BranchTrunk, DenseTrunk, MixtureParameters

torch.set_num_threads(1)


def two_modes(n: int = 40, share: float = 0.7, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Queries near 0 and 3-D weights at +1 (share of the pairs) or -1, plus small noise."""
    rng = np.random.default_rng(seed)
    q = rng.uniform(-0.1, 0.1, (n, 1))
    side = np.where(np.arange(n) < round(share * n), 1.0, -1.0)[:, None]
    return q, side * np.ones((n, 3)) + 0.05 * rng.standard_normal((n, 3))


def single_mode(n: int = 40, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Queries in [-1, 1], weights N(0, 0.1^2) in 3-D regardless of the query."""
    rng = np.random.default_rng(seed)
    return rng.uniform(-1.0, 1.0, (n, 1)), 0.1 * rng.standard_normal((n, 3))


# -------------------------------------------------------------------------------- costs
def test_entropy_cost_equals_the_formula_for_given_mixing_coefficients() -> None:
    pi = np.array([[0.7, 0.2, 0.1], [0.5, 0.5, 0.0], [0.1, 0.3, 0.6], [0.2, 0.2, 0.6]])
    p = pi.mean(axis=0)  # p_k = sum_i pi_k(q_i) p(q_i), p(q_i) = 1 / M (eq. 4.16)
    by_hand = math.log(3) + sum(pk * math.log(pk) for pk in p)  # log K + eq. 4.15
    log_pi = torch.log(torch.tensor(pi, dtype=torch.float64))
    assert float(model_entropy_cost(log_pi)) == pytest.approx(by_hand, rel=1e-12)


def test_entropy_cost_is_zero_when_balanced_and_log_k_when_one_component_takes_all() -> None:
    # p = (1/3, 1/3, 1/3) although no single query is balanced
    balanced = torch.log(
        torch.tensor([[0.5, 0.25, 0.25], [0.0, 0.5, 0.5], [0.5, 0.25, 0.25]], dtype=torch.float64)
    )
    collapsed = torch.log(torch.tensor([[1.0, 0.0, 0.0], [1.0, 0.0, 0.0]], dtype=torch.float64))
    assert float(model_entropy_cost(balanced)) == pytest.approx(0.0, abs=1e-6)
    assert float(model_entropy_cost(collapsed)) == pytest.approx(math.log(3), rel=1e-12)


def _params(means: torch.Tensor) -> MixtureParameters:
    m, k, d = means.shape
    return MixtureParameters(torch.full((m, k), -math.log(k)), means, torch.zeros(m, k, d))


def test_log_failure_cost_is_eq_4_18_and_pushes_the_mean_away() -> None:
    failure = torch.zeros(1, 2)
    means = torch.tensor([[[0.3, -0.1]]], requires_grad=True)  # (1, K=1, D=2), near the failure
    cost = failure_cost(_params(means), failure, torch.tensor(0.5), form="log", moves_means=True)
    assert float(cost.detach()) == pytest.approx(-(0.3**2 + 0.1**2) / (2 * 0.5), rel=1e-6)  # log pi + log N
    cost.backward()
    assert means.grad is not None
    stepped = means.detach() - 0.1 * means.grad  # one gradient-descent step
    assert float(stepped.norm()) > float(means.detach().norm())
    # eq. 4.18 as printed: the push grows with the distance (gradient d / sigma_neg)
    assert means.grad[0, 0] == pytest.approx(-means.detach()[0, 0] / 0.5)


def test_capped_log_failure_cost_leaves_distant_means_alone() -> None:
    means = torch.tensor([[[3.0, 0.0]]], requires_grad=True)
    failure_cost(
        _params(means),
        torch.zeros(1, 2),
        torch.tensor(0.5),
        form="log",
        moves_means=True,
        max_squared_distance=4.0,
    ).backward()
    assert means.grad is not None
    assert torch.all(means.grad == 0)


def test_probability_failure_cost_by_hand_and_its_gradient_reaches_only_the_mixing() -> None:
    means = torch.tensor([[[0.0, 0.0], [1.0, 1.0]]], requires_grad=True)  # (1, K=2, D=2)
    logits = torch.tensor([[0.4, -0.4]], requires_grad=True)
    params = MixtureParameters(torch.log_softmax(logits, dim=1), means, torch.zeros(1, 2, 2))
    failure = torch.tensor([[0.2, -0.1]])
    cost = failure_cost(params, failure, torch.tensor(0.5))
    pi = np.exp([0.4, -0.4]) / np.exp([0.4, -0.4]).sum()
    d2 = np.array([0.2**2 + 0.1**2, 0.8**2 + 1.1**2])
    assert float(cost.detach()) == pytest.approx(float(pi @ np.exp(-d2 / (2 * 0.5))), rel=1e-6)
    cost.backward()
    assert means.grad is None or torch.all(means.grad == 0)  # the means are left alone
    assert logits.grad is not None
    # descending the cost moves weight to the component far from the failure
    assert float(logits.grad[0, 0]) > 0 > float(logits.grad[0, 1])


def test_failure_cost_rejects_an_unknown_form() -> None:
    with pytest.raises(ConfigError, match=r"failure form must be one of \['probability', 'log'\], got 'sum'"):
        failure_cost(_params(torch.zeros(1, 1, 2)), torch.zeros(1, 2), torch.tensor(0.5), form="sum")


def test_failure_buffer_keeps_the_most_recent() -> None:
    buffer = FailureBuffer(3, n_inputs=1, n_outputs=2)
    buffer.add(torch.arange(2.0)[:, None], torch.zeros(2, 2))
    buffer.add(torch.arange(2.0, 4.0)[:, None], torch.ones(2, 2))
    assert len(buffer) == 3
    assert buffer.queries[:, 0].tolist() == [1.0, 2.0, 3.0]


# -------------------------------------------------------------------------------- training
def test_nll_decreases() -> None:
    q, w = single_mode()
    model = MDN(n_steps=300, entropy_weight=0.0, seed=0).fit(q, w)
    nll = model.history.nll
    assert model.history.steps[0] == 0 and model.history.steps[-1] == 299
    assert nll[-1] < nll[0] - 1.0  # measured: 4.3 -> 1.9 (nats per pair, standardised units)


def test_seeded_training_is_reproducible_bit_for_bit() -> None:
    q, w = two_modes(20)
    first = MDN(n_steps=50, seed=3).fit(q, w).predict(q)
    second = MDN(n_steps=50, seed=3).fit(q, w).predict(q)
    other = MDN(n_steps=50, seed=4).fit(q, w).predict(q)
    for a, b in ((first.weights, second.weights), (first.means, second.means)):
        assert np.array_equal(a, b)
    assert not np.array_equal(first.means, other.means)


def test_entropy_mdn_gives_both_modes_weight() -> None:
    q, w = two_modes(share=0.7)
    model = MDN(n_steps=800, entropy_weight=50.0, seed=0).fit(q, w)
    mixture = model.predict(np.zeros(1))
    upper = mixture.means[0, :, 0] > 0
    assert mixture.weights[0, upper].sum() > 0.15  # measured: 0.50 (the data: 0.7)
    assert mixture.weights[0, ~upper].sum() > 0.15  # measured: 0.50 (the data: 0.3)
    assert model.history.entropy[-1] < 0.05  # measured 6e-5 (NLL only: 0.49, one component unused)
    draws = model.sample(np.zeros(1), 50, rng=0)
    assert (draws[:, 0] > 0).any() and (draws[:, 0] < 0).any()
    # the NLL-only MDN may leave components unused; only its imbalance is asserted
    original = MDN(n_steps=800, entropy_weight=0.0, seed=0).fit(q, w)
    assert original.history.entropy[-1] > model.history.entropy[-1]


def test_failure_cost_moves_the_means_away_from_a_planted_failure() -> None:
    q, w = single_mode()

    def check(queries: np.ndarray, weights: np.ndarray) -> np.ndarray:
        return weights[:, 0] > 0.1  # the data's mean region (w_0 near 0) is planted as failure

    grid = np.linspace(-1.0, 1.0, 20)[:, None]
    options = {"n_steps": 1000, "failure_every": 100, "seed": 0}
    plain = MDN(**options).fit(q, w).most_probable(grid)
    pushed_model = MDN(**options, failure_form="log", failure_moves_means=True).fit(
        q, w, success_check=check, eval_queries=grid
    )
    pushed = pushed_model.most_probable(grid)
    # the failures sit where the plain model's means are (w_0 near 0); the pushed means left them
    assert np.abs(pushed[:, 0]).mean() > np.abs(plain[:, 0]).mean() + 0.3  # measured: 0.06 -> 0.70
    assert pushed_model.history.buffer_size[-1] > 0
    assert pushed_model.sigma_neg == pytest.approx(w.var(axis=0).min(), rel=1e-5)


def test_failure_cost_hands_the_mode_to_the_component_that_succeeds() -> None:
    q, w = two_modes(share=0.7)  # 70 % of the demonstrations at w = +1, 30 % at w = -1

    def check(queries: np.ndarray, weights: np.ndarray) -> np.ndarray:
        return weights[:, 0] < 0  # the majority mode is planted as failure

    grid = np.linspace(-0.1, 0.1, 9)[:, None]
    options = {"n_steps": 800, "entropy_weight": 0.0, "seed": 0}
    plain = MDN(**options).fit(q, w)
    assert np.all(plain.most_probable(grid)[:, 0] > 0)  # NLL favours the majority
    model = MDN(**options, failure_every=50).fit(q, w, success_check=check, eval_queries=grid)
    assert np.all(model.most_probable(grid)[:, 0] < 0)  # now the minority mode is the mode
    # the means still sit on the demonstrations: the mixing coefficients changed
    mixture = model.predict(np.zeros(1))
    assert mixture.most_probable()[0] == pytest.approx(-np.ones(3), abs=0.1)
    assert np.abs(mixture.means[0, :, 0] - 1.0).min() < 0.1  # the majority's component is kept
    assert model.history.eval_success[0] == 0.0 and model.history.eval_success[-1] == 1.0


def test_branch_trunk_sees_each_object_with_the_context() -> None:
    network = BranchTrunk(n_branches=3, branch_inputs=2, hidden=8, features=4)(10)
    assert network(torch.zeros(5, 10)).shape == (5, 12)
    shared = BranchTrunk(3, 2, hidden=8, features=4, shared=True)(10)
    assert sum(p.numel() for p in shared.parameters()) * 3 == sum(p.numel() for p in network.parameters())


# -------------------------------------------------------------------------------- persistence
@pytest.mark.parametrize("trunk", [None, BranchTrunk(2, 1, hidden=8, features=4)])
def test_save_load_round_trip_gives_identical_predictions(tmp_path: Path, trunk: BranchTrunk | None) -> None:
    rng = np.random.default_rng(1)
    q, w = rng.standard_normal((15, 3)), rng.standard_normal((15, 4))
    model = MDN(trunk=trunk, n_steps=30, seed=2).fit(q, w)
    model.save(tmp_path)
    loaded = Generalizer.load(tmp_path)
    assert isinstance(loaded, MDN) and loaded.trunk == model.trunk
    before, after = model.predict(q), loaded.predict(q)
    for a, b in (
        (before.weights, after.weights),
        (before.means, after.means),
        (before.variances, after.variances),
    ):
        assert np.array_equal(a, b)


def test_custom_trunk_needs_the_factory_to_load(tmp_path: Path) -> None:
    def factory(n_inputs: int) -> torch.nn.Module:
        return torch.nn.Sequential(torch.nn.Linear(n_inputs, 6), torch.nn.Tanh())

    q, w = two_modes(10)
    model = MDN(trunk=factory, n_steps=10).fit(q, w)
    model.save(tmp_path)
    with pytest.raises(SerializationError, match="custom trunk"):
        Generalizer.load(tmp_path)
    assert np.array_equal(MDN.load(tmp_path, trunk=factory).predict(q).means, model.predict(q).means)


# -------------------------------------------------------------------------------- errors
@pytest.mark.parametrize(
    ("options", "match"),
    [
        ({"n_components": 0}, "n_components must be an integer >= 1, got 0"),
        ({"n_steps": 1.5}, "n_steps must be an integer"),
        ({"entropy_weight": -1.0}, "entropy_weight must be finite and >= 0"),
        ({"learning_rate": 0.0}, "learning_rate must be finite and > 0"),
        ({"log_variance_range": (2.0, -2.0)}, "low < high"),
        ({"device": "tpu"}, r"device must be one of \['cpu', 'cuda'\]"),
        ({"trunk": 3}, "trunk must be"),
    ],
)
def test_bad_configuration_raises(options: dict[str, object], match: str) -> None:
    with pytest.raises(ConfigError, match=match):
        MDN(**options)  # type: ignore[arg-type]


def test_bad_trunk_sizes_raise() -> None:
    with pytest.raises(ConfigError, match="features must be an integer >= 1"):
        DenseTrunk(features=0)
    with pytest.raises(ConfigError, match="at least n_branches \\* branch_inputs = 6"):
        MDN(trunk=BranchTrunk(3, 2)).fit(np.zeros((4, 5)), np.zeros((4, 2)))


def test_bad_data_and_queries_raise() -> None:
    q, w = two_modes(10)
    with pytest.raises(NotFittedError, match="must be fitted"):
        MDN().predict(np.zeros(1))
    with pytest.raises(NotFittedError, match="must be fitted"):
        MDN().save("unused")
    bad = w.copy()
    bad[2, 1] = np.nan
    with pytest.raises(NonFiniteError, match="weights must be finite"):
        MDN(n_steps=1).fit(q, bad)
    model = MDN(n_steps=1).fit(q, w)
    with pytest.raises(ShapeError, match="must have 1 task parameter"):
        model.predict(np.zeros((2, 3)))
    with pytest.raises(NonFiniteError, match="query must be finite"):
        model.predict(np.array([np.nan]))


def test_bad_failure_setup_raises() -> None:
    q, w = two_modes(10)

    def check(queries: np.ndarray, weights: np.ndarray) -> np.ndarray:
        return np.ones(len(queries), dtype=bool)

    with pytest.raises(ConfigError, match="both success_check and eval_queries"):
        MDN(n_steps=1).fit(q, w, success_check=check)
    with pytest.raises(ConfigError, match="failure_weight is 0"):
        MDN(n_steps=1, failure_weight=0.0).fit(q, w, success_check=check, eval_queries=q)
    with pytest.raises(ShapeError, match=r"eval_queries must have shape \(m, 1\)"):
        MDN(n_steps=1).fit(q, w, success_check=check, eval_queries=np.zeros((3, 2)))
    with pytest.raises(ShapeError, match=r"success_check must return \(30,\) booleans"):
        MDN(n_steps=3, failure_every=1).fit(q, w, success_check=lambda a, b: np.ones(2), eval_queries=q)
    with pytest.raises(ConfigError, match=r"smallest variance .* is 0"):
        MDN(n_steps=1).fit(q, np.ones_like(w), success_check=check, eval_queries=q)
