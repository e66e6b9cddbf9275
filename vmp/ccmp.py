"""The Coordinate Change Movement Primitive, CC-MP (thesis sec. 5.1, eq. 5.1-5.2).

The follower's demonstration is expressed in the leader's (time-varying) frame,
y_L^f = T(y_G^l)^-1 y_G^f (eq. 5.1), and learned there by an ordinary primitive. At execution
the local motion is mapped back with the leader's *current* pose, y_G^f = T(y_G^l) y_L^f
(eq. 5.2), so the follower adapts to any leader motion without changing a parameter. The
thesis writes T for the world-to-leader map; here T(pose) is the leader's frame itself
(local to world), so eq. 5.1 uses its inverse.

A pose is [x, y, z, qw, qx, qy, qz] (position in [m], unit quaternion in (w, x, y, z) order);
a leader is always a pose. A follower is a pose (7 numbers, learned by a
:class:`~vmp.taskspace.TaskSpaceVMP`) or a position (3 numbers, learned by a 3-D
:class:`~vmp.vmp.VMP` or a :class:`~vmp.periodic.PeriodicVMP`).

Chains (a leader that is the follower of another, as the thesis's wiping hierarchy): a link's
:meth:`CoordinateChangeMP.frame` is the pose its own followers are expressed in. A pose
follower's frame is its world pose; a position follower's frame is its world position with its
leader's axes (the follower moves in the leader's frame, so it carries that frame's
orientation). :func:`chain_world` evaluates a whole chain from the root's pose.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from vmp import quaternion as quat
from vmp._validate import finite_array
from vmp.exceptions import ConfigError, DemonstrationError, ShapeError
from vmp.periodic import PeriodicVMP
from vmp.taskspace import TaskSpaceVMP
from vmp.vmp import VMP

Follower = VMP | TaskSpaceVMP | PeriodicVMP
#: A CC-MP demonstration: t (n,) in [s], leader poses (n, 7), follower poses (n, 7) or positions (n, 3).
CCDemonstration = tuple[npt.ArrayLike, npt.ArrayLike, npt.ArrayLike]


def _poses(name: str, value: npt.ArrayLike, widths: tuple[int, ...]) -> np.ndarray:
    """``value`` as a (w,) or (n, w) float array with w in ``widths``; quaternions normalised.

    Raises:
        ShapeError: Wrong dimension count or width.
        QuaternionError: A quaternion (w = 7) is not of unit norm within 1e-6.
        NonFiniteError: NaN or infinite entries.
    """
    array = finite_array(name, value)
    if array.ndim not in (1, 2) or array.shape[-1] not in widths:
        allowed = " or ".join(f"({w},) or (n, {w})" for w in widths)
        raise ShapeError(f"{name} must have shape {allowed}, got {array.shape}")
    if array.shape[-1] == 7:
        q = quat.normalize(quat.check_unit(array[..., 3:], f"{name} orientation"))
        array = np.concatenate([array[..., :3], q], axis=-1)
    return array


def _matching(leader: np.ndarray, other: np.ndarray, other_name: str) -> None:
    """Raise ShapeError unless the two arrays' lengths broadcast (equal, or one of them single)."""
    if (
        leader.ndim == 2
        and other.ndim == 2
        and len(leader) != len(other)
        and 1 not in (len(leader), len(other))
    ):
        raise ShapeError(f"leader poses have {len(leader)} rows but {other_name} has {len(other)}")


def to_leader_frame(leader_poses: npt.ArrayLike, follower: npt.ArrayLike) -> np.ndarray:
    """Express follower poses or positions in the leader's frame (eq. 5.1).

    p_L = R_l^T (p_G - p_l) and q_L = q_l^-1 * q_G.

    Args:
        leader_poses: (7,) or (n, 7) leader poses in the world.
        follower: (7,) or (n, 7) follower poses, or (3,) or (n, 3) follower positions, in the
            world. A single leader pose applies to every row, and a single follower row to
            every leader pose.

    Returns:
        (n, 7) or (n, 3) local poses or positions ((7,) or (3,) when both inputs are single).

    Raises:
        ShapeError: Wrong shapes or mismatched lengths.
        QuaternionError: A quaternion is not of unit norm.
    """
    leader = _poses("leader poses", leader_poses, (7,))
    world = _poses("follower", follower, (3, 7))
    _matching(leader, world, "follower")
    rotation = quat.to_matrix(leader[..., 3:])
    position = np.einsum("...ji,...j->...i", rotation, world[..., :3] - leader[..., :3])
    if world.shape[-1] == 3:
        return position
    return np.concatenate([position, quat.multiply(quat.conjugate(leader[..., 3:]), world[..., 3:])], axis=-1)


def to_world(leader_pose: npt.ArrayLike, local: npt.ArrayLike) -> np.ndarray:
    """Map local follower poses or positions back to the world with the leader's pose (eq. 5.2).

    p_G = p_l + R_l p_L and q_G = q_l * q_L.

    Args:
        leader_pose: (7,) or (n, 7) leader poses in the world.
        local: (7,) or (n, 7) poses, or (3,) or (n, 3) positions, in the leader's frame.

    Returns:
        (n, 7) or (n, 3) world poses or positions ((7,) or (3,) when both inputs are single).

    Raises:
        ShapeError: Wrong shapes or mismatched lengths.
        QuaternionError: A quaternion is not of unit norm.
    """
    leader = _poses("leader pose", leader_pose, (7,))
    follower = _poses("local", local, (3, 7))
    _matching(leader, follower, "local")
    position = leader[..., :3] + np.einsum(
        "...ij,...j->...i", quat.to_matrix(leader[..., 3:]), follower[..., :3]
    )
    if follower.shape[-1] == 3:
        return position
    return np.concatenate([position, quat.multiply(leader[..., 3:], follower[..., 3:])], axis=-1)


class CoordinateChangeMP:
    """A follower primitive learned in its leader's frame (thesis sec. 5.1).

    Args:
        follower: The (unfitted or fitted) primitive of the local motion: a
            :class:`~vmp.taskspace.TaskSpaceVMP` (poses), a 3-D :class:`~vmp.vmp.VMP` or a
            :class:`~vmp.periodic.PeriodicVMP` (positions). Its phase is the CC-MP's phase: in
            [0, 1] from 1 to 0 for the discrete ones, an angle in [rad] for the periodic one.
            Via-points, duration, period etc. are set on ``follower`` itself, in the leader's frame.

    Raises:
        ConfigError: ``follower`` is none of these, or a VMP with other than 3 dimensions.

    Example:
        >>> ccmp = CoordinateChangeMP(TaskSpaceVMP(30)).fit([(t, leader_demo, follower_demo)])
        >>> for t_now in control_times:  # one control step
        ...     x = ccmp.phase(t_now)
        ...     target = ccmp.world(x, leader_pose_now)[0]  # (7,) follower pose in the world
    """

    def __init__(self, follower: Follower) -> None:
        if not isinstance(follower, (VMP, TaskSpaceVMP, PeriodicVMP)):
            raise ConfigError(
                f"follower must be a TaskSpaceVMP, a 3-D VMP or a PeriodicVMP, got {type(follower).__name__}"
            )
        if isinstance(follower, VMP) and follower.n_dims != 3:
            raise ConfigError(f"a VMP follower must have 3 dimensions (a position), got {follower.n_dims}")
        self.follower = follower

    @property
    def width(self) -> int:
        """Numbers per follower sample: 7 (pose) or 3 (position)."""
        return 7 if isinstance(self.follower, TaskSpaceVMP) else 3

    def local_demos(self, demos: Sequence[CCDemonstration]) -> list[tuple[np.ndarray, np.ndarray]]:
        """The follower demonstrations in the leader's frame (eq. 5.1), ready for ``follower.fit``.

        Use it to fit the follower with its own options, e.g. ``PeriodicVMP.fit(..., period=2.0)``.

        Args:
            demos: Non-empty list of ``(t, leader_poses, follower)`` triples: t (n,) in [s],
                leader poses (n, 7), follower poses (n, 7) for a TaskSpaceVMP or positions
                (n, 3) otherwise, all in the world.

        Returns:
            List of ``(t, local)`` pairs, local (n, 7) or (n, 3).

        Raises:
            DemonstrationError: Not a non-empty list of triples.
            ShapeError: Wrong shapes or mismatched lengths.
            QuaternionError: A quaternion is not of unit norm.
        """
        if not isinstance(demos, (list, tuple)) or not demos:
            raise DemonstrationError(
                f"demos must be a non-empty list of (t, leader, follower) triples, got {demos!r:.80}"
            )
        result = []
        for i, demo in enumerate(demos):
            if not isinstance(demo, (list, tuple)) or len(demo) != 3:
                raise DemonstrationError(
                    f"demo {i} must be a (t, leader_poses, follower) triple, got {demo!r:.80}"
                )
            t = finite_array(f"demo {i} t", demo[0], ndim=1)
            leader = _poses(f"demo {i} leader poses", demo[1], (7,))
            follower = _poses(f"demo {i} follower", demo[2], (self.width,))
            for name, array in (("leader poses", leader), ("follower", follower)):
                if array.ndim != 2 or len(array) != t.size:
                    raise ShapeError(
                        f"demo {i} {name} must have shape ({t.size}, {array.shape[-1]}) to match t, got {array.shape}"
                    )
            result.append((t, to_leader_frame(leader, follower)))
        return result

    def fit(self, demos: Sequence[CCDemonstration]) -> CoordinateChangeMP:
        """Learn the follower in the leader's frame; see :meth:`local_demos` for ``demos``.

        Returns:
            self (the follower is fitted with its default options).
        """
        self.follower.fit(self.local_demos(demos))
        return self

    def phase(self, t: npt.ArrayLike) -> np.ndarray:
        """(n,) follower phases at times t (n,) in [s] since the start of the motion."""
        if isinstance(self.follower, PeriodicVMP):
            return self.follower.phase(t)
        clock = (
            self.follower.position.phase if isinstance(self.follower, TaskSpaceVMP) else self.follower.phase
        )
        return clock.phase(t)

    def local(self, x: npt.ArrayLike) -> np.ndarray:
        """(n, 7) or (n, 3) learned mean of the follower in the leader's frame at phases x (n,)."""
        return self.follower.mean(x)

    def world(self, x: npt.ArrayLike, leader_pose: npt.ArrayLike) -> np.ndarray:
        """The follower in the world given the leader's current pose (eq. 5.2).

        Args:
            x: (n,) follower phases (or a scalar).
            leader_pose: (7,) current leader pose, or (n, 7) one per phase.

        Returns:
            (n, 7) poses or (n, 3) positions in the world.
        """
        return to_world(leader_pose, self.local(x))

    def frame(self, x: npt.ArrayLike, leader_pose: npt.ArrayLike) -> np.ndarray:
        """(n, 7) poses of the frame this link's own followers are expressed in.

        A pose follower's world pose, or a position follower's world position with the
        leader's orientation.
        """
        return self._as_frame(self.world(x, leader_pose), _poses("leader pose", leader_pose, (7,)))

    def _as_frame(self, world: np.ndarray, leader: np.ndarray) -> np.ndarray:
        """(n, 7) frame poses of this link's world outputs (n, width) under validated leader poses."""
        if self.width == 7:
            return world
        return np.concatenate([world, np.broadcast_to(leader[..., 3:], (len(world), 4))], axis=-1)


def chain_world(
    chain: Sequence[CoordinateChangeMP], x: Sequence[npt.ArrayLike], root_pose: npt.ArrayLike
) -> list[np.ndarray]:
    """World outputs of a leader-follower chain: link 0 follows the root, link i follows link i-1.

    Args:
        chain: The links, from the one that follows the root to the last follower.
        x: Phases of each link, (n,) or scalars, one entry per link (links may run on
            different phases, e.g. a discrete leader and a periodic follower).
        root_pose: (7,) or (n, 7) pose of the root leader in the world (uncontrolled, e.g. a
            human or a tracked surface).

    Returns:
        One (n, 7) or (n, 3) array per link: its world poses or positions.

    Raises:
        ConfigError: ``chain`` is empty or ``x`` has another number of entries.
    """
    if len(chain) == 0 or len(x) != len(chain):
        raise ConfigError(
            f"need one phase array per link of a non-empty chain, got {len(x)} for {len(chain)} links"
        )
    outputs, leader = [], _poses("root pose", root_pose, (7,))
    for link, phase in zip(chain, x, strict=True):
        world = link.world(phase, leader)
        outputs.append(world)
        leader = link._as_frame(world, leader)
    return outputs
