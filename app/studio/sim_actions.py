"""What the front end does with the live simulation: commands, stop and correct, teaching, replays.

A mixin of :class:`~app.studio.front.FrontEnd` (which owns the attributes declared here). The
hand gizmo appears at the measured hand pose when the robot stops (or a recording starts);
its drags become "correct" commands. A recording keeps only the hand's motion; the stored
demonstration is drawn and left unfitted until "Fit from demos". :meth:`SimActions.play_frames`
plays recorded body poses (a generalizer's replay) through the scene view while live snapshot
updates pause.
"""

from __future__ import annotations

import threading
import time

import numpy as np
import numpy.typing as npt
import viser

from app.errors import ConflictError
from app.io.exports import encode_run_mcap
from app.io.trajectories import TrajectoryFile
from app.service import Studio
from app.service.views import SkillView, TaughtDemonstration, ViaPointView
from app.sim.scene import Scene
from app.studio.notify import Notifier
from app.studio.readouts import taught_text
from app.studio.scene_view import SceneView
from app.studio.sim_panels import CorrectionPanel, PlaybackPanel


class SimActions:
    """Simulation commands, correction, teaching and replay playback of the front end."""

    studio: Studio
    server: viser.ViserServer
    skill_id: int | None
    notifier: Notifier
    playback: PlaybackPanel
    correction: CorrectionPanel
    scene_view: SceneView | None
    replay_speed: float
    _stopping: threading.Event
    _animating: bool
    #: The skill "Record a demonstration here" teaches: refit when its recording stops.
    _refit_after_recording: int | None = None

    def play(self) -> None:
        """Play the selected skill from the current phase."""
        self.studio.simulation().play()

    def pause(self) -> None:
        """Freeze the phase (the hand holds the skill's pose)."""
        self.studio.simulation().pause()

    def download_last_run(self, client: viser.ClientHandle) -> TrajectoryFile:
        """Send the log of the simulation's last run of a skill, as ROS 2 MCAP, to ``client``'s browser.

        Raises:
            ConflictError: No skill has run yet.
        """
        file = encode_run_mcap(self.studio.simulation().last_run())
        client.send_file_download(file.filename, file.content, save_immediately=True)
        return file

    def stop_robot(self) -> None:
        """Stop and hold the hand where it is."""
        self.studio.simulation().stop()

    def reset_robot(self) -> None:
        """Back to the home pose, phase 1."""
        self.studio.simulation().reset()

    def set_speed(self, factor: float) -> None:
        """Temporal factor of the playback (> 0)."""
        self.studio.simulation().set_speed(factor)

    def seek(self, phase: float) -> None:
        """Jump to ``phase`` in [0, 1]."""
        self.studio.simulation().seek(phase)

    def stop_and_correct(self) -> np.ndarray:
        """Stop and hold the robot and show the hand gizmo at the measured hand pose."""
        sim = self.studio.simulation()
        sim.stop()
        pose = sim.hand_pose()
        self.correction.show_hand(pose)
        return pose

    def correct(self, position: npt.ArrayLike, wxyz: npt.ArrayLike) -> None:
        """Move the held hand to this pose (the hand gizmo's drag)."""
        self.studio.simulation().correct(position, wxyz)

    def accept(self, tolerance: float = 0.0) -> ViaPointView:
        """Store the held hand pose as a via-point; hides the hand gizmo."""
        view = self.studio.accept_correction(tolerance)
        self.correction.hide_hand()
        self.notifier.notify("Correction accepted", f"Via-point at phase {view.phase:.3f}", "success")
        return view

    def resume(self) -> None:
        """Continue a skill stopped mid-motion from its phase; hides the hand gizmo.

        Raises:
            ConflictError: The skill was not stopped mid-motion (e.g. it finished).
        """
        self.studio.simulation().resume()
        self.correction.hide_hand()

    def record_demo(self) -> np.ndarray:
        """Start teaching the selected skill: the hand gizmo appears, dragging it records.

        The demonstration begins when the hand first moves; the recorded path is drawn live.
        """
        self.studio.start_teaching(_selected(self.skill_id))
        self.correction.hide_demonstration()
        pose = self.studio.simulation().hand_pose()
        self.correction.show_hand(pose)
        self.playback.refresh_controls()
        return pose

    def record_demonstration_here(self) -> np.ndarray:
        """ "Record a demonstration here" (the via-points bent the skill past the departure
        threshold): start teaching the selected skill at its start and goal; stopping the
        recording stores the demonstration and refits the skill with it."""
        pose = self.record_demo()
        self._refit_after_recording = self.skill_id
        return pose

    def stop_recording(self) -> TaughtDemonstration:
        """Store the recorded motion as a demonstration (not fitted) and draw it in its own colour.

        The notification says how many samples and seconds were kept and how much idle time
        was trimmed.
        """
        try:
            taught = self.studio.stop_teaching()
        finally:
            self.correction.hide_hand()
            self.playback.refresh_controls()
        data = taught.demonstration
        summary = data.summary
        self.correction.show_demonstration(taught.skill_id, data.values[:, :3])
        refit, self._refit_after_recording = self._refit_after_recording == taught.skill_id, None
        body = taught_text(summary.n_steps, summary.duration, taught.idle_before + taught.idle_after, refit)
        self.notifier.notify(f"Demonstration {summary.name!r} recorded", body, "success")
        if refit:
            self.fit_from_demos()
        return taught

    def fit_from_demos(self) -> SkillView:
        """Re-fit the selected skill from all its demonstrations (the recorded one is then part of it)."""
        with self.notifier.progress("Fitting from demos"):
            view = self.studio.skills.fit(_selected(self.skill_id))
        self.correction.hide_demonstration()
        self.notifier.notify("Fitted", f"{view.name}: {view.n_demonstrations} demonstration(s)", "success")
        return view

    def play_frames(self, frames: list[tuple[float, np.ndarray]], scene: str | None = None) -> None:
        """Show (time, body poses) frames at their pace, live updates paused (a replay)."""
        if not frames:
            return
        nbody = np.asarray(frames[0][1]).shape[0]
        self._animating = True
        live, temporary = self.scene_view, None
        try:
            view = live
            if view is None or view.nbody != nbody:
                if scene is None:
                    return
                temporary = view = SceneView(
                    self.server.scene, Scene.load(scene).model, "/replay", atomic=self.server.atomic
                )
                _set_visible(live, False)
            begin, t0 = time.perf_counter(), frames[0][0]
            for t, poses in frames:
                delay = (t - t0) / self.replay_speed - (time.perf_counter() - begin)
                if delay > 0 and self._stopping.wait(delay):
                    break
                view.update(poses)
        finally:
            if temporary is not None:
                temporary.remove()
                _set_visible(live, True)
            self._animating = False


def _set_visible(view: SceneView | None, visible: bool) -> None:
    if view is not None:
        for handle in [*view.frames.values(), *view.meshes]:
            handle.visible = visible


def _selected(skill_id: int | None) -> int:
    if skill_id is None:
        raise ConflictError("select a skill first")
    return skill_id
