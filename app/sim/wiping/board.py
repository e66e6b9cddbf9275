"""The wiping task in the sim: board pose, the stroke learned in the board's frame, the tool's contact force.

Pattern (thesis sec. 5.1.1 and CC-MP, eq. 5.1-5.2). A seeded human-like demonstration
(:func:`vmp.datasets.wiping.wiping_demo`, an elliptic "circle" stroke of 7 cm by 4.9 cm with a
2 s period and a slowly drifting centre) is generated on the board's plane in the world,
expressed in the board's frame with :func:`vmp.ccmp.to_leader_frame` (the board is the leader),
split by :func:`vmp.wiping.decompose` into its discrete drift and one averaged period, and the
period is learned by a 2-D :class:`~vmp.periodic.PeriodicVMP` over the board's (x, y). The drift
is dropped: the stroke is anchored at a chosen centre on the board. At execution the local
stroke is mapped back with the board's *current* pose (:func:`vmp.ccmp.to_world`), so the
pattern follows a board that moves or tilts (mocap).

Board placement. The scene's default board pose (flat, top face at z = 0.86 m, 0.34 m below the
shoulders) asks for a tool pointing straight down at the edge of this arm's workspace: the
wrist pitch limit (1.2 rad) leaves mink's IK 3-15 cm short of most such poses (measured from
home), and at 30 degrees of tilt the wrist still sits on its limit. The task therefore places
the mocap board inclined by 45 degrees towards the robot, lower and nearer (:data:`BOARD_POSE`),
like the thesis's inclined wiping surface (fig. 5.12): every target of the stroke is then
reachable with the tool normal to the board, with 0.25 rad of joint margin.

Frames. Board frame = the mocap body ``wiping_board``: z is the surface normal, the top face at
z = +0.01 m (the box's half thickness). The tool is the sponge welded to the right hand; its
axis is the hand site's z axis and its face lies :attr:`WipingBoard.tool_length` (0.05 m) beyond
the site along it. The nominal tool orientation in the board frame is a half turn about x
(tool z = -board z, tool x = board x).

Contact force. The force the board exerts on the sponge, summed over all their contacts
(``mujoco.mj_contactForce``), expressed in the board frame: component z is the normal force
(positive when pressing), x and y the friction. This is the tool-surface interaction a wrist
F/T sensor would see after removing the hand's weight and inertia; measured from the contacts
it carries no sensor offset.
"""

from __future__ import annotations

import mujoco
import numpy as np
import numpy.typing as npt

from app.sim.scene import Scene
from vmp import quaternion as quat
from vmp.ccmp import to_leader_frame, to_world

#: Default board pose [x, y, z in m, qw, qx, qy, qz]: tilted 45 degrees about world y so that its
#: normal leans towards the robot, its centre (the stroke's) 0.5 m ahead of the right shoulder.
BOARD_POSE = np.concatenate([[0.50, -0.30, 0.72], quat.exp([0.0, -np.pi / 4.0, 0.0])])
#: Nominal tool orientation in the board frame (tool axis against the board normal).
TOOL_IN_BOARD = np.array([0.0, 1.0, 0.0, 0.0])
#: Height of the board's top face in its own frame [m].
SURFACE_Z = 0.01
BOARD_POSE.setflags(write=False)
TOOL_IN_BOARD.setflags(write=False)
BOARD_BODY, BOARD_GEOM, TOOL_GEOM, GRASP = "wiping_board", "wiping_board_geom", "sponge_geom", "sponge_grasp"


def pose_rotation(pose: npt.ArrayLike) -> np.ndarray:
    """(3, 3) rotation matrix of a pose (7,) [x, y, z, qw, qx, qy, qz]."""
    return quat.to_matrix(np.asarray(pose, dtype=float)[3:])


class WipingBoard:
    """The wiping scene's board, tool and contact: geometry and measurements.

    Args:
        scene: The loaded ``wiping`` scene (or one with the same board and sponge names).
        arm: Arm holding the sponge.
    """

    def __init__(self, scene: Scene, arm: str = "right") -> None:
        self.scene, self.arm = scene, arm
        model, data = scene.model, scene.data
        self.site = scene.arm(arm).site
        body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, BOARD_BODY)
        self.board_mocap = int(model.body_mocapid[body])
        self.board_geom = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, BOARD_GEOM)
        self.tool_geom = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, TOOL_GEOM)
        self.tool_body = int(model.geom_bodyid[self.tool_geom])
        self.grasp = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_EQUALITY, GRASP)
        mujoco.mj_forward(model, data)
        rotation = data.site_xmat[self.site].reshape(3, 3)
        in_site = rotation.T @ (data.geom_xpos[self.tool_geom] - data.site_xpos[self.site])
        #: Distance [m] from the hand site to the sponge's face along the tool axis.
        self.tool_length = float(in_site[2] + model.geom_size[self.tool_geom, 2])

    def board_pose(self) -> np.ndarray:
        """(7,) current board pose in the world (the mocap body's)."""
        data = self.scene.data
        return np.concatenate([data.mocap_pos[self.board_mocap], data.mocap_quat[self.board_mocap]])

    def set_board_pose(self, pose: npt.ArrayLike) -> None:
        """Move the mocap board to (7,) ``pose``; takes effect at the next physics step."""
        pose = np.asarray(pose, dtype=float)
        self.scene.data.mocap_pos[self.board_mocap] = pose[:3]
        self.scene.data.mocap_quat[self.board_mocap] = quat.normalize(pose[3:])

    def site_target(self, stroke_xy: npt.ArrayLike, offset: float, board_pose: npt.ArrayLike) -> np.ndarray:
        """(3,) world position of the hand site that puts the sponge face at ``stroke_xy``, ``offset`` deep.

        Args:
            stroke_xy: Board (x, y) [m].
            offset: Commanded depth of the face below the board's surface [m] (the force PID's).
            board_pose: (7,) board pose.
        """
        x, y = np.asarray(stroke_xy, dtype=float)
        return to_world(board_pose, np.array([x, y, SURFACE_Z + self.tool_length - offset]))

    def hand_local(self, board_pose: npt.ArrayLike) -> np.ndarray:
        """(3,) hand-site position in the board frame [m]."""
        return to_leader_frame(board_pose, self.scene.data.site_xpos[self.site].copy())

    def contact_force(self, board_pose: npt.ArrayLike) -> np.ndarray:
        """(3,) force [N] of the board on the sponge in the board frame (z: normal, pressing > 0)."""
        model, data = self.scene.model, self.scene.data
        total, wrench = np.zeros(3), np.zeros(6)
        pair = {self.board_geom, self.tool_geom}
        for i in range(data.ncon):
            contact = data.contact[i]
            if {int(contact.geom1), int(contact.geom2)} != pair:
                continue
            mujoco.mj_contactForce(model, data, i, wrench)
            force = contact.frame.reshape(3, 3).T @ wrench[:3]  # on geom2, along the normal 1 -> 2
            total += force if contact.geom2 == self.tool_geom else -force
        return pose_rotation(board_pose).T @ total
