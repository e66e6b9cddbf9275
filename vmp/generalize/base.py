"""The one interface of every generalizer: task parameters q to a distribution over MP weights.

A generalizer learns from pairs (q_i, w_i) - q a fixed-length task-parameter vector, w the MP
weights of demonstration i - and answers a query with a Gaussian mixture over w (thesis
ch. 4). A deterministic regressor answers with a one-component mixture whose variance is the
one it was given. Motion generation (sec. 4.3.5) then takes the most probable mode, or tries
samples in turn until a success check passes (:mod:`vmp.generalize.generation`).
"""

from __future__ import annotations

import json
from abc import ABC, abstractmethod
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from vmp._validate import SeedLike, as_generator, finite_array
from vmp.exceptions import ConfigError, NotFittedError, SerializationError, ShapeError


@dataclass(frozen=True)
class Mixture:
    """Gaussian mixtures with diagonal covariances, one per query.

    Attributes:
        weights: (m, K) mixing coefficients, each row summing to 1.
        means: (m, K, n_params) component means.
        variances: (m, K, n_params) diagonal variances (>= 0).
    """

    weights: np.ndarray
    means: np.ndarray
    variances: np.ndarray

    @property
    def n_components(self) -> int:
        return int(self.weights.shape[1])

    def most_probable(self) -> np.ndarray:
        """(m, n_params) mean of the component with the largest weight, per query."""
        best = np.argmax(self.weights, axis=1)
        return self.means[np.arange(self.weights.shape[0]), best]

    def sample(self, n: int, rng: SeedLike = None) -> np.ndarray:
        """(m, n, n_params) draws: a component by its weight, then its Gaussian."""
        return self.draw(n, rng)[0]

    def draw(self, n: int, rng: SeedLike = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """:meth:`sample`'s draws (m, n, n_params) with the component each came from (m, n) and its
        standard-normal noise (m, n, n_params)."""
        generator = as_generator(rng)
        m, _, d = self.means.shape
        cumulative = np.cumsum(self.weights, axis=1)
        picks = (generator.random((m, n, 1)) > cumulative[:, None, :-1]).sum(axis=2)  # (m, n)
        rows = np.arange(m)[:, None]
        noise = generator.standard_normal((m, n, d))
        return self.means[rows, picks] + np.sqrt(self.variances[rows, picks]) * noise, picks, noise

    def log_density(self, w: npt.ArrayLike) -> np.ndarray:
        """(m,) log density of w (m, n_params) under each query's mixture."""
        w = np.asarray(w, dtype=float)[:, None, :]
        var = np.maximum(self.variances, 1e-300)
        log_normal = -0.5 * np.sum((w - self.means) ** 2 / var + np.log(2 * np.pi * var), axis=2)
        joint = np.log(np.maximum(self.weights, 1e-300)) + log_normal  # (m, K)
        top = joint.max(axis=1, keepdims=True)
        return (top + np.log(np.exp(joint - top).sum(axis=1, keepdims=True)))[:, 0]


class Generalizer(ABC):
    """Maps task parameters to a mixture over MP weights. Subclasses implement the learning."""

    kind: str = ""

    def __init__(self) -> None:
        self.n_inputs: int | None = None
        self.n_outputs: int | None = None

    # ---------------------------------------------------------------- public API
    def fit(self, queries: npt.ArrayLike, weights: npt.ArrayLike) -> Generalizer:
        """Learn from queries (n, n_inputs) and MP weights (n, n_outputs); returns self."""
        q = finite_array("queries", queries)
        w = finite_array("weights", weights)
        q = q[:, None] if q.ndim == 1 else q
        w = w[:, None] if w.ndim == 1 else w
        if q.ndim != 2 or w.ndim != 2:
            raise ShapeError(f"queries and weights must be 2-D, got shapes {q.shape} and {w.shape}")
        if q.shape[0] != w.shape[0]:
            raise ShapeError(f"queries have {q.shape[0]} rows but weights have {w.shape[0]}; they must match")
        if q.shape[0] < 1:
            raise ShapeError("need at least one (query, weights) pair")
        self.n_inputs, self.n_outputs = q.shape[1], w.shape[1]
        self._fit(q, w)
        return self

    def predict(self, queries: npt.ArrayLike) -> Mixture:
        """Mixture over weights for queries (m, n_inputs) or one query (n_inputs,) (then m = 1)."""
        return self._predict(self._queries(queries))

    def most_probable(self, queries: npt.ArrayLike) -> np.ndarray:
        """Most probable weights: (n_outputs,) for one query, (m, n_outputs) for a batch."""
        q = np.asarray(queries, dtype=float)
        result = self.predict(q).most_probable()
        return result[0] if q.ndim == 1 else result

    def sample(self, queries: npt.ArrayLike, n: int, rng: SeedLike = None) -> np.ndarray:
        """Sampled weights: (n, n_outputs) for one query, (m, n, n_outputs) for a batch."""
        if not isinstance(n, (int, np.integer)) or n < 1:
            raise ConfigError(f"number of samples n must be an integer >= 1, got {n!r}")
        q = np.asarray(queries, dtype=float)
        result = self.predict(q).sample(int(n), rng)
        return result[0] if q.ndim == 1 else result

    def save(self, directory: str | Path) -> None:
        """Write ``config.json`` and the learned state into ``directory`` (no pickle)."""
        if self.n_inputs is None:
            raise NotFittedError(f"{type(self).__name__} must be fitted before saving")
        path = Path(directory)
        path.mkdir(parents=True, exist_ok=True)
        config = {"kind": self.kind, "n_inputs": self.n_inputs, "n_outputs": self.n_outputs, **self._config()}
        (path / "config.json").write_text(json.dumps(config, indent=2))
        self._save_state(path)

    @classmethod
    def load(cls, directory: str | Path) -> Generalizer:
        """Read a generalizer written by :meth:`save` (any registered kind)."""
        from vmp.generalize.registry import generalizer_class

        path = Path(directory)
        try:
            config = json.loads((path / "config.json").read_text())
        except (OSError, ValueError) as error:
            raise SerializationError(f"cannot read {path / 'config.json'}: {error}") from error
        kind = config.pop("kind", None)
        model_class = generalizer_class(kind)
        n_inputs, n_outputs = config.pop("n_inputs"), config.pop("n_outputs")
        model = model_class.from_config(config)
        model.n_inputs, model.n_outputs = n_inputs, n_outputs
        model._load_state(path)
        return model

    # ---------------------------------------------------------------- subclass hooks
    @classmethod
    def from_config(cls, config: dict[str, Any]) -> Generalizer:
        """Build an unfitted model from the dict that :meth:`_config` wrote."""
        return cls(**config)

    @abstractmethod
    def _config(self) -> dict[str, Any]:
        """Constructor arguments as a JSON-able dict."""

    @abstractmethod
    def _fit(self, queries: np.ndarray, weights: np.ndarray) -> None:
        """Learn from validated (n, n_inputs) queries and (n, n_outputs) weights."""

    @abstractmethod
    def _predict(self, queries: np.ndarray) -> Mixture:
        """Mixture for validated (m, n_inputs) queries."""

    @abstractmethod
    def _save_state(self, directory: Path) -> None:
        """Write the learned state (npz with allow_pickle=False, or torch state dicts)."""

    @abstractmethod
    def _load_state(self, directory: Path) -> None:
        """Read the learned state written by :meth:`_save_state`."""

    # ---------------------------------------------------------------- helpers
    def _queries(self, queries: npt.ArrayLike) -> np.ndarray:
        if self.n_inputs is None:
            raise NotFittedError(f"{type(self).__name__} must be fitted before it is queried")
        q = finite_array("query", queries)
        q = q[None, :] if q.ndim == 1 else q
        if q.ndim != 2 or q.shape[1] != self.n_inputs:
            raise ShapeError(
                f"query must have {self.n_inputs} task parameter(s) per row, got shape {q.shape}"
            )
        return q
