"""What the user picks in a recording: columns, episodes, time base, topic, segments, joints.

The CLI and the REST route hand the same strings to :meth:`RecordingOptions.parse`, so both
accept the same syntax:

- a column: ``observation.state``, or some of its elements by index, slice or name:
  ``observation.state[0:3]``, ``action[0,2,5]``, ``observation.state[x,y,z]``;
- episodes: ``0,3,5-9`` (ranges inclusive);
- a segment: ``START:END`` in [s] after the recording's start, either side may be empty;
- joints: ``shoulder,elbow,wrist`` (names, in the order of the demonstration's columns);
- forward kinematics: ``SCENE:ARM``, e.g. ``reach:right``;
- joint space: ``SCENE:ARM`` as well: the joint angles stay, checked against that arm's limits.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

from app.io.recordings.errors import RecordingError

Kind = Literal["lerobot", "ros"]
#: Time bases of each kind of recording; the first is the default.
TIME_BASES: dict[Kind, tuple[str, ...]] = {"lerobot": ("timestamp", "frame"), "ros": ("header", "log")}
#: What each kind of recording is called in messages.
KIND_NAMES: dict[Kind, str] = {"lerobot": "a LeRobot dataset", "ros": "a ROS 2 recording (.mcap, rosbag2)"}


@dataclass(frozen=True)
class Segment:
    """A stretch of a recording, by log time: ``start`` to ``end`` in [s] after its first message.

    Attributes:
        start: Seconds after the recording's start, >= 0.
        end: Seconds after the recording's start (inclusive), > ``start``; None for its end.
    """

    start: float = 0.0
    end: float | None = None

    def __post_init__(self) -> None:
        if not (math.isfinite(self.start) and self.start >= 0):
            raise RecordingError(f"a segment's start must be a number of seconds >= 0, got {self.start!r}")
        if self.end is not None and not (math.isfinite(self.end) and self.end > self.start):
            raise RecordingError(
                f"a segment's end must be a number of seconds after its start {self.start:g} s, got {self.end!r}"
            )

    @classmethod
    def parse(cls, text: str) -> Segment:
        """The segment ``START:END`` (seconds; an empty side is the recording's start or end)."""
        start, colon, end = text.partition(":")
        if not colon:
            raise RecordingError(f"a segment is START:END in seconds (e.g. 2.5:8), got {text!r}")
        try:
            first, last = float(start) if start.strip() else 0.0, float(end) if end.strip() else None
        except ValueError:
            raise RecordingError(f"a segment is START:END in seconds (e.g. 2.5:8), got {text!r}") from None
        return cls(first, last)

    @property
    def label(self) -> str:
        """``2.5-8 s``, or ``2.5 s-end``."""
        return f"{self.start:g}-{self.end:g} s" if self.end is not None else f"{self.start:g} s-end"


def parse_episodes(text: str) -> tuple[int, ...]:
    """Episode indices of ``0,3,5-9`` (ranges inclusive), in the order given, without repeats."""
    chosen: dict[int, None] = {}
    for part in (p.strip() for p in text.split(",")):
        low, dash, high = part.partition("-")
        try:
            first, last = int(low), int(high if dash else low)
        except ValueError:
            raise RecordingError(f"episodes are indices and ranges such as 0,3,5-9, got {text!r}") from None
        if not 0 <= first <= last:
            raise RecordingError(f"episode range {part!r} must run from a smaller index >= 0 to a larger one")
        if last - first >= 1_000_000:
            raise RecordingError(f"episode range {part!r} spans more than a million episodes")
        chosen.update(dict.fromkeys(range(first, last + 1)))
    return tuple(chosen)


def _scene_arm(what: str, text: str | None) -> tuple[str, str] | None:
    """``(scene, arm)`` of ``SCENE:ARM`` (None for None)."""
    if text is None:
        return None
    scene, colon, name = text.rpartition(":")
    if not (colon and scene.strip() and name.strip()):
        raise RecordingError(f"{what} is SCENE:ARM (e.g. reach:right), got {text!r}")
    return scene.strip(), name.strip()


def parse_names(text: str) -> tuple[str, ...]:
    """The names of ``a,b,c`` (blanks around them dropped; none may be empty)."""
    names = tuple(name.strip() for name in text.split(","))
    if not all(names):
        raise RecordingError(f"names are separated by commas, none empty, got {text!r}")
    return names


@dataclass(frozen=True)
class RecordingOptions:
    """How a recording becomes demonstrations; each option applies to one kind of recording.

    Attributes:
        columns: LeRobot feature columns, each maybe with elements (module docstring); their
            values side by side make a demonstration's columns. Empty: ``observation.state``.
        episodes: LeRobot episode indices; None for all.
        time_base: ``timestamp`` (column, [s]) or ``frame`` (``frame_index / fps``) for
            LeRobot; ``header`` (header stamps) or ``log`` (log time) for ROS; None: the first.
        topic: ROS topic (PoseStamped or JointState); None: the recording's only such topic.
        segments: ROS segments, one demonstration each; empty: the whole recording.
        joints: JointState joints, in the order of the columns; None: all, in recorded order.
        forward_kinematics: ``(scene, arm)``: joint positions become that arm's hand poses.
        joint_space: ``(scene, arm)``: joint positions stay joint angles (a skill over the arm's
            joints), each checked against its joint's range.
    """

    columns: tuple[str, ...] = ()
    episodes: tuple[int, ...] | None = None
    time_base: str | None = None
    topic: str | None = None
    segments: tuple[Segment, ...] = ()
    joints: tuple[str, ...] | None = None
    forward_kinematics: tuple[str, str] | None = None
    joint_space: tuple[str, str] | None = None

    @classmethod
    def parse(
        cls,
        columns: Sequence[str] = (),
        episodes: str | None = None,
        time_base: str | None = None,
        topic: str | None = None,
        segments: Sequence[str] = (),
        joints: str | None = None,
        forward_kinematics: str | None = None,
        joint_space: str | None = None,
    ) -> RecordingOptions:
        """The options of the strings a user typed (syntax in the module docstring)."""
        if forward_kinematics is not None and joint_space is not None:
            raise RecordingError(
                "choose forward kinematics (hand poses) or joint space (joint angles), not both"
            )
        return cls(
            columns=tuple(c.strip() for c in columns),
            episodes=None if episodes is None else parse_episodes(episodes),
            time_base=time_base,
            topic=topic,
            segments=tuple(Segment.parse(s) for s in segments),
            joints=None if joints is None else parse_names(joints),
            forward_kinematics=_scene_arm("forward kinematics", forward_kinematics),
            joint_space=_scene_arm("joint space", joint_space),
        )

    @property
    def is_default(self) -> bool:
        """Whether nothing was picked (a plain demonstration file takes no options)."""
        return self == RecordingOptions()

    def for_kind(self, kind: Kind) -> str:
        """The time base for a ``kind`` recording, after checking every option applies to it.

        Raises:
            RecordingError: An option of the other kind, or a time base this kind lacks.
        """
        given = {
            "columns": bool(self.columns),
            "episodes": self.episodes is not None,
            "topic": self.topic is not None,
            "segments": bool(self.segments),
            "joints": self.joints is not None,
        }
        others = ("topic", "segments", "joints") if kind == "lerobot" else ("columns", "episodes")
        wrong = [name for name in others if given[name]]
        if wrong:
            raise RecordingError(f"{', '.join(wrong)} cannot be chosen for {KIND_NAMES[kind]}")
        bases = TIME_BASES[kind]
        if self.time_base is None:
            return bases[0]
        if self.time_base not in bases:
            raise RecordingError(
                f"the time base of {KIND_NAMES[kind]} is one of {list(bases)}, got {self.time_base!r}"
            )
        return self.time_base
