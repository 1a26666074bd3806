"""Perceived objects as the planner's objects: geometry from the measured planes alone.

A :class:`~gat_sim.perception.perceiver.PerceivedObject` (a confirmed track, its label and its
measured planes) becomes an :class:`~gat_sim.catalog.ObjectInstance` the rest of the planner's
stack reads as it reads a prior map's object (grounding, the believed occupancy grid, approach
poses, the believed room whose sweeps the temporal level estimates), with nothing taken from the
catalog's templates:

- **id and category**: ``<label>_p<track>`` and the detector's open-vocabulary label
  (:class:`~gat_sim.catalog.DetectedCategory`), variant ``"perceived"``;
- **pose**: the centre of the minimum-area rectangle around the planes' corners (floor
  projection) and the heading of the largest plane's in-plane axis (the object's own axes, as
  the furniture's planes are square to one another);
- **parts**: one thin box per plane, :data:`SLAB_THICKNESS_M` behind it (the box is axis-aligned
  in the object frame, so a plane turned against the heading gets its bounding box): the obstacle
  the believed room has where the measurement put the surface. For a known category, a plane its
  template names none of (``plane_k``: a leg, a frame, several struts RANSAC joined into one
  plane whose rectangle spans empty space) is neither a part nor a surface: its rectangle would
  wall in the named parts' lamp poses in the believed room (the true room's collisions are the
  executor's, at execution), and the template says it is not a disinfectable surface;
- **surfaces**: the measured planes (centre, normal, in-plane axis, shape), ids
  ``<id>/<part name>``, with their extents grown by ``margin_m`` on every side (default
  :data:`COVERAGE_MARGIN_M`): the planner's cover for the measurement's error, since a sweep
  doses the rectangle it is planned on and the true surface's edge lies up to a few centimetres
  beyond the measured one (``benchmarks/bench_perception.py``: median centroid error 1-2 cm,
  area IoU about 0.8). ``margin_m=0`` gives back the measured geometry to rounding;
- **usage history**: none (a perceived object has no record of use).

An object with no fitted plane (or, of a known category, no named one) has no surface to plan
on: :func:`perceived_instance` returns None for it, and its rejections say why.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from gat_sim.catalog import (
    DetectedCategory,
    ObjectGeometry,
    ObjectInstance,
    Part,
    SurfaceDecl,
    UsageHistory,
)
from gat_sim.footprints import Pose2D
from gat_sim.perception.naming import UNNAMED_PREFIX, known_categories
from gat_sim.perception.perceiver import PerceivedObject

__all__ = [
    "COVERAGE_MARGIN_M",
    "PERCEIVED_VARIANT",
    "SLAB_THICKNESS_M",
    "perceived_instance",
]

#: Thickness [m] of the box the believed room has behind each measured plane (a board's
#: thickness: 1-3 cm for seats, table tops and shelves; the smallest is taken).
SLAB_THICKNESS_M = 0.01
#: Margin [m] the planner's surfaces extend beyond the measured planes on every side (about
#: twice the benchmark's median centroid error, 1-2 cm; see the module docstring).
COVERAGE_MARGIN_M = 0.03
#: The variant name of every perceived object (it has no catalog variant).
PERCEIVED_VARIANT = "perceived"


def _corners(center: np.ndarray, u: np.ndarray, v: np.ndarray, hu: float, hv: float) -> np.ndarray:
    return np.array([center + a * hu * u + b * hv * v for a in (-1, 1) for b in (-1, 1)])


def perceived_instance(
    obj: PerceivedObject, margin_m: float = COVERAGE_MARGIN_M
) -> ObjectInstance | None:
    """The planner's object of a perceived one (module docstring); None without planes."""
    if not obj.planes:
        return None
    corners = np.concatenate(
        [_corners(p.center, p.u_axis, p.v_axis, p.half_u, p.half_v) for p in obj.planes]
    )
    (cx, cy), _, _ = cv2.minAreaRect(corners[:, :2].astype(np.float32))
    largest = max(obj.planes, key=lambda p: p.area_m2)
    axis = largest.u_axis if abs(largest.normal[2]) > 0.7 else largest.normal
    yaw = math.atan2(float(axis[1]), float(axis[0]))
    pose = Pose2D(float(cx), float(cy), yaw)
    c, s = math.cos(yaw), math.sin(yaw)
    to_local = np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])  # world -> object frame
    offset = np.array([cx, cy, 0.0])
    parts: list[Part] = []
    decls: list[SurfaceDecl] = []
    known = obj.label in known_categories()
    for name, p in zip(obj.names, obj.planes, strict=True):
        face = _corners(p.center, p.u_axis, p.v_axis, p.half_u, p.half_v)
        box = np.concatenate([face, face - SLAB_THICKNESS_M * p.normal])
        local = (box - offset) @ to_local.T
        lo, hi = local.min(axis=0), local.max(axis=0)
        half = np.maximum(0.5 * (hi - lo), 1e-3)
        if known and name.startswith(UNNAMED_PREFIX):
            continue
        parts.append(
            Part(
                name,
                "box",
                tuple(float(x) for x in 0.5 * (lo + hi)),  # type: ignore[arg-type]
                tuple(float(x) for x in half),  # type: ignore[arg-type]
            )
        )
        normal = to_local @ p.normal
        u_axis = to_local @ p.u_axis
        decls.append(
            SurfaceDecl(
                name,
                tuple(float(x) for x in to_local @ (p.center - offset)),  # type: ignore[arg-type]
                tuple(float(x) for x in normal),  # type: ignore[arg-type]
                tuple(float(x) for x in u_axis),  # type: ignore[arg-type]
                float(p.half_u) + margin_m,
                float(p.half_v) + margin_m,
                p.shape,
            )
        )
    if not decls:
        return None
    geometry = ObjectGeometry(
        DetectedCategory(obj.label), PERCEIVED_VARIANT, tuple(parts), tuple(decls)
    )
    return ObjectInstance(obj.id, geometry, pose, UsageHistory(0.0, ()))
