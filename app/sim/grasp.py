"""A weld-based grasp: the scene's "grasp" weld attaches an object to the hand, then lets it go.

The humanoid's hands have fixed fingers, so nothing in the physics can hold an object. A scene
that should let a skill carry one declares a body-based weld equality named ``grasp`` between
the hand body (``body1``) and the object (``body2``), inactive at start::

    <equality>
      <weld name="grasp" body1="right_hand" body2="cube" relpose="0 0 0 1 0 0 0" active="false"/>
    </equality>

:class:`Grasp` switches it: :meth:`Grasp.attach` turns the weld on when the hand touches the
object (a gap of at most ``reach`` between their collision geoms), with the weld's relative pose
set to the current one so neither body jumps; :meth:`Grasp.release` turns it off. This is not a
simulated gripper: no finger closes and no friction holds the object; the weld does.

``mjModel.eq_data`` of a body-based weld (MuJoCo 4): ``[0:3]`` anchor in body2's frame,
``[3:6]`` the anchor in body1's frame and ``[6:10]`` the orientation (wxyz) of body2 relative to
body1 (together the ``relpose``), ``[10]`` torquescale, ``[11]`` nonzero when ``mj_setConst``
recomputes the relative pose from ``qpos0`` (zeroed here, so it keeps the pose set).
"""

from __future__ import annotations

import mujoco
import numpy as np

from app.sim.scene import Scene, SceneError
from vmp._validate import positive

#: Name of the weld equality a scene declares to let the hand carry an object.
GRASP_EQUALITY = "grasp"
#: Default largest gap [m] between the hand's and the object's collision geoms that grasps.
GRASP_REACH = 0.01


def _collision_geoms(model: mujoco.MjModel, body: int) -> list[int]:
    """Ids of ``body``'s geoms that take part in collisions (contype or conaffinity set)."""
    return [
        g
        for g in range(model.ngeom)
        if model.geom_bodyid[g] == body and (model.geom_contype[g] or model.geom_conaffinity[g])
    ]


class Grasp:
    """The "grasp" weld of a scene, switched on when the hand touches the object.

    Args:
        scene: Loaded scene whose model has a body-based weld named :data:`GRASP_EQUALITY`.
        reach: Largest gap [m] (>= 0) between the hand's and the object's collision geoms at
            which :meth:`attach` grasps.

    Raises:
        ConfigError: ``reach`` is negative or not finite.
        SceneError: The scene's "grasp" equality is not a body-based weld (naming what it is).
    """

    def __init__(self, scene: Scene, reach: float = GRASP_REACH) -> None:
        model = scene.model
        self.scene, self.reach = scene, positive("grasp reach", reach, allow_zero=True)
        self.equality = model.equality(GRASP_EQUALITY).id
        kind = mujoco.mjtEq(model.eq_type[self.equality])
        if kind != mujoco.mjtEq.mjEQ_WELD or model.eq_objtype[self.equality] != mujoco.mjtObj.mjOBJ_BODY:
            raise SceneError(
                f"the scene's {GRASP_EQUALITY!r} equality must be a body-based weld, "
                f"it is a {kind.name} between {mujoco.mjtObj(model.eq_objtype[self.equality]).name}s"
            )
        self.hand = int(model.eq_obj1id[self.equality])
        self.held_body = int(model.eq_obj2id[self.equality])
        self._pairs = [
            (a, b)
            for a in _collision_geoms(model, self.hand)
            for b in _collision_geoms(model, self.held_body)
        ]

    @classmethod
    def of(cls, scene: Scene, arm: str, reach: float = GRASP_REACH) -> Grasp | None:
        """The grasp of ``arm``'s hand in ``scene``, or None if the scene has no "grasp" weld or
        its weld holds another body than the one carrying ``arm``'s end-effector site."""
        model = scene.model
        if mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_EQUALITY, GRASP_EQUALITY) < 0:
            return None
        grasp = cls(scene, reach)
        return grasp if model.site_bodyid[scene.arm(arm).site] == grasp.hand else None

    @property
    def holding(self) -> bool:
        """Whether the weld is on."""
        return bool(self.scene.data.eq_active[self.equality])

    def gap(self) -> float:
        """Smallest distance [m] between the hand's and the object's collision geoms (< 0: overlap)."""
        model, data = self.scene.model, self.scene.data
        limit = self.reach + 1.0  # distances beyond this are not needed exactly
        return min(mujoco.mj_geomDistance(model, data, a, b, limit, None) for a, b in self._pairs)

    def attach(self) -> bool:
        """Weld the object to the hand in their current relative pose if the hand touches it.

        Returns:
            Whether the object is held now.
        """
        if self.holding:
            return True
        model, data = self.scene.model, self.scene.data
        mujoco.mj_kinematics(model, data)  # poses of the current qpos (mj_step leaves them one step old)
        if self.gap() > self.reach:
            return False
        eq = model.eq_data[self.equality]
        hand_quat, object_quat, relative = np.empty(4), np.empty(4), np.empty(4)
        mujoco.mju_mat2Quat(hand_quat, data.xmat[self.hand])
        mujoco.mju_mat2Quat(object_quat, data.xmat[self.held_body])
        mujoco.mju_negQuat(hand_quat, hand_quat)
        mujoco.mju_mulQuat(relative, hand_quat, object_quat)  # body2 relative to body1
        offset = data.xpos[self.held_body] - data.xpos[self.hand]  # (3,) world
        eq[0:3] = 0.0  # the anchor at the object's origin
        eq[3:6] = data.xmat[self.hand].reshape(3, 3).T @ offset  # the same point in the hand's frame
        eq[6:10] = relative
        eq[11] = 0.0
        data.eq_active[self.equality] = 1
        return True

    def release(self) -> None:
        """Let the object go (the weld off)."""
        self.scene.data.eq_active[self.equality] = 0
