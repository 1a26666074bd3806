"""What a plane fitted to an object's points is: :class:`MeasuredPlane`, and its geometry.

The fit (:func:`gat_sim.perception.planes.fit_planes`) and the bar search
(:mod:`gat_sim.perception.bars`) both make them; :mod:`gat_sim.perception.planes` re-exports
everything here, where its users import it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from gat_sim.surfaces import PlanarShape

__all__ = ["MeasuredPlane", "distance_to_rectangle", "plane_basis"]


@dataclass(frozen=True, eq=False)
class MeasuredPlane(PlanarShape):
    """A plane fitted to measured points, in the world frame.

    Attributes:
        center: Centre of the fitted shape [m], shape (3,).
        normal: Unit normal towards the side the cameras saw, shape (3,).
        u_axis: Unit in-plane axis of the rectangle's first side, shape (3,).
        half_u, half_v: Half extents along ``u_axis`` and ``normal x u_axis`` [m] (the radius
            twice for a disk).
        shape: ``"rect"`` or ``"disk"``.
        n_points: Inlier points.
        rms_m: RMS distance of the inliers to the plane [m].
        bar: Whether it is a bar's top surface (:mod:`gat_sim.perception.bars`: a cylinder's
            points, not a plane's inliers).
        facet: Whether it is a strip no wider than a bar (``bar_max_radius_m`` half-width) that
            no bar took: a facet RANSAC cut from a curved part that is no bar (a post, a slanted
            frame tube) or a flat part that narrow (an armrest's top). A known category's
            template tells which; for an unknown one it is not a surface
            (:func:`gat_sim.perception.instances.perceived_instance`).
        sparse: Whether its points cover less than
            :attr:`~gat_sim.perception.planes.PlaneFitConfig.min_fill` of its rectangle: several parts
            RANSAC joined into one plane (the posts and rail of a walker's side), whose
            rectangle spans the empty space between them. For an unknown category it is no
            surface and no part (:func:`gat_sim.perception.instances.perceived_instance`).
    """

    center: np.ndarray
    normal: np.ndarray
    u_axis: np.ndarray
    half_u: float
    half_v: float
    shape: Literal["rect", "disk"]
    n_points: int
    rms_m: float
    bar: bool = False
    facet: bool = False
    sparse: bool = False


def plane_basis(normal: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two unit in-plane axes orthogonal to ``normal`` (and to each other)."""
    helper = np.array([0.0, 0.0, 1.0]) if abs(normal[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    e1 = np.cross(helper, normal)
    e1 /= np.linalg.norm(e1)
    return e1, np.cross(normal, e1)


def distance_to_rectangle(points: np.ndarray, plane: MeasuredPlane) -> np.ndarray:
    """Distance [m] of each point (N, 3) to the rectangle of ``plane`` (its disk as the
    enclosing square)."""
    rel = points - plane.center
    a = np.maximum(np.abs(rel @ plane.u_axis) - plane.half_u, 0.0)
    b = np.maximum(np.abs(rel @ plane.v_axis) - plane.half_v, 0.0)
    return np.sqrt(a * a + b * b + (rel @ plane.normal) ** 2)
