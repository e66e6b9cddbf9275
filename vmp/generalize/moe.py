"""Mixture of experts trained by hard EM or Leave-One-Out EM (thesis sec. 4.2, eq. 4.1-4.5).

K experts (small MLPs or GPs, :mod:`vmp.generalize.experts`) each own a part of the
demonstrations. Training starts from a k-means clustering of the weights (or a random
assignment), then alternates an M-step, retraining every expert on its samples, with a hard
E-step (4.4) that moves sample i to k_i = argmax_k exp(-h ||w_i - omega_k(q_i)||) (4.3). The
argmax does not depend on the hardness h > 0, so h is no parameter here. Plain EM scores a
sample by its own expert, which has seen it; a flexible expert fits its samples, so EM stops
in a local optimum close to where it started. Leave-One-Out EM (4.5) scores a sample against
its own expert with a model of that expert trained without the sample, so a sample its expert
merely memorised moves to the expert that predicts it. A model trained on no sample (an empty
expert, or the leave-one-out model of a sample alone in its expert) predicts the mean weights,
so experts can empty and refill. Iterations stop when no sample moves, or after
``n_iterations`` (then the experts are retrained on the last assignment). Norms are measured
in the weights' own units; the experts learn on standardised queries and weights.

Every M-step trains every network from a fresh seeded initialisation. An MLP leave-one-out
model is early-stopped: it takes ``loo_steps`` Adam steps (100) where the experts take
``n_steps`` (2000). On the generalization benchmark a LOO-EM M-step then costs about 1.5 plain
ones, against 8 with fully trained leave-one-out models (LOO-EM was 80-100x plain EM there, as
EM stops after 1 round and LOO-EM runs 10); on fig. 4.2 (:mod:`app.experiments.loo_em`) LOO-EM
separates the branches in 23 of 30 runs (mean error 0.154), against 22 (0.180) with fully
trained ones. Continuing the previous M-step's networks instead loses what LOO-EM is for: it
then separates them in 0 to 3 of 30 runs, even when every score comes from a network that
never trained on the sample.

At query time an expert is chosen by the nearest training query (in standardised units) or by
a classifier (scikit-learn's logistic regression, C = 1, on the standardised queries, saved as
its coefficients). ``predict`` returns a K-component mixture whose means are every expert's
prediction, each with the constructor's variance, and whose weights are one-hot on the chosen
expert ("nearest") or the classifier's probabilities ("classifier"); :meth:`most_probable` is
then the chosen expert's answer, and sampling draws around it (or across the experts, in
proportion to the classifier's probabilities).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from sklearn.cluster import KMeans
from sklearn.linear_model import LogisticRegression

from vmp._validate import choice, count, positive
from vmp.exceptions import ConfigError, NotFittedError, SerializationError
from vmp.generalize.base import Generalizer, Mixture
from vmp.generalize.experts import Experts, GPExperts, MLPExperts
from vmp.generalize.regression import column_scale


class MixtureOfExperts(Generalizer):
    """K regression experts with a hard data association learned by EM or LOO-EM.

    Args:
        n_experts: Number of experts K >= 1.
        expert: "mlp" (two tanh layers of ``hidden`` units, torch) or "gpr" (squared-exponential
            GP per expert, scikit-learn).
        em: "em" (4.3-4.4) or "loo" (Leave-One-Out EM, 4.5).
        selector: Expert choice at query time: "nearest" training query or "classifier".
        init: Initial association: "kmeans" on the weights (the thesis's) or "random" (a
            random permutation dealt round-robin, so every expert starts with n / K samples).
        n_iterations: Maximum number of M-step/E-step rounds >= 1.
        variance: Variance of every MP parameter around each expert's prediction (>= 0).
        hidden: MLP units per hidden layer.
        n_steps: Full-batch Adam steps of every MLP expert per M-step.
        learning_rate: Adam step size of the MLPs.
        loo_steps: Full-batch Adam steps of every MLP leave-one-out model per LOO-EM M-step
            (early-stopped models, see the module docstring; unused by plain EM and GPs).
        seed: Seed of the initial association and of the expert trainings.

    Attributes:
        labels_: (n,) expert of each training sample after training.
        n_iterations_: Rounds run.
        converged_: Whether the last E-step moved no sample.
    """

    kind = "moe"

    def __init__(
        self,
        n_experts: int = 2,
        expert: str = "mlp",
        em: str = "loo",
        selector: str = "nearest",
        init: str = "kmeans",
        n_iterations: int = 10,
        variance: float = 0.01,
        hidden: int = 40,
        n_steps: int = 2000,
        learning_rate: float = 1e-2,
        loo_steps: int = 100,
        seed: int = 0,
    ) -> None:
        super().__init__()
        self.n_experts = count("n_experts (K)", n_experts)
        self.expert = choice("expert", expert, ("mlp", "gpr"))
        self.em = choice("em", em, ("em", "loo"))
        self.selector = choice("selector", selector, ("nearest", "classifier"))
        self.init = choice("init", init, ("kmeans", "random"))
        self.n_iterations = count("n_iterations", n_iterations)
        self.variance = positive("variance", variance, allow_zero=True)
        self.hidden = count("hidden", hidden)
        self.n_steps = count("n_steps", n_steps)
        self.learning_rate = positive("learning_rate", learning_rate)
        self.loo_steps = count("loo_steps", loo_steps)
        self.seed = int(seed)
        self.labels_ = np.zeros(0, dtype=int)
        self.n_iterations_ = 0
        self.converged_ = False
        self._arrays: dict[str, np.ndarray] = {}
        self._experts: Experts | None = None

    def _config(self) -> dict[str, Any]:
        names = ("n_experts", "expert", "em", "selector", "init", "n_iterations", "variance", "hidden")
        return {
            name: getattr(self, name) for name in (*names, "n_steps", "learning_rate", "loo_steps", "seed")
        }

    def _new_experts(self, n_inputs: int, n_outputs: int) -> Experts:
        if self.expert == "gpr":
            return GPExperts(self.n_experts, n_inputs, n_outputs)
        return MLPExperts(
            self.n_experts, n_inputs, n_outputs, self.hidden, self.n_steps, self.learning_rate, self.loo_steps
        )

    # ---------------------------------------------------------------- training
    def _fit(self, queries: np.ndarray, weights: np.ndarray) -> None:
        n, k = len(queries), self.n_experts
        if n < k:
            raise ConfigError(f"n_experts (K) = {k} needs at least {k} demonstrations, got {n}")
        q_offset, q_scale = column_scale(queries)
        w_offset, w_scale = column_scale(weights)
        x, y = (queries - q_offset) / q_scale, (weights - w_offset) / w_scale
        rng = np.random.default_rng(self.seed)
        if self.init == "kmeans":
            labels = KMeans(k, n_init=10, random_state=self.seed).fit_predict(weights)
        else:
            labels = rng.permutation(n) % k
        experts = self._new_experts(x.shape[1], y.shape[1])
        self.converged_ = False
        for iteration in range(1, self.n_iterations + 1):
            self.n_iterations_ = iteration
            loo = experts.fit(x, y, labels, self.em == "loo", int(rng.integers(2**31)))
            moved = _e_step(experts.predict(x), y, labels, loo, w_scale)
            self.converged_ = bool(np.array_equal(moved, labels))
            if self.converged_:
                break
            labels = moved
        if not self.converged_:
            experts.fit(x, y, labels, False, int(rng.integers(2**31)))
        self._experts, self.labels_ = experts, labels
        self._arrays = {"q_offset": q_offset, "q_scale": q_scale, "w_offset": w_offset, "w_scale": w_scale}
        self._arrays.update(inputs=x, outputs=y, labels=labels, **self._fit_classifier(x, labels))

    def _fit_classifier(self, x: np.ndarray, labels: np.ndarray) -> dict[str, np.ndarray]:
        """Coefficients (c, n_inputs), intercepts (c,) and classes (c,) of the selector."""
        classes = np.unique(labels)
        if self.selector == "nearest" or len(classes) == 1:
            return {"coef": np.zeros((1, x.shape[1])), "intercept": np.zeros(1), "classes": classes}
        model = LogisticRegression().fit(x, labels)
        return {"coef": model.coef_, "intercept": model.intercept_, "classes": model.classes_}

    # ---------------------------------------------------------------- prediction
    def _predict(self, queries: np.ndarray) -> Mixture:
        experts, a = self._trained()
        x = (queries - a["q_offset"]) / a["q_scale"]
        means = np.swapaxes(experts.predict(x), 0, 1) * a["w_scale"] + a["w_offset"]  # (m, K, D)
        weights = self._selection(x)
        return Mixture(weights, means, np.full_like(means, self.variance))

    def _selection(self, x: np.ndarray) -> np.ndarray:
        """(m, K) mixing weights for (m, n_inputs) standardised queries."""
        a = self._arrays
        weights = np.zeros((len(x), self.n_experts))
        if self.selector == "nearest":
            distance = ((x[:, None, :] - a["inputs"][None]) ** 2).sum(axis=2)  # (m, n)
            weights[np.arange(len(x)), a["labels"][np.argmin(distance, axis=1)]] = 1.0
            return weights
        classes = a["classes"]
        if len(classes) == 1:
            weights[:, classes[0]] = 1.0
            return weights
        logits = x @ a["coef"].T + a["intercept"]  # (m, c), or (m, 1) for two classes
        if len(classes) == 2:
            logits = np.hstack([np.zeros_like(logits), logits])
        logits -= logits.max(axis=1, keepdims=True)
        weights[:, classes] = np.exp(logits) / np.exp(logits).sum(axis=1, keepdims=True)
        return weights

    def _trained(self) -> tuple[Experts, dict[str, np.ndarray]]:
        if self._experts is None:
            raise NotFittedError("MixtureOfExperts must be fitted before it is used")
        return self._experts, self._arrays

    # ---------------------------------------------------------------- persistence
    def _save_state(self, directory: Path) -> None:
        experts, arrays = self._trained()
        stored: dict[str, Any] = arrays
        np.savez(directory / "state.npz", **stored)
        experts.save(directory)

    def _load_state(self, directory: Path) -> None:
        try:
            with np.load(directory / "state.npz", allow_pickle=False) as archive:
                self._arrays = {key: archive[key] for key in archive.files}
            x, y, labels = self._arrays["inputs"], self._arrays["outputs"], self._arrays["labels"]
        except (OSError, KeyError, ValueError) as error:
            raise SerializationError(
                f"cannot read mixture-of-experts state in {directory}: {error}"
            ) from error
        self.labels_ = labels
        self._experts = self._new_experts(x.shape[1], y.shape[1])
        self._experts.load(directory, x, y, labels)


def _e_step(
    predictions: np.ndarray,
    y: np.ndarray,
    labels: np.ndarray,
    loo: np.ndarray,
    scale: np.ndarray,
) -> np.ndarray:
    """New association k_i = argmin_k ||w_i - omega_k(q_i)|| (4.4), with (4.5) if ``loo`` is given.

    Args:
        predictions: (K, n, D) standardised predictions of every expert at the training queries.
        y: (n, D) standardised training weights.
        labels: (n,) current association.
        loo: (n, D) standardised leave-one-out predictions of each sample's own expert, or
            (0, D) for plain EM.
        scale: (D,) weight std, so norms are in the weights' own units.

    Returns:
        (n,) expert index of every sample.
    """
    distance = np.linalg.norm((y[None] - predictions) * scale, axis=2).T  # (n, K)
    if len(loo):
        distance[np.arange(len(y)), labels] = np.linalg.norm((y - loo) * scale, axis=1)
    return np.argmin(distance, axis=1)
