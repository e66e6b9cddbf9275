"""The thesis's single-model baselines from task parameters to MP weights (sec. 2.2.1).

Kernel regression with the tricube kernel (2.40-2.41), locally weighted regression with
receptive fields over the query space (2.42-2.48), Gaussian process regression with a
squared-exponential (2.50) or dot-product (2.58, appendix A) kernel, and support vector
regression. Every model measures queries in standardised units (each task parameter minus its
training mean, divided by its training std) and answers a one-component mixture whose variance
is the one given to the constructor (the "Sigma = 0.01 I" of the thesis's hit-ball baselines);
a GP may answer its predictive variance instead.

Saved models hold no pickle: ``state.npz`` (read with ``allow_pickle=False``) keeps the fitted
arrays, or for GPR and SVR the training data and fitted hyperparameters, from which the model
is refitted without optimisation, so a loaded model predicts bit-for-bit what it did before.
"""

from __future__ import annotations

from abc import abstractmethod
from pathlib import Path
from typing import Any

import numpy as np
from sklearn.cluster import KMeans
from sklearn.gaussian_process import GaussianProcessRegressor
from sklearn.gaussian_process.kernels import RBF, ConstantKernel, DotProduct, Kernel, WhiteKernel
from sklearn.svm import SVR

from vmp._validate import choice, count, positive
from vmp.exceptions import ConfigError, SerializationError
from vmp.generalize.base import Generalizer, Mixture


def column_scale(values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(D,) mean and (D,) std of (n, D) values; a constant column gets std 1."""
    scale = values.std(axis=0)
    return values.mean(axis=0), np.where(scale > 0, scale, 1.0)


def gp_kernel(kind: str) -> Kernel:
    """Unfitted GP covariance: "se" = c RBF(l) + noise (2.50), "dot" = c (q.q' + s0^2) + noise (2.58)."""
    noise = WhiteKernel(1e-2, (1e-10, 1e1))
    if kind == "se":
        return ConstantKernel(1.0, (1e-3, 1e3)) * RBF(1.0, (1e-2, 1e2)) + noise
    if kind == "dot":
        return ConstantKernel(1.0, (1e-3, 1e3)) * DotProduct(1.0, (1e-3, 1e3)) + noise
    raise ConfigError(f"GP kernel must be 'se' or 'dot', got {kind!r}")


def _auto_or_positive(name: str, value: object) -> float | str:
    if value == "auto":
        return "auto"
    if isinstance(value, str):
        raise ConfigError(f"{name} must be 'auto' or a number > 0, got {value!r}")
    return positive(name, value)  # type: ignore[arg-type]


class PointRegressor(Generalizer):
    """A deterministic regressor: a one-component mixture around its prediction.

    Args:
        variance: Variance of every MP parameter around the prediction (>= 0), in squared
            weight units.
    """

    def __init__(self, variance: float = 0.01) -> None:
        super().__init__()
        self.variance = positive("variance", variance, allow_zero=True)
        self._offset = np.zeros(0)
        self._scale = np.ones(0)

    def _fit(self, queries: np.ndarray, weights: np.ndarray) -> None:
        self._offset, self._scale = column_scale(queries)
        self._fit_scaled((queries - self._offset) / self._scale, weights)

    def _predict(self, queries: np.ndarray) -> Mixture:
        means, variances = self._moments((queries - self._offset) / self._scale)  # (m, D) each
        return Mixture(np.ones((len(means), 1)), means[:, None, :], variances[:, None, :])

    def _moments(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(m, D) means and variances for (m, n_inputs) standardised queries."""
        means = self._mean(x)
        return means, np.full_like(means, self.variance)

    def _save_state(self, directory: Path) -> None:
        arrays: dict[str, Any] = {"offset": self._offset, "scale": self._scale, **self._arrays()}
        np.savez(directory / "state.npz", **arrays)

    def _load_state(self, directory: Path) -> None:
        try:
            with np.load(directory / "state.npz", allow_pickle=False) as archive:
                arrays = {key: archive[key] for key in archive.files}
            self._offset, self._scale = arrays.pop("offset"), arrays.pop("scale")
            self._restore(arrays)
        except (OSError, KeyError, ValueError) as error:
            raise SerializationError(
                f"cannot read {type(self).__name__} state in {directory}: {error}"
            ) from error

    @abstractmethod
    def _fit_scaled(self, x: np.ndarray, weights: np.ndarray) -> None:
        """Learn from (n, n_inputs) standardised queries and (n, D) weights."""

    @abstractmethod
    def _mean(self, x: np.ndarray) -> np.ndarray:
        """(m, D) predicted weights for (m, n_inputs) standardised queries."""

    @abstractmethod
    def _arrays(self) -> dict[str, np.ndarray]:
        """The learned arrays to save."""

    @abstractmethod
    def _restore(self, arrays: dict[str, np.ndarray]) -> None:
        """Rebuild the model from :meth:`_arrays`."""


class KernelRegression(PointRegressor):
    """Nadaraya-Watson kernel regression with the tricube kernel (2.40-2.41).

    omega(q) = sum_k K(d_k / h) w_k / sum_k K(d_k / h), K(u) = (1 - |u|^3)^3 for |u| < 1.

    Args:
        bandwidth: h in standardised query units (> 0), or "auto": per query, twice the distance
            to its ``n_neighbors``-th nearest training query (the adaptive span of LOESS), so at
            least that many demonstrations contribute. With a fixed h, a query with no training
            query within h answers the weights of its nearest one (the limit h -> 0).
        n_neighbors: Neighbours defining the "auto" bandwidth (>= 1, capped at the data size).
        variance: See :class:`PointRegressor`.
    """

    kind = "kernel_regression"

    def __init__(self, bandwidth: float | str = "auto", n_neighbors: int = 5, variance: float = 0.01) -> None:
        super().__init__(variance)
        self.bandwidth = _auto_or_positive("bandwidth", bandwidth)
        self.n_neighbors = count("n_neighbors", n_neighbors)
        self._x = np.zeros((0, 0))
        self._w = np.zeros((0, 0))

    def _config(self) -> dict[str, Any]:
        return {"bandwidth": self.bandwidth, "n_neighbors": self.n_neighbors, "variance": self.variance}

    def _fit_scaled(self, x: np.ndarray, weights: np.ndarray) -> None:
        self._x, self._w = x, weights

    def _mean(self, x: np.ndarray) -> np.ndarray:
        d = np.linalg.norm(x[:, None, :] - self._x[None, :, :], axis=2)  # (m, n)
        if self.bandwidth == "auto":
            k = min(self.n_neighbors, len(self._x))
            h = 2.0 * np.partition(d, k - 1, axis=1)[:, k - 1 : k]  # (m, 1)
        else:
            h = np.full((len(x), 1), float(self.bandwidth))
        u = np.divide(d, h, out=np.where(d > 0, np.inf, 0.0), where=h > 0)
        kernel = np.where(u < 1.0, (1.0 - u**3) ** 3, 0.0)  # (m, n)
        empty = kernel.sum(axis=1) == 0
        kernel[empty, np.argmin(d[empty], axis=1)] = 1.0
        return kernel @ self._w / kernel.sum(axis=1, keepdims=True)

    def _arrays(self) -> dict[str, np.ndarray]:
        return {"inputs": self._x, "outputs": self._w}

    def _restore(self, arrays: dict[str, np.ndarray]) -> None:
        self._x, self._w = arrays["inputs"], arrays["outputs"]


class LocallyWeightedRegression(PointRegressor):
    """Local models blended by Gaussian receptive fields over the query space (2.42-2.48).

    w(q) = sum_i psi_i(q) m_i(q) / sum_i psi_i(q), psi_i(q) = exp(-||q - c_i||^2 / (2 width^2)).
    With ``local_model="constant"`` m_i is the psi_i-weighted mean of the training weights
    (2.45), the thesis's form; with "linear" (default) m_i(q) = B_i [q - c_i; 1] is fitted by
    psi_i-weighted ridge least squares, which reproduces a linear mapping exactly.

    Args:
        n_centres: Receptive fields, placed by k-means on the training queries; None puts one
            at every training query.
        width: Field std in standardised query units (> 0), or "auto": twice the median distance
            from a centre to its nearest other centre, so a field spans a few of them (1 for a
            single centre).
        local_model: "linear" or "constant".
        ridge: Ridge on the local slopes (>= 0); the offsets are not penalised.
        variance: See :class:`PointRegressor`.
        seed: Seed of k-means.
    """

    kind = "lwr"

    def __init__(
        self,
        n_centres: int | None = None,
        width: float | str = "auto",
        local_model: str = "linear",
        ridge: float = 1e-6,
        variance: float = 0.01,
        seed: int = 0,
    ) -> None:
        super().__init__(variance)
        self.n_centres = None if n_centres is None else count("n_centres", n_centres)
        self.width = _auto_or_positive("width", width)
        self.local_model = choice("local_model", local_model, ("linear", "constant"))
        self.ridge = positive("ridge", ridge, allow_zero=True)
        self.seed = int(seed)
        self._centres = np.zeros((0, 0))
        self._width = 1.0
        self._coef = np.zeros((0, 0, 0))

    def _config(self) -> dict[str, Any]:
        return {
            "n_centres": self.n_centres,
            "width": self.width,
            "local_model": self.local_model,
            "ridge": self.ridge,
            "variance": self.variance,
            "seed": self.seed,
        }

    def _design(self, x: np.ndarray) -> np.ndarray:
        """(C, n, n_inputs + 1) rows [q - c_i, 1] of every local model (just [1] if constant)."""
        ones = np.ones((len(self._centres), len(x), 1))
        if self.local_model == "constant":
            return ones
        return np.concatenate([x[None, :, :] - self._centres[:, None, :], ones], axis=2)

    def _log_fields(self, x: np.ndarray) -> np.ndarray:
        """(n, C) log psi_i(q)."""
        d2 = ((x[:, None, :] - self._centres[None, :, :]) ** 2).sum(axis=2)
        return -0.5 * d2 / self._width**2

    def _fit_scaled(self, x: np.ndarray, weights: np.ndarray) -> None:
        if self.n_centres is None or self.n_centres >= len(x):
            self._centres = x.copy()
        else:
            kmeans = KMeans(self.n_centres, n_init=10, random_state=self.seed).fit(x)
            self._centres = kmeans.cluster_centers_
        if self.width != "auto":
            self._width = float(self.width)
        elif len(self._centres) > 1:
            gaps = np.linalg.norm(self._centres[:, None] - self._centres[None], axis=2)
            np.fill_diagonal(gaps, np.inf)
            nearest = float(np.median(gaps.min(axis=1)))
            self._width = 2.0 * nearest if nearest > 0 else 1.0
        log_psi = self._log_fields(x)
        psi = np.exp(log_psi - log_psi.max(axis=0)).T  # (C, n), each field scaled to max 1
        design = self._design(x)  # (C, n, p)
        gram = np.einsum("cn,cni,cnj->cij", psi, design, design)
        penalty = np.full(design.shape[2], self.ridge)
        penalty[-1] = 0.0
        gram += np.diag(penalty)
        self._coef = np.linalg.solve(gram, np.einsum("cn,cni,nk->cik", psi, design, weights))  # (C, p, D)

    def _mean(self, x: np.ndarray) -> np.ndarray:
        log_psi = self._log_fields(x)
        blend = np.exp(log_psi - log_psi.max(axis=1, keepdims=True))
        blend /= blend.sum(axis=1, keepdims=True)  # (m, C), stable far from every centre
        return np.einsum("mc,cmi,cik->mk", blend, self._design(x), self._coef)

    def _arrays(self) -> dict[str, np.ndarray]:
        return {"centres": self._centres, "width": np.array(self._width), "coef": self._coef}

    def _restore(self, arrays: dict[str, np.ndarray]) -> None:
        self._centres, self._width, self._coef = arrays["centres"], float(arrays["width"]), arrays["coef"]


class GaussianProcess(PointRegressor):
    """Gaussian process regression (2.49-2.54) with scikit-learn.

    One GP for all MP parameters: the thesis builds one per parameter; here they share the
    kernel hyperparameters (fitted by maximum marginal likelihood) while each output is
    normalised by its own mean and std, i.e. per-parameter GPs with a common kernel.

    Args:
        kernel: "se" (squared exponential + white noise) or "dot" (dot product + white noise),
            on standardised queries.
        variance: A fixed variance (>= 0), or "predictive" for the GP's predictive variance
            (2.51, white noise included) per query and parameter.
        n_restarts: Extra random restarts of the hyperparameter optimiser.
        seed: Seed of the restarts.
    """

    kind = "gpr"

    def __init__(
        self, kernel: str = "se", variance: float | str = 0.01, n_restarts: int = 0, seed: int = 0
    ) -> None:
        self.predictive = variance == "predictive"
        if isinstance(variance, str) and not self.predictive:
            raise ConfigError(f"variance must be 'predictive' or a number >= 0, got {variance!r}")
        super().__init__(0.0 if isinstance(variance, str) else variance)
        self.kernel = choice("kernel", kernel, ("se", "dot"))
        self.n_restarts = count("n_restarts", n_restarts, minimum=0)
        self.seed = int(seed)
        self._x = np.zeros((0, 0))
        self._w = np.zeros((0, 0))
        self._model = GaussianProcessRegressor()

    def _config(self) -> dict[str, Any]:
        variance = "predictive" if self.predictive else self.variance
        return {"kernel": self.kernel, "variance": variance, "n_restarts": self.n_restarts, "seed": self.seed}

    def _refit(self, x: np.ndarray, weights: np.ndarray, theta: np.ndarray) -> None:
        """Fit with fixed log-hyperparameters ``theta`` (the path shared by fit and load)."""
        self._x, self._w = x, weights
        kernel = gp_kernel(self.kernel).clone_with_theta(theta)
        self._model = GaussianProcessRegressor(kernel, optimizer=None, normalize_y=True).fit(x, weights)

    def _fit_scaled(self, x: np.ndarray, weights: np.ndarray) -> None:
        search = GaussianProcessRegressor(
            gp_kernel(self.kernel),
            normalize_y=True,
            n_restarts_optimizer=self.n_restarts,
            random_state=self.seed,
        ).fit(x, weights)
        self._refit(x, weights, search.kernel_.theta)

    def _mean(self, x: np.ndarray) -> np.ndarray:
        return np.asarray(self._model.predict(x)).reshape(len(x), -1)

    def _moments(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        if not self.predictive:
            return super()._moments(x)
        mean, std = self._model.predict(x, return_std=True)
        return np.asarray(mean).reshape(len(x), -1), np.asarray(std).reshape(len(x), -1) ** 2

    def _arrays(self) -> dict[str, np.ndarray]:
        return {"inputs": self._x, "outputs": self._w, "theta": self._model.kernel_.theta}

    def _restore(self, arrays: dict[str, np.ndarray]) -> None:
        self._refit(arrays["inputs"], arrays["outputs"], arrays["theta"])


class SupportVectorRegression(PointRegressor):
    """Epsilon-SVR (scikit-learn), one per MP parameter, on standardised queries and weights.

    Args:
        kernel: libsvm kernel: "rbf", "linear", "poly" or "sigmoid" (gamma = "scale").
        C: Regularisation (> 0).
        epsilon: Insensitive tube half-width in standardised weight units (>= 0).
        variance: See :class:`PointRegressor`.
    """

    kind = "svr"

    def __init__(
        self, kernel: str = "rbf", C: float = 1.0, epsilon: float = 0.1, variance: float = 0.01
    ) -> None:
        super().__init__(variance)
        self.kernel = choice("kernel", kernel, ("rbf", "linear", "poly", "sigmoid"))
        self.C = positive("C", C)
        self.epsilon = positive("epsilon", epsilon, allow_zero=True)
        self._x = np.zeros((0, 0))
        self._w = np.zeros((0, 0))
        self._w_offset = np.zeros(0)
        self._w_scale = np.ones(0)
        self._models: list[SVR] = []

    def _config(self) -> dict[str, Any]:
        return {"kernel": self.kernel, "C": self.C, "epsilon": self.epsilon, "variance": self.variance}

    def _fit_scaled(self, x: np.ndarray, weights: np.ndarray) -> None:
        self._x, self._w = x, weights
        self._w_offset, self._w_scale = column_scale(weights)
        targets = (weights - self._w_offset) / self._w_scale  # (n, D)
        self._models = [
            SVR(kernel=self.kernel, C=self.C, epsilon=self.epsilon).fit(x, column) for column in targets.T
        ]

    def _mean(self, x: np.ndarray) -> np.ndarray:
        scaled = np.stack([model.predict(x) for model in self._models], axis=1)  # (m, D)
        return scaled * self._w_scale + self._w_offset

    def _arrays(self) -> dict[str, np.ndarray]:
        return {"inputs": self._x, "outputs": self._w}

    def _restore(self, arrays: dict[str, np.ndarray]) -> None:
        self._fit_scaled(arrays["inputs"], arrays["outputs"])
