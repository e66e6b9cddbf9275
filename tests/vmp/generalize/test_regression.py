"""The single-model baselines: the thesis's formulas, a linear mapping, save/load, bad input."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from vmp.exceptions import ConfigError, NonFiniteError, NotFittedError, ShapeError, VmpError
from vmp.generalize.base import Generalizer
from vmp.generalize.regression import (
    GaussianProcess,
    KernelRegression,
    LocallyWeightedRegression,
    PointRegressor,
    SupportVectorRegression,
)

pytestmark = pytest.mark.filterwarnings("ignore::sklearn.exceptions.ConvergenceWarning")


@pytest.fixture(scope="module")
def linear() -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Training (40, 2) -> (40, 5) and test (50, 2) -> (50, 5) pairs of w = A q + b."""
    rng = np.random.default_rng(0)
    a, b = rng.normal(size=(2, 5)), rng.normal(size=5)
    q, q_test = rng.uniform(-1, 1, (40, 2)), rng.uniform(-0.8, 0.8, (50, 2))
    return q, q @ a + b, q_test, q_test @ a + b


MODELS = [
    KernelRegression(),
    LocallyWeightedRegression(),
    LocallyWeightedRegression(n_centres=6, local_model="constant"),
    GaussianProcess(),
    GaussianProcess("dot", variance="predictive"),
    SupportVectorRegression(),
]


@pytest.mark.parametrize(
    ("model", "tolerance"),
    [
        (LocallyWeightedRegression(), 1e-5),
        (LocallyWeightedRegression(n_centres=8), 1e-5),
        (GaussianProcess("dot"), 1e-6),
        (GaussianProcess("se"), 1e-3),
        (SupportVectorRegression("linear", epsilon=0.01), 0.03),
    ],
)
def test_deterministic_models_recover_a_linear_mapping(
    linear: tuple[np.ndarray, ...], model: PointRegressor, tolerance: float
) -> None:
    q, w, q_test, w_test = linear
    predicted = model.fit(q, w).most_probable(q_test)
    # measured: LWR 3e-7 and 5e-8, GPR-dot 2e-11, GPR-se 1.5e-6, linear SVR 6e-3
    assert np.max(np.abs(predicted - w_test)) < tolerance


def test_deterministic_answer_is_one_component_with_the_given_variance(linear: tuple) -> None:
    q, w, q_test, _ = linear
    mixture = SupportVectorRegression(variance=0.04).fit(q, w).predict(q_test)
    assert mixture.weights.shape == (50, 1) and np.all(mixture.weights == 1.0)
    assert mixture.means.shape == (50, 1, 5)
    assert np.all(mixture.variances == 0.04)


def test_kernel_regression_is_the_tricube_weighted_mean() -> None:
    """Eq. 2.40-2.41 by hand, for a fixed bandwidth in standardised query units."""
    rng = np.random.default_rng(1)
    q, w = rng.uniform(0, 4, (30, 1)), rng.normal(size=(30, 3))
    model = KernelRegression(bandwidth=0.7).fit(q, w)
    query = np.array([2.1])
    d = np.abs((q[:, 0] - query[0]) / q.std())
    kernel = np.where(d < 0.7, (1 - (d / 0.7) ** 3) ** 3, 0.0)
    np.testing.assert_allclose(model.most_probable(query), kernel @ w / kernel.sum(), rtol=1e-12)


def test_kernel_regression_far_query_answers_the_nearest_demonstration() -> None:
    q, w = np.array([[0.0], [1.0], [2.0]]), np.array([[1.0], [2.0], [3.0]])
    assert KernelRegression(bandwidth=0.1).fit(q, w).most_probable([10.0])[0] == 3.0


def test_constant_lwr_is_eq_2_42_with_2_45() -> None:
    rng = np.random.default_rng(2)
    q, w = rng.uniform(-1, 1, (12, 2)), rng.normal(size=(12, 4))
    model = LocallyWeightedRegression(local_model="constant", width=0.8).fit(q, w)
    x = (q - q.mean(0)) / q.std(0)  # centres = standardised training queries
    query = np.array([0.3, -0.2])
    xq = (query - q.mean(0)) / q.std(0)

    def psi(point: np.ndarray) -> np.ndarray:
        return np.exp(-0.5 * ((x - point) ** 2).sum(axis=1) / 0.8**2)

    fields = np.stack([psi(c) for c in x])  # (centres, samples): psi_i(q_k)
    eta = fields @ w / fields.sum(axis=1, keepdims=True)  # (2.45)
    expected = psi(xq) @ eta / psi(xq).sum()  # (2.42)
    np.testing.assert_allclose(model.most_probable(query), expected, rtol=1e-10)


def test_gp_predictive_variance_grows_away_from_the_data() -> None:
    q = np.linspace(0, 1, 15)[:, None]
    w = np.sin(3 * q)
    model = GaussianProcess(variance="predictive").fit(q, w)
    near, far = model.predict(np.array([[0.5], [3.0]])).variances[:, 0, 0]
    assert near < 1e-3 < far


@pytest.mark.parametrize("model", MODELS, ids=lambda m: type(m).__name__)
def test_save_load_round_trip_is_identical(linear: tuple, model: PointRegressor, tmp_path: Path) -> None:
    q, w, q_test, _ = linear
    before = model.fit(q, w + 0.01 * np.sin(7 * q[:, :1])).predict(q_test)
    model.save(tmp_path)
    after = Generalizer.load(tmp_path).predict(q_test)
    assert type(Generalizer.load(tmp_path)) is type(model)
    assert np.array_equal(before.means, after.means)
    assert np.array_equal(before.variances, after.variances)
    assert not any(path.suffix == ".pkl" for path in tmp_path.iterdir())


def test_damaged_state_raises_serialization_error(linear: tuple, tmp_path: Path) -> None:
    q, w, _, _ = linear
    KernelRegression().fit(q, w).save(tmp_path)
    np.savez(tmp_path / "state.npz", offset=np.zeros(2))
    with pytest.raises(VmpError, match="cannot read KernelRegression state"):
        Generalizer.load(tmp_path)


@pytest.mark.parametrize(
    ("build", "message"),
    [
        (lambda: KernelRegression(bandwidth=-1.0), r"bandwidth must be finite and > 0, got -1.0"),
        (lambda: KernelRegression(bandwidth="wide"), r"bandwidth must be 'auto' or a number > 0, got 'wide'"),
        (lambda: KernelRegression(n_neighbors=0), r"n_neighbors must be an integer >= 1, got 0"),
        (lambda: LocallyWeightedRegression(local_model="cubic"), r"local_model must be one of"),
        (lambda: GaussianProcess(kernel="matern"), r"kernel must be one of \['se', 'dot'\], got 'matern'"),
        (lambda: GaussianProcess(variance="big"), r"variance must be 'predictive' or a number >= 0"),
        (lambda: SupportVectorRegression(C=0.0), r"C must be finite and > 0, got 0.0"),
        (lambda: SupportVectorRegression(variance=-0.1), r"variance must be finite and >= 0"),
    ],
)
def test_bad_configuration(build: object, message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        build()  # type: ignore[operator]


def test_bad_data_and_queries(linear: tuple) -> None:
    q, w, _, _ = linear
    model = GaussianProcess()
    with pytest.raises(NotFittedError, match="GaussianProcess must be fitted before it is queried"):
        model.predict(q[:3])
    with pytest.raises(ShapeError, match="queries have 40 rows but weights have 39"):
        model.fit(q, w[:-1])
    bad = q.copy()
    bad[4, 1] = np.nan
    with pytest.raises(NonFiniteError, match=r"queries must be finite, got nan at index \(4, 1\)"):
        model.fit(bad, w)
    model = KernelRegression().fit(q, w)
    with pytest.raises(
        ShapeError, match=r"query must have 2 task parameter\(s\) per row, got shape \(1, 3\)"
    ):
        model.predict([0.1, 0.2, 0.3])
