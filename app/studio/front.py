"""The 3D studio: a viser server showing the live simulation and the selected skill, driven by the service.

:class:`FrontEnd` never changes state itself: every button, slider and gizmo calls the
:class:`~app.service.Studio`, and the front end redraws from the service when it publishes an
event, so a change made through REST shows in every browser tab. Scene nodes:

    /sim/...                 the MuJoCo scene (:class:`~app.studio.scene_view.SceneView`)
    /replay/...              a task's scene while a replay of another scene plays
    /skill/...               mean, band, samples, gizmos (:mod:`app.studio.trajectory_view`)
    /demos/demo_<id>         the skill's demonstrations, when drawn (:mod:`app.studio.demo_panel`)
    /hand/gizmo              the hand gizmo of stop-and-correct and teaching
    /generalize/...          task-parameter marker and modes (:mod:`app.studio.generalize_view`)
    /task/leader, /task/push the chapter-5 task's leader and the push tool (:mod:`app.studio.task_panel`)

Threads: snapshots arrive on the simulation loop's thread (only body poses and a throttled
readout are sent from there); GUI actions and gizmo drags run in order on one worker thread
(:class:`~app.studio.worker.Worker`); replays run in their own thread. :meth:`FrontEnd.stop`
ends all of them and the viser server.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable
from typing import Any

import viser

from app.service import Studio
from app.settings import Settings
from app.sim.loop import Snapshot
from app.sim.scene import Scene
from app.studio.camera_panel import CameraPanel
from app.studio.generalize_view import GeneralizeView
from app.studio.notify import Notifier
from app.studio.panels import SkillPanel, ViaPointPanel
from app.studio.quiet import Quiet
from app.studio.scene_panel import ScenePanel
from app.studio.scene_view import SceneView
from app.studio.sim_actions import SimActions
from app.studio.sim_panels import CorrectionPanel, PlaybackPanel
from app.studio.skill_actions import SkillActions
from app.studio.task_panel import TaskPanel
from app.studio.trajectory_view import TrajectoryView
from app.studio.worker import Worker

logger = logging.getLogger(__name__)

#: Highest rate in [Hz] of the live pose updates sent to the browsers (replays keep their frames' pace).
POSE_HZ = 30.0
#: Initial camera: in front of the robot, to its right, looking at the table at hand height.
CAMERA_POSITION = (1.55, -1.15, 1.45)
CAMERA_LOOK_AT = (0.55, -0.1, 0.95)


class FrontEnd(SkillActions, SimActions):
    """The viser front end of ``studio``: call :meth:`stop` to end it.

    Args:
        studio: The service every action goes through.
        host: Interface viser listens on (viser has no authentication: loopback by default).
        port: Port (0: a free one; see :attr:`port`).
        replay_speed: Playback speed of replay frames (1 = real time; tests use more).
        max_upload_bytes: Largest demonstration file "Upload demos" accepts, in bytes.

    Attributes:
        server: The viser server. port: Its real port.
        drag_latencies: Seconds from a drag "update" event to its redraw being sent, per event.
        skill_id: The skill drawn (None: none).
        scene_view, trajectory: The scene and skill drawings; skill_panel, via_panel, playback,
            correction, generalize: the GUI folders; notifier: notifications (and their
            history); worker: the thread running GUI actions in order.

    Actions (what the GUI calls; tests call them directly): :meth:`select_skill`,
    :meth:`show_skill`, :meth:`set_show_samples`, :meth:`on_drag`, :meth:`gizmo_event`,
    :meth:`add_via_point`, :meth:`update_via_point`, :meth:`delete_via_point`, :meth:`undo`,
    :meth:`redo`, :meth:`play`, :meth:`stop_robot`, :meth:`stop_and_correct`, :meth:`correct`,
    :meth:`accept`, :meth:`resume`, :meth:`record_demo`, :meth:`record_demonstration_here`,
    :meth:`stop_recording`, :meth:`upload_demos`, :meth:`fit_from_demos`, :meth:`play_frames`;
    ``generalize.query`` / ``generalize.replay``, ``generalize.improver.improve`` / ``.stop``.
    They raise on errors; the GUI runs them through :meth:`callback`, which shows errors.
    """

    def __init__(
        self,
        studio: Studio,
        host: str = "127.0.0.1",
        port: int = 8080,
        replay_speed: float = 1.0,
        max_upload_bytes: int = Settings.model_fields["max_upload_bytes"].default,
    ) -> None:
        self.studio, self.replay_speed, self.max_upload_bytes = studio, replay_speed, max_upload_bytes
        self.server = viser.ViserServer(host=host, port=port, verbose=False)
        self.port = self.server.get_port()
        self.drag_latencies: list[float] = []
        self.skill_id: int | None = None
        self.show_samples = False
        self.quiet = Quiet()
        self.notifier = Notifier(self.server)
        self.worker = Worker("vmp-front-worker")
        self.scene_view: SceneView | None = None
        self._lock = threading.RLock()  # the drawn skill; never held while waiting for the runner
        self._scene_lock = threading.Lock()  # the scene view (the loop's thread only try-locks it)
        self._stopping = threading.Event()
        self._animating = False
        self._last_pose = 0.0
        try:
            self._build()
        except BaseException:
            self.stop()
            raise

    def _build(self) -> None:
        server, studio = self.server, self.studio
        server.scene.set_up_direction("+z")
        server.initial_camera.position = CAMERA_POSITION
        server.initial_camera.look_at = CAMERA_LOOK_AT
        server.initial_camera.up = (0.0, 0.0, 1.0)
        self.trajectory = TrajectoryView(server.scene, self.gizmo_event, atomic=server.atomic)
        self.skill_panel = SkillPanel(self)
        self.via_panel = ViaPointPanel(self)
        self.playback = PlaybackPanel(self)
        self.correction = CorrectionPanel(self)
        self.generalize = GeneralizeView(self)
        self.tasks = TaskPanel(self)
        self.scenes = ScenePanel(self)
        self.view = CameraPanel(self)
        if studio.has_simulation:
            self._on_scene(studio.simulation().scene)
            studio.simulation().on_scene(self._on_scene)
            studio.simulation().on_snapshot(self._on_snapshot)
        studio.subscribe(self._on_event)
        self.skill_panel.set_skills(studio.skills.all())
        active = studio.simulation().skill_id if studio.has_simulation else None
        self.notifier.guard(self.show_skill, active)
        self.playback.refresh_controls(reload=True)

    # ------------------------------------------------------------------ plumbing
    def callback(
        self, action: Callable[..., Any], *args: Any, coalesce: object = None
    ) -> Callable[[Any], None]:
        """A GUI callback running ``action(*args)`` on the worker, errors shown as notifications."""

        def run(_event: Any) -> None:
            self.worker.submit(self.notifier.guard, action, *args, coalesce=coalesce)

        return self.quiet.wrap(run)

    def on_value(self, handle: Any, action: Callable[[Any], Any], coalesce: object = None) -> None:
        """Run ``action(value)`` on the worker for every value the user gives ``handle``.

        The value is read when the user's update arrives, not when the worker gets to it: the
        server may assign the input in between (the Phase slider follows the robot), and the
        user's value must win. Updates waiting under the same ``coalesce`` key collapse to the last.
        """

        def run(_event: Any) -> None:
            self.worker.submit(self.notifier.guard, action, handle.value, coalesce=coalesce)

        handle.on_update(self.quiet.wrap(run))

    def stop(self) -> None:
        """Stop the viser server and every thread of the front end (listeners then do nothing)."""
        if self._stopping.is_set():
            return
        self._stopping.set()
        if hasattr(self, "generalize"):
            self.generalize.join(timeout=5.0)
            self.generalize.improver.join(timeout=5.0)
        self.worker.close()
        self.studio.unsubscribe(self._on_event)
        if self.studio.has_simulation:
            for listener in (self._on_snapshot, self._on_scene):
                self.studio.simulation().remove_listener(listener)
        self.server.stop()

    # ------------------------------------------------------------------ service events
    def _on_event(self, topic: str, payload: dict[str, Any]) -> None:
        if self._stopping.is_set():
            return
        if topic == "skills":
            self.skill_panel.set_skills(self.studio.skills.all())
            if payload.get("deleted") and payload.get("id") == self.skill_id:
                self.show_skill(None)
            else:
                self.skill_panel.set_selected(self.skill_id)
        elif topic == "skill" and payload.get("id") == self.skill_id:
            self.redraw()
        elif topic == "sim" and payload.get("skill_id") != self.skill_id:
            self.show_skill(payload.get("skill_id"))
        elif topic == "generalizer":
            self.generalize.refresh(self.skill_id)
        elif topic == "improve":
            self.generalize.improver.on_update(payload)
        elif topic == "notify":
            title, body = str(payload.get("title", "")), str(payload.get("body", ""))
            self.notifier.notify(title, body, str(payload.get("level", "info")))
        elif topic == "replay" and not self.generalize.busy:
            outcome = "success" if payload.get("success") else "failure"
            self.notifier.notify(f"Replay: {outcome}", f"after {payload.get('tries', 1)} tries")
        # another skill's change leaves the selected skill's summary as it was: no store read
        selected_changed = topic in ("skills", "sim") or (
            topic == "skill" and payload.get("id") == self.skill_id
        )
        self.playback.refresh_controls(reload=selected_changed)

    def _on_scene(self, scene: Scene) -> None:
        with self._scene_lock:
            if self.scene_view is not None:
                self.scene_view.remove()
            self.scene_view = SceneView(self.server.scene, scene.model, "/sim", atomic=self.server.atomic)
        if hasattr(self, "scenes"):
            self.scenes.follow(self.studio.simulation().scene_name)

    def _on_snapshot(self, snapshot: Snapshot) -> None:
        """Loop thread: pose updates at :data:`POSE_HZ` and a readout at a few Hz, nothing else."""
        if self._stopping.is_set():
            return
        self.playback.show_state(snapshot)
        self.tasks.show_state(snapshot)
        self.skill_panel.plots.show_state(snapshot)
        now = time.perf_counter()
        if self._animating or now - self._last_pose < 1.0 / POSE_HZ:
            return
        if self._scene_lock.acquire(blocking=False):
            try:
                view = self.scene_view
                if view is not None and snapshot.body_poses.shape == (view.nbody, 7):
                    view.update(snapshot.body_poses)
                    self._last_pose = now
            finally:
                self._scene_lock.release()
