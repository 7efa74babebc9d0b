"""Drawing helpers shared by the parts of a recording: planar points at a height, yaw
quaternions, colours, and a MuJoCo geom as a rerun shape."""

from __future__ import annotations

from typing import Any

import mujoco
import numpy as np
import rerun as rr

from guide_sim.common.rotations import xyzw_from_wxyz, yaw_quat_wxyz

VISIBLE_GEOM_GROUPS = 3
"""Geom groups below this are drawn solid (MuJoCo's viewer shows groups 0-2 by default);
higher groups (collision geoms by our MJCF convention) are drawn as wireframes."""
_DEFAULT_GEOM_RGBA = (0.5, 0.5, 0.5, 1.0)


def rgba8(rgba: np.ndarray) -> tuple[int, int, int, int]:
    """RGBA in [0, 1] -> 0-255 integers (clipped)."""
    r, g, b, a = (round(255 * float(np.clip(v, 0.0, 1.0))) for v in rgba)
    return r, g, b, a


def yaw_quat(yaw: float) -> np.ndarray:
    """rerun (x, y, z, w) quaternion of a rotation by yaw [rad] about +z."""
    return xyzw_from_wxyz(np.array(yaw_quat_wxyz(yaw)))


def at_height(xy: np.ndarray, z: float) -> np.ndarray:
    """(n, 2) planar points -> (n, 3) at height z."""
    xy = np.asarray(xy, dtype=float).reshape(-1, 2)
    out = np.empty((len(xy), 3))  # np.column_stack([xy, np.full(len(xy), z)]), at a third
    out[:, :2] = xy
    out[:, 2] = z
    return out


def geom_shape(model: mujoco.MjModel, g: int) -> Any | None:
    """The rerun shape of geom g in its own frame, or None for types we do not draw
    (infinite planes, height fields, SDFs: not used on robot or visitor bodies)."""
    t = mujoco.mjtGeom
    gtype = int(model.geom_type[g])
    size = model.geom_size[g]
    rgba = model.geom_rgba[g]
    if model.geom_matid[g] >= 0 and np.allclose(rgba, _DEFAULT_GEOM_RGBA):
        rgba = model.mat_rgba[model.geom_matid[g]]  # MuJoCo: material color unless rgba set
    color = [rgba8(rgba)]
    hidden = int(model.geom_group[g]) >= VISIBLE_GEOM_GROUPS
    fill = rr.components.FillMode.MajorWireframe if hidden else rr.components.FillMode.Solid
    if gtype == t.mjGEOM_BOX:
        return rr.Boxes3D(half_sizes=[size], colors=color, fill_mode=fill)
    if gtype == t.mjGEOM_SPHERE:
        return rr.Ellipsoids3D(half_sizes=[[size[0]] * 3], colors=color, fill_mode=fill)
    if gtype == t.mjGEOM_ELLIPSOID:
        return rr.Ellipsoids3D(half_sizes=[size], colors=color, fill_mode=fill)
    if gtype == t.mjGEOM_CAPSULE:
        # MuJoCo: centred on the geom frame, half-length size[1] along z; rerun: from the
        # origin to (0, 0, length).
        return rr.Capsules3D(lengths=[2 * size[1]], radii=[size[0]],
                             translations=[[0.0, 0.0, -size[1]]], colors=color, fill_mode=fill)
    if gtype == t.mjGEOM_CYLINDER:  # both centred, axis z
        return rr.Cylinders3D(lengths=[2 * size[1]], radii=[size[0]], colors=color,
                              fill_mode=fill)
    if gtype == t.mjGEOM_PLANE and size[0] > 0 and size[1] > 0:
        return rr.Boxes3D(half_sizes=[[size[0], size[1], 1e-3]], colors=color, fill_mode=fill)
    if gtype == t.mjGEOM_MESH:
        m = int(model.geom_dataid[g])
        v0, nv = int(model.mesh_vertadr[m]), int(model.mesh_vertnum[m])
        f0, nf = int(model.mesh_faceadr[m]), int(model.mesh_facenum[m])
        verts = np.asarray(model.mesh_vert[v0:v0 + nv], dtype=np.float32)
        faces = np.asarray(model.mesh_face[f0:f0 + nf], dtype=np.uint32)
        # Smooth vertex normals: area-weighted sum of the adjacent face normals.
        a0, a1, a2 = (verts[faces[:, k]] for k in range(3))
        fn = np.cross(a1 - a0, a2 - a0)
        normals = np.zeros_like(verts)
        for k in range(3):
            np.add.at(normals, faces[:, k], fn)
        normals /= np.maximum(np.linalg.norm(normals, axis=1, keepdims=True), 1e-12)
        r, gr, b, a = color[0]
        return rr.Mesh3D(vertex_positions=verts, triangle_indices=faces, vertex_normals=normals,
                         albedo_factor=(r, gr, b, 80 if hidden else a))
    return None
