"""Ranking a generalizer's candidates by predicted success before any trial (thesis sec. 6.2.2).

A stored generalizer's state directory (:mod:`app.service.generalizers`) may hold, beside its
model, the outcomes of its own candidates checked by its task (:data:`OUTCOMES_FILE`: rollouts
of "Rank samples" and the tries of replays) and a
:class:`~vmp.generalize.discriminator.SuccessDiscriminator` fitted on them (:data:`RANKER_DIR`).
Retraining the generalizer drops both: they describe the old model's candidates.

"Rank samples" draws tasks near the training queries, checks the K component
means and ``n_samples`` draws of the mixture at each in the task's simulation (in worker
processes), adds what replays stored, and fits the discriminator on all of it.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from app.errors import ConflictError
from app.torch_threads import one_torch_thread

if TYPE_CHECKING:
    from vmp.generalize.base import Mixture
    from vmp.generalize.discriminator import Candidates, SuccessDiscriminator

#: Checked candidates inside a generalizer's state directory.
OUTCOMES_FILE = "outcomes.npz"
#: The fitted discriminator inside a generalizer's state directory.
RANKER_DIR = "ranker"
#: Draws ranked beside the K modes when a replay picks the best candidate.
RANK_SAMPLES = 10


@dataclass(frozen=True)
class Outcomes:
    """Candidates of a generalizer checked by its task, one row per task.

    Attributes:
        queries: (m, n_parameters) tasks.
        weights: (m, n, D) candidate weights in model units.
        log_pi: (m, n) and distance: (m, n) their place in the mixture
            (:class:`~vmp.generalize.discriminator.Candidates`).
        solved: (m, n) whether each solved its task.
    """

    queries: np.ndarray
    weights: np.ndarray
    log_pi: np.ndarray
    distance: np.ndarray
    solved: np.ndarray

    @classmethod
    def of(cls, queries: np.ndarray, found: Candidates, solved: np.ndarray) -> Outcomes:
        """Outcomes of the candidates ``found`` at ``queries``."""
        return cls(queries, found.weights, found.log_pi, found.distance, np.asarray(solved, dtype=bool))

    @property
    def count(self) -> int:
        """Checked candidates."""
        return int(self.solved.size)

    def candidates(self) -> Candidates:
        """The checked candidates."""
        from vmp.generalize.discriminator import Candidates

        return Candidates(self.weights, self.log_pi, self.distance)

    def flat(self) -> Outcomes:
        """The same outcomes with one candidate per row (m n, 1, ...), so that rows of other
        candidate counts can join them."""
        m, n, d = self.weights.shape
        return Outcomes(
            np.repeat(self.queries, n, axis=0),
            self.weights.reshape(m * n, 1, d),
            self.log_pi.reshape(m * n, 1),
            self.distance.reshape(m * n, 1),
            self.solved.reshape(m * n, 1),
        )

    def joined(self, other: Outcomes | None) -> Outcomes:
        """These outcomes and ``other``'s (stored first), one candidate per row."""
        if other is None:
            return self.flat()
        mine, theirs = self.flat(), other.flat()
        return Outcomes(
            *(
                np.concatenate([a, b])
                for a, b in zip(
                    (theirs.queries, theirs.weights, theirs.log_pi, theirs.distance, theirs.solved),
                    (mine.queries, mine.weights, mine.log_pi, mine.distance, mine.solved),
                    strict=True,
                )
            )
        )

    def save(self, directory: Path) -> None:
        """Write :data:`OUTCOMES_FILE` into ``directory``."""
        np.savez(
            directory / OUTCOMES_FILE,
            queries=self.queries,
            weights=self.weights,
            log_pi=self.log_pi,
            distance=self.distance,
            solved=self.solved,
            allow_pickle=False,
        )

    @classmethod
    def load(cls, directory: Path) -> Outcomes | None:
        """The outcomes stored in ``directory``, or None."""
        path = directory / OUTCOMES_FILE
        if not path.exists():
            return None
        with np.load(path, allow_pickle=False) as data:
            return cls(data["queries"], data["weights"], data["log_pi"], data["distance"], data["solved"])


def ranking_tasks(training_queries: np.ndarray, n_tasks: int, rng: np.random.Generator) -> np.ndarray:
    """(n_tasks, n_parameters) tasks where the generalizer is used: training queries drawn at
    random, moved by Gaussian noise of a tenth of the queries' spread (per parameter) and kept
    inside their axis-aligned box."""
    low, high = training_queries.min(axis=0), training_queries.max(axis=0)
    picked = training_queries[rng.integers(len(training_queries), size=n_tasks)]
    noise = rng.standard_normal(picked.shape) * 0.1 * training_queries.std(axis=0)
    return np.clip(picked + noise, low, high)


def fit_ranker(outcomes: Outcomes, seed: int) -> SuccessDiscriminator:
    """A discriminator fitted on ``outcomes``.

    Raises:
        ConflictError: Every checked candidate succeeded, or none did (the message says which
            and how many): there is nothing to rank by.
    """
    from vmp.exceptions import ConfigError
    from vmp.generalize.discriminator import SuccessDiscriminator

    try:
        with one_torch_thread():
            return SuccessDiscriminator(n_steps=1000, seed=seed).fit(
                outcomes.queries, outcomes.candidates(), outcomes.solved
            )
    except ConfigError as error:
        raise ConflictError(f"cannot rank samples yet: {error}; check more tasks") from error


def load_ranker(directory: Path) -> SuccessDiscriminator | None:
    """The discriminator stored in a generalizer's state ``directory``, or None."""
    from vmp.generalize.discriminator import SuccessDiscriminator

    path = directory / RANKER_DIR
    return SuccessDiscriminator.load(path) if path.exists() else None


@dataclass(frozen=True)
class Ranked:
    """A query's candidates ordered by predicted success, best first.

    Attributes:
        found: (1, n, D) the K modes (by mixing weight, as the query lists them) then the draws.
        success: (n,) predicted success of each, in ``found``'s order.
        order: (n,) indices into ``found``, best first.
        n_modes: K.
    """

    found: Candidates
    success: np.ndarray
    order: np.ndarray
    n_modes: int

    def label(self, index: int) -> str:
        """``"mode k"`` or ``"sample i"`` (1-based) of candidate ``index``."""
        if index < self.n_modes:
            return f"mode {index + 1}"
        return f"sample {index - self.n_modes + 1}"


def rank_candidates(
    ranker: SuccessDiscriminator, mixture: Mixture, query: np.ndarray, n_samples: int, seed: int
) -> Ranked:
    """The modes (by mixing weight) and ``n_samples`` draws (those of ``mixture.sample(n_samples,
    seed)``) of one query's mixture, ranked by ``ranker``."""
    from vmp.generalize.discriminator import Candidates, candidates

    drawn = candidates(mixture, n_samples, seed)  # the means in the model's order, then the draws
    k = mixture.weights.shape[1]
    by_weight = np.concatenate([np.argsort(-mixture.weights[0], kind="stable"), np.arange(k, k + n_samples)])
    found = Candidates(drawn.weights[:, by_weight], drawn.log_pi[:, by_weight], drawn.distance[:, by_weight])
    success = ranker.probability(query[None], found)[0]
    return Ranked(found, success, np.argsort(-success, kind="stable"), k)
