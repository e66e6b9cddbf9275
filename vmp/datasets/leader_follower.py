"""Seeded demonstrations of two moving things whose leader is known (thesis sec. 5.1, 6.2.3).

Generated, not recorded from a person. Each demonstration is a triple (t, a, b) in the world,
as :func:`vmp.leader.decide_leader` and :class:`vmp.ccmp.CoordinateChangeMP` take them, and
every demonstration has its own duration (up to 10 % either way) and sample count.

* :func:`bimanual_demos` (fig. 5.9): the left hand carries a board along a different path each
  time (start, lowering, forward shift, turn all drawn); the right hand grips the board at one
  fixed point of the left hand's frame, but its wrist sits at another angle on the grip in each
  demonstration and turns a little during it. Known leader: the left hand.
* :func:`board_wiping_demos` (fig. 5.4): a board moves and tilts differently in each
  demonstration while the hand wipes the same stroke (a drifting circle) in the board's frame;
  the hand is a position track. Known leader: the board.
* :func:`rigid_demos`: B rigidly attached to A (a fixed relative pose), A moving freely:
  neither frame explains more than the other. Known leader: none.

Noise is isotropic on every position coordinate (``noise`` [m]) and a random rotation vector
on every orientation (``angle_noise`` [rad] per axis), independently per sample.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from vmp import quaternion as quat
from vmp._validate import SeedLike, as_generator, count, positive, vector
from vmp.ccmp import to_world
from vmp.datasets.wiping import wiping_demo
from vmp.elementary import minimum_jerk
from vmp.exceptions import ConfigError

#: Default left-hand start: in front of the body at table height, identity orientation.
LEFT_HAND_START = (0.35, 0.20, 1.00, 1.0, 0.0, 0.0, 0.0)
#: Default board pose: 0.6 m ahead, 0.8 m high, level.
BOARD_START = (0.60, 0.00, 0.80, 1.0, 0.0, 0.0, 0.0)


@dataclass(frozen=True, eq=False)
class LeaderDemos:
    """Generated demonstrations of two tracks and the answer they were built with.

    Attributes:
        demos: Triples (t (n_i,) in [s], a (n_i, 7) or (n_i, 3), b (n_i, 7) or (n_i, 3)).
        names: Names of tracks a and b.
        leader: The true leader's name, or None when neither leads.
    """

    demos: list[tuple[np.ndarray, np.ndarray, np.ndarray]]
    names: tuple[str, str]
    leader: str | None


def bimanual_demos(
    n: int = 6,
    rng: SeedLike = None,
    left_start: npt.ArrayLike = LEFT_HAND_START,
    grip: npt.ArrayLike = (0.0, -0.40, 0.0, 1.0, 0.0, 0.0, 0.0),
    wrist_angle: float = 0.4,
    noise: float = 0.001,
    angle_noise: float = 0.003,
    duration: float = 3.0,
    rate: float = 50.0,
) -> LeaderDemos:
    """Bimanual carrying demonstrations; tracks a = left hand (leader), b = right hand, poses.

    Args:
        n: Number of demonstrations, >= 1.
        rng: Generator or seed.
        left_start: (7,) nominal start pose of the left hand; each demonstration starts up to
            5 cm and 0.2 rad (yaw) away from it.
        grip: (7,) the right hand's nominal pose in the left hand's frame; its position [m] is
            kept in every demonstration.
        wrist_angle: Largest angle [rad] by which the right wrist sits turned from the grip's
            orientation, about the left hand's x and z axes, drawn per demonstration (plus a
            turn of up to half of it during it).
        noise: Position noise [m].
        angle_noise: Orientation noise [rad].
        duration: Nominal duration [s].
        rate: Samples per second.
    """
    generator, n = as_generator(rng), count("n", n)
    start, grip = _pose("left_start", left_start), _pose("grip", grip)
    wrist_angle = positive("wrist_angle", wrist_angle, allow_zero=True)
    demos = []
    for _ in range(n):
        t, s = _clock(generator, duration, rate)
        left = _wander(generator, start, s, reach=0.05, shift=(0.10, 0.05, 0.12), turn=0.2)
        axes = np.array([1.0, 0.0, 1.0])
        wrist = generator.uniform(-1.0, 1.0, 3) * axes * wrist_angle
        wrist_turn = generator.uniform(-0.5, 0.5, 3) * axes * wrist_angle
        turned = quat.multiply(quat.exp(wrist + minimum_jerk(s)[:, None] * wrist_turn), grip[3:])
        local = np.hstack([np.tile(grip[:3], (len(s), 1)), turned])
        right = to_world(left, local)
        demos.append(
            (t, _noisy(generator, left, noise, angle_noise), _noisy(generator, right, noise, angle_noise))
        )
    return LeaderDemos(demos, ("left hand", "right hand"), "left hand")


def board_wiping_demos(
    n: int = 6,
    rng: SeedLike = None,
    board_start: npt.ArrayLike = BOARD_START,
    tilt: float = 0.35,
    amplitude: float = 0.07,
    noise: float = 0.001,
    angle_noise: float = 0.003,
    duration: float = 8.0,
    rate: float = 50.0,
) -> LeaderDemos:
    """Wiping on a moving, tilting board; tracks a = hand positions (n, 3), b = board poses.

    The stroke in the board's frame is one generated wiping (:func:`vmp.datasets.wiping.wiping_demo`,
    a circle of long semi-axis ``amplitude`` drifting 10 cm, 0.5 strokes per second, seed 0)
    on the board's surface, the same in every demonstration at the same phase.

    Args:
        n: Number of demonstrations, >= 1.
        rng: Generator or seed.
        board_start: (7,) nominal board pose; each demonstration starts up to 5 cm away, tilted
            up to ``tilt`` about a random horizontal axis and turned up to 0.5 rad about z, and
            moves up to 15 cm and turns up to ``tilt`` more during it.
        tilt: Largest tilt [rad].
        amplitude: Stroke size [m].
        noise: Position noise [m].
        angle_noise: Orientation noise [rad] (the board).
        duration: Nominal duration [s].
        rate: Samples per second.
    """
    generator, n = as_generator(rng), count("n", n)
    start, tilt = _pose("board_start", board_start), positive("tilt", tilt, allow_zero=True)
    horizontal = (np.zeros(3), np.array([0.0, 0.0, 1.0]))
    stroke_t, stroke, _ = wiping_demo(
        0, duration, rate, frequency=0.5, amplitude=amplitude, drift=0.1, noise=0.0, plane=horizontal
    )
    stroke_s = stroke_t / stroke_t[-1]
    demos = []
    for _ in range(n):
        t, s = _clock(generator, duration, rate)
        axis = generator.uniform(0.0, 2.0 * np.pi)
        lean = tilt * generator.uniform(0.0, 1.0) * np.array([np.cos(axis), np.sin(axis), 0.0])
        yaw = np.array([0.0, 0.0, generator.uniform(-0.5, 0.5)])
        posed = np.concatenate([start[:3], quat.multiply(quat.exp(lean + yaw), start[3:])])
        board = _wander(generator, posed, s, reach=0.05, shift=(0.15, 0.15, 0.05), turn=tilt)
        local = np.column_stack([np.interp(s, stroke_s, stroke[:, k]) for k in range(3)])
        hand = to_world(board, local)
        demos.append((t, _noisy(generator, hand, noise, 0.0), _noisy(generator, board, noise, angle_noise)))
    return LeaderDemos(demos, ("hand", "board"), "board")


def rigid_demos(
    n: int = 6,
    rng: SeedLike = None,
    offset: npt.ArrayLike = (0.0, -0.40, 0.0, 1.0, 0.0, 0.0, 0.0),
    noise: float = 0.001,
    angle_noise: float = 0.003,
    duration: float = 3.0,
    rate: float = 50.0,
) -> LeaderDemos:
    """Two poses rigidly attached (B = A * offset in every sample), A moving as the left hand of
    :func:`bimanual_demos`; tracks a = "A", b = "B". Known leader: none."""
    generator, n = as_generator(rng), count("n", n)
    start, offset = _pose("start", LEFT_HAND_START), _pose("offset", offset)
    demos = []
    for _ in range(n):
        t, s = _clock(generator, duration, rate)
        a = _wander(generator, start, s, reach=0.05, shift=(0.10, 0.05, 0.12), turn=0.2)
        b = to_world(a, offset)
        demos.append((t, _noisy(generator, a, noise, angle_noise), _noisy(generator, b, noise, angle_noise)))
    return LeaderDemos(demos, ("A", "B"), None)


def _pose(name: str, value: npt.ArrayLike) -> np.ndarray:
    """(7,) pose with a normalised quaternion."""
    pose = vector(name, value, 7)
    return np.concatenate([pose[:3], quat.normalize(quat.check_unit(pose[3:], f"{name} orientation"))])


def _clock(generator: np.random.Generator, duration: float, rate: float) -> tuple[np.ndarray, np.ndarray]:
    """Time stamps (n,) [s] of a duration within 10 % of ``duration``, and their phases s (n,) in [0, 1]."""
    length = positive("duration", duration) * generator.uniform(0.9, 1.1)
    samples = round(length * positive("rate", rate)) + 1
    if samples < 3:
        raise ConfigError(f"duration * rate must give at least 3 samples, got {samples}")
    t = np.linspace(0.0, length, samples)
    return t, t / length


def _wander(
    generator: np.random.Generator,
    start: np.ndarray,
    s: np.ndarray,
    reach: float,
    shift: tuple[float, float, float],
    turn: float,
) -> np.ndarray:
    """(n, 7) a pose moving by minimum jerk from up to ``reach`` [m] and 0.2 rad (yaw) off
    ``start``, by a shift up to ``shift`` [m] per axis and a turn up to ``turn`` [rad] per axis."""
    first = start[:3] + generator.uniform(-reach, reach, 3)
    q0 = quat.multiply(quat.exp([0.0, 0.0, generator.uniform(-0.2, 0.2)]), start[3:])
    move = generator.uniform(-1.0, 1.0, 3) * np.asarray(shift)
    rotation = generator.uniform(-turn, turn, 3)
    progress = minimum_jerk(s)[:, None]  # (n, 1)
    return np.hstack([first + progress * move, quat.multiply(quat.exp(progress * rotation), q0)])


def _noisy(generator: np.random.Generator, track: np.ndarray, noise: float, angle_noise: float) -> np.ndarray:
    """``track`` (n, 3) or (n, 7) with position noise [m] and orientation noise [rad]."""
    noise = positive("noise", noise, allow_zero=True)
    angle_noise = positive("angle_noise", angle_noise, allow_zero=True)
    position = track[:, :3] + noise * generator.standard_normal((len(track), 3))
    if track.shape[1] == 3:
        return position
    jitter = quat.exp(angle_noise * generator.standard_normal((len(track), 3)))
    return np.hstack([position, quat.multiply(jitter, track[:, 3:])])
