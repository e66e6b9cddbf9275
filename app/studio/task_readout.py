"""What the task panel says about a running chapter-5 task, from one snapshot's status only.

:func:`describe` turns a :class:`~app.sim.loop.ControllerStatus` into a few lines of markdown: what
the controller is doing and why (compliant wiping: "compliant: force 12.0 N above the model's
prediction", "recovering: second model", "stiff: tracking"), the figures with their units (N,
mm, s, stiffness as a percentage of its maximum) and the progress: cycles of a periodic task
("cycle 3, 42 %"), the share done of a discrete one.
"""

from __future__ import annotations

from collections.abc import Mapping

from app.sim.live_tasks import LIVE_TASKS, LiveTaskName
from app.sim.loop import ControllerStatus
from app.studio.readouts import progress_text


def progress(name: LiveTaskName, phase: float) -> str:
    """The task's progress: cycles of a periodic task, else the share done (phase x runs 1 -> 0)."""
    if LIVE_TASKS[name].periodic:
        return progress_text(phase, periodic=True)
    return f"{100.0 * (1.0 - min(max(phase, 0.0), 1.0)):.0f} % done"


def compliant_state(stage: str, readout: Mapping[str, float]) -> str:
    """What the compliant-wiping controller is doing and why, in one line."""
    error = readout["force_error"]
    if stage == "approaching":
        return "approaching: moving stiffly over the stroke's start"
    if stage == "compliant":
        side = "above" if error >= 0.0 else "below"
        return (
            f"compliant: force {abs(error):.1f} N {side} the model's prediction "
            f"({readout['normal_force']:.1f} N measured, {readout['predicted_force']:.1f} N predicted); "
            f"abnormal score {readout['abnormal_score']:.0f} < threshold {readout['threshold']:.0f}"
        )
    if stage == "recovering":
        why = (
            "second model: the arm at rest is what the recovery model expects"
            if readout["explained_by"] == 2.0
            else "normal mode again"
        )
        return f"recovering: {why}; stiffness rising, returning over the stroke before pressing"
    if readout["model_ready"] == 0.0:
        return "stiff: tracking; force models still training (no adaptation yet)"
    line = f"stiff: tracking, {readout['normal_force']:.1f} N for {readout['target_force']:.1f} N, as the model predicts"
    if readout["recovery_time"] > 0.0:
        line += f"; stiff again {readout['recovery_time']:.2f} s after the last push ended"
    return line


def compliant_figures(readout: Mapping[str, float]) -> str:
    """The compliant-wiping figures with their units, in one line."""
    return (
        f"stiffness {100.0 * readout['stiffness']:.0f} % of max · tracking error "
        f"{1e3 * readout['tracking_error']:.0f} mm · push {readout['push_force']:.0f} N · "
        f"{readout['stage_time']:.1f} s in this stage"
    )


def leader_follower_figures(readout: Mapping[str, float]) -> list[str]:
    """The leader-follower tasks' figures with their units."""
    lines = []
    if "relative_position_error" in readout:
        lines.append(
            f"follower error in the leader's frame: {1e3 * readout['relative_position_error']:.1f} mm"
        )
    if "contact_force" in readout:
        lines.append(f"contact force {readout['contact_force']:.1f} N")
    return lines


def describe(name: LiveTaskName, status: ControllerStatus, time: float) -> str:
    """Markdown lines of task ``name``'s status at simulation ``time`` [s]."""
    readout = status.readout
    lines = [f"**{name}** · {status.stage} · {progress(name, status.phase)} · t {time:.1f} s"]
    if "force_error" in readout:  # compliant wiping's (a snapshot of the task before has not)
        lines += [compliant_state(status.stage, readout), compliant_figures(readout)]
    else:
        lines += leader_follower_figures(readout)
    return "  \n".join(lines)
