"""A success discriminator p(success | q, w) that ranks a generalizer's candidates before any trial.

The thesis's future work (sec. 6.2.2): a model of the probability that MP weights w solve the
task q, learned from outcomes the system already produces (the failure buffer's checks,
rollouts, executions), used to pick among the modes and samples of a mixture instead of the
most probable mode. The thesis's own attempt, a fully connected network on hit-ball, did not
beat the most probable mode. Two choices make this one work where it was tried here
(``vmp-studio experiment discriminator``):

- it learns from the generalizer's *own* candidates (its K component means and samples at
  tasks with no demonstration), checked by the task, so it is trained on the distribution it
  has to rank; and
- a candidate's inputs are the task, the weights and where the candidate sits in the mixture
  (the log mixing coefficient of its component and its squared standardised distance from that
  component's mean), so it learns when the mixture's own preference is wrong.

The classifier is a leaky-ReLU MLP on z-scored inputs, trained with AdamW on minibatches of the
binary cross-entropy, the positives weighted so both outcomes count alike.

Example:
    >>> q, found, solved = checked_candidates(mdn.predict(tasks), tasks, check, n_samples=4, rng=0)
    >>> judge = SuccessDiscriminator(seed=0).fit(q, found, solved)
    >>> chosen, p = judge.choose(mdn.predict(test_queries), test_queries, n_samples=10, rng=1)
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import numpy.typing as npt
import torch
from torch import nn

from vmp._validate import SeedLike, finite_array
from vmp.exceptions import ConfigError, NotFittedError, SerializationError, ShapeError
from vmp.generalize.base import Mixture
from vmp.generalize.generation import SuccessCheck


@dataclass(frozen=True)
class Candidates:
    """Candidate weights per query and the mixture features the discriminator reads.

    Attributes:
        weights: (m, n, D) candidate weights: the K component means first, then the samples.
        log_pi: (m, n) log mixing coefficient of the component each candidate belongs to.
        distance: (m, n) squared distance of each candidate from its component's mean, in units
            of that component's standard deviations, divided by D (0 for the means).
    """

    weights: np.ndarray
    log_pi: np.ndarray
    distance: np.ndarray

    @property
    def features(self) -> np.ndarray:
        """(m, n, 2) the mixture features of every candidate."""
        return np.stack([self.log_pi, self.distance], axis=2)


def candidates(mixture: Mixture, n_samples: int, rng: SeedLike = None, modes: bool = True) -> Candidates:
    """The K component means (if ``modes``) and ``n_samples`` draws of each query's mixture.

    Args:
        mixture: Mixtures of m queries over D weights.
        n_samples: Draws per query (>= 0); a draw first picks a component by its weight.
        rng: Seed or generator of the draws.
        modes: Whether the K component means come first.

    Raises:
        ConfigError: No candidate at all, or a negative ``n_samples``.
    """
    if not isinstance(n_samples, (int, np.integer)) or n_samples < 0:
        raise ConfigError(f"n_samples must be an integer >= 0, got {n_samples!r}")
    if n_samples == 0 and not modes:
        raise ConfigError("no candidates: n_samples = 0 and modes = False")
    m, k, _ = mixture.means.shape
    rows = np.arange(m)[:, None]
    parts_w, parts_pi, parts_d = [], [], []
    if modes:
        parts_w.append(mixture.means)
        parts_pi.append(np.log(np.maximum(mixture.weights, 1e-300)))
        parts_d.append(np.zeros((m, k)))
    if n_samples > 0:
        draws, picks, noise = mixture.draw(n_samples, rng)
        parts_w.append(draws)
        parts_pi.append(np.log(np.maximum(mixture.weights[rows, picks], 1e-300)))
        parts_d.append(np.mean(noise**2, axis=2))
    return Candidates(
        np.concatenate(parts_w, axis=1), np.concatenate(parts_pi, axis=1), np.concatenate(parts_d, axis=1)
    )


def top_ranked(found: Candidates, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Each query's candidate of highest probability ``p`` (m, n): (m, D) weights, (m,) its probability."""
    best = np.argmax(p, axis=1)
    rows = np.arange(len(best))
    return found.weights[rows, best], p[rows, best]


def checked_candidates(
    mixture: Mixture,
    queries: npt.ArrayLike,
    check: SuccessCheck,
    n_samples: int,
    rng: SeedLike = None,
) -> tuple[np.ndarray, Candidates, np.ndarray]:
    """Training data for a discriminator: a mixture's candidates at ``queries``, checked by the task.

    Args:
        mixture: A generalizer's answer at ``queries`` (``model.predict(queries)``).
        queries: (m, n_inputs) tasks to check at (not the ones it will be scored on).
        check: The task's batched success check.
        n_samples: Draws per query besides the K component means.
        rng: Seed or generator of the draws.

    Returns:
        The queries (m, n_inputs), their candidates (n = K + n_samples each) and whether each
        candidate solved its task (m, n) bool.
    """
    q = finite_array("queries", queries)
    if q.ndim != 2 or q.shape[0] != mixture.means.shape[0]:
        raise ShapeError(
            f"queries must be ({mixture.means.shape[0]}, n_inputs), one per mixture, got {q.shape}"
        )
    found = candidates(mixture, n_samples, rng)
    m, n, d = found.weights.shape
    solved = np.asarray(check(np.repeat(q, n, axis=0), found.weights.reshape(m * n, d)), dtype=bool)
    if solved.shape != (m * n,):
        raise ShapeError(f"the success check must return ({m * n},) booleans, got shape {solved.shape}")
    return q, found, solved.reshape(m, n)


class SuccessDiscriminator:
    """p(success | q, w, the candidate's place in the mixture), a classifier that ranks candidates.

    Args:
        hidden: Units of the hidden layers.
        n_steps: AdamW steps.
        batch_size: Candidates per step, drawn at random (all of them if fewer).
        learning_rate: AdamW's learning rate.
        weight_decay: AdamW's weight decay.
        seed: Seed of the initial weights and of the minibatches.
    """

    def __init__(
        self,
        hidden: tuple[int, ...] = (128, 128),
        n_steps: int = 2000,
        batch_size: int = 2048,
        learning_rate: float = 3e-3,
        weight_decay: float = 1e-4,
        seed: int = 0,
    ) -> None:
        if not hidden or any(not isinstance(h, int) or isinstance(h, bool) or h < 1 for h in hidden):
            raise ConfigError(f"hidden must be a non-empty tuple of integers >= 1, got {hidden!r}")
        for name, value in (("n_steps", n_steps), ("batch_size", batch_size)):
            if not isinstance(value, int) or isinstance(value, bool) or value < 1:
                raise ConfigError(f"{name} must be an integer >= 1, got {value!r}")
        if not learning_rate > 0 or not weight_decay >= 0:
            raise ConfigError(
                f"learning_rate must be > 0 and weight_decay >= 0, got {learning_rate!r} and {weight_decay!r}"
            )
        self.hidden, self.n_steps, self.batch_size = tuple(hidden), n_steps, batch_size
        self.learning_rate, self.weight_decay, self.seed = learning_rate, weight_decay, seed
        self.network: nn.Sequential | None = None
        self._mean = self._scale = np.zeros(0)
        #: Training loss (the minibatch's weighted binary cross-entropy) every 100 steps.
        self.losses: list[float] = []

    def fit(self, queries: npt.ArrayLike, found: Candidates, solved: npt.ArrayLike) -> SuccessDiscriminator:
        """Learn from checked candidates, as :func:`checked_candidates` returns them; returns self.

        Args:
            queries: (m, n_inputs) tasks.
            found: Their candidates, n per task.
            solved: (m, n) whether each candidate solved its task.

        Raises:
            ShapeError: The shapes disagree.
            ConfigError: Every candidate succeeded, or none did: there is nothing to tell apart.
        """
        labels = np.asarray(solved, dtype=bool)
        inputs = self._inputs(finite_array("queries", queries), found)
        if labels.shape != found.log_pi.shape:
            raise ShapeError(
                f"solved must have the candidates' shape {found.log_pi.shape}, got {labels.shape}"
            )
        y = labels.reshape(-1)
        positives = int(y.sum())
        if positives in (0, y.size):
            raise ConfigError(
                f"all {y.size} candidates {'succeeded' if positives else 'failed'}: nothing to learn"
            )
        self._mean = inputs.mean(axis=0)
        std = inputs.std(axis=0)
        self._scale = np.where(std > 1e-12, std, 1.0)
        x = torch.as_tensor((inputs - self._mean) / self._scale, dtype=torch.float32)
        target = torch.as_tensor(y, dtype=torch.float32)
        with torch.random.fork_rng(devices=[]):
            torch.manual_seed(self.seed)
            network = self._build(x.shape[1])
        loss_of = nn.BCEWithLogitsLoss(pos_weight=torch.tensor((y.size - positives) / positives))
        optimizer = torch.optim.AdamW(
            network.parameters(), lr=self.learning_rate, weight_decay=self.weight_decay
        )
        self.losses = []
        rows = np.random.default_rng(self.seed)
        for step in range(self.n_steps):
            batch = (
                torch.as_tensor(rows.choice(len(y), self.batch_size, replace=False))
                if self.batch_size < len(y)
                else slice(None)
            )
            loss = loss_of(network(x[batch])[:, 0], target[batch])
            optimizer.zero_grad()
            loss.backward()
            optimizer.step()
            if step % 100 == 0 or step == self.n_steps - 1:
                self.losses.append(float(loss.detach()))
        self.network = network.eval()
        return self

    def probability(self, queries: npt.ArrayLike, found: Candidates) -> np.ndarray:
        """(m, n) the predicted probability that each candidate solves its task (ranks, calibrated up to the
        class weighting)."""
        if self.network is None:
            raise NotFittedError("SuccessDiscriminator must be fitted before it ranks candidates")
        inputs = self._inputs(finite_array("queries", queries), found)
        if inputs.shape[1] != self._mean.shape[0]:
            raise ShapeError(
                f"the discriminator was fitted on {self._mean.shape[0]} inputs per candidate, got {inputs.shape[1]}"
            )
        x = torch.as_tensor((inputs - self._mean) / self._scale, dtype=torch.float32)
        with torch.inference_mode():
            p = torch.sigmoid(self.network(x)[:, 0]).double().numpy()
        return p.reshape(found.log_pi.shape)

    def choose(
        self,
        mixture: Mixture,
        queries: npt.ArrayLike,
        n_samples: int,
        rng: SeedLike = None,
        modes: bool = True,
    ) -> tuple[np.ndarray, np.ndarray]:
        """The top-ranked candidate of each query: of its K means (if ``modes``) and ``n_samples`` draws.

        Returns:
            (m, D) the chosen weights and (m,) their predicted success probability.
        """
        found = candidates(mixture, n_samples, rng, modes)
        return top_ranked(found, self.probability(queries, found))

    def save(self, directory: str | Path) -> None:
        """Write ``config.json``, the network's ``network.pt`` and the input scaling ``scaling.npz``
        into ``directory`` (no pickle: torch reads the state dict back with ``weights_only``)."""
        if self.network is None:
            raise NotFittedError("SuccessDiscriminator must be fitted before saving")
        path = Path(directory)
        path.mkdir(parents=True, exist_ok=True)
        config = {
            "hidden": list(self.hidden),
            "n_steps": self.n_steps,
            "batch_size": self.batch_size,
            "learning_rate": self.learning_rate,
            "weight_decay": self.weight_decay,
            "seed": self.seed,
            "losses": self.losses,
        }
        (path / "config.json").write_text(json.dumps(config, indent=2))
        torch.save(self.network.state_dict(), path / "network.pt")
        np.savez(path / "scaling.npz", mean=self._mean, scale=self._scale, allow_pickle=False)

    @classmethod
    def load(cls, directory: str | Path) -> SuccessDiscriminator:
        """Read a discriminator written by :meth:`save`.

        Raises:
            SerializationError: A file is missing or does not fit the configuration.
        """
        path = Path(directory)
        try:
            config = json.loads((path / "config.json").read_text())
            losses = config.pop("losses")
            judge = cls(**{**config, "hidden": tuple(config["hidden"])})
            with np.load(path / "scaling.npz", allow_pickle=False) as scaling:
                judge._mean, judge._scale = scaling["mean"], scaling["scale"]
            network = judge._build(len(judge._mean))
            network.load_state_dict(torch.load(path / "network.pt", weights_only=True))
        except (OSError, ValueError, KeyError, TypeError, RuntimeError) as error:
            raise SerializationError(f"cannot read a success discriminator from {path}: {error}") from error
        judge.network, judge.losses = network.eval(), list(losses)
        return judge

    def _inputs(self, queries: np.ndarray, found: Candidates) -> np.ndarray:
        """(m n, n_inputs + D + 2) one row per candidate: task, weights, mixture features."""
        m, n, d = found.weights.shape
        if queries.ndim != 2 or queries.shape[0] != m:
            raise ShapeError(
                f"queries must be ({m}, n_inputs) for {m} tasks' candidates, got {queries.shape}"
            )
        return np.concatenate(
            [
                np.repeat(queries, n, axis=0),
                found.weights.reshape(m * n, d),
                found.features.reshape(m * n, 2),
            ],
            axis=1,
        )

    def _build(self, n_inputs: int) -> nn.Sequential:
        layers: list[nn.Module] = []
        for width in self.hidden:
            layers += [nn.Linear(n_inputs, width), nn.LeakyReLU()]
            n_inputs = width
        return nn.Sequential(*layers, nn.Linear(n_inputs, 1))
