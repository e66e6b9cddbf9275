"""Deciding the leader and the follower from demonstrations (thesis sec. 6.2.3).

The thesis fixes by hand which of two moving things leads (sec. 5.1) and leaves the choice to
future work. Here the leader is the one in whose frame the other's demonstrations vary least:
each demonstration's track B is expressed in A's frame and A in B's (eq. 5.1), the relative
tracks are time-normalised onto one phase grid, and their spread across demonstrations is
compared.

The measure, and why it has no orientation term. The spread of a relative track is

    spread = sqrt( mean over phase s of  (1/N) sum_i || p_i(s) - mean_j p_j(s) ||^2 )   [m],

the RMS distance of the other's origin from its across-demonstration mean, i.e. the square
root of the phase-averaged trace of its position covariance (population covariance, so two
demonstrations d apart give d / 2). The relative orientation is not part of it: B's
orientation in A's frame is the inverse of A's in B's, and the geodesic spread of a set of
rotations equals that of their inverses (the metric is bi-invariant), so an orientation term
would add the same amount to both spreads and only pull their ratio towards 1. It is
reported once, as :attr:`LeaderChoice.orientation_spread`. What tells the frames apart is
how the relative rotation moves the other's origin: if B sits at a fixed point of A's frame
while its orientation relative to A changes from one demonstration to the next, B's position
in A's frame is fixed but A's position in B's frame swings on the lever arm; A leads. When the
relative pose is the same in every demonstration (rigidly attached, or any motion replayed
identically) both spreads are the noise and the choice is undecided. Only the relative motion
counts: how the pair moves in the world (each demonstration carried anywhere) changes nothing.

A track is a pose (n, 7) [x, y, z in m, qw, qx, qy, qz] or a position (n, 3). A position's
frame has the world's axes at that position; when either track is a position, both relative
tracks are positions (the other's orientation is never compared).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from vmp import quaternion as quat
from vmp._validate import count, finite_array, positive
from vmp.ccmp import CCDemonstration, to_leader_frame
from vmp.exceptions import ConfigError, DemonstrationError, ShapeError

#: A demonstration of two tracks: t (n,) in [s], track A (n, 7) or (n, 3), track B likewise.
PairDemonstration = CCDemonstration


@dataclass(frozen=True)
class LeaderChoice:
    """Which of two tracks leads, with the evidence.

    Attributes:
        names: The names of tracks A and B.
        spreads: Spread [m] of B's demonstrations in A's frame, and of A's in B's frame.
        ratio: Larger spread over smaller (each at least ``resolution``), >= 1.
        factor: The ratio from which the choice is decided.
        leader: Name of the track whose frame has the smaller spread, or None when undecided
            (``ratio < factor``).
        orientation_spread: RMS geodesic angle [rad] of the relative orientation from its mean
            across demonstrations (the same in both frames), or None if a track is a position.
        n_demos: Number of demonstrations.
    """

    names: tuple[str, str]
    spreads: tuple[float, float]
    ratio: float
    factor: float
    leader: str | None
    orientation_spread: float | None
    n_demos: int

    @property
    def decided(self) -> bool:
        """Whether the ratio reaches the factor."""
        return self.leader is not None

    @property
    def follower(self) -> str | None:
        """The other track's name, or None when undecided."""
        if self.leader is None:
            return None
        return self.names[1] if self.leader == self.names[0] else self.names[0]

    def summary(self) -> str:
        """One line, e.g. "Leader: left hand (spread in its frame 2.1 mm vs 38 mm in the right hand's; ratio 18)"."""
        a, b = self.names
        if self.leader is None:
            return (
                f"Leader: undecided (spread {_mm(self.spreads[0])} in the {a}'s frame vs "
                f"{_mm(self.spreads[1])} in the {b}'s; ratio {_ratio(self.ratio)} < {self.factor:g})"
            )
        first = self.leader == a
        mine, other = (self.spreads[0], self.spreads[1]) if first else (self.spreads[1], self.spreads[0])
        return (
            f"Leader: {self.leader} (spread in its frame {_mm(mine)} vs {_mm(other)} "
            f"in the {self.follower}'s; ratio {_ratio(self.ratio)})"
        )


def _mm(metres: float) -> str:
    """A spread in [mm]: 0.05 mm, 2.3 mm, 162 mm."""
    millimetres = 1000.0 * metres
    return f"{millimetres:.{2 if millimetres < 1.0 else 1 if millimetres < 10.0 else 0}f} mm"


def _ratio(ratio: float) -> str:
    return f"{ratio:.3g}" if ratio < 1000.0 else f"{ratio:.0f}"


def decide_leader(
    demos: Sequence[PairDemonstration],
    names: tuple[str, str] = ("A", "B"),
    factor: float = 2.0,
    n_phases: int = 100,
    resolution: float = 1e-6,
) -> LeaderChoice:
    """Decide which of two tracks leads: the one in whose frame the other varies least.

    Args:
        demos: At least 2 triples ``(t, a, b)``: time stamps t (n_i,) in [s], strictly
            increasing; tracks a and b (n_i, 7) poses or (n_i, 3) positions in the world (at
            least one of them poses), the same widths in every demonstration. Lengths and
            durations may differ between demonstrations.
        names: Names of tracks A and B, used in the result.
        factor: Ratio of the spreads from which the choice is decided, > 1.
        n_phases: Points of the common phase grid on [0, 1], >= 2.
        resolution: Smallest spread [m] the ratio distinguishes (> 0): smaller spreads count as
            this much, so two exactly repeated demonstrations give ratio 1, not 0 / 0.

    Returns:
        The :class:`LeaderChoice` (see the module docstring for the measure).

    Raises:
        DemonstrationError: Fewer than 2 demonstrations, a demonstration not a triple, or time
            stamps not strictly increasing.
        ShapeError: Wrong widths, both tracks positions, widths that change between
            demonstrations, or tracks whose rows do not match t.
        QuaternionError: A quaternion not of unit norm.
        ConfigError: ``names``, ``factor``, ``n_phases`` or ``resolution`` out of range.
    """
    if not isinstance(names, (tuple, list)) or len(names) != 2 or names[0] == names[1]:
        raise ConfigError(f"names must be two different names, got {names!r}")
    factor = positive("factor", factor)
    if factor <= 1.0:
        raise ConfigError(f"factor must be > 1, got {factor!r}")
    n_phases = count("n_phases", n_phases, minimum=2)
    resolution = positive("resolution", resolution)
    a_in_b, b_in_a = [], []
    grid = np.linspace(0.0, 1.0, n_phases)
    widths: tuple[int, int] | None = None
    for i, (t, a, b) in enumerate(_triples(demos)):
        if widths is None:
            widths = (a.shape[1], b.shape[1])
        elif (a.shape[1], b.shape[1]) != widths:
            raise ShapeError(f"demo {i} has track widths {(a.shape[1], b.shape[1])} but demo 0 has {widths}")
        if 3 in widths:  # a position's frame has the world's axes: compare positions only
            a_in_b.append(_resample(t, _in_frame(b, a), grid))
            b_in_a.append(_resample(t, _in_frame(a, b), grid))
        else:
            a_in_b.append(_resample(t, to_leader_frame(b, a), grid))
            b_in_a.append(_resample(t, to_leader_frame(a, b), grid))
    spread_b_in_a, angle = track_spread(np.stack(b_in_a))
    spread_a_in_b, _ = track_spread(np.stack(a_in_b))
    spreads = (spread_b_in_a, spread_a_in_b)
    low, high = sorted(max(s, resolution) for s in spreads)
    ratio = high / low
    leader = None if ratio < factor else names[int(np.argmin(spreads))]
    return LeaderChoice(
        (str(names[0]), str(names[1])), spreads, float(ratio), factor, leader, angle, len(b_in_a)
    )


def track_spread(tracks: npt.ArrayLike) -> tuple[float, float | None]:
    """Spread across demonstrations of time-normalised tracks (the module docstring's measure).

    Args:
        tracks: (N, m, 3) positions [m] or (N, m, 7) unit-quaternion poses of N demonstrations
            at the same m phases.

    Returns:
        The position spread [m] and, for poses, the RMS geodesic angle [rad] of the
        orientations from their chordal mean at each phase (None for positions).

    Raises:
        ShapeError: ``tracks`` not of shape (N, m, 3) or (N, m, 7).
        QuaternionError: A quaternion not of unit norm.
    """
    tracks = finite_array("tracks", tracks, ndim=3)
    if tracks.shape[-1] not in (3, 7):
        raise ShapeError(f"tracks must have shape (N, m, 3) or (N, m, 7), got {tracks.shape}")
    if tracks.shape[-1] == 7:
        quat.check_unit(tracks[..., 3:], "tracks orientation")
    positions = tracks[..., :3]  # (N, m, 3)
    deviation = positions - positions.mean(axis=0)
    spread = float(np.sqrt(np.mean(np.sum(deviation**2, axis=-1))))
    if tracks.shape[-1] != 7:
        return spread, None
    q = tracks[..., 3:]  # (N, m, 4)
    signs = np.where(np.sum(q * q[:1], axis=-1, keepdims=True) < 0.0, -1.0, 1.0)
    mean = quat.normalize(np.sum(signs * q, axis=0))  # (m, 4)
    angles = quat.geodesic_distance(mean[None], q)  # (N, m)
    return spread, float(np.sqrt(np.mean(angles**2)))


def _triples(demos: Sequence[PairDemonstration]) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """Validated (t (n,), a (n, wa), b (n, wb)) with quaternions normalised."""
    if not isinstance(demos, (list, tuple)) or len(demos) < 2:
        size = len(demos) if isinstance(demos, (list, tuple)) else type(demos).__name__
        raise DemonstrationError(f"deciding a leader needs at least 2 demonstrations (t, a, b), got {size}")
    result = []
    for i, demo in enumerate(demos):
        if not isinstance(demo, (list, tuple)) or len(demo) != 3:
            raise DemonstrationError(f"demo {i} must be a (t, a, b) triple, got {demo!r:.80}")
        t = finite_array(f"demo {i} t", demo[0], ndim=1)
        if t.size < 2 or np.any(np.diff(t) <= 0.0):
            raise DemonstrationError(
                f"demo {i} t must hold at least 2 strictly increasing time stamps, got {t[:5]!r:.80}"
            )
        tracks = []
        for name, value in (("a", demo[1]), ("b", demo[2])):
            array = finite_array(f"demo {i} {name}", value)
            if array.ndim != 2 or array.shape[1] not in (3, 7) or len(array) != t.size:
                raise ShapeError(
                    f"demo {i} {name} must have shape ({t.size}, 7) or ({t.size}, 3) to match t, "
                    f"got {array.shape}"
                )
            if array.shape[1] == 7:
                q = quat.check_unit(array[:, 3:], f"demo {i} {name} orientation")
                array = np.hstack([array[:, :3], quat.normalize(q)])
            tracks.append(array)
        if tracks[0].shape[1] == tracks[1].shape[1] == 3:
            raise ShapeError(f"demo {i}: at least one track must be poses (n, 7), got two positions")
        result.append((t, tracks[0], tracks[1]))
    return result


def _in_frame(frame: np.ndarray, other: np.ndarray) -> np.ndarray:
    """(n, 3) positions of ``other`` (n, w) in ``frame`` (n, w), where one of them is a position:
    with ``frame``'s axes if it is a pose, the world's if it is a position."""
    offset = other[:, :3] - frame[:, :3]
    if frame.shape[1] == 3:
        return offset
    return np.einsum("nji,nj->ni", quat.to_matrix(frame[:, 3:]), offset)


def _resample(t: np.ndarray, track: np.ndarray, grid: np.ndarray) -> np.ndarray:
    """(m, w) ``track`` (n, w) at phases ``grid`` (m,) of [0, 1] over t's span: positions
    linearly, orientations by slerp between neighbouring samples."""
    s = (t - t[0]) / (t[-1] - t[0])
    index = np.clip(np.searchsorted(s, grid, side="right") - 1, 0, len(s) - 2)
    alpha = (grid - s[index]) / (s[index + 1] - s[index])  # (m,)
    position = track[index, :3] + alpha[:, None] * (track[index + 1, :3] - track[index, :3])
    if track.shape[1] == 3:
        return position
    q = quat.make_continuous(track[:, 3:])
    return np.hstack([position, quat.normalize(quat.slerp(q[index], q[index + 1], alpha))])
