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
  template names none of (``plane_k``) is no surface: the template says it is not a
  disinfectable one. A strip no wider than a bar (a facet) or a bar among them is a part, the
  obstacle the believed room has where a leg's side or a strut was measured: without it the
  sweep estimates drove the base under a table's top where the true legs stand (no-prior seed
  1: two of four table sweeps, whose estimated moves put the chassis 1-2.5 cm into a true leg,
  were planned again at execution, 19 % and 44 % longer than estimated). A wider one is neither (a frame, several struts RANSAC
  joined into one plane whose rectangle spans empty space): its rectangle would wall in the
  named parts' lamp poses in the believed room (the true room's collisions are the executor's,
  at execution). For an
  unknown category, a facet (:attr:`~gat_sim.perception.planes.MeasuredPlane.facet`: a strip no
  wider than a bar that no bar took, what RANSAC cuts from a walker's posts and slanted frame
  tubes) is a part but no surface: with no template to name it, a strip that narrow is a curved
  tube's side, not a plane a sweep can cover (on zero-shot seed 0, 13 of a walker's 19 planes
  were facets; planned as surfaces, they made the walker overrun the time budget, so the temporal
  level dropped it whole). A truly flat part that narrow (an armrest's top) is lost with them.
  A sparse plane of an unknown category (:attr:`~gat_sim.perception.planes.MeasuredPlane.sparse`:
  a walker's side frame, whose posts and rail RANSAC joined) is neither, as a known category's
  wide unnamed plane: its rectangle is mostly empty space, no surface to dose, and as a slab it
  walled in the seat's lamp poses in the believed room;
- **surfaces**: the measured planes (centre, normal, in-plane axis, shape), ids
  ``<id>/<part name>``, with their extents grown by ``margin_m`` on every side (default
  :data:`COVERAGE_MARGIN_M`): the planner's cover for the measurement's error, since a sweep
  doses the rectangle it is planned on and the true surface's edge lies up to a few centimetres
  beyond the measured one (``benchmarks/bench_perception.py``: median centroid error 1-2 cm,
  area IoU about 0.8). A side that meets another measured plane of the object (a seat's rear
  edge at the back, its sides at the armrests) grows only up to that plane
  (:func:`edge_margins`): the surface cannot run on beyond the surface measured there, and a
  grown seat would put the lamp poses of its rear rows into the back's slab (seed 0's no-prior
  demo had two seats and a back with no feasible sweep that way). A neighbour behind the plane,
  reaching no more than :data:`BEHIND_TOL_M` in front of it (a board's own edge faces, the legs
  under a table's top), bounds nothing: neither the grown surface nor its lamp poses can reach
  it, and the measured top ends about a centimetre short of the true edge those faces hang from
  (``bench_scenarios.py --seeds 0..11``: the walker's seat, bounded on all four sides by its
  edge faces and grown by 0-0.5 cm, under-dosed at 21-24.7 mJ/cm² in its corner patches on 5
  zero-shot runs, 0 since; 609 -> 612 surfaces at Φ_target). A disk grows by its smallest
  side margin. For a known category, a named plane's normal is levelled (+z) or made upright
  (horizontal) as its template part's is (:func:`~gat_sim.perception.naming.part_orientations`):
  the catalog's objects stand upright and their surfaces are level or upright, so the tilt a
  small plane's fit measures is the fit's error (no-prior seed 0: pedals 17-23°, two armrests
  12° and 17°, from edge points of the faces beside them), and a sweep planned square to it
  doses the true surface's far edge short. ``margin_m=0`` gives back the measured geometry to
  rounding, orientation aside. For an unknown category (no template to say which planes
  people touch), a surface is the part of a plane within hands' reach, :data:`HAND_REACH_M`
  (:func:`within_reach`: an upward plane by its centre's height, another cut along its axis
  nearer vertical); a plane wholly out of reach is a part, no surface. Assumption, from the
  2010 ADA Standards' reach ranges (section 308): people touch what their hands reach, and a
  sweep of the rest is time the budget lacks. On zero-shot seed 2 a free-standing bedside
  cabinet's four sides, floor to top, were each swept for 140 s with the lamp 35° down (the arm
  does not reach their lower half with the lamp level), which shaded the drawer front under its
  handle bar; cut at 0.38 m they take 41-45 s each with the lamp level. ``bench_scenarios.py
  --seeds 0..11``: the zero-shot runs 685.9 -> 629.2 min in all, the drawer under-dosed 8 -> 0
  times, the surfaces at Φ_target 307 -> 307 (tables the temporal level dropped instead);
- **usage history**: none (a perceived object has no record of use).

An object with no fitted plane (or, of a known category, no named one) has no surface to plan
on: :func:`perceived_instance` returns None for it, and its rejections say why.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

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
from gat_sim.perception.naming import UNNAMED_PREFIX, known_categories, part_orientations
from gat_sim.perception.perceiver import PerceivedObject
from gat_sim.perception.planes import (
    UP_MIN_COS,
    MeasuredPlane,
    PlaneFitConfig,
    distance_to_rectangle,
)
from gat_sim.sweep import SweepConfig

__all__ = [
    "BEHIND_TOL_M",
    "COVERAGE_MARGIN_M",
    "HAND_REACH_M",
    "PERCEIVED_VARIANT",
    "SLAB_THICKNESS_M",
    "edge_margins",
    "perceived_instance",
    "within_reach",
]

#: Thickness [m] of the box the believed room has behind each measured plane (a board's
#: thickness: 1-3 cm for seats, table tops and shelves; the smallest is taken).
SLAB_THICKNESS_M = 0.01
#: Margin [m] the planner's surfaces extend beyond the measured planes on every side (about
#: twice the benchmark's median centroid error, 1-2 cm; see the module docstring).
COVERAGE_MARGIN_M = 0.03
#: How far [m] in front of a surface another measured plane bounds its margin (module docstring):
#: the farthest lamp stand-off a sweep tries (:attr:`gat_sim.sweep.SweepConfig.standoffs_m`),
#: since the lamp's poses over a grown edge stand that far out.
FRONT_REACH_M = max(SweepConfig().standoffs_m)
#: A neighbour that reaches no farther than this [m] in front of a plane lies behind it and
#: bounds none of its sides (module docstring): a board's own edge faces, whose strips the fit
#: puts up to 2.7 cm above the top it hangs from (zero-shot seeds 0 and 2: a walker's seat, a
#: table's top), a table's legs under its top.
BEHIND_TOL_M = 0.03
#: The variant name of every perceived object (it has no catalog variant).
PERCEIVED_VARIANT = "perceived"
#: Heights [m] above the floor between which hands reach a surface: the 2010 ADA Standards for
#: Accessible Design, section 308 (unobstructed forward and side reach: at most 48 in, at
#: least 15 in above the floor). An unknown category's surfaces are the parts of its planes
#: within this band (module docstring).
HAND_REACH_M = (0.38, 1.22)


def _oriented(plane: MeasuredPlane, up: bool | None) -> tuple[np.ndarray, np.ndarray]:
    """The plane's normal and in-plane axis, levelled (``up``: normal +z) or made upright
    (``up`` False: normal horizontal) as its template part is (module docstring); as measured
    for None."""
    n, u = plane.normal, plane.u_axis
    z = np.array([0.0, 0.0, 1.0])
    if up is None:
        return n, u
    if up:
        flat = np.array([u[0], u[1], 0.0])
        if np.linalg.norm(flat) < 1e-6:  # u along z: cannot be for a plane within 25 deg of level
            flat = np.array([plane.v_axis[0], plane.v_axis[1], 0.0])
        return z, flat / np.linalg.norm(flat)
    flat_n = np.array([n[0], n[1], 0.0])
    if np.linalg.norm(flat_n) < 1e-6:
        return n, u
    flat_n /= np.linalg.norm(flat_n)
    across = np.cross(z, flat_n)  # the horizontal in-plane axis
    axis = across if abs(u[2]) < math.sqrt(0.5) else z
    return flat_n, axis if float(axis @ u) >= 0 else -axis


def _rectangle_corners(plane: MeasuredPlane) -> np.ndarray:
    """The four corners of ``plane``'s rectangle (a disk's enclosing square) in cyclic order."""
    u, v = plane.half_u * plane.u_axis, plane.half_v * plane.v_axis
    return np.array([plane.center + a * u + b * v for a, b in ((-1, -1), (-1, 1), (1, 1), (1, -1))])


def _distance_to_polygon(points: np.ndarray, corners: np.ndarray) -> np.ndarray:
    """Distance of each 2-D point (N, 2) to the convex polygon of ``corners`` (K, 2, cyclic),
    0 inside; a polygon of no area is its edges."""
    a, b = corners, np.roll(corners, -1, axis=0)
    ab = b - a
    rel = points[:, None, :] - a[None, :, :]  # (N, K, 2)
    t = np.clip(
        np.einsum("nkj,kj->nk", rel, ab) / np.maximum(np.einsum("kj,kj->k", ab, ab), 1e-18), 0, 1
    )
    edge = np.linalg.norm(rel - t[..., None] * ab[None], axis=2).min(axis=1)
    cross = ab[None, :, 0] * rel[..., 1] - ab[None, :, 1] * rel[..., 0]
    inside = np.all(cross >= 0, axis=1) | np.all(cross <= 0, axis=1)
    return np.where(inside, 0.0, edge)


def edge_margins(
    plane: MeasuredPlane, others: Sequence[MeasuredPlane], margin_m: float
) -> tuple[float, float, float, float]:
    """How far [m] each side of ``plane`` grows (+u, -u, +v, -v): ``margin_m``, or up to the
    nearest of the ``others`` that the side runs along (module docstring); one that rises no
    more than :data:`BEHIND_TOL_M` in front of ``plane`` bounds nothing.

    The gap from a side to another plane is the median, over nine points along the side, of
    their distance to the other plane's rectangle: in 3-D, and, for a rectangle that reaches into
    the space in front of ``plane`` within :data:`FRONT_REACH_M`, also in ``plane``'s own
    coordinates to the rectangle's projection onto it (an armrest above a seat's side bounds the
    side as a back standing on its rear edge does). The median, not the minimum: a side that
    only touches another plane at its end (a back's side, at the seat) still grows.
    """
    t = np.linspace(-1.0, 1.0, 9)[:, None]
    u, v, n = plane.u_axis, plane.v_axis, plane.normal
    sides = (
        plane.center + plane.half_u * u + t * plane.half_v * v,
        plane.center - plane.half_u * u + t * plane.half_v * v,
        plane.center + plane.half_v * v + t * plane.half_u * u,
        plane.center - plane.half_v * v + t * plane.half_u * u,
    )
    to_uv = np.stack([u, v], axis=1)  # (3, 2): world offsets -> plane coordinates
    bounding: list[MeasuredPlane] = []  # the others that rise in front of the plane
    projected: list[np.ndarray | None] = []  # each one's rectangle on the plane, if in front
    for q in others:
        corners = _rectangle_corners(q)
        height = (corners - plane.center) @ n
        if height.max() <= BEHIND_TOL_M:
            continue  # behind the plane: bounds nothing (module docstring)
        bounding.append(q)
        in_front = height.min() < FRONT_REACH_M  # and above the plane: it rises
        projected.append((corners - plane.center) @ to_uv if in_front else None)
    grown = []
    for side in sides:
        side_uv = (side - plane.center) @ to_uv
        gap = math.inf
        for q, q_uv in zip(bounding, projected, strict=True):
            gap = min(gap, float(np.median(distance_to_rectangle(side, q))))
            if q_uv is not None:
                gap = min(gap, float(np.median(_distance_to_polygon(side_uv, q_uv))))
        grown.append(min(margin_m, gap))
    return grown[0], grown[1], grown[2], grown[3]


def within_reach(
    plane: MeasuredPlane,
    margins: tuple[float, float, float, float],
    reach_m: tuple[float, float] = HAND_REACH_M,
) -> tuple[float, float, float, float] | None:
    """The margins (+u, -u, +v, -v, as :func:`edge_margins`' [m], negative where the side moves
    in) of the part of ``plane``, grown by ``margins``, that lies between the heights
    ``reach_m``; None when no part of at least the plane fit's ``min_area_m2`` does.

    An upward plane (or a disk) is within reach or not by its centre's height. Another plane is
    cut along its in-plane axis nearer vertical (an upright side from floor to top keeps its
    upper part), the other axis's tilt neglected.
    """
    lo, hi = reach_m
    up, un, vp, vn = margins
    if plane.normal[2] >= UP_MIN_COS or plane.shape == "disk":
        return margins if lo <= float(plane.center[2]) <= hi else None
    along_u = abs(float(plane.u_axis[2])) >= abs(float(plane.v_axis[2]))
    axis, half = (plane.u_axis, plane.half_u) if along_u else (plane.v_axis, plane.half_v)
    grow_pos, grow_neg = (up, un) if along_u else (vp, vn)
    a, b = -half - grow_neg, half + grow_pos  # the side's span along ``axis`` [m]
    slope, z0 = float(axis[2]), float(plane.center[2])
    if abs(slope) > 1e-9:  # the span whose heights z0 + s * slope are within reach
        s_lo, s_hi = sorted(((lo - z0) / slope, (hi - z0) / slope))
        a, b = max(a, s_lo), min(b, s_hi)
    elif not lo <= z0 <= hi:
        return None
    other = 2.0 * (plane.half_v + 0.5 * (vp + vn) if along_u else plane.half_u + 0.5 * (up + un))
    if b <= a or (b - a) * other < PlaneFitConfig.min_area_m2:
        return None
    if along_u:
        return b - half, -half - a, vp, vn
    return up, un, b - half, -half - a


def _slab(plane: MeasuredPlane, offset: np.ndarray, to_local: np.ndarray, name: str) -> Part:
    """The part of a measured plane: the box :data:`SLAB_THICKNESS_M` behind it, axis-aligned
    in the object frame (``to_local`` turns world offsets from ``offset`` into it)."""
    face = _rectangle_corners(plane)
    box = np.concatenate([face, face - SLAB_THICKNESS_M * plane.normal])
    local = (box - offset) @ to_local.T
    lo, hi = local.min(axis=0), local.max(axis=0)
    half = np.maximum(0.5 * (hi - lo), 1e-3)
    return Part(
        name,
        "box",
        tuple(float(x) for x in 0.5 * (lo + hi)),  # type: ignore[arg-type]
        tuple(float(x) for x in half),  # type: ignore[arg-type]
    )


def perceived_instance(
    obj: PerceivedObject, margin_m: float = COVERAGE_MARGIN_M
) -> ObjectInstance | None:
    """The planner's object of a perceived one (module docstring); None without planes."""
    if not obj.planes:
        return None
    corners = np.concatenate([_rectangle_corners(p) for p in obj.planes])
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
    orientations = part_orientations(obj.label)
    unnamed = [known and name.startswith(UNNAMED_PREFIX) for name in obj.names]
    kept = [(n, p) for n, p, off in zip(obj.names, obj.planes, unnamed, strict=True) if not off]
    # A known category's unnamed strip or bar (module docstring): an obstacle, no surface.
    for n, p, off in zip(obj.names, obj.planes, unnamed, strict=True):
        if off and (p.facet or p.bar):
            parts.append(_slab(p, offset, to_local, n))
    for name, p in kept:
        if p.sparse and not known:
            continue  # no part, no surface (module docstring)
        parts.append(_slab(p, offset, to_local, name))
        if p.facet and not known:
            continue  # a part, no surface (module docstring)
        normal, u_axis = _oriented(p, orientations.get(name))
        normal, u_axis = to_local @ normal, to_local @ u_axis
        up, un, vp, vn = edge_margins(p, [q for _, q in kept if q is not p], margin_m)
        if p.shape == "disk":
            up = un = vp = vn = min(up, un, vp, vn)
        if not known:
            within = within_reach(p, (up, un, vp, vn))
            if within is None:
                continue  # a part, no surface: out of hands' reach (module docstring)
            up, un, vp, vn = within
        center = p.center + 0.5 * (up - un) * p.u_axis + 0.5 * (vp - vn) * p.v_axis
        decls.append(
            SurfaceDecl(
                name,
                tuple(float(x) for x in to_local @ (center - offset)),  # type: ignore[arg-type]
                tuple(float(x) for x in normal),  # type: ignore[arg-type]
                tuple(float(x) for x in u_axis),  # type: ignore[arg-type]
                float(p.half_u) + 0.5 * (up + un),
                float(p.half_v) + 0.5 * (vp + vn),
                p.shape,
            )
        )
    if not decls:
        return None
    geometry = ObjectGeometry(
        DetectedCategory(obj.label), PERCEIVED_VARIANT, tuple(parts), tuple(decls)
    )
    return ObjectInstance(obj.id, geometry, pose, UsageHistory(0.0, ()))
