"""The texts of the simulation readouts, with units (pure functions, no viser).

A discrete motion's progress is its phase x (1 = start, 0 = goal) and the share of it done; a
periodic one (the wiping stroke, whose phase is an angle growing by 2 pi per stroke) counts
cycles instead. Times are in s, distances in mm.
"""

from __future__ import annotations

import math

from app.sim.recording import RecordingStatus


def progress_text(phase: float, periodic: bool = False) -> str:
    """ "phase 0.420 (58 %)" for a discrete motion, "cycle 3, 42 %" for a periodic one.

    Args:
        phase: Discrete: x in [0, 1], 1 = start. Periodic: the angle in [rad] since the start.
        periodic: Whether the motion repeats.
    """
    if periodic:
        cycles = max(phase, 0.0) / (2.0 * math.pi)
        whole = math.floor(cycles)
        return f"cycle {whole + 1}, {math.floor(100.0 * (cycles - whole) + 1e-6):.0f} %"  # 1e-6: rounding
    return f"phase {phase:.3f} ({100.0 * (1.0 - phase):.0f} %)"


def playback_text(stage: str, phase: float, time: float, speed: float | None, periodic: bool = False) -> str:
    """The "Playback" readout: stage, progress, simulation time [s] and the speed factor.

    Args:
        stage: The controller's stage.
        phase: Its phase (see :func:`progress_text`).
        time: Simulation time [s].
        speed: The skill runner's temporal factor (None for a task: not shown).
        periodic: Whether the motion repeats.
    """
    parts = [f"State: **{stage}**", progress_text(phase, periodic), f"t {time:.1f} s"]
    if speed is not None:
        parts.append(f"speed ×{speed:.2f}")
    return " · ".join(parts)


def recording_text(status: RecordingStatus) -> str:
    """The recording indicator: waiting for the hand to move, or the motion and the waiting so far."""
    if not status.started:
        return "**● Recording**: waiting for the hand to move (drag the hand gizmo)"
    return (
        f"**● Recording** {status.seconds:.1f} s of motion · hand {1e3 * status.displacement:.0f} mm "
        f"from the start · still for {status.idle:.1f} s (trimmed)"
    )


def recording_label(status: RecordingStatus) -> str:
    """The label of the "Stop recording" button while a recording runs."""
    if not status.started:
        return "Stop recording · waiting for motion"
    return f"Stop recording · {status.seconds:.1f} s, {1e3 * status.displacement:.0f} mm"


def taught_text(n_samples: int, seconds: float, idle: float, refit: bool = False) -> str:
    """The notification after a recording: what was kept, how much waiting was trimmed, and
    whether the skill is refit with it now (``refit``) or waits for "Fit from demos"."""
    fitting = "Refitting the skill with it." if refit else "Not fitted yet: press Fit from demos."
    return (
        f"{n_samples} samples, {seconds:.2f} s of motion kept; {idle:.1f} s of idle time trimmed. {fitting}"
    )
