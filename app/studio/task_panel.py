"""GUI of the chapter-5 tasks: run one instead of a skill, drag its leader, push the arm.

The "Chapter 5 tasks" folder starts a task of :data:`app.sim.live_tasks.LIVE_TASKS` (docking
onto a target, wiping a moving board, bimanual carrying, compliant wiping) and shows its state,
read from the simulation's snapshots only, a few times per second (stage, the follower's error in its leader's frame, and, for compliant
wiping, the stiffness and the abnormal score). Two gizmos:

* ``/task/leader``: the task's leader (the docking target, the board, the left hand); dragging
  it moves the leader, and the follower keeps its pose in the leader's frame (eq. 5.2);
* "Add leader via-point" (bimanual carrying): a via-point on the leader's skill only, at the
  leader gizmo's position and the chosen phase; the follower keeps its pose on the leader;
* ``/task/push``: a push tool on the right forearm, like MuJoCo's viewer perturbation: dragging
  it away from the forearm applies a force proportional to the displacement
  (:data:`PUSH_STIFFNESS`), released when the drag ends.
"""

from __future__ import annotations

import time
from typing import TYPE_CHECKING, Any

import numpy as np
import viser

from app.sim.live_tasks import LIVE_TASK_NAMES
from app.sim.loop import Snapshot
from app.studio.gizmo_style import StyledGizmo
from vmp.taskspace import PoseViaPoint

if TYPE_CHECKING:
    from app.studio.front import FrontEnd

LEADER_GIZMO, PUSH_GIZMO = "/task/leader", "/task/push"
#: Force per displacement [N/m] of the push tool, and the body it pushes.
PUSH_STIFFNESS, PUSH_BODY = 300.0, "right_forearm"
#: Seconds a push lasts after the last drag event (renewed while dragging).
PUSH_HOLD = 0.3
READOUT_PERIOD = 0.25
NONE = "(none)"


class TaskPanel:
    """The "Chapter 5 tasks" folder, the leader gizmo and the push tool."""

    def __init__(self, front: FrontEnd) -> None:
        self.front, gui, scene = front, front.server.gui, front.server.scene
        with gui.add_folder("Chapter 5 tasks", order=50, expand_by_default=False):
            self.dropdown = gui.add_dropdown("Task", (NONE, *LIVE_TASK_NAMES), initial_value=NONE)
            self.start = gui.add_button("Start task", icon=viser.Icon.PLAYER_PLAY)
            self.stop = gui.add_button("Stop task", icon=viser.Icon.PLAYER_STOP)
            self.via_phase = gui.add_slider("Leader via-point phase", 0.0, 1.0, 0.01, 0.5)
            self.add_via = gui.add_button("Add leader via-point", hint="At the leader gizmo (bimanual)")
            self.readout = gui.add_markdown("No task running.")
        self.start.on_click(front.callback(self._start))
        self.stop.on_click(front.callback(self._stop))
        self.add_via.on_click(front.callback(self.add_leader_via_point))
        self.leader = StyledGizmo(scene, LEADER_GIZMO, "leader", visible=False).handle
        self.push = StyledGizmo(scene, PUSH_GIZMO, "push", visible=False, disable_rotations=True).handle
        self.leader.on_update(self._on_leader)
        self.push.on_update(self._on_push)
        self._anchor = np.zeros(3)
        self._last = 0.0

    # ------------------------------------------------------------------ actions (worker thread)
    def _start(self) -> None:
        name = self.dropdown.value
        if name not in LIVE_TASK_NAMES:
            raise ValueError("choose a task in the 'Task' dropdown first")
        self.front.show_skill(None)
        self.front.studio.start_task(name)  # type: ignore[arg-type]
        self.show_gizmos()

    def _stop(self) -> None:
        self.front.studio.stop_task()
        self.leader.visible = self.push.visible = False
        self.readout.content = "No task running."

    def add_leader_via_point(self) -> None:
        """A via-point on the leader's skill at the leader gizmo's position and the chosen phase;
        the dragged leader is then released onto the re-planned skill."""
        sim = self.front.studio.simulation()
        point = PoseViaPoint(self.via_phase.value, position=np.asarray(self.leader.position, dtype=float))
        sim.add_leader_via_point(point)
        sim.release_leader()
        self.front.notifier.notify("Leader via-point", f"at phase {point.x:.2f}")

    def show_gizmos(self) -> None:
        """Put the leader gizmo on the task's leader and the push tool on the forearm."""
        state = self.front.studio.simulation().state()
        if state.leader_pose is not None:
            leader = state.leader_pose
            self.leader.position, self.leader.wxyz = tuple(leader[:3]), tuple(leader[3:])
        snapshot = self.front.studio.simulation().latest()
        if snapshot is not None:
            body = self.front.studio.simulation().scene.model.body(PUSH_BODY).id
            self._anchor = np.array(snapshot.body_poses[body, :3])
        self.push.position, self.push.wxyz = self._anchor.copy(), (1.0, 0.0, 0.0, 0.0)
        self.leader.visible = self.push.visible = True

    # ------------------------------------------------------------------ gizmos (viser's thread)
    def _on_leader(self, event: Any) -> None:
        handle = event.target
        pose = [*handle.position, *handle.wxyz]
        self.front.worker.submit(
            self.front.notifier.guard, self.front.studio.simulation().set_leader_pose, pose, coalesce="leader"
        )

    def _on_push(self, event: Any) -> None:
        sim = self.front.studio.simulation()
        if event.phase == "end":
            force = np.zeros(3)
            self.push.position = self._anchor.copy()
        else:
            force = PUSH_STIFFNESS * (np.asarray(event.target.position) - self._anchor)
            force *= min(1.0, 150.0 / max(float(np.linalg.norm(force)), 1e-9))  # at most 150 N
        self.front.worker.submit(
            self.front.notifier.guard, sim.push, PUSH_BODY, force, PUSH_HOLD, coalesce="push"
        )

    # ------------------------------------------------------------------ readout (sim thread)
    def show_state(self, snapshot: Snapshot) -> None:
        """The task's stage and figures, at most every :data:`READOUT_PERIOD` seconds."""
        studio = self.front.studio
        now = time.perf_counter()
        if not studio.has_simulation or now - self._last < READOUT_PERIOD:
            return
        sim = studio.simulation()
        if sim.task_name is None:
            return
        self._last = now
        status = snapshot.status
        lines = [f"**{sim.task_name}** · {status.stage} · t {snapshot.time:.1f} s"]
        readout = status.readout
        if "relative_position_error" in readout:
            error = readout["relative_position_error"]
            lines.append(f"follower error in the leader's frame: {1e3 * error:.1f} mm")
        for key in ("stiffness", "abnormal_score", "normal_force", "contact_force"):
            if key in readout:
                lines.append(f"{key.replace('_', ' ')}: {readout[key]:.3g}")
        self.readout.content = "  \n".join(lines)
