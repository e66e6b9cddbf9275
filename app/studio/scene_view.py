"""A live MuJoCo scene in viser: meshes built once per body, then only body poses are sent.

Node layout under ``root`` (default ``/sim``)::

    /sim                       frame at the world origin, owned by the view
    /sim/world_<k>             geoms of the world body (the floor), never updated
    /sim/<body>                one frame per body (id >= 1) with a visible geom, at its world pose
    /sim/<body>/mesh_<k>       that body's visible geoms of one colour, merged into one mesh

``<body>`` is the body's name made safe for a scene-tree path (``body_<id>`` when it has none or
the name is taken). Geoms are merged per body and per RGBA so the node count stays low (the
reach scene: 15 body frames and 26 meshes for the 39 drawn geoms of 56) while every colour and
opacity survives. Body frames sit flat under ``root`` and carry world poses
(``data.xpos`` / ``data.xquat``), so the kinematic tree is not mirrored in the node names;
bodies without visible geoms get no frame. Bodies welded to the world (table, ladder) get a frame
like any other: their pose never changes, so :meth:`update` never sends it, yet they still follow
if a caller moves them by editing ``model.body_pos`` and running ``mj_forward``.

Example::

    server = viser.ViserServer(port=0)
    view = SceneView(server.scene, scene.model, atomic=server.atomic)
    ...
    mujoco.mj_step(scene.model, scene.data)
    view.update(np.hstack([scene.data.xpos, scene.data.xquat]))
"""

from __future__ import annotations

import contextlib
import re
import warnings
from collections.abc import Callable, Iterable
from typing import Any

import mujoco
import numpy as np
import numpy.typing as npt
import trimesh
import viser

from app.studio.geoms import geom_mesh, geom_rgba, geom_transform, visible_geoms

#: A body frame is re-sent when any of its 7 pose numbers moved by more than this.
POSE_TOLERANCE = 1e-6

_UNSAFE = re.compile(r"[^A-Za-z0-9_.-]+")


def _colour_key(rgba: npt.NDArray[np.float64]) -> tuple[int, int, int, int]:
    r, g, b, a = (round(float(c) * 255) for c in np.clip(rgba, 0.0, 1.0))
    return r, g, b, a


def _merge(meshes: list[trimesh.Trimesh]) -> tuple[npt.NDArray[np.float32], npt.NDArray[np.uint32]]:
    """Stacks meshes into one vertex array and one face array (faces re-indexed)."""
    offsets = np.cumsum([0] + [len(m.vertices) for m in meshes[:-1]])
    vertices = np.concatenate([np.asarray(m.vertices) for m in meshes]).astype(np.float32)
    faces = np.concatenate([np.asarray(m.faces) + off for m, off in zip(meshes, offsets, strict=True)])
    return vertices, faces.astype(np.uint32)


class SceneView:
    """Draws the visible geoms of ``model`` under ``root`` and moves the body frames on :meth:`update`.

    Args:
        scene_api: Where to draw: ``server.scene`` (every client) or ``client.scene`` (one client).
        model: The compiled model; its geoms are read once, here.
        root: Scene-tree path of the view's own root frame; :meth:`remove` deletes it with
            everything below.
        groups: Geom groups to draw (see :func:`~app.studio.geoms.visible_geoms`).
        atomic: Factory of the context manager that :meth:`update` (and the construction) runs
            in, e.g. ``server.atomic`` so clients apply a frame's poses together.

    The frames start at the model's default pose (``qpos0``, forward kinematics); call
    :meth:`update` with the live poses. Geoms that cannot be drawn (height fields, SDFs) are
    skipped with a warning.
    """

    def __init__(
        self,
        scene_api: viser.SceneApi,
        model: mujoco.MjModel,
        root: str = "/sim",
        groups: Iterable[int] = (0, 1, 2),
        atomic: Callable[[], contextlib.AbstractContextManager[Any]] = contextlib.nullcontext,
    ) -> None:
        root = "/" + root.strip("/")
        if root == "/":
            raise ValueError("root must name a node below the scene root, e.g. '/sim'")
        self.root = root
        self.nbody = int(model.nbody)
        self._atomic = atomic

        by_body: dict[int, dict[tuple[int, int, int, int], list[trimesh.Trimesh]]] = {}
        for g in visible_geoms(model, groups):
            try:
                mesh = geom_mesh(model, g)
            except ValueError as err:
                warnings.warn(f"SceneView: skipping {err}", stacklevel=2)
                continue
            mesh.apply_transform(geom_transform(model, g))
            body = int(model.geom_bodyid[g])
            by_body.setdefault(body, {}).setdefault(_colour_key(geom_rgba(model, g)), []).append(mesh)

        kinematics = mujoco.MjData(model)
        mujoco.mj_kinematics(model, kinematics)
        initial = np.hstack([kinematics.xpos, kinematics.xquat])

        self._frames: dict[int, viser.FrameHandle] = {}
        self._meshes: list[viser.MeshHandle] = []
        used: set[str] = set()
        with self._atomic():
            self._root = scene_api.add_frame(root, show_axes=False)
            for body in sorted(by_body):
                if body == 0:
                    parent, prefix = root, "world_"
                else:
                    name = self._node_name(model, body, used)
                    parent, prefix = f"{root}/{name}", "mesh_"
                    self._frames[body] = scene_api.add_frame(
                        parent, show_axes=False, position=initial[body, :3], wxyz=initial[body, 3:]
                    )
                for k, (colour, meshes) in enumerate(by_body[body].items()):
                    vertices, faces = _merge(meshes)
                    self._meshes.append(
                        scene_api.add_mesh_simple(
                            f"{parent}/{prefix}{k}",
                            vertices=vertices,
                            faces=faces,
                            color=colour[:3],
                            opacity=None if colour[3] >= 255 else colour[3] / 255,
                        )
                    )
        self._body_ids = np.array(sorted(self._frames), dtype=np.intp)
        self._last = initial[self._body_ids].copy()

    @staticmethod
    def _node_name(model: mujoco.MjModel, body: int, used: set[str]) -> str:
        name = _UNSAFE.sub("_", mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, body) or "").strip("_")
        if not name or name in used or name.startswith("world_"):
            name = f"body_{body}"
        while name in used:
            name += "_"
        used.add(name)
        return name

    @property
    def n_frames(self) -> int:
        """Number of body frames (bodies with at least one drawn geom, the world body excluded)."""
        return len(self._frames)

    @property
    def n_meshes(self) -> int:
        """Number of mesh nodes (one per body and colour, world body included)."""
        return len(self._meshes)

    @property
    def frames(self) -> dict[int, viser.FrameHandle]:
        """Body frame handles by body id (a copy)."""
        return dict(self._frames)

    @property
    def meshes(self) -> list[viser.MeshHandle]:
        """Mesh handles (a copy)."""
        return list(self._meshes)

    def update(self, body_poses: npt.ArrayLike) -> int:
        """Moves every body frame whose pose changed by more than :data:`POSE_TOLERANCE`.

        Args:
            body_poses: (nbody, 7) world poses ``[x y z qw qx qy qz]`` of all bodies, i.e.
                ``np.hstack([data.xpos, data.xquat])``.

        Returns:
            The number of frames updated (0 when nothing moved).

        Raises:
            ValueError: ``body_poses`` does not have shape (nbody, 7).
        """
        poses = np.asarray(body_poses, dtype=float)
        if poses.shape != (self.nbody, 7):
            raise ValueError(f"body_poses must have shape ({self.nbody}, 7), got {poses.shape}")
        if not self._frames:
            return 0
        new = poses[self._body_ids]
        changed = np.flatnonzero(np.abs(new - self._last).max(axis=1) > POSE_TOLERANCE)
        if changed.size == 0:
            return 0
        with self._atomic():
            for i in changed:
                handle = self._frames[int(self._body_ids[i])]
                handle.position = new[i, :3]
                handle.wxyz = new[i, 3:]
        self._last[changed] = new[changed]
        return int(changed.size)

    def remove(self) -> None:
        """Removes the root frame and every node below it; the view is empty afterwards."""
        with self._atomic():
            with warnings.catch_warnings():  # someone else may have removed the root already
                warnings.simplefilter("ignore")
                self._root.remove()
        self._frames.clear()
        self._meshes.clear()
        self._body_ids = np.zeros(0, dtype=np.intp)
        self._last = np.zeros((0, 7))
