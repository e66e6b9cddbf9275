"""Which controls each state enables (the table of app.studio.controls_state), and the readouts' texts."""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import pytest

from app.sim.recording import RecordingStatus
from app.studio.controls_state import CONTROLS, ControlState, enabled_controls
from app.studio.readouts import playback_text, progress_text, recording_label, recording_text, taught_text

#: A selected, fitted task-space skill with one demonstration, active in the skill runner.
SKILL = ControlState(selected=True, taskspace=True, n_demonstrations=1, runner=True, playable=True)


def state(**changes: Any) -> ControlState:
    return dataclasses.replace(SKILL, **changes)


@pytest.mark.parametrize(
    ("name", "current", "enabled"),
    [
        ("selected, idle", state(), {"Play", "Reset", "Speed", "Phase", "Record demo", "Fit from demos"}),
        (
            "playing",
            state(stage="playing", phase=0.6),
            {"Pause", "Stop", "Reset", "Speed", "Phase", "Stop and correct", "Fit from demos"},
        ),
        (
            "paused mid-motion",
            state(stage="paused", phase=0.6),
            {
                "Play",
                "Reset",
                "Speed",
                "Phase",
                "Stop and correct",
                "Resume",
                "Record demo",
                "Fit from demos",
            },
        ),
        (
            "holding mid-motion (stop and correct)",
            state(stage="holding", phase=0.4),
            {"Play", "Reset", "Speed", "Phase", "Accept", "Resume", "Record demo", "Fit from demos"},
        ),
        (
            "holding at the start: nothing to resume",
            state(stage="holding", phase=1.0),
            {"Play", "Reset", "Speed", "Phase", "Accept", "Record demo", "Fit from demos"},
        ),
        (
            "finished: Resume is off",
            state(stage="finished", phase=0.0),
            {"Play", "Reset", "Speed", "Phase", "Record demo", "Fit from demos"},
        ),
        ("recording", state(stage="holding", phase=1.0, recording=True), {"Speed", "Stop recording"}),
        (
            "no demonstrations",
            state(n_demonstrations=0),
            {"Play", "Reset", "Speed", "Phase", "Record demo"},
        ),
        (
            "not fitted: teach it",
            state(n_demonstrations=0, playable=False),
            {"Reset", "Speed", "Record demo"},
        ),
        (
            "a position skill: replayed, not recorded",
            state(taskspace=False, playable=False),
            {"Reset", "Speed", "Fit from demos"},
        ),
        ("no skill selected", ControlState(runner=True), {"Reset", "Speed"}),
        (
            "a chapter-5 task runs",
            state(runner=False, playable=False, stage="wiping", phase=12.0),
            {"Fit from demos"},
        ),
        (
            "no simulation",
            ControlState(selected=True, taskspace=True, n_demonstrations=2),
            {"Fit from demos"},
        ),
    ],
)
def test_each_state_enables_exactly_its_controls(name: str, current: ControlState, enabled: set[str]) -> None:
    assert enabled <= set(CONTROLS)
    assert set(enabled_controls(current)) == enabled, name


def test_progress_of_a_discrete_and_a_periodic_motion() -> None:
    assert progress_text(1.0) == "phase 1.000 (0 %)"
    assert progress_text(0.42) == "phase 0.420 (58 %)"
    assert progress_text(0.0) == "phase 0.000 (100 %)"
    assert progress_text(2 * (2 * math.pi) + 0.42 * 2 * math.pi, periodic=True) == "cycle 3, 42 %"
    assert progress_text(87.912, periodic=True) == "cycle 14, 99 %"  # 13.99 strokes done
    assert progress_text(0.0, periodic=True) == "cycle 1, 0 %"


def test_readouts_carry_units() -> None:
    assert (
        playback_text("playing", 0.25, 3.04, 1.5)
        == "State: **playing** · phase 0.250 (75 %) · t 3.0 s · speed ×1.50"
    )
    assert playback_text("wiping", 3 * math.pi, 12.0, None, periodic=True) == (
        "State: **wiping** · cycle 2, 50 % · t 12.0 s"
    )
    waiting = RecordingStatus(started=False, seconds=0.0, idle=0.0, displacement=0.0004, n_samples=0)
    assert "waiting for the hand to move" in recording_text(waiting)
    moving = RecordingStatus(started=True, seconds=3.21, idle=12.04, displacement=0.0449, n_samples=460)
    assert recording_text(moving) == (
        "**● Recording** 3.2 s of motion · hand 45 mm from the start · still for 12.0 s (trimmed)"
    )
    assert recording_label(moving) == "Stop recording · 3.2 s, 45 mm"
    assert taught_text(31, 1.04, 40.52).startswith(
        "31 samples, 1.04 s of motion kept; 40.5 s of idle time trimmed"
    )
