"""The "Improve" folder inside "Generalize": reinforcement learning on top of the generalizer (thesis sec. 6.2.2).

"Improve" searches the skill's weights at the marker, from the generalizer's most probable mode
or from the skill's own weights (e.g. those a first run stored), with the chosen method for the
chosen number of updates (:mod:`app.service.improving`, a background job; run k of the session
is seeded with k, so a second run from the same start draws other weights). Its learning curve,
the best stop distance so far in [m] against the rollouts spent (beside each batch's mean and the
task's success radius), is drawn with uPlot and grows at every "improve" event of the job (its
first point, at 0 rollouts, is the start's own rollout). "Stop improving" ends the search after
the update under way and keeps the best weights found. When the job ends a notification says
what was stored ("revision 4: best stop 3.1 cm from the target after 60 rollouts", or that no
rollout beat the skill's own weights); the skill's drawing follows the new revision and Undo
returns to the weights before it.
"""

from __future__ import annotations

import threading
import time
from typing import TYPE_CHECKING, Any

import numpy as np
import viser
import viser.uplot

from app.errors import ConflictError
from app.service.improving import UPDATES
from app.sim.success import SUCCESS_CHECKS

if TYPE_CHECKING:
    from app.studio.front import FrontEnd
    from app.studio.generalize_view import GeneralizeView

#: The methods and the starts by their label in the dropdowns.
METHODS = {"CMA-ES": "cmaes", "PI^BB": "pibb"}
STARTS = {"most probable mode": "mode", "the skill's weights": "skill"}
#: Updates of a run unless the slider says otherwise.
DEFAULT_UPDATES = 10
#: Seconds between two looks at a running job.
JOB_POLL = 0.2
#: Spacings of the rollout axis's ticks (whole rollouts).
ROLLOUT_TICKS = (1.0, 2.0, 5.0, 10.0, 20.0, 50.0, 100.0, 200.0, 500.0, 1000.0, 2000.0, 5000.0)
BEST_STROKE, MEAN_STROKE, RADIUS_STROKE = "#1f77b4", "rgba(90, 90, 110, 0.7)", "#2ca02c"


class ImproveView:
    """The Improve controls and learning curve of the selected skill's generalizer.

    Attributes:
        batch_size: Rollouts per update. workers: Processes that roll out (0: one per CPU).
        curve: (rollouts, best cost [m], mean cost [m]) of the run shown: the start's, then one
            per update.
        job_id: The last run's job (None before the first run).
    """

    def __init__(self, front: FrontEnd, generalize: GeneralizeView) -> None:
        self.front, self.generalize, gui = front, generalize, front.server.gui
        self.batch_size, self.workers = 10, 0
        self.curve: list[tuple[int, float, float]] = []
        self.job_id: int | None = None
        self._generalizer_id, self._runs = 0, 0
        self.plot: viser.GuiUplotHandle | None = None
        self._radius = 0.0
        self._lock = threading.Lock()
        self._thread: threading.Thread | None = None
        with gui.add_folder("Improve", expand_by_default=True) as self.folder:
            self.method = gui.add_dropdown("Method", tuple(METHODS), initial_value="CMA-ES")
            self.start = gui.add_dropdown("Start from", tuple(STARTS), initial_value="most probable mode")
            self.updates = gui.add_slider("Updates", UPDATES[0], UPDATES[1], 1, DEFAULT_UPDATES)
            self.improve_button = gui.add_button(
                "Improve",
                hint="Search the skill's weights at the marker by trial and error in the task's simulation; "
                "the best becomes a new revision of the skill (Undo returns)",
            )
            self.stop_button = gui.add_button(
                "Stop improving",
                disabled=True,
                hint="End the search after this update and keep the best weights found",
            )
            self.status = gui.add_markdown("Best stop distance so far, against the rollouts.")
        self.improve_button.on_click(front.callback(lambda: self.improve()))
        self.stop_button.on_click(front.callback(lambda: self.stop()))

    @property
    def running(self) -> bool:
        """Whether a run is being awaited."""
        return self._thread is not None and self._thread.is_alive()

    def improve(self, generalizer_id: int | None = None) -> threading.Thread:
        """Start improving at the marker; a thread awaits the job and notifies what it stored."""
        if self.running:
            raise ConflictError("an improvement is running; stop it or wait for it to end")
        gid = self.generalize.generalizer_id() if generalizer_id is None else generalizer_id
        task = self.front.studio.generalizers.get(gid).task
        target = self.generalize.target
        # the run's first point may come before its job id is known: events are matched by generalizer
        with self._lock:
            self._generalizer_id, self.curve = gid, []
            self._radius = SUCCESS_CHECKS[task]().radius if task in SUCCESS_CHECKS else 0.0
            if self.plot is not None:
                self.plot.remove()
                self.plot = None
        job = self.front.studio.generalizers.improve(
            gid,
            target,
            STARTS[self.start.value],
            method=METHODS[self.method.value],
            n_updates=int(self.updates.value),
            batch_size=self.batch_size,
            seed=self._runs,
            workers=self.workers,
        )
        self.job_id, self._runs = job.id, self._runs + 1
        self.improve_button.disabled, self.stop_button.disabled = True, False
        self.status.content = f"{self.method.value} at ({target[0]:.2f}, {target[1]:.2f}) m: first update…"
        thread = threading.Thread(target=self._await, args=(job.id,), name="vmp-front-improve", daemon=True)
        self._thread = thread
        thread.start()
        return thread

    def stop(self) -> None:
        """Ask the run to stop after its update under way (it keeps the best weights found)."""
        self.stop_button.disabled = True
        self.front.studio.generalizers.stop_improving(self._generalizer_id)
        self.status.content = "Stopping after this update; the best weights found are kept."

    def on_update(self, payload: dict[str, Any]) -> None:
        """An "improve" event: add its point to the curve if it is of the run shown (of its generalizer,
        which runs one improvement at a time)."""
        with self._lock:
            if payload.get("generalizer_id") != self._generalizer_id:
                return
            rollouts, best = int(payload["rollouts"]), float(payload["best_cost"])
            self.curve.append((rollouts, best, float(payload["mean_cost"])))
            self._draw()
        what = f"Update {payload['update']}" if payload["update"] else "Start"
        self.status.content = f"{what}: best stop {100 * best:.1f} cm after {rollouts} rollouts"

    def join(self, timeout: float = 5.0) -> None:
        """Wait for the thread awaiting a run."""
        if self._thread is not None:
            self._thread.join(timeout)

    def _draw(self) -> None:
        """The chart of :attr:`curve` (behind the lock)."""
        rollouts, best, mean = (np.array(column, dtype=float) for column in zip(*self.curve, strict=True))
        data = (rollouts, best, mean, np.full(len(rollouts), self._radius))
        if self.plot is not None:
            self.plot.data = data
            return
        series = (
            viser.uplot.Series(label="rollouts"),
            viser.uplot.Series(
                label="best (m)", stroke=BEST_STROKE, width=2.5, points=viser.uplot.Series_Points(show=True)
            ),
            viser.uplot.Series(label="batch mean (m)", stroke=MEAN_STROKE, width=1.5, dash=(4.0, 4.0)),
            viser.uplot.Series(label="success radius", stroke=RADIUS_STROKE, width=1.5, dash=(2.0, 3.0)),
        )
        with self.folder:
            self.plot = self.front.server.gui.add_uplot(
                data=data,
                series=series,
                title="stop distance (m) against rollouts",
                scales={"x": viser.uplot.Scale(time=False)},
                axes=(
                    viser.uplot.Axis(label="rollouts", incrs=ROLLOUT_TICKS),
                    viser.uplot.Axis(label="stop distance (m)"),
                ),
                legend=viser.uplot.Legend(live=False),
                aspect=1.3,
            )

    def _await(self, job_id: int) -> None:
        front = self.front
        try:
            with front.notifier.progress("Improving the skill", "rolling out in the task's simulation"):
                while (job := front.studio.job(job_id)).status in ("queued", "running"):
                    time.sleep(JOB_POLL)
            if job.status == "done":
                result = job.result
                early = " (stopped early)" if result["stopped"] else ""
                best = f"best stop {100 * result['best_cost']:.1f} cm from the target"
                if result["stored"]:
                    title = "Skill improved"
                    body = f"revision {result['revision']}: {best} after {result['rollouts']} rollouts{early}"
                else:
                    title = "Skill unchanged"
                    body = (
                        f"none of {result['rollouts']} rollouts beat the skill's own weights, which stop "
                        f"the ball {100 * result['skill_cost']:.1f} cm from the target ({best}){early}"
                    )
                self.status.content = body
                front.notifier.notify(title, body, "success" if result["success"] else "info")
            else:
                self.status.content = f"Improve {job.status}: nothing was stored."
                front.notifier.notify(f"Improve {job.status}", job.error or "nothing was stored", "warning")
        except Exception as error:  # shown, never raised into a thread nobody joins
            front.notifier.error(error)
        finally:
            self.improve_button.disabled, self.stop_button.disabled = False, True
