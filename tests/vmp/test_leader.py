"""Deciding the leader (thesis sec. 6.2.3) on generated demonstrations whose answer is known."""

from __future__ import annotations

import numpy as np
import pytest

from vmp import quaternion as quat
from vmp.ccmp import to_leader_frame, to_world
from vmp.datasets.leader_follower import bimanual_demos, board_wiping_demos, rigid_demos
from vmp.exceptions import ConfigError, DemonstrationError, QuaternionError, ShapeError
from vmp.leader import decide_leader, track_spread

Z90 = quat.exp([0.0, 0.0, np.pi / 2])


def swapped(demos):
    return [(t, b, a) for t, a, b in demos]


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_bimanual_leader_is_the_left_hand_and_swapping_swaps_it(seed):
    data = bimanual_demos(6, rng=seed)
    choice = decide_leader(data.demos, data.names)
    assert choice.leader == data.leader == "left hand"
    assert choice.follower == "right hand"
    assert choice.spreads[0] < 0.005  # the right hand in the left's frame: the noise, about 2 mm
    assert choice.spreads[1] > 0.05  # the left hand in the right's: the wrist angle on a 40 cm lever
    assert choice.ratio > 10.0
    back = decide_leader(swapped(data.demos), data.names[::-1])
    assert back.leader == "left hand"
    assert back.spreads == pytest.approx(choice.spreads[::-1])
    assert back.ratio == pytest.approx(choice.ratio)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_board_wiping_leader_is_the_board(seed):
    data = board_wiping_demos(6, rng=seed)
    assert data.demos[0][1].shape[1] == 3  # the hand is a position track
    choice = decide_leader(data.demos, data.names)
    assert choice.leader == data.leader == "board"
    assert choice.spreads[1] < 0.005 < 0.015 < choice.spreads[0]
    assert choice.ratio > 5.0
    assert choice.orientation_spread is None  # a position track: orientations never compared


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_rigidly_attached_poses_are_undecided(seed):
    data = rigid_demos(6, rng=seed)
    choice = decide_leader(data.demos, data.names)
    assert choice.leader is None and not choice.decided and choice.follower is None
    assert choice.ratio == pytest.approx(1.0, abs=0.3)
    assert "undecided" in choice.summary()


@pytest.mark.parametrize("noise", [0.0, 0.002, 0.004])
def test_the_choice_survives_noise(noise):
    bimanual = bimanual_demos(5, rng=7, noise=noise, angle_noise=3.0 * noise)
    wiping = board_wiping_demos(5, rng=7, noise=noise, angle_noise=3.0 * noise)
    assert decide_leader(bimanual.demos, bimanual.names).leader == "left hand"
    assert decide_leader(wiping.demos, wiping.names).leader == "board"


def test_spreads_against_a_hand_computation():
    """Two demos of three samples, on the grid's phases 0, 1/2, 1 although their durations differ.

    B sits 10 cm along A's x in both; in demo 2 A is moved and turned 90 deg about z, and B is
    turned 90 deg about z relative to A. B in A's frame: (0.1, 0, 0) twice, spread 0. A in B's
    frame: (-0.1, 0, 0) and Rz(-90 deg) (-0.1, 0, 0) = (0, 0.1, 0), 0.1 sqrt(2) apart, so the
    population variance is (0.1 sqrt(2) / 2)^2 at every phase: spread 0.1 / sqrt(2). Relative
    orientations 0 and 90 deg: 45 deg from their mean each.
    """
    identity = np.array([1.0, 0.0, 0.0, 0.0])
    a1 = np.tile(np.concatenate([[0.0, 0.0, 0.0], identity]), (3, 1))
    b1 = np.tile(np.concatenate([[0.1, 0.0, 0.0], identity]), (3, 1))
    a2 = np.tile(np.concatenate([[1.0, 0.0, 0.0], Z90]), (3, 1))
    b2 = np.tile(np.concatenate([[1.0, 0.1, 0.0], quat.multiply(Z90, Z90)]), (3, 1))
    demos = [(np.array([0.0, 1.0, 2.0]), a1, b1), (np.array([0.0, 2.0, 4.0]), a2, b2)]
    choice = decide_leader(demos, ("A", "B"), n_phases=3)
    assert choice.spreads[0] == pytest.approx(0.0, abs=1e-12)
    assert choice.spreads[1] == pytest.approx(0.1 / np.sqrt(2.0), rel=1e-12)
    assert choice.orientation_spread == pytest.approx(np.pi / 4.0, rel=1e-9)
    assert choice.ratio == pytest.approx(0.1 / np.sqrt(2.0) / 1e-6, rel=1e-9)  # 0 counts as the resolution
    assert choice.leader == "A" and choice.n_demos == 2
    assert choice.summary() == "Leader: A (spread in its frame 0.00 mm vs 71 mm in the B's; ratio 70711)"


def test_position_spread_between_samples_and_population_variance():
    """B a position moving along x at 1 m per unit phase in A's (identity) frame, one demo 2 cm
    ahead of the other, sampled at different times: spread 1 cm (half the distance) at every
    phase, also between the samples; A in B's world-axes frame likewise."""
    identity = np.array([1.0, 0.0, 0.0, 0.0])
    demos = []
    for offset, t in ((0.0, np.linspace(0.0, 2.0, 7)), (0.02, np.linspace(0.0, 3.0, 11))):
        s = t / t[-1]
        b = np.column_stack([s + offset, np.zeros_like(s), np.zeros_like(s)])
        demos.append((t, np.tile(np.concatenate([np.zeros(3), identity]), (len(t), 1)), b))
    choice = decide_leader(demos, n_phases=50)
    assert choice.spreads == pytest.approx((0.01, 0.01), rel=1e-9)
    assert choice.ratio == pytest.approx(1.0) and choice.leader is None


def test_relative_orientation_spread_is_the_same_in_both_frames():
    data = bimanual_demos(4, rng=3)
    grid_spreads = []
    for frame, other in ((1, 2), (2, 1)):
        tracks = [to_leader_frame(demo[frame], demo[other])[:100] for demo in data.demos]
        grid_spreads.append(track_spread(np.stack(tracks))[1])
    assert grid_spreads[0] == pytest.approx(grid_spreads[1], rel=1e-9)


@pytest.mark.parametrize("seed", [0, 1])
def test_moving_each_demonstration_rigidly_in_the_world_changes_nothing(seed):
    """Only the relative tracks count: each demonstration carried by its own rigid transform of
    the world gives the same spreads."""
    rng = np.random.default_rng(seed)
    data = bimanual_demos(4, rng=seed)
    moved = []
    for t, a, b in data.demos:
        carrier = np.concatenate([rng.uniform(-1.0, 1.0, 3), quat.exp(rng.uniform(-2.0, 2.0, 3))])
        moved.append((t, to_world(carrier, a), to_world(carrier, b)))
    before, after = decide_leader(data.demos, data.names), decide_leader(moved, data.names)
    assert after.spreads == pytest.approx(before.spreads, rel=1e-9)
    assert after.orientation_spread == pytest.approx(before.orientation_spread, rel=1e-9)


def test_track_spread_checks_its_input():
    with pytest.raises(
        ShapeError, match=r"tracks must have shape \(N, m, 3\) or \(N, m, 7\), got \(2, 5, 4\)"
    ):
        track_spread(np.zeros((2, 5, 4)))
    with pytest.raises(ShapeError, match="tracks must have 3 dimension"):
        track_spread(np.zeros((5, 3)))


def test_repeated_identical_demonstrations_give_ratio_one():
    data = bimanual_demos(1, rng=0, noise=0.0, angle_noise=0.0)
    choice = decide_leader(data.demos * 3, data.names)
    assert choice.spreads == pytest.approx((0.0, 0.0), abs=1e-12)
    assert choice.ratio == 1.0 and choice.leader is None


def _demo(n=5, a_width=7, b_width=7):
    t = np.linspace(0.0, 1.0, n)
    pose = np.array([0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0])
    return t, np.tile(pose[:a_width], (n, 1)), np.tile(pose[:b_width], (n, 1))


@pytest.mark.parametrize(
    ("demos", "error", "match"),
    [
        ([_demo()], DemonstrationError, "at least 2 demonstrations.*got 1"),
        ("demos", DemonstrationError, "at least 2 demonstrations.*got str"),
        ([_demo(), _demo()[:2]], DemonstrationError, r"demo 1 must be a \(t, a, b\) triple"),
        ([_demo(), _demo(4)[:1] + _demo(5)[1:]], ShapeError, r"demo 1 a must have shape \(4, 7\)"),
        ([_demo(), _demo(b_width=6)], ShapeError, r"demo 1 b must have shape \(5, 7\) or \(5, 3\).*\(5, 6\)"),
        (
            [_demo(), _demo(b_width=3)],
            ShapeError,
            r"demo 1 has track widths \(7, 3\) but demo 0 has \(7, 7\)",
        ),
        ([_demo(a_width=3, b_width=3)] * 2, ShapeError, "at least one track must be poses"),
        ([_demo(), (np.zeros(5), *_demo()[1:])], DemonstrationError, "demo 1 t must hold .* increasing"),
    ],
)
def test_bad_demonstrations_raise(demos, error, match):
    with pytest.raises(error, match=match):
        decide_leader(demos)


def test_a_non_unit_quaternion_is_named():
    t, a, b = _demo()
    b = b.copy()
    b[2, 3:] = [0.9, 0.0, 0.0, 0.0]
    with pytest.raises(
        QuaternionError, match=r"demo 1 b orientation must be a unit quaternion.*0\.9 at index \(2,\)"
    ):
        decide_leader([_demo(), (t, a, b)])


@pytest.mark.parametrize(
    ("options", "match"),
    [
        ({"factor": 1.0}, "factor must be > 1, got 1.0"),
        ({"names": ("hand", "hand")}, "names must be two different names"),
        ({"n_phases": 1}, "n_phases must be an integer >= 2, got 1"),
        ({"resolution": 0.0}, "resolution must be finite and > 0, got 0.0"),
    ],
)
def test_bad_options_raise(options, match):
    with pytest.raises(ConfigError, match=match):
        decide_leader([_demo(), _demo()], **options)
