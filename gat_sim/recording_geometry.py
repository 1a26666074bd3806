"""MuJoCo geoms as Rerun archetypes, for the static geometry of a recording
(:class:`gat_sim.recording.RolloutRecorder`): boxes, planes, spheres, ellipsoids, capsules,
cylinders and meshes, each in its geom's own frame, in its colour.
"""

from __future__ import annotations

from typing import Any

import mujoco
import numpy as np
import rerun as rr

__all__ = ["geom_archetype", "geom_color"]

_PLANE_HALF_EXTENT_M = 10.0  # an infinite MuJoCo plane (size 0) is drawn 20 m x 20 m


def geom_color(model: mujoco.MjModel, g: int) -> np.ndarray:
    """RGBA 0-255 of geom ``g`` (its material's colour when it has one)."""
    m = model
    rgba = m.mat_rgba[m.geom_matid[g]] if m.geom_matid[g] >= 0 else m.geom_rgba[g]
    return (255 * np.clip(rgba, 0, 1)).astype(np.uint8)


def geom_archetype(model: mujoco.MjModel, g: int) -> Any:
    """Geom ``g`` as a rerun archetype in its own frame, or None (heightfields, SDFs)."""
    m = model
    size = m.geom_size[g]
    color = [geom_color(m, g)]
    kind = m.geom_type[g]
    solid = rr.components.FillMode.Solid
    if kind == mujoco.mjtGeom.mjGEOM_BOX:
        return rr.Boxes3D(half_sizes=[size], colors=color, fill_mode=solid)
    if kind == mujoco.mjtGeom.mjGEOM_PLANE:
        hx = size[0] if size[0] > 0 else _PLANE_HALF_EXTENT_M
        hy = size[1] if size[1] > 0 else _PLANE_HALF_EXTENT_M
        return rr.Boxes3D(
            half_sizes=[[hx, hy, 0.0005]],
            centers=[[0, 0, -0.0005]],
            colors=color,
            fill_mode=solid,
        )
    if kind == mujoco.mjtGeom.mjGEOM_SPHERE:
        return rr.Ellipsoids3D(half_sizes=[[size[0]] * 3], colors=color, fill_mode=solid)
    if kind == mujoco.mjtGeom.mjGEOM_ELLIPSOID:
        return rr.Ellipsoids3D(half_sizes=[size], colors=color, fill_mode=solid)
    if kind == mujoco.mjtGeom.mjGEOM_CAPSULE:
        # rerun's capsule starts at its translation and extends along +z.
        return rr.Capsules3D(
            lengths=[2 * size[1]],
            radii=[size[0]],
            translations=[[0, 0, -size[1]]],
            colors=color,
        )
    if kind == mujoco.mjtGeom.mjGEOM_CYLINDER:
        return rr.Cylinders3D(
            lengths=[2 * size[1]],
            radii=[size[0]],
            centers=[[0, 0, 0]],
            colors=color,
            fill_mode=solid,
        )
    if kind == mujoco.mjtGeom.mjGEOM_MESH:
        mesh = m.geom_dataid[g]
        v0, nv = m.mesh_vertadr[mesh], m.mesh_vertnum[mesh]
        f0, nf = m.mesh_faceadr[mesh], m.mesh_facenum[mesh]
        return rr.Mesh3D(
            vertex_positions=m.mesh_vert[v0 : v0 + nv],
            triangle_indices=m.mesh_face[f0 : f0 + nf],
            albedo_factor=color[0],
        )
    return None  # heightfields and SDFs are not drawn
