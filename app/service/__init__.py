"""The one service layer: the only code that changes the studio's state.

REST routes (:mod:`app.api`) and the viser front end (:mod:`app.studio`) both call one
:class:`Studio`; it publishes every change on :attr:`Studio.events`, so every browser tab and
every API client sees the same skills and the same simulation.
"""

from __future__ import annotations

import json
import logging
import tempfile
import threading
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from sqlalchemy import select

from app.errors import ConflictError, NotFoundError
from app.jobs import Job, Jobs
from app.service.events import Events, Listener
from app.service.generalizers import Generalizers
from app.service.simulation import RunOutcome, SimState, Simulation
from app.service.skills import Skills
from app.sim.live_tasks import LiveTaskName
from app.sim.success import Outcome
from app.skills import ViaPointRecord, copy_model
from app.store import Execution, Store
from vmp.taskspace import TaskSpaceVMP

__all__ = ["Events", "Listener", "Studio"]

logger = logging.getLogger(__name__)

#: Experiments the studio can start (names of ``vmp-studio experiment``).
EXPERIMENT_NAMES = ("loo-em", "polynomial", "one-obstacle", "random-obstacles", "docking", "hit-ball")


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
        self.store = store
        self.events = Events()
        self.jobs = Jobs()
        self.skills = Skills(store, self.events)
        self.generalizers = Generalizers(store, self.events, self.jobs, self.skills)
        self.sim = Simulation(scene, realtime=realtime) if simulate else None
        self._execution: int | None = None
        self._lock = threading.RLock()
        self.last_replay: Outcome | None = None
        if self.sim is not None:
            self.sim.set_run_listener(self)
        self.events.subscribe(self._on_event)

    # ------------------------------------------------------------------ simulation
    def simulation(self) -> Simulation:
        """The live simulation (ConflictError when the studio runs without one)."""
        if self.sim is None:
            raise ConflictError("this studio runs without a simulation")
        return self.sim

    def select(self, skill_id: int) -> SimState:
        """Make a skill the one the simulation plays (loading its scene); a skill of another
        kind is shown in its scene but cannot be played there (replay it instead)."""
        info = self.skills.get(skill_id)
        sim = self.simulation()
        if info["kind"] != "taskspace":
            reason = f"skill {info['name']!r} is a {info['kind']} skill: replay it through its generalizer"
            sim.activate(skill_id, None, scene=info["scene"], unplayable=reason)
        else:
            model = self.skills.model(skill_id)
            assert isinstance(model, TaskSpaceVMP)
            sim.activate(skill_id, copy_model(model), info["arm"], info["scene"])  # type: ignore[arg-type]
        self.events.publish("sim", {"skill_id": skill_id})
        return sim.state()

    def start_task(self, name: LiveTaskName) -> SimState:
        """Run a chapter-5 task (docking, board wiping, bimanual, compliant wiping) in the sim."""
        sim = self.simulation()
        sim.start_task(name)
        self.events.publish("sim", {"task": name})
        return sim.state()

    def stop_task(self) -> SimState:
        """End the running task; the simulation returns to the skills."""
        sim = self.simulation()
        sim.stop_task()
        self.events.publish("sim", {"task": None})
        return sim.state()

    def accept_correction(self, tolerance: float = 0.0) -> dict[str, Any]:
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
        """Start recording the hand while the user drags it (selecting the skill if needed)."""
        sim = self.simulation()
        if sim.skill_id != skill_id:
            self.select(skill_id)
        sim.start_recording()
        return sim.state()

    def stop_teaching(self, name: str | None = None) -> dict[str, Any]:
        """Stop recording and store the recording as a demonstration (source "teach")."""
        sim = self.simulation()
        skill_id = sim.skill_id
        if skill_id is None:
            raise ConflictError("no skill is active in the simulation")
        times, poses = sim.stop_recording()
        label = name or f"taught {datetime.now(UTC):%Y-%m-%d %H:%M:%S}"
        return self.skills.add_demonstrations(skill_id, [(label, times, poses)], source="teach")[0]

    # ------------------------------------------------------------------ generalizers
    def replay(self, generalizer_id: int, query: Any, n_samples: int = 0, seed: int = 0) -> dict[str, Any]:
        """Replay a generalized motion in the task's simulation and store the execution."""
        info = self.generalizers.get(generalizer_id)
        summary, outcome = self.generalizers.replay(generalizer_id, query, n_samples, seed)
        self.last_replay = outcome
        with self.store.transaction() as session:
            row = Execution(
                skill_id=info["skill_id"],
                kind="samples" if n_samples else "replay",
                outcome="success" if summary["success"] else "failure",
                details={**summary, "generalizer_id": generalizer_id},
                finished_at=datetime.now(UTC),
            )
            session.add(row)
            session.flush()
            summary["execution_id"] = row.id
        self.events.publish("replay", {"generalizer_id": generalizer_id, **summary})
        return summary

    # ------------------------------------------------------------------ executions
    def executions(self, skill_id: int) -> list[dict[str, Any]]:
        """A skill's executions, oldest first."""
        self.skills.get(skill_id)
        with self.store.read() as session:
            rows = session.scalars(
                select(Execution).where(Execution.skill_id == skill_id).order_by(Execution.id)
            )
            return [
                {
                    "id": r.id,
                    "kind": r.kind,
                    "outcome": r.outcome,
                    "details": dict(r.details or {}),
                    "started_at": r.started_at.isoformat(),
                    "finished_at": None if r.finished_at is None else r.finished_at.isoformat(),
                }
                for r in rows
            ]

    def run_started(self, skill_id: int, scene: str) -> None:
        """Store a running execution of ``skill_id`` (the simulation's :class:`RunListener`)."""
        with self._lock:
            if self._execution is not None:
                return
            with self.store.transaction() as session:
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
            with self.store.transaction() as session:
                row = session.get(Execution, execution)
                if row is not None:
                    row.outcome, row.finished_at = outcome, datetime.now(UTC)
                    row.details = {**(row.details or {}), "resets": resets}

    def _on_event(self, topic: str, payload: dict[str, Any]) -> None:
        """Keep the simulation on the re-planned model of the active skill (none once deleted)."""
        if self.sim is None or payload.get("id") != self.sim.skill_id:
            return
        if topic == "skills" and payload.get("deleted"):
            self.sim.activate(None, None)
            self.events.publish("sim", {"skill_id": None})
            return
        if topic != "skill":
            return
        try:
            model = self.skills.model(payload["id"])
        except (ConflictError, NotFoundError):
            return
        if isinstance(model, TaskSpaceVMP):
            self.sim.replan(payload["id"], copy_model(model))  # type: ignore[arg-type]

    # ------------------------------------------------------------------ experiments
    def start_experiment(self, name: str, seed: int = 0, quick: bool = True, out: Path | None = None) -> Job:
        """Run ``vmp-studio experiment NAME`` as a job; its result is the report's JSON."""
        if name not in EXPERIMENT_NAMES:
            raise NotFoundError(f"unknown experiment {name!r}; known: {list(EXPERIMENT_NAMES)}")

        directory = out if out is not None else Path(tempfile.mkdtemp(prefix=f"vmp-{name}-"))

        def work(report: Any) -> Any:
            from app.experiments.report import run_experiment

            run_experiment(name, seed=seed, out=directory, quick=quick)
            return {"out": str(directory), **json.loads((directory / "results.json").read_text())}

        return self.jobs.start("experiment", name, work)

    def close(self) -> None:
        """Stop the simulation and wait briefly for jobs."""
        if self.sim is not None:
            self.sim.close()
        self.jobs.join(timeout=1.0)
