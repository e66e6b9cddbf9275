"""Pure conversions of MuJoCo geoms to triangle meshes and colours, for drawing a scene in viser.

:func:`geom_mesh` gives a geom's surface in the geom's own frame (MuJoCo sizes are half-extents;
capsules and cylinders run along +Z, centred on the origin); :func:`geom_transform` places it in
its body's frame. :func:`geom_rgba` is the colour MuJoCo would draw, without textures, and
:func:`visible_geoms` picks what to draw: the bundled humanoid keeps its visual geoms in group 2
and its collision geoms in group 3, while the scenes' floor, tables, obstacles and objects are
in the default group 0, so the default groups ``(0, 1, 2)`` show everything once.
"""

from __future__ import annotations

from collections.abc import Iterable

import mujoco
import numpy as np
import numpy.typing as npt
import trimesh

#: Half-extent used for a plane whose MJCF size is 0 (MuJoCo draws those as infinite).
INFINITE_PLANE_HALF_EXTENT = 5.0
#: Thickness of the box drawn for a plane; its top face is the plane (z = 0 in the geom frame).
PLANE_THICKNESS = 0.002

_SPHERE_SUBDIVISIONS = 3
_SECTIONS = 32

_GT = mujoco.mjtGeom


def _geom_type_name(geom_type: int) -> str:
    try:
        return mujoco.mjtGeom(geom_type).name
    except ValueError:
        return f"geom type {geom_type}"


def geom_mesh(model: mujoco.MjModel, geom_id: int) -> trimesh.Trimesh:
    """Returns the surface of geom ``geom_id`` in the geom's own frame.

    Planes become a thin finite box whose top face is the plane (``size[0]`` / ``size[1]`` of 0,
    i.e. infinite, become :data:`INFINITE_PLANE_HALF_EXTENT`); spheres and ellipsoids are
    (scaled) icospheres; capsules and cylinders lie along +Z, centred; meshes are the model's
    vertices and faces as compiled (MuJoCo stores them in the mesh frame, which ``geom_pos`` /
    ``geom_quat`` already account for).

    Raises:
        ValueError: ``geom_id`` is out of range, or the type cannot be drawn (HFIELD, SDF, ...).
    """
    if not 0 <= geom_id < model.ngeom:
        raise ValueError(f"geom id {geom_id} out of range; the model has {model.ngeom} geoms")
    geom_type = int(model.geom_type[geom_id])
    size = np.asarray(model.geom_size[geom_id], dtype=float)
    if geom_type == _GT.mjGEOM_PLANE:
        half = [s if s > 0 else INFINITE_PLANE_HALF_EXTENT for s in size[:2]]
        transform = trimesh.transformations.translation_matrix([0.0, 0.0, -PLANE_THICKNESS / 2])
        return trimesh.creation.box(extents=[2 * half[0], 2 * half[1], PLANE_THICKNESS], transform=transform)
    if geom_type == _GT.mjGEOM_BOX:
        return trimesh.creation.box(extents=2 * size)
    if geom_type == _GT.mjGEOM_SPHERE:
        return trimesh.creation.icosphere(subdivisions=_SPHERE_SUBDIVISIONS, radius=size[0])
    if geom_type == _GT.mjGEOM_ELLIPSOID:
        sphere = trimesh.creation.icosphere(subdivisions=_SPHERE_SUBDIVISIONS, radius=1.0)
        sphere.apply_scale(size)
        return sphere
    if geom_type == _GT.mjGEOM_CAPSULE:
        # trimesh's ``height`` is the cylinder part: the capsule spans z in [-(h/2 + r), h/2 + r].
        return trimesh.creation.capsule(height=2 * size[1], radius=size[0], count=[_SECTIONS, _SECTIONS])
    if geom_type == _GT.mjGEOM_CYLINDER:
        return trimesh.creation.cylinder(radius=size[0], height=2 * size[1], sections=_SECTIONS)
    if geom_type == _GT.mjGEOM_MESH:
        mesh_id = int(model.geom_dataid[geom_id])
        v0, nv = int(model.mesh_vertadr[mesh_id]), int(model.mesh_vertnum[mesh_id])
        f0, nf = int(model.mesh_faceadr[mesh_id]), int(model.mesh_facenum[mesh_id])
        vertices = np.array(model.mesh_vert[v0 : v0 + nv], dtype=float)
        faces = np.array(model.mesh_face[f0 : f0 + nf], dtype=np.int64)  # indices local to the mesh
        return trimesh.Trimesh(vertices=vertices, faces=faces, process=False)
    raise ValueError(f"geom {geom_id}: cannot draw geom type {_geom_type_name(geom_type)}")


def geom_transform(model: mujoco.MjModel, geom_id: int) -> npt.NDArray[np.float64]:
    """Returns the (4, 4) pose of geom ``geom_id`` in its body's frame (``geom_pos``, ``geom_quat``)."""
    rotation = np.zeros(9)
    mujoco.mju_quat2Mat(rotation, np.asarray(model.geom_quat[geom_id], dtype=float))
    transform = np.eye(4)
    transform[:3, :3] = rotation.reshape(3, 3)
    transform[:3, 3] = model.geom_pos[geom_id]
    return transform


def geom_rgba(model: mujoco.MjModel, geom_id: int) -> npt.NDArray[np.float64]:
    """Returns the (4,) RGBA in 0..1 of geom ``geom_id``: its material's when it has one, else its own.

    Textures are ignored, so a textured material (the checker floor) gives the material's plain
    ``rgba`` (white unless the MJCF sets it).
    """
    mat_id = int(model.geom_matid[geom_id])
    rgba = model.mat_rgba[mat_id] if mat_id >= 0 else model.geom_rgba[geom_id]
    return np.array(rgba, dtype=float)


def visible_geoms(model: mujoco.MjModel, groups: Iterable[int] = (0, 1, 2)) -> list[int]:
    """Returns the ids of the geoms in one of ``groups`` whose alpha (:func:`geom_rgba`) is above 0."""
    wanted = {int(g) for g in groups}
    return [
        g for g in range(model.ngeom) if int(model.geom_group[g]) in wanted and geom_rgba(model, g)[3] > 0
    ]
