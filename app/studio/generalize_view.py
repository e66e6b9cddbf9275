"""The "Generalize" folder: a task-parameter marker on the table, the mixture's modes, replays.

Shown when the selected skill has a trained generalizer. The marker (node
``/generalize/target``, a gizmo moving only in the table plane at z = 0.75 m) is where the ball
should stop; on release the generalizer is queried and each mode is drawn in its own colour
(``/generalize/mode_<k>``, at the hand height 0.845 m) with a label of its mixing weight
(``/generalize/labels/mode_<k>``). "Replay" and "Try samples" run the task's simulation in a
worker thread, then play its frames through the scene view and notify the outcome.

"Rank samples" (thesis sec. 6.2.2) checks the generalizer's modes and samples in the task's
simulation and learns which succeed (:mod:`app.service.ranking`, a background job). From then on
every query shows each mode's predicted success in its label, draws the best-ranked candidate
(``/generalize/best``, dashed white, when it is a sample) and "Replay" runs that candidate.
"Improve" (:mod:`app.studio.improve_view`) then learns better weights at the marker by trial.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt
import viser

from app.errors import ConflictError
from app.io.trajectories import TrajectoryFile
from app.service.ranking import RANK_SAMPLES
from app.service.views import GeneralizerView, Mode, QueryResult, ReplayResult
from app.sim.success import SUCCESS_CHECKS
from app.studio.drawing import TABLE_HEIGHT, to_points
from app.studio.gizmo_style import StyledGizmo
from app.studio.improve_view import ImproveView
from app.studio.notify import Progress

if TYPE_CHECKING:
    from app.studio.front import FrontEnd

NONE = "(none)"
#: Where the marker starts: on the hit-ball table, 0.5 m ahead of the ball and in line with it, left
#: of the GUI panel in the initial view.
DEFAULT_TARGET = (1.15, -0.25)
#: Samples tried by "Try samples".
N_TRY = 10
MODE_COLOURS = ((31, 119, 180), (44, 160, 44), (214, 39, 40), (148, 103, 189), (255, 127, 14))
#: Colour of the best-ranked sample.
BEST_COLOUR = (255, 255, 255)
#: Seconds between two looks at a running ranking job.
JOB_POLL = 0.2


#: Rate [Hz] of a downloaded mode.
MODE_RATE = 100.0


class GeneralizeView:
    """Folder, marker, drawn modes and replays of the selected skill's generalizers."""

    def __init__(self, front: FrontEnd) -> None:
        self.front, gui, self.scene = front, front.server.gui, front.server.scene
        self.generalizers: dict[str, GeneralizerView] = {}
        self.modes: list[viser.SplineCatmullRomHandle | viser.LineSegmentsHandle] = []
        self.labels: list[viser.LabelHandle] = []
        self.last_query: QueryResult | None = None
        self.last_replay: ReplayResult | None = None
        #: What "Rank samples" checks: tasks, and draws per task beside the modes.
        self.rank_tasks, self.rank_draws = 30, 4
        self._thread: threading.Thread | None = None
        self._training: dict[int, Progress] = {}  # a loading notification per generalizer training
        self._training_lock = threading.Lock()
        self.folder = gui.add_folder("Generalize", order=40, visible=False)
        with self.folder:
            self.dropdown = gui.add_dropdown("Generalizer", (NONE,), initial_value=NONE)
            self.info = gui.add_markdown("Drag the marker on the table to where the ball should stop.")
            self.replay_button = gui.add_button(
                "Replay", hint="Run the most probable mode (the best-ranked candidate once ranked)"
            )
            self.samples_button = gui.add_button("Try samples")
            self.rank_button = gui.add_button(
                "Rank samples",
                hint="Check modes and samples in the task's simulation and learn which succeed; "
                "then queries show their predicted success and Replay runs the best",
            )
            self.download_button = gui.add_button(
                "Download mode",
                icon=viser.Icon.DOWNLOAD,
                hint="The most probable mode at the marker: the skill run with its weights, CSV at 100 Hz",
            )
            self.improver = ImproveView(front, self)
        self.marker = StyledGizmo(
            self.scene,
            "/generalize/target",
            "target",
            disable_rotations=True,
            active_axes=(True, True, False),
            position=(*DEFAULT_TARGET, TABLE_HEIGHT),
            visible=False,
        ).handle
        self.marker.on_update(self._on_marker)
        self.dropdown.on_update(front.callback(lambda: self.query() if self.generalizers else None))
        self.replay_button.on_click(front.callback(lambda: self.replay()))
        self.samples_button.on_click(front.callback(lambda: self.replay(n_samples=N_TRY)))
        self.rank_button.on_click(front.callback(lambda: self.rank_samples()))
        self.download_button.on_click(self._on_download)

    async def _on_download(self, event: viser.GuiEvent[viser.GuiButtonHandle]) -> None:
        """Event loop: have the worker send the mode at the marker to the browser that asked."""
        if event.client is not None:
            self.front.worker.submit(self.front.notifier.guard, self.download_mode, event.client)

    def download_mode(self, client: viser.ClientHandle) -> TrajectoryFile:
        """Send the most probable mode at the marker, as CSV at :data:`MODE_RATE` Hz, to ``client``'s browser."""
        exported = self.front.studio.export_mode(self.generalizer_id(), self.target, "csv", MODE_RATE)
        client.send_file_download(exported.file.filename, exported.file.content, save_immediately=True)
        return exported.file

    # ------------------------------------------------------------------ state
    @property
    def busy(self) -> bool:
        """Whether a replay or a ranking runs."""
        return self._thread is not None and self._thread.is_alive()

    @property
    def target(self) -> list[float]:
        """The marker's (x, y) in [m]."""
        return [float(v) for v in np.asarray(self.marker.position)[:2]]

    def generalizer_id(self) -> int:
        """The generalizer picked in the dropdown."""
        info = self.generalizers.get(self.dropdown.value)
        if info is None:
            raise ConflictError("this skill has no trained generalizer")
        return info.id

    def refresh(self, skill_id: int | None) -> None:
        """Show the folder and the marker if ``skill_id`` has trained generalizers, and a
        loading notification while one of its generalizers trains."""
        mine = [
            g for g in self.front.studio.generalizers.all() if skill_id is not None and g.skill_id == skill_id
        ]
        training = {g.id: g.name for g in mine if g.status == "training"}
        with self._training_lock:
            for gid in [gid for gid in self._training if gid not in training]:
                self._training.pop(gid).done()
            for gid, name in training.items():
                if gid not in self._training:
                    self._training[gid] = self.front.notifier.start(
                        f"Training {name!r}", "the modes appear when it ends"
                    )
        trained = [g for g in mine if g.trained]
        self.generalizers = {f"{g.name} (#{g.id})": g for g in trained}
        with self.front.quiet():
            self.dropdown.options = tuple(self.generalizers) or (NONE,)
        shown = bool(trained)
        self.folder.visible = shown
        self.marker.visible = shown
        if not shown:
            self.clear_modes()

    # ------------------------------------------------------------------ queries
    async def _on_marker(self, event: viser.TransformControlsEvent) -> None:
        """Event loop: on release, query at the marker (on the worker)."""
        if event.phase == "end" and self.generalizers:
            target = [float(v) for v in np.asarray(event.target.position)[:2]]
            self.front.worker.submit(self.front.notifier.guard, self.query, None, target)

    def query(self, generalizer_id: int | None = None, target: npt.ArrayLike | None = None) -> QueryResult:
        """Query the mixture at ``target`` (default: the marker) and draw its modes."""
        gid = self.generalizer_id() if generalizer_id is None else generalizer_id
        q = self.target if target is None else [float(v) for v in np.asarray(target, dtype=float)]
        ranked = "ranker" in self.front.studio.generalizers.get(gid).metrics
        n_samples = RANK_SAMPLES if ranked else 0
        result = self.front.studio.generalizers.query(gid, q, n_samples, n_steps=100, rank=ranked)
        if target is not None and len(q) == 2:
            self.marker.position = (q[0], q[1], TABLE_HEIGHT)
        self.last_query = result
        self.draw_modes(result.modes)
        weights = ", ".join(f"{m.weight:.0%}" for m in result.modes)
        text = f"Target ({q[0]:.2f}, {q[1]:.2f}) m · modes {weights}"
        best = result.best
        if best is not None and result.sample_success is not None:
            kind, index = best
            if kind == "sample":
                self.draw_best(result.samples[index], float(result.sample_success[index]), index)
                p = float(result.sample_success[index])
            else:
                p = result.modes[index].predicted_success or 0.0
            text += f" · Replay runs {kind} {index + 1} (predicted success {p:.0%})"
        self.info.content = text
        return result

    def draw_modes(self, modes: Sequence[Mode]) -> None:
        """One path per mode, in its own colour, labelled with its weight."""
        with self.front.server.atomic():
            self.clear_modes()
            for k, mode in enumerate(modes):
                points = to_points(mode.path, "position")
                if points is None:
                    continue
                colour = MODE_COLOURS[k % len(MODE_COLOURS)]
                self.modes.append(
                    self.scene.add_spline_catmull_rom(
                        f"/generalize/mode_{k}",
                        points,
                        thickness=0.006 + 0.006 * mode.weight,
                        color=colour,
                    )
                )
                middle = points[len(points) // 2] + np.array([0.0, 0.0, 0.05])
                text = f"mode {k + 1}: {mode.weight:.0%}"
                if mode.predicted_success is not None:
                    text += f" · success {mode.predicted_success:.0%}"
                self.labels.append(
                    self.scene.add_label(f"/generalize/labels/mode_{k}", text, position=middle)
                )

    def draw_best(self, path: np.ndarray, success: float, index: int) -> None:
        """The best-ranked sample's (n_steps, d) path, dashed, labelled with its predicted success."""
        points = to_points(path, "position")
        if points is None:
            return
        with self.front.server.atomic():
            dashes = np.stack([points[:-1:2], points[1::2]], axis=1)  # every other segment
            self.modes.append(
                self.scene.add_line_segments("/generalize/best", dashes, colors=BEST_COLOUR, thickness=0.008)
            )
            self.labels.append(
                self.scene.add_label(
                    "/generalize/labels/best",
                    f"best: sample {index + 1} · success {success:.0%}",
                    position=points[-1] + np.array([0.0, 0.0, 0.05]),
                )
            )

    def clear_modes(self) -> None:
        """Remove the drawn modes."""
        for handle in [*self.modes, *self.labels]:
            handle.remove()
        self.modes, self.labels = [], []

    # ------------------------------------------------------------------ ranking
    def rank_samples(self, generalizer_id: int | None = None) -> threading.Thread:
        """Start learning to rank the generalizer's candidates; a thread waits for the job, then
        notifies what was checked and queries the marker again with the ranking."""
        if self.busy:
            raise ConflictError("a replay or a ranking is running; wait for it to end")
        gid = self.generalizer_id() if generalizer_id is None else generalizer_id
        job = self.front.studio.generalizers.train_ranker(gid, self.rank_tasks, self.rank_draws)
        thread = threading.Thread(
            target=self._await_ranking, args=(gid, job.id), name="vmp-front-rank", daemon=True
        )
        self._thread = thread
        thread.start()
        return thread

    def _await_ranking(self, generalizer_id: int, job_id: int) -> None:
        front = self.front
        try:
            with front.notifier.progress(
                "Ranking samples", "checking modes and samples in the task's simulation"
            ):
                while (job := front.studio.job(job_id)).status in ("queued", "running"):
                    time.sleep(JOB_POLL)
            if job.status != "done":
                front.notifier.notify(f"Ranking {job.status}", job.error or "", "warning")
                return
            result = job.result
            front.notifier.notify(
                "Samples ranked",
                f"{result['solved']} of {result['checked']} checked candidates succeeded; "
                f"the ranker learned from {result['outcomes']}. Replay now runs the best-ranked one.",
                "success",
            )
            if self.generalizers:
                self.query(generalizer_id)
        except Exception as error:  # shown, never raised into a thread nobody joins
            front.notifier.error(error)

    # ------------------------------------------------------------------ replays
    def replay(
        self, generalizer_id: int | None = None, target: npt.ArrayLike | None = None, n_samples: int = 0
    ) -> threading.Thread:
        """Start a replay (most probable mode, or up to ``n_samples`` samples) in a thread."""
        if self.busy:
            raise ConflictError("a replay or a ranking is running; wait for it to end")
        gid = self.generalizer_id() if generalizer_id is None else generalizer_id
        q = self.target if target is None else [float(v) for v in np.asarray(target, dtype=float)]
        thread = threading.Thread(
            target=self._replay, args=(gid, q, n_samples), name="vmp-front-replay", daemon=True
        )
        self._thread = thread
        thread.start()
        return thread

    def join(self, timeout: float = 5.0) -> None:
        """Wait for a running replay."""
        thread = self._thread
        if thread is not None and thread is not threading.current_thread():
            thread.join(timeout)

    def _replay(self, generalizer_id: int, q: list[float], n_samples: int) -> None:
        front = self.front
        try:
            info = front.studio.generalizers.get(generalizer_id)
            action = f"Trying up to {n_samples} samples" if n_samples else "Replaying the most probable mode"
            with front.notifier.progress(
                action, "at (" + ", ".join(f"{v:.2f}" for v in q) + ") in the task's simulation"
            ):
                result = front.studio.replay(generalizer_id, q, n_samples=n_samples)
            task = SUCCESS_CHECKS.get(info.task or "")
            front.play_frames(list(result.frames), None if task is None else task.scene)
            self.last_replay = result
            success, tries = result.success, result.tries
            distance = result.details.get("distance")
            body = "" if distance is None else f"The ball stopped {distance:.3f} m from the target."
            if n_samples:
                title = f"{'succeeded' if success else 'failed'} after {tries} tries"
            else:
                title = "success" if success else "failure"
            if "candidate" in result.details:
                p = result.details["predicted_success"]
                body += f" It ran {result.details['candidate']} (predicted success {p:.0%})."
            front.notifier.notify(title, body, "success" if success else "warning")
        except Exception as error:  # shown, never raised into a thread nobody joins
            front.notifier.error(error)
