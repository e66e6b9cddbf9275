"""Generalizers: from task parameters to a skill's MP weights (thesis ch. 4), trained in the background.

A stored generalizer belongs to one skill, names its task parameters and, optionally, a task
(:mod:`app.sim.success`) whose success check replays a generalized motion. Its trained state is
the engine's :meth:`~vmp.generalize.base.Generalizer.save` directory (JSON config plus torch
state dicts or ``.npz``, no pickle), zipped into the store, with the training pairs beside it.
The models see the weights times ``weight_scale`` (the hit-ball task trains in [cm]). A
generalizer with a task can also rank its candidates by predicted success before any trial
(:mod:`app.service.ranking`); its replays then run the best-ranked candidate. And it can improve
its skill at one task parameter by reinforcement learning in the task (:mod:`app.service.improving`).
"""

from __future__ import annotations

import hashlib
import os
import tempfile
import threading
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from datetime import datetime
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt
from sqlalchemy import select
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session

from app.errors import ConflictError, NotFoundError
from app.jobs import Jobs, JobView, Report
from app.limits import MAX_TRAINING_PAIRS, check_generalizer_config
from app.service.events import Events
from app.service.improving import Improvements, Plan, check_request, mode_start, skill_start
from app.service.ranking import (
    RANK_SAMPLES,
    RANKER_DIR,
    Outcomes,
    Ranked,
    fit_ranker,
    load_ranker,
    rank_candidates,
    ranking_tasks,
)
from app.service.skills import Skills, check_name
from app.service.views import GeneralizerView, Mode, QueryResult
from app.sim.loop import frozen
from app.sim.success import SUCCESS_CHECKS, Outcome, SuccessCheck, success_check
from app.store import Generalizer as GeneralizerRow
from app.store import Store, pack_directory, unpack_directory
from app.torch_threads import one_torch_thread
from vmp._validate import count, finite_array
from vmp.exceptions import ConfigError, ShapeError
from vmp.generalize.base import Generalizer, Mixture
from vmp.generalize.registry import KINDS, generalizer_class
from vmp.improve import make_search

if TYPE_CHECKING:
    from vmp.generalize.discriminator import SuccessDiscriminator


#: Training pairs file inside a stored state directory.
TRAINING_FILE = "training.npz"


class Generalizers:
    """Create, train (as a job), query and replay generalizers; thread-safe.

    Args:
        store: The open store.
        events: Where changes are published ("generalizer").
        jobs: Runs the training.
        skills: The skills whose weights are generalized.
    """

    def __init__(self, store: Store, events: Events, jobs: Jobs, skills: Skills) -> None:
        self._store, self._events, self._jobs, self._skills = store, events, jobs, skills
        # the loaded model and ranker, each with the row's updated_at it was loaded at
        self._models: dict[int, tuple[datetime, Generalizer]] = {}
        self._rankers: dict[int, tuple[datetime, SuccessDiscriminator | None]] = {}
        self._ranking: set[int] = set()  # generalizers whose ranker is being trained
        self._tasks: dict[str, SuccessCheck] = {}
        self._improvements = Improvements(jobs, events, skills)
        self._lock = threading.RLock()

    # ------------------------------------------------------------------ records
    def all(self) -> list[GeneralizerView]:
        """Every generalizer, by id."""
        with self._store.read() as session:
            return [_view(row) for row in session.scalars(select(GeneralizerRow).order_by(GeneralizerRow.id))]

    def get(self, generalizer_id: int) -> GeneralizerView:
        """One generalizer's summary (status and progress while it trains)."""
        with self._store.read() as session:
            return _view(_row(session, generalizer_id))

    def create(
        self,
        name: str,
        skill_id: int,
        kind: str,
        parameter_names: Sequence[str],
        config: dict[str, Any] | None = None,
        task_name: str | None = None,
        weight_scale: float = 1.0,
    ) -> GeneralizerView:
        """A new, untrained generalizer for ``skill_id``'s weights.

        Args:
            kind: One of :data:`vmp.generalize.registry.KINDS`.
            parameter_names: Names of the task parameters (the query's entries).
            config: Keyword arguments of the model's constructor (e.g. ``n_components``); every
                numeric one within :data:`app.limits.GENERALIZER_BOUNDS`.
            task_name: A check of :data:`app.sim.success.SUCCESS_CHECKS` for replays, or None.
            weight_scale: Factor from the skill's weights to the model's training units.
        """
        if kind not in KINDS:
            raise ConfigError(f"generalizer kind must be one of {sorted(KINDS)}, got {kind!r}")
        if task_name is not None and task_name not in SUCCESS_CHECKS:
            raise ConfigError(f"task must be one of {sorted(SUCCESS_CHECKS)} or null, got {task_name!r}")
        names = [str(n) for n in parameter_names]
        if not names or len(set(names)) != len(names):
            raise ConfigError(f"parameter_names must be unique and not empty, got {names}")
        if not (np.isfinite(weight_scale) and weight_scale > 0):
            raise ConfigError(f"weight_scale must be a finite number > 0, got {weight_scale!r}")
        config = dict(config or {})
        check_generalizer_config(kind, config)
        _build(kind, config)  # validates the constructor arguments
        self._skills.get(skill_id)
        try:
            with self._store.transaction() as session:
                row = GeneralizerRow(
                    name=check_name(name),
                    skill_id=skill_id,
                    kind=kind,
                    parameter_names=names,
                    config={"model": config, "task": task_name, "weight_scale": float(weight_scale)},
                )
                session.add(row)
                session.flush()
                view = _view(row)
        except IntegrityError as error:
            raise ConflictError(f"a generalizer named {name!r} exists already") from error
        self._events.publish("generalizer", {"id": view.id})
        return view

    def delete(self, generalizer_id: int) -> None:
        """Delete a generalizer and its trained state."""
        with self._store.transaction() as session:
            row = _row(session, generalizer_id, lock=True)
            if row.status == "training":
                raise ConflictError(f"generalizer {generalizer_id} is training; wait for the job to end")
            session.delete(row)
        with self._lock:
            self._models.pop(generalizer_id, None)
            self._rankers.pop(generalizer_id, None)
        self._events.publish("generalizer", {"id": generalizer_id, "deleted": True})

    # ------------------------------------------------------------------ training
    def train(
        self,
        generalizer_id: int,
        queries: npt.ArrayLike,
        weights: npt.ArrayLike | None = None,
        demonstration_ids: Sequence[int] | None = None,
    ) -> JobView:
        """Start training on (queries, weights) pairs; returns the job to poll (and cancel).

        The job reports progress per optimizer step (MDN) and can be cancelled: the
        generalizer then keeps its previous state ("trained" or "untrained").

        Args:
            queries: (n, n_parameters) task parameters.
            weights: (n, n_weights) skill weights, or None to regress them from the skill's
                demonstrations ``demonstration_ids`` (one per query, in order).
        """
        with self._store.read() as session:
            row = _row(session, generalizer_id)
            names, skill_id, status = list(row.parameter_names), row.skill_id, row.status
        if skill_id is None:
            raise ConflictError(f"generalizer {generalizer_id} belongs to no skill (it was deleted)")
        if status == "training":
            raise ConflictError(f"generalizer {generalizer_id} is training already")
        if generalizer_id in self._ranking:
            raise ConflictError(
                f"generalizer {generalizer_id} is learning to rank its samples; wait for that job"
            )
        q = finite_array("queries", queries, ndim=2)
        if q.shape[1] != len(names):
            raise ShapeError(f"queries must have {len(names)} columns ({names}), got shape {q.shape}")
        w = self._training_weights(skill_id, weights, demonstration_ids)
        if len(w) != len(q):
            raise ShapeError(f"{len(q)} queries but {len(w)} weight vectors; give one per query")
        if not 2 <= len(q) <= MAX_TRAINING_PAIRS:
            raise ShapeError(f"training needs 2 to {MAX_TRAINING_PAIRS} pairs, got {len(q)}")
        self._claim(generalizer_id)
        return self._jobs.start(
            "train",
            f"generalizer {generalizer_id}",
            lambda report: self._train(generalizer_id, q, w, report),
            on_end=lambda job: self._ended(generalizer_id, job),
        )

    def _training_weights(
        self, skill_id: int, weights: npt.ArrayLike | None, demonstration_ids: Sequence[int] | None
    ) -> np.ndarray:
        model = self._skills.position_vmp(skill_id)
        n_weights = model.n_dims * model.config.n_kernels
        if weights is not None:
            w = finite_array("weights", weights, ndim=2)
            if w.shape[1] != n_weights:
                raise ShapeError(f"weights must have {n_weights} columns for this skill, got shape {w.shape}")
            return w
        if not demonstration_ids:
            raise ShapeError("give either weights or demonstration_ids")
        demos = {d.id: i for i, d in enumerate(self._skills.demonstrations(skill_id))}
        missing = [i for i in demonstration_ids if i not in demos]
        if missing:
            raise NotFoundError(f"skill {skill_id} has no demonstrations with ids {missing}")
        arrays = self._skills.demo_arrays(skill_id)
        return model.demo_weights([arrays[demos[i]] for i in demonstration_ids])

    def _train(self, generalizer_id: int, q: np.ndarray, w: np.ndarray, report: Report) -> dict[str, int]:
        with self._store.read() as session:
            row = _row(session, generalizer_id)
            kind, config = row.kind, dict(row.config)
        model = _build(kind, dict(config["model"]))
        if kind == "mdn":
            from vmp.generalize.mdn import MDN  # torch only for an MDN

            assert isinstance(model, MDN)
            model.on_progress = lambda done, total: self._progress(generalizer_id, done / total, report)
        with one_torch_thread():  # small networks: torch's thread pool only costs on shared cores
            model.fit(q, config["weight_scale"] * w)
        report(1.0)  # a cancellation asked during a fit without progress reports stops here
        with tempfile.TemporaryDirectory() as directory:
            path = Path(directory)
            model.save(path / "model")
            np.savez(path / TRAINING_FILE, queries=q, weights=w, allow_pickle=False)
            state = pack_directory(path)
        stamp = self._set(
            generalizer_id, state=state, status="trained", progress=1.0, metrics={"n_pairs": len(q)}
        )
        with self._lock:  # the ranker described the old model's candidates: the new state has none
            self._models[generalizer_id] = (stamp, model)
            self._rankers[generalizer_id] = (stamp, None)
        return {"n_pairs": len(q)}

    def _progress(self, generalizer_id: int, fraction: float, report: Report) -> None:
        report(fraction)
        self._set(generalizer_id, progress=fraction, publish=False)

    def _ended(self, generalizer_id: int, job: JobView) -> None:
        if job.status == "failed":
            self._set(generalizer_id, status="failed", error=job.error)
        elif job.status == "cancelled":
            with self._store.read() as session:
                trained = _row(session, generalizer_id).state is not None
            status = "trained" if trained else "untrained"
            self._set(
                generalizer_id, status=status, progress=1.0 if trained else 0.0, error="training cancelled"
            )
        self._events.publish(
            "notify", {"title": f"Training {job.status}", "body": job.error or "", "level": "info"}
        )

    # ------------------------------------------------------------------ queries
    @contextmanager
    def _state(self, generalizer_id: int) -> Iterator[tuple[Path, datetime]]:
        """The stored state directory of a trained generalizer, unpacked into a temporary one,
        with the row's ``updated_at``."""
        with self._store.read() as session:
            row = _row(session, generalizer_id)
            if row.state is None:
                raise ConflictError(f"generalizer {generalizer_id} ({row.name!r}) is not trained yet")
            state, stamp = row.state, row.updated_at
        with tempfile.TemporaryDirectory() as directory:
            unpack_directory(state, Path(directory))
            yield Path(directory), stamp

    def _fresh(self, generalizer_id: int, stamp: datetime) -> bool:
        """Whether what was loaded at ``stamp`` is current: on a shared store (where other
        processes may train it again) one query checks the row's ``updated_at``."""
        if not self._store.shared:
            return True
        with self._store.read() as session:
            found = session.scalar(
                select(GeneralizerRow.updated_at).where(GeneralizerRow.id == generalizer_id)
            )
        return found == stamp

    def _model(self, generalizer_id: int) -> Generalizer:
        """The trained engine model, loaded from the store once per change of its row."""
        with self._lock:
            cached = self._models.get(generalizer_id)
            if cached is not None and self._fresh(generalizer_id, cached[0]):
                return cached[1]
            with self._state(generalizer_id) as (directory, stamp):
                model = Generalizer.load(directory / "model")
            self._models[generalizer_id] = (stamp, model)
            return model

    def _ranker(self, generalizer_id: int) -> SuccessDiscriminator | None:
        """The generalizer's fitted success discriminator, None before "Rank samples"."""
        with self._lock:
            cached = self._rankers.get(generalizer_id)
            if cached is not None and self._fresh(generalizer_id, cached[0]):
                return cached[1]
            with self._state(generalizer_id) as (directory, stamp):
                ranker = load_ranker(directory)
            self._rankers[generalizer_id] = (stamp, ranker)
            return ranker

    def query(
        self,
        generalizer_id: int,
        query: npt.ArrayLike,
        n_samples: int = 0,
        seed: int = 0,
        n_steps: int = 100,
        rank: bool = False,
    ) -> QueryResult:
        """The mixture for one query: its modes by weight (skill weights, variances in model
        units, (n_steps, d) mean path), the most probable one's index (0) and sampled paths;
        with ``rank``, the predicted success of every mode and sample.

        Raises:
            ConflictError: ``rank`` but the generalizer has not learned to rank its samples.
        """
        info = self.get(generalizer_id)
        q = _query(info, query, n_samples)
        if not isinstance(n_steps, int) or not 2 <= n_steps <= 10_000:
            raise ConfigError(f"n_steps must be an integer in [2, 10000], got {n_steps!r}")
        scale = info.weight_scale
        mixture = self._model(generalizer_id).predict(q[None])
        skill_id = self._skill_id(info)
        x = np.linspace(1.0, 0.0, n_steps)
        order = np.argsort(-mixture.weights[0], kind="stable")
        means = mixture.means[0, order] / scale
        paths = self._skills.mean_for_weights(skill_id, means, x)
        ranked = self._ranked(info, mixture, q, n_samples, seed, self._ranker(info.id)) if rank else None
        modes = tuple(
            Mode(
                float(mixture.weights[0, k]),
                frozen(means[i]),
                frozen(mixture.variances[0, k]),
                frozen(paths[i]),
                None if ranked is None else float(ranked.success[i]),
            )
            for i, k in enumerate(order)
        )
        samples = np.zeros((0, *paths.shape[1:]))
        if n_samples:
            drawn = mixture.sample(n_samples, seed)[0] / scale
            samples = self._skills.mean_for_weights(skill_id, drawn, x)
        sample_success = None if ranked is None else frozen(ranked.success[len(order) :])
        return QueryResult(frozen(q), modes, 0, frozen(samples), frozen(x), sample_success)

    def _ranked(
        self,
        info: GeneralizerView,
        mixture: Mixture,
        q: np.ndarray,
        n_samples: int,
        seed: int,
        ranker: SuccessDiscriminator | None,
    ) -> Ranked:
        """``rank_candidates`` with ``ranker`` (the generalizer's, looked up once by the caller)."""
        if ranker is None:
            raise ConflictError(
                f"generalizer {info.id} ({info.name!r}) has not learned to rank its samples yet: "
                "run Rank samples (POST /generalizers/{id}/ranker) first"
            )
        return rank_candidates(ranker, mixture, q, n_samples, seed)

    def replay(
        self,
        generalizer_id: int,
        query: npt.ArrayLike,
        n_samples: int = 0,
        seed: int = 0,
        rank: bool | None = None,
    ) -> tuple[Outcome, int, np.ndarray]:
        """Run the most probable mode (``n_samples`` = 0) or samples in turn until one succeeds.

        With a ranker (``rank`` None: if the generalizer has one; True: it must), the candidates
        are its K modes and ``max(n_samples, RANK_SAMPLES)`` draws, tried best-ranked first: one
        try for ``n_samples`` = 0, else up to ``n_samples``. The tries' outcomes are stored for
        the ranker's next training. The outcome's details then name the candidate
        ("candidate": "mode 2") and its predicted success.

        Returns:
            The last try's outcome (with its frames), the number of tries and the
            (n_weights,) skill weights of the last try.
        """
        info = self.get(generalizer_id)
        task_name = info.task
        if task_name is None:
            raise ConflictError(f"generalizer {generalizer_id} has no task, so a replay has no success check")
        q = _query(info, query, n_samples)
        scale = info.weight_scale
        model = self._model(generalizer_id)
        runner = self._check(task_name)
        ranker = None if rank is False else self._ranker(generalizer_id)
        use_ranker = ranker is not None if rank is None else rank
        if use_ranker:
            mixture = model.predict(q[None])
            ranked = self._ranked(info, mixture, q, max(n_samples, RANK_SAMPLES), seed, ranker)
            tried = ranked.order[: max(1, n_samples)]
            candidates = ranked.found.weights[0, tried] / scale
        elif n_samples:
            candidates = np.atleast_2d(model.sample(q, n_samples, seed)) / scale
        else:
            candidates = model.most_probable(q)[None] / scale
        outcomes = []
        for weights in candidates:
            outcomes.append(runner.run(weights, q))
            if outcomes[-1].success:
                break
        last = outcomes[-1]
        if use_ranker:
            index = int(tried[len(outcomes) - 1])
            last.details.update(candidate=ranked.label(index), predicted_success=float(ranked.success[index]))
            done = tried[: len(outcomes)]
            self._add_outcomes(
                generalizer_id,
                Outcomes(
                    q[None],
                    ranked.found.weights[:, done],
                    ranked.found.log_pi[:, done],
                    ranked.found.distance[:, done],
                    np.array([[o.success for o in outcomes]]),
                ),
            )
        return last, len(outcomes), candidates[len(outcomes) - 1]

    def _check(self, task_name: str) -> SuccessCheck:
        with self._lock:
            if task_name not in self._tasks:
                self._tasks[task_name] = success_check(task_name)
            return self._tasks[task_name]

    # ------------------------------------------------------------------ ranking
    def train_ranker(
        self, generalizer_id: int, n_tasks: int = 30, n_samples: int = 4, seed: int = 0, workers: int = 0
    ) -> JobView:
        """Start learning to rank the generalizer's candidates ("Rank samples"); returns the job.

        The job checks the K modes and ``n_samples`` draws at ``n_tasks`` tasks near the training
        queries (:func:`~app.service.ranking.ranking_tasks`) with the task's simulation (``workers`` processes, 0 = one per
        CPU), adds the outcomes stored before, fits the discriminator and stores both.

        Raises:
            ConflictError: The generalizer is untrained, has no task, or trains or ranks already.
            ConfigError: ``n_tasks`` outside [1, 200] or ``n_samples`` outside [0, 20].
        """
        info = self.get(generalizer_id)
        if info.task is None:
            raise ConflictError(
                f"generalizer {generalizer_id} has no task whose check could label its samples"
            )
        if not info.trained or info.status == "training":
            raise ConflictError(
                f"generalizer {generalizer_id} must be trained (and not training) to rank samples"
            )
        count("n_tasks", n_tasks, 1, 200)
        count("n_samples", n_samples, 0, 20)
        with self._lock:
            if generalizer_id in self._ranking:
                raise ConflictError(f"generalizer {generalizer_id} is learning to rank its samples already")
            self._ranking.add(generalizer_id)

        def work(report: Report) -> dict[str, Any]:
            return self._train_ranker(info, n_tasks, n_samples, seed, workers or os.cpu_count() or 1, report)

        def ended(job: JobView) -> None:
            with self._lock:
                self._ranking.discard(generalizer_id)
            self._events.publish("generalizer", {"id": generalizer_id})

        return self._jobs.start("rank", f"generalizer {generalizer_id}", work, on_end=ended)

    def _train_ranker(
        self, info: GeneralizerView, n_tasks: int, n_samples: int, seed: int, workers: int, report: Report
    ) -> dict[str, Any]:
        assert info.task is not None
        with self._state(info.id) as (directory, _):
            digest = _model_digest(directory)
            with np.load(directory / TRAINING_FILE, allow_pickle=False) as training:
                tasks = ranking_tasks(training["queries"], n_tasks, np.random.default_rng(seed))
        from vmp.generalize.discriminator import candidates

        scale = info.weight_scale
        found = candidates(self._model(info.id).predict(tasks), n_samples, seed)
        m, n, d = found.weights.shape
        done = [0]

        def advance(count: int) -> None:
            done[0] += count
            report(0.9 * done[0] / (m * n))

        solved = self._check(info.task).run_many(
            found.weights.reshape(m * n, d) / scale, np.repeat(tasks, n, axis=0), workers, advance
        )
        checked = Outcomes.of(tasks, found, solved.reshape(m, n))
        with self._lock:  # replays add outcomes meanwhile: join them with the latest stored ones
            with self._state(info.id) as (directory, _):
                if _model_digest(directory) != digest:
                    raise ConflictError(
                        f"generalizer {info.id} was retrained while it learned to rank; rank again"
                    )
                outcomes = checked.joined(Outcomes.load(directory))
                report(0.9)
                ranker = fit_ranker(outcomes, seed)
                outcomes.save(directory)
                ranker.save(directory / RANKER_DIR)
                stamp = self._store_state(info.id, directory, ranker=_ranker_metrics(outcomes, checked))
            self._rankers[info.id] = (stamp, ranker)
        return {"checked": checked.count, "solved": int(checked.solved.sum()), "outcomes": outcomes.count}

    # ------------------------------------------------------------------ improving
    def improve(
        self,
        generalizer_id: int,
        query: npt.ArrayLike,
        start: str = "mode",
        mode: int = 0,
        method: str = "cmaes",
        n_updates: int = 20,
        batch_size: int = 10,
        seed: int = 0,
        workers: int = 0,
    ) -> JobView:
        """Start improving the skill's weights at task parameter ``query`` ("Improve"); returns the job.

        See :mod:`app.service.improving`: stop it with :meth:`stop_improving` (keeps the best
        weights found) or cancel the job (stores nothing); its result holds the learning curve.
        The best of the start's mean and the search's rollouts becomes the skill's weight mean
        if it beats the skill's own weights at ``query``.

        Args:
            query: (n_parameters,) the task parameter, e.g. where the ball should stop [m].
            start: "mode": the generalizer's mode ``mode`` at ``query`` (0: the most probable);
                "skill": the skill's own weight mean and the diagonal of its covariance.
            method: "cmaes" or "pibb".
            n_updates: Updates in [1, 200]. batch_size: Rollouts per update in [2, 32].
            seed: Seed of the search's draws (>= 0).
            workers: Processes that roll out (0: one per CPU, at most ``batch_size``).

        Raises:
            ConfigError: A value out of range or not one of its options.
            ConflictError: No task; untrained (for a mode start); the skill is not a fitted
                position skill; or the generalizer or its skill is being improved already.
        """
        info = self.get(generalizer_id)
        check_request(method, start, n_updates, batch_size, seed)
        if info.task is None:
            raise ConflictError(f"generalizer {generalizer_id} has no task, so its rollouts have no cost")
        q = _query(info, query, 0)
        skill_id = self._skill_id(info)
        skill = self._skills.position_vmp(skill_id)
        if start == "skill":
            (mean, covariance), label, index = skill_start(skill), "the skill", None
        elif not info.trained:
            raise ConflictError(
                f"generalizer {generalizer_id} ({info.name!r}) is not trained yet, so it has no mode to start from"
            )
        else:
            mixture = self._model(generalizer_id).predict(q[None])
            mean, covariance = mode_start(mixture, mode, info.weight_scale)
            label, index = f"mode {mode + 1}", mode
        try:
            search = make_search(method, mean, covariance, batch_size, np.random.default_rng(seed))
        except ConfigError as error:
            raise ConfigError(f"{label} cannot start a search: {error}") from error
        processes = max(1, min(batch_size, workers or os.cpu_count() or 1))
        plan = Plan(generalizer_id, skill_id, q, method, search, n_updates, processes, start, index)
        return self._improvements.start(plan, self._check(info.task))

    def stop_improving(self, generalizer_id: int) -> JobView:
        """Stop the generalizer's running improvement after its update under way; the best weights
        found so far are stored as when it ends by itself. Returns its job.

        Raises:
            ConflictError: No improvement of the generalizer runs.
        """
        self.get(generalizer_id)
        return self._improvements.stop(generalizer_id)

    def _add_outcomes(self, generalizer_id: int, tried: Outcomes) -> None:
        """Store the outcomes of a ranked replay's tries beside the earlier ones."""
        with self._lock, self._state(generalizer_id) as (directory, _):
            tried.joined(Outcomes.load(directory)).save(directory)
            self._store_state(generalizer_id, directory)

    def _store_state(self, generalizer_id: int, directory: Path, **metrics: Any) -> datetime:
        """Store ``directory`` as the generalizer's state (and ``metrics``); the row's new
        ``updated_at``, which the loaded model and ranker (the same files) are then current at."""
        with self._store.transaction() as session:
            row = _row(session, generalizer_id)
            row.state = pack_directory(directory)
            if metrics:
                row.metrics = {**(row.metrics or {}), **metrics}
            session.flush()
            stamp = row.updated_at
        with self._lock:
            for cache in (self._models, self._rankers):
                if generalizer_id in cache:
                    cache[generalizer_id] = (stamp, cache[generalizer_id][1])  # type: ignore[assignment]
        return stamp

    @staticmethod
    def _skill_id(info: GeneralizerView) -> int:
        if info.skill_id is None:
            raise ConflictError(f"generalizer {info.id} belongs to no skill (it was deleted)")
        return info.skill_id

    def _claim(self, generalizer_id: int) -> None:
        """Marks the generalizer "training" unless it is already (by another studio process of a
        shared store meanwhile: the row is locked between the check and the change)."""
        with self._store.transaction() as session:
            row = _row(session, generalizer_id, lock=True)
            if row.status == "training":
                raise ConflictError(f"generalizer {generalizer_id} is training already")
            row.status, row.progress, row.error = "training", 0.0, None
        self._events.publish("generalizer", {"id": generalizer_id})

    def _set(self, generalizer_id: int, publish: bool = True, **values: Any) -> datetime:
        """Sets columns of the generalizer's row; returns its new ``updated_at``."""
        with self._store.transaction() as session:
            row = _row(session, generalizer_id)
            for name, value in values.items():
                setattr(row, name, value)
            session.flush()
            stamp = row.updated_at
        if publish:
            self._events.publish("generalizer", {"id": generalizer_id})
        return stamp


def _model_digest(directory: Path) -> str:
    """SHA-256 of the model files of a state directory (what a ranker was learned for)."""
    digest = hashlib.sha256()
    for path in sorted((directory / "model").rglob("*")):
        if path.is_file():
            digest.update(path.relative_to(directory).as_posix().encode() + b"\0" + path.read_bytes())
    return digest.hexdigest()


def _ranker_metrics(outcomes: Outcomes, checked: Outcomes) -> dict[str, int]:
    """What the ranker learned from: checked candidates in all and solved, and those of its last run."""
    return {
        "outcomes": outcomes.count,
        "solved": int(outcomes.solved.sum()),
        "last_checked": checked.count,
        "last_solved": int(checked.solved.sum()),
    }


def _query(info: GeneralizerView, query: npt.ArrayLike, n_samples: int) -> np.ndarray:
    """The validated (n_parameters,) query of generalizer ``info``; checks n_samples in [0, 100]."""
    q = finite_array("query", query, ndim=1)
    names = list(info.parameter_names)
    if len(q) != len(names):
        raise ShapeError(f"query must have {len(names)} numbers ({names}), got {len(q)}")
    if not isinstance(n_samples, int) or not 0 <= n_samples <= 100:
        raise ConfigError(f"n_samples must be an integer in [0, 100], got {n_samples!r}")
    return q


def _build(kind: str, config: dict[str, Any]) -> Generalizer:
    try:
        return generalizer_class(kind).from_config(config)
    except TypeError as error:
        raise ConfigError(f"bad config for a {kind!r} generalizer: {error}") from error


def _row(session: Session, generalizer_id: int, lock: bool = False) -> GeneralizerRow:
    """The generalizer's row (locked until the transaction ends if ``lock``); NotFoundError if none."""
    row = session.get(GeneralizerRow, generalizer_id, with_for_update=lock)
    if row is None:
        raise NotFoundError(f"no generalizer with id {generalizer_id}")
    return row


def _view(row: GeneralizerRow) -> GeneralizerView:
    return GeneralizerView(
        id=row.id,
        name=row.name,
        skill_id=row.skill_id,
        kind=row.kind,
        parameter_names=tuple(row.parameter_names),
        config=dict(row.config),
        status=row.status,
        progress=row.progress,
        error=row.error,
        metrics=dict(row.metrics or {}),
        trained=row.state is not None,
    )
