"""The one service layer: the only code that changes the studio's state.

REST routes (:mod:`app.api`) and the viser front end (:mod:`app.studio`) both call one
:class:`Studio` and get frozen views back (:mod:`app.service.views`). It composes the services
(:attr:`Studio.skills`, :attr:`Studio.generalizers`, :attr:`Studio.exports`, the simulation) and keeps the store, the
jobs and the event bus to itself; it publishes every change to its subscribers
(:meth:`Studio.subscribe`), so every browser tab and every API client sees the same skills and
the same simulation.
"""

from __future__ import annotations

import json
import logging
import tempfile
import threading
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy.typing as npt
from sqlalchemy import select

from app.errors import ConflictError, NotFoundError
from app.experiments.report import EXPERIMENTS
from app.jobs import Jobs, JobView, Report
from app.service.avoidance import ObstacleAvoidance
from app.service.events import Events, Listener
from app.service.exports import Exported, ExportFormat, Exports
from app.service.generalizers import Generalizers
from app.service.simulation import RunOutcome, SimState, Simulation
from app.service.skills import Skills, check_place
from app.service.views import ExecutionView, ReplayResult, TaughtDemonstration, ViaPointView
from app.sim.leader_choice import decide_task_leader
from app.sim.live_tasks import LiveTaskName
from app.sim.robots import RobotEntry, robots
from app.skills import ViaPointRecord
from app.store import Execution, Store
from vmp.exceptions import ConfigError
from vmp.leader import LeaderChoice
from vmp.taskspace import TaskSpaceVMP

__all__ = ["Listener", "Studio"]

logger = logging.getLogger(__name__)


class Studio:
    """Skills, generalizers, the live simulation, executions and jobs, behind one object.

    Args:
        store: The open store.
        scene: Scene loaded at start (name or MJCF path).
        realtime: Pace the simulation to the wall clock.
        simulate: Start the live simulation (False for engine-only use, e.g. some tests).
    """

    def __init__(
        self, store: Store, scene: str | Path = "reach", realtime: bool = True, simulate: bool = True
    ) -> None:
        self._store = store
        self._events = Events()
        self._jobs = Jobs()
        self.skills = Skills(store, self._events)
        self.generalizers = Generalizers(store, self._events, self._jobs, self.skills)
        self.exports = Exports(self.skills)
        self.avoidance = ObstacleAvoidance(self.skills)
        self._sim = Simulation(scene, realtime=realtime) if simulate else None
        self._execution: int | None = None
        self._lock = threading.RLock()
        if self._sim is not None:
            self._sim.set_run_listener(self)
        self._events.subscribe(self._on_event)

    # ------------------------------------------------------------------ events
    def subscribe(self, listener: Listener) -> None:
        """Call ``listener(topic, payload)`` after every change (see :data:`Listener`)."""
        self._events.subscribe(listener)

    def unsubscribe(self, listener: Listener) -> None:
        """Stop calling ``listener``."""
        self._events.unsubscribe(listener)

    # ------------------------------------------------------------------ simulation
    @property
    def has_simulation(self) -> bool:
        """Whether the studio runs the live simulation."""
        return self._sim is not None

    def simulation(self) -> Simulation:
        """The live simulation (ConflictError when the studio runs without one)."""
        if self._sim is None:
            raise ConflictError("this studio runs without a simulation")
        return self._sim

    def robots(self) -> list[RobotEntry]:
        """The robots the studio has scenes for, and which of them can load here."""
        return robots()

    def load_scene(self, scene: str) -> SimState:
        """Load a bundled scene (``"reach"``, ``"aloha/reach"``) with no skill active; a running
        task ends.

        Raises:
            ConfigError: No such scene.
            SceneError: Its robot's model package is not installed.
        """
        check_place(scene, None)
        sim = self.simulation()
        sim.ensure_scene(scene)  # another scene than the current one ends the active skill
        self._events.publish("sim", {"scene": scene})
        return sim.state()

    def select(self, skill_id: int, scene: str | None = None, arm: str | None = None) -> SimState:
        """Make a skill the one the simulation plays (loading its scene); a skill of another
        kind is shown in its scene but cannot be played there (replay it instead).

        ``scene`` and ``arm`` replay the skill on another robot or arm than it was taught on, in
        the same world frame: inverse kinematics decides what the other arm reaches.
        """
        info = self.skills.get(skill_id)
        elsewhere = (scene is not None and scene != info.scene) or (arm is not None and arm != info.arm)
        scene, arm = scene or info.scene, arm or (info.arm if scene is None else None)
        check_place(scene, arm)
        sim = self.simulation()
        if info.kind != "taskspace":
            reason = f"skill {info.name!r} is a {info.kind} skill: replay it through its generalizer"
            sim.activate(skill_id, None, scene=scene, unplayable=reason)
        else:
            model = self.skills.model(skill_id)
            assert isinstance(model, TaskSpaceVMP)
            out_of_reach = None
            if elsewhere and scene is not None and arm is not None:
                report = self.exports.reach(skill_id, scene, arm)
                if not report.within_tolerance:
                    out_of_reach = f"the {arm} arm of {scene} does not reach the motion: {report.summary()}"
                    self._events.publish(
                        "notify", {"title": "Out of reach", "body": out_of_reach, "level": "warning"}
                    )
            sim.activate(skill_id, model, arm, scene, out_of_reach=out_of_reach)
        self._events.publish("sim", {"skill_id": skill_id})
        return sim.state()

    def start_task(self, name: LiveTaskName, robot: str | None = None) -> SimState:
        """Run a chapter-5 task (docking, board wiping, bimanual, compliant wiping) in the sim,
        on ``robot`` where it has a scene for it (None: the humanoid).

        Raises:
            SceneError: The robot has no scene for the task, or cannot load here.
        """
        sim = self.simulation()
        sim.start_task(name, robot)
        self._events.publish("sim", {"task": name})
        return sim.state()

    def leader_choice(self, name: LiveTaskName, robot: str | None = None) -> LeaderChoice:
        """Which of task ``name``'s two moving things leads, decided from its generated
        demonstrations (:mod:`app.sim.leader_choice`, sec. 6.2.3), with the evidence; the live
        simulation is not touched.

        Raises:
            ConfigError: The task has no leader to decide (compliant wiping).
            SceneError: The robot has no scene for the task, or cannot load here.
        """
        return decide_task_leader(name, robot)

    def stop_task(self) -> SimState:
        """End the running task; the simulation returns to the skills."""
        sim = self.simulation()
        sim.stop_task()
        self._events.publish("sim", {"task": None})
        return sim.state()

    def accept_correction(self, tolerance: float = 0.0) -> ViaPointView:
        """Store the held hand pose as a via-point at the current phase (source "correction").

        The skill is re-planned through it and the runner keeps its phase, so Resume continues
        along the new motion.
        """
        sim = self.simulation()
        phase, pose = sim.held_pose()
        skill_id = sim.skill_id
        if skill_id is None:
            raise ConflictError("no skill is active in the simulation")
        record = ViaPointRecord(
            phase=phase,
            position=tuple(pose[:3]),
            orientation=tuple(pose[3:]),
            position_sigma=tolerance,
            source="correction",
        )
        return self.skills.add_via_point(skill_id, record)

    def start_teaching(self, skill_id: int) -> SimState:
        """Start recording the hand while the user drags it (selecting the skill if needed).

        A task-space skill not fitted yet (teaching it from nothing) becomes the simulation's
        skill without a model: the hand holds until it is fitted.

        Raises:
            ConflictError: The skill is not a task-space skill (its values are not hand poses).
        """
        info = self.skills.get(skill_id)
        if info.kind != "taskspace":
            raise ConflictError(
                f"skill {info.name!r} is a {info.kind} skill: only a taskspace skill records the hand's poses"
            )
        sim = self.simulation()
        if sim.skill_id != skill_id and info.fitted:
            self.select(skill_id)
        elif sim.skill_id != skill_id:
            reason = f"skill {info.name!r} is not fitted yet: press Fit from demos first"
            sim.activate(skill_id, None, info.arm, info.scene, unplayable=reason)
            self._events.publish("sim", {"skill_id": skill_id})
        sim.start_recording()
        return sim.state()

    def stop_teaching(self, name: str | None = None) -> TaughtDemonstration:
        """Stop recording and store its motion as a demonstration (source "teach"), not fitted.

        Only the motion is kept: the waiting before the hand first moved and after it came to
        rest is trimmed (:func:`app.sim.recording.trim_idle`). Fitting is up to the user.
        """
        sim = self.simulation()
        skill_id = sim.skill_id
        if skill_id is None:
            raise ConflictError("no skill is active in the simulation")
        motion = sim.stop_recording()
        label = name or f"taught {datetime.now(UTC):%Y-%m-%d %H:%M:%S}"
        (view,) = self.skills.add_demonstrations(
            skill_id, [(label, motion.times, motion.poses)], source="teach"
        )
        data = self.skills.demonstration(skill_id, view.id)
        return TaughtDemonstration(skill_id, data, motion.idle_before, motion.idle_after)

    # ------------------------------------------------------------------ generalizers
    def export_mode(
        self, generalizer_id: int, query: npt.ArrayLike, fmt: ExportFormat, rate: float, mode: int = 0
    ) -> Exported:
        """The generalizer's ``mode`` (0: the most probable) for ``query``: its skill run with the
        mode's weights, as a ``fmt`` file (csv, npz, json) at ``rate`` Hz.

        Raises:
            ConfigError: A bad query, format, rate or mode index.
            ConflictError: The generalizer is not trained or has no skill; a format of joints or poses.
        """
        result = self.generalizers.query(generalizer_id, query, n_steps=2)
        if isinstance(mode, bool) or not isinstance(mode, int) or not 0 <= mode < len(result.modes):
            raise ConfigError(
                f"mode must be an index in [0, {len(result.modes) - 1}] (0: the most probable), got {mode!r}"
            )
        info = self.generalizers.get(generalizer_id)
        query_text = ", ".join(f"{v:g}" for v in result.query)
        label = f"mode {mode} of {info.name} at {query_text}"
        assert info.skill_id is not None  # the query checked it
        return self.exports.export_mode(info.skill_id, result.modes[mode].weights, fmt, rate, label)

    def replay(
        self,
        generalizer_id: int,
        query: npt.ArrayLike,
        n_samples: int = 0,
        seed: int = 0,
        rank: bool | None = None,
    ) -> ReplayResult:
        """Replay a generalized motion in the task's simulation and store the execution
        (best-ranked candidates first if the generalizer has a ranker, see
        :meth:`~app.service.generalizers.Generalizers.replay`).

        Returns:
            The outcome, with the frames of the last try for a viewer to animate.
        """
        info = self.generalizers.get(generalizer_id)
        started = datetime.now(UTC)
        outcome, tries, weights = self.generalizers.replay(generalizer_id, query, n_samples, seed, rank)
        summary = {"success": outcome.success, "tries": tries, "details": outcome.details}
        with self._store.transaction() as session:
            row = Execution(
                skill_id=info.skill_id,
                kind="samples" if n_samples else "replay",
                outcome="success" if outcome.success else "failure",
                details={**summary, "weights": weights.tolist(), "generalizer_id": generalizer_id},
                started_at=started,
                finished_at=datetime.now(UTC),
            )
            session.add(row)
            session.flush()
            result = ReplayResult.of(outcome, tries, weights, row.id)
        self._events.publish(
            "replay", {"generalizer_id": generalizer_id, **summary, "execution_id": result.execution_id}
        )
        return result

    # ------------------------------------------------------------------ executions
    def executions(self, skill_id: int) -> list[ExecutionView]:
        """A skill's executions, oldest first."""
        self.skills.get(skill_id)
        with self._store.read() as session:
            rows = session.scalars(
                select(Execution).where(Execution.skill_id == skill_id).order_by(Execution.id)
            )
            return [
                ExecutionView(
                    id=r.id,
                    kind=r.kind,
                    outcome=r.outcome,
                    details=dict(r.details or {}),
                    started_at=r.started_at.isoformat(),
                    finished_at=None if r.finished_at is None else r.finished_at.isoformat(),
                )
                for r in rows
            ]

    def run_started(self, skill_id: int, scene: str) -> None:
        """Store a running execution of ``skill_id`` (the simulation's :class:`RunListener`)."""
        with self._lock:
            if self._execution is not None:
                return
            with self._store.transaction() as session:
                row = Execution(skill_id=skill_id, kind="play", outcome="running", details={"scene": scene})
                session.add(row)
                session.flush()
                self._execution = row.id

    def run_ended(self, outcome: RunOutcome, resets: int) -> None:
        """Store how the running execution ended."""
        with self._lock:
            execution, self._execution = self._execution, None
            if execution is None:
                return
            with self._store.transaction() as session:
                row = session.get(Execution, execution)
                if row is not None:
                    row.outcome, row.finished_at = outcome, datetime.now(UTC)
                    row.details = {**(row.details or {}), "resets": resets}

    def _on_event(self, topic: str, payload: dict[str, Any]) -> None:
        """Keep the simulation on the re-planned model of the active skill (none once deleted)."""
        if self._sim is None or payload.get("id") != self._sim.skill_id:
            return
        if topic == "skills" and payload.get("deleted"):
            self._sim.activate(None, None)
            self._events.publish("sim", {"skill_id": None})
            return
        if topic != "skill":
            return
        try:
            model = self.skills.model(payload["id"])
        except (ConflictError, NotFoundError):
            return
        if isinstance(model, TaskSpaceVMP):
            self._sim.replan(payload["id"], model)

    # ------------------------------------------------------------------ experiments and jobs
    def start_experiment(
        self, name: str, seed: int = 0, quick: bool = True, out: Path | None = None
    ) -> JobView:
        """Run ``vmp-studio experiment NAME`` (a name of :data:`EXPERIMENTS`) as a job.

        The job's progress is the experiment's; its result is the report's JSON and ``out``.
        """
        if name not in EXPERIMENTS:
            raise NotFoundError(f"unknown experiment {name!r}; known: {list(EXPERIMENTS)}")

        directory = out if out is not None else Path(tempfile.mkdtemp(prefix=f"vmp-{name}-"))

        def work(report: Report) -> dict[str, Any]:
            from app.experiments.report import run_experiment

            run_experiment(name, seed=seed, out=directory, quick=quick, progress=report)
            return {"out": str(directory), **json.loads((directory / "results.json").read_text())}

        return self._jobs.start("experiment", name, work)

    def job(self, job_id: int) -> JobView:
        """One job (NotFoundError if there is none)."""
        return self._jobs.get(job_id)

    def jobs(self) -> list[JobView]:
        """Every job of this process, oldest first."""
        return self._jobs.all()

    def cancel_job(self, job_id: int) -> JobView:
        """Cancel a job: a queued one at once, a running one at its next progress report."""
        return self._jobs.cancel(job_id)

    def close(self) -> None:
        """Stop the simulation, cancel the jobs and wait briefly for the running ones."""
        if self._sim is not None:
            self._sim.close()
        self._jobs.close(timeout=1.0)
