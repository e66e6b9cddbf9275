"""Which simulation controls the current state allows: one table, no scattered conditions.

:func:`enabled_controls` maps a :class:`ControlState` (what the selected skill, the simulation's
latest snapshot and a running recording say) to the set of controls a user may use now;
:data:`RULES` holds one condition per control. The 3D studio enables exactly that set and
disables the rest (:class:`app.studio.sim_panels.PlaybackPanel` and ``CorrectionPanel``).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from types import MappingProxyType
from typing import Literal, get_args

from app.sim.runner import can_resume

#: The controls of the "Playback" and "Correct and teach" folders, by label.
Control = Literal[
    "Play",
    "Pause",
    "Stop",
    "Reset",
    "Speed",
    "Phase",
    "Stop and correct",
    "Accept",
    "Resume",
    "Record demo",
    "Stop recording",
    "Fit from demos",
]
CONTROLS: tuple[Control, ...] = get_args(Control)


@dataclass(frozen=True)
class ControlState:
    """What decides which controls are enabled.

    Attributes:
        selected: A skill is selected in the studio.
        taskspace: The selected skill is a task-space skill (its demonstrations are hand poses).
        n_demonstrations: Demonstrations stored on the selected skill.
        runner: The simulation runs the skill runner (False without a simulation or while a
            chapter-5 task runs).
        playable: The runner has the selected skill and can play it (fitted, task space).
        stage: The runner's state ("idle", "playing", "paused", "holding", "finished", "reset").
        phase: The runner's phase x in [0, 1] (1 = start).
        recording: A teach recording runs.
    """

    selected: bool = False
    taskspace: bool = False
    n_demonstrations: int = 0
    runner: bool = False
    playable: bool = False
    stage: str = "idle"
    phase: float = 1.0
    recording: bool = False

    @property
    def free(self) -> bool:
        """The skill runner is there and not recording: playback commands may run."""
        return self.runner and not self.recording

    @property
    def moving(self) -> bool:
        """The skill is playing."""
        return self.free and self.stage == "playing"


#: When each control is enabled.
RULES: Mapping[Control, Callable[[ControlState], bool]] = MappingProxyType(
    {
        "Play": lambda s: s.free and s.playable and s.stage != "playing",
        "Pause": lambda s: s.moving,
        "Stop": lambda s: s.moving,
        "Reset": lambda s: s.free,
        "Speed": lambda s: s.runner,
        "Phase": lambda s: s.free and s.playable,
        "Stop and correct": lambda s: s.free and s.playable and s.stage in ("playing", "paused"),
        "Accept": lambda s: s.free and s.playable and s.stage == "holding",
        "Resume": lambda s: s.free and s.playable and can_resume(s.stage, s.phase),
        "Record demo": lambda s: s.free and s.selected and s.taskspace and s.stage != "playing",
        "Stop recording": lambda s: s.runner and s.recording,
        "Fit from demos": lambda s: s.selected and s.n_demonstrations > 0 and not s.recording,
    }
)
assert tuple(RULES) == CONTROLS


def enabled_controls(state: ControlState) -> frozenset[Control]:
    """The controls ``state`` allows (every other one is disabled)."""
    return frozenset(control for control, rule in RULES.items() if rule(state))
