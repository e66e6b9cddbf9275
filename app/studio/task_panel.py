"""GUI of the chapter-5 tasks: run one instead of a skill, drag its leader, push the arm.

The "Chapter 5 tasks" folder starts a task of :data:`app.sim.live_tasks.LIVE_TASKS` (docking
onto a target, wiping a moving board, bimanual carrying, compliant wiping) and shows its state,
read from the simulation's snapshots only, a few times per second (:func:`app.studio.task_readout.describe`:
what the controller does and why, its figures with units, cycles of a periodic task). "Decide
leader" says which of the chosen task's two moving things leads, decided from its generated
demonstrations (:mod:`app.sim.leader_choice`, sec. 6.2.3), with the spreads it compared. Two gizmos:

* ``/task/leader``: the task's leader (the docking target, the board, the left hand); dragging
  it moves the leader, and the follower keeps its pose in the leader's frame (eq. 5.2);
* "Add leader via-point" (bimanual carrying): a via-point on the leader's skill only, at the
  leader gizmo's position and the chosen phase; the follower keeps its pose on the leader;
* ``/task/push``: a push tool on the right hand, a person's hand gripping it: dragging the tool
  away from the hand pulls the hand towards the tool with a spring-damper
  (:class:`app.sim.grip.HandGrip`, ``xfrc_applied`` on the hand every control tick), bounded to
  a person's push: the tool moves at most :data:`~app.sim.grip.PERSON_REACH` = 10 cm from where
  the drag started (it stops at that distance on screen) and the force is at most
  :data:`~app.sim.grip.PERSON_FORCE` = 40 N (a firm one-handed push, five times the wiping
  force, well within what the stiff arm's actuators hold). The grip lets go when the drag ends,
  and the tool returns to the hand.
"""

from __future__ import annotations

import time
from typing import TYPE_CHECKING, Any

import numpy as np
import viser

from app.sim.grip import bounded_reach
from app.sim.live_tasks import LIVE_TASK_NAMES
from app.sim.loop import Snapshot
from app.sim.scene import robot_of
from app.studio.gizmo_style import StyledGizmo
from app.studio.task_readout import describe
from vmp.exceptions import VmpError
from vmp.leader import LeaderChoice
from vmp.taskspace import PoseViaPoint

if TYPE_CHECKING:
    from app.studio.front import FrontEnd

LEADER_GIZMO, PUSH_GIZMO = "/task/leader", "/task/push"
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
            self.decide = gui.add_button(
                "Decide leader", icon=viser.Icon.SCALE, hint="Which of the task's two moving things leads"
            )
            self.leader_text = gui.add_markdown("Leader: choose a task, then Decide leader.")
        self.start.on_click(front.callback(self._start))
        self.stop.on_click(front.callback(self._stop))
        self.add_via.on_click(front.callback(self.add_leader_via_point))
        self.decide.on_click(front.callback(self.decide_leader))
        self.leader = StyledGizmo(scene, LEADER_GIZMO, "leader", visible=False).handle
        self.push = StyledGizmo(scene, PUSH_GIZMO, "push", visible=False, disable_rotations=True).handle
        self.leader.on_update(self._on_leader)
        self.push.on_update(self._on_push)
        self._anchor = np.zeros(3)
        self._dragging, self._stage = False, ""
        self._last = 0.0

    # ------------------------------------------------------------------ actions (worker thread)
    def _start(self) -> None:
        name = self.dropdown.value
        if name not in LIVE_TASK_NAMES:
            raise ValueError("choose a task in the 'Task' dropdown first")
        self.front.show_skill(None)
        robot = robot_of(self.front.studio.simulation().scene_name)  # the loaded scene's robot
        self.front.studio.start_task(name, robot)  # type: ignore[arg-type]
        self.show_gizmos()

    def _stop(self) -> None:
        self.front.studio.stop_task()
        self.leader.visible = self.push.visible = False
        self._stage = ""
        self.readout.content = "No task running."

    def decide_leader(self) -> None:
        """Show which of the chosen task's two moving things leads, with the evidence, decided on
        the loaded robot's scene of the task; a task with none to decide says why."""
        name = self.dropdown.value
        if name not in LIVE_TASK_NAMES:
            raise ValueError("choose a task in the 'Task' dropdown first")
        studio = self.front.studio
        robot = robot_of(studio.simulation().scene_name) if studio.has_simulation else None
        try:
            choice = studio.leader_choice(name, robot)  # type: ignore[arg-type]
        except VmpError as error:
            self.leader_text.content = f"Leader of **{name}**: not decided, {error}."
            return
        self.leader_text.content = leader_markdown(name, choice)

    def add_leader_via_point(self) -> None:
        """A via-point on the leader's skill at the leader gizmo's position and the chosen phase;
        the dragged leader is then released onto the re-planned skill."""
        sim = self.front.studio.simulation()
        point = PoseViaPoint(self.via_phase.value, position=np.asarray(self.leader.position, dtype=float))
        sim.add_leader_via_point(point)
        sim.release_leader()
        self.front.notifier.notify("Leader via-point", f"at phase {point.x:.2f}")

    def show_gizmos(self) -> None:
        """Put the leader gizmo on the task's leader and the push tool on the hand (where it stays while not dragged)."""
        state = self.front.studio.simulation().state()
        if state.leader_pose is not None:
            leader = state.leader_pose
            self.leader.position, self.leader.wxyz = tuple(leader[:3]), tuple(leader[3:])
        self._put_push_on_hand()
        self.leader.visible = self.push.visible = True

    # ------------------------------------------------------------------ gizmos (viser's thread)
    def _on_leader(self, event: Any) -> None:
        handle = event.target
        pose = [*handle.position, *handle.wxyz]
        self.front.worker.submit(
            self.front.notifier.guard, self.front.studio.simulation().set_leader_pose, pose, coalesce="leader"
        )

    def _put_push_on_hand(self, snapshot: Snapshot | None = None) -> None:
        """The push tool (and the grip's anchor) on the hand of ``snapshot`` (default: the latest)."""
        sim = self.front.studio.simulation()
        snapshot = sim.latest() if snapshot is None else snapshot
        body = sim.gripped_body()
        if snapshot is not None and body is not None:
            self._anchor = np.array(snapshot.body_poses[body, :3])
        self.push.position, self.push.wxyz = tuple(self._anchor), (1.0, 0.0, 0.0, 0.0)

    def _on_push(self, event: Any) -> None:
        """Drag start: the grip starts at the hand; drag: the person's hand is the tool (at most
        :data:`~app.sim.grip.PERSON_REACH` away); drag end: let go, the tool back on the hand."""
        sim, worker, guard = self.front.studio.simulation(), self.front.worker, self.front.notifier.guard
        if event.phase == "end":
            self._dragging = False
            worker.submit(guard, sim.release_hand, coalesce="push")
            self._put_push_on_hand()
            return
        self._dragging = True
        offset = np.asarray(event.target.position, dtype=float) - self._anchor
        bounded = bounded_reach(offset)
        if not np.allclose(bounded, offset):
            self.push.position = tuple(self._anchor + bounded)  # the tool stops at the reach
        worker.submit(guard, sim.grab_hand, bounded, coalesce="push")

    # ------------------------------------------------------------------ readout (sim thread)
    def show_state(self, snapshot: Snapshot) -> None:
        """The task's stage and figures, at most every :data:`READOUT_PERIOD` seconds and at once
        when the stage changes (a recovery lasts under a second); the push tool moves onto the
        hand when the stage changes while it is not dragged (once the approach is over, once the
        arm is back after a push)."""
        studio = self.front.studio
        now, stage = time.perf_counter(), snapshot.status.stage
        if not studio.has_simulation or (now - self._last < READOUT_PERIOD and stage == self._stage):
            return
        sim = studio.simulation()
        if sim.task_name is None:
            return
        self._last = now
        if stage != self._stage:  # kept while dragged too: a change after the release still counts
            self._stage = stage
            if not self._dragging:
                self._put_push_on_hand(snapshot)
        self.readout.content = describe(sim.task_name, snapshot.status, snapshot.time)


def leader_markdown(name: str, choice: LeaderChoice) -> str:
    """The panel's text of a leader choice: the task, the line of evidence, the relative orientation."""
    a, b = choice.names
    lines = [
        f"**{name}**, from {choice.n_demos} generated demonstrations of the {a} and the {b}:",
        choice.summary(),
    ]
    if choice.orientation_spread is not None:
        lines.append(
            f"Relative orientation spread {choice.orientation_spread:.2f} rad (the same in both frames)."
        )
    return "\n\n".join(lines)
