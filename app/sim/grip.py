"""A person's hand gripping a robot body and pulling it: a spring-damper capped at a person's force.

:func:`grip_force` is the force of such a grip; :class:`HandGrip` applies it live, every control
tick, through ``data.xfrc_applied`` while a user drags the studio's push tool (the person's
hand), and lets go when the drag ends. Because the force is a spring towards where the person's
hand is, not a constant, a limp (compliant) arm follows the hand and stops there instead of
being thrown: the displacement is bounded by how far the hand moves.

Numbers (a person's push, not a robot's): at most :data:`PERSON_FORCE` = 40 N, a firm one-handed
push of a person standing beside the robot and five times the wiping force (8 N), so the force
controller cannot mistake it for wiping; the studio's push tool moves at most :data:`PERSON_REACH`
= 10 cm from where the grip starts, about a hand's width, so a drag reads as a push of the hand
rather than a throw. The spring (:data:`GRIP_STIFFNESS` = 400 N/m) reaches the cap at that
reach; :data:`GRIP_DAMPING` = 30 N s/m keeps a limp arm from oscillating around the hand
(critically damped for about 0.6 kg, the hand and wrist).
"""

from __future__ import annotations

import mujoco
import numpy as np
import numpy.typing as npt

from app.sim.scene import Scene, SceneError
from vmp._validate import vector

#: Largest force of a person's push [N].
PERSON_FORCE = 40.0
#: Largest displacement [m] of the person's hand from where the grip starts.
PERSON_REACH = 0.10
#: Spring [N/m] and damping [N s/m] of the grip.
GRIP_STIFFNESS, GRIP_DAMPING = PERSON_FORCE / PERSON_REACH, 30.0


def grip_force(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    body: int,
    hand: np.ndarray,
    stiffness: float = GRIP_STIFFNESS,
    damping: float = GRIP_DAMPING,
    max_force: float = PERSON_FORCE,
) -> np.ndarray:
    """(3,) world force [N] on ``body``'s centre of mass from a hand at ``hand`` (3,) [m]:
    ``stiffness (hand - com) - damping v_com``, its magnitude capped at ``max_force``."""
    velocity = np.zeros(6)  # (angular, linear) at the body's centre of mass, world frame
    mujoco.mj_objectVelocity(model, data, mujoco.mjtObj.mjOBJ_BODY, body, velocity, 0)
    force = stiffness * (hand - data.xipos[body]) - damping * velocity[3:]
    magnitude = float(np.linalg.norm(force))
    if magnitude > max_force:
        force *= max_force / magnitude
    return force


def bounded_reach(displacement: npt.ArrayLike) -> np.ndarray:
    """(3,) ``displacement`` [m] shortened to at most :data:`PERSON_REACH`, direction kept."""
    offset = np.array(displacement, dtype=float)
    distance = float(np.linalg.norm(offset))
    return offset * (PERSON_REACH / distance) if distance > PERSON_REACH else offset


class HandGrip:
    """The studio's push tool on ``body``: a person's hand held at a point, applied every tick.

    Not thread-safe: the loop's thread calls every method (other threads go through the loop).

    Args:
        scene: The scene whose ``data.xfrc_applied`` the grip writes.
        body: The body gripped (the wiping hand).

    Raises:
        SceneError: The scene has no such body.
    """

    def __init__(self, scene: Scene, body: str = "right_hand") -> None:
        self.scene = scene
        self.body = mujoco.mj_name2id(scene.model, mujoco.mjtObj.mjOBJ_BODY, body)
        if self.body < 0:
            raise SceneError(f"no body named {body!r} in the scene to grip")
        self._start: np.ndarray | None = None
        self._hand: np.ndarray | None = None
        self.force = np.zeros(3)

    @property
    def holding(self) -> bool:
        """Whether the person's hand grips the body."""
        return self._hand is not None

    def hold(self, displacement: npt.ArrayLike) -> None:
        """Grip (or keep gripping) with the person's hand ``displacement`` (3,) [m, world] from
        where the grip started (the body's centre of mass at the first call after a release);
        a displacement longer than :data:`PERSON_REACH` is shortened to it."""
        offset = vector("grip displacement", displacement, 3)
        if self._start is None:
            self._start = self.scene.data.xipos[self.body].copy()
        self._hand = self._start + bounded_reach(offset)

    def release(self) -> None:
        """Let go: no force from the next tick on."""
        self._start = self._hand = None

    def apply(self) -> np.ndarray:
        """Write this tick's grip force into ``xfrc_applied`` (zero once released); returns it (3,) [N]."""
        data = self.scene.data
        if self._hand is None:
            if np.any(self.force):
                data.xfrc_applied[self.body, :3] = 0.0
                self.force = np.zeros(3)
            return self.force
        self.force = grip_force(self.scene.model, data, self.body, self._hand)
        data.xfrc_applied[self.body, :3] = self.force
        return self.force
