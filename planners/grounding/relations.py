"""Spatial and usage selection for the grounding, on plain positions.

Distances are between object centres and landmark points (door and window centres) in the
floor plane [m]. "Near" a reference is within :data:`NEAR_M` of it; "within d m of" it is within
d; "the N nearest / farthest" ranks by the distance to the reference's closest point (a reference
of several objects, "the racks", counts its nearest member); "the half of the room nearest X" is
the half of the room's *area* closest to X (the points whose distance to X is at most the median
over the room, sampled every :data:`REGION_GRID_M`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

__all__ = [
    "NEAR_M",
    "REGION_GRID_M",
    "distance_to_points",
    "half_of_room",
    "rank_by",
]

#: "near" means within this distance of the reference point [m]: about an arm's reach plus the
#: robot's footprint, the distance at which a person would call two pieces of furniture "next to"
#: each other in a 10 m room. An assumption of this testbed; the paper does not define it.
NEAR_M = 1.5

#: Spacing of the sample grid that splits the room's area in halves [m] (a tenth of a chair's
#: width: the median moves by less than that).
REGION_GRID_M = 0.05


def distance_to_points(
    position_xy: tuple[float, float], points: Sequence[tuple[float, float]]
) -> float:
    """Distance from a position to the closest of ``points`` [m] (inf when there are none)."""
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    if not len(pts):
        return float("inf")
    return float(np.min(np.linalg.norm(pts - np.asarray(position_xy, dtype=float), axis=1)))


def rank_by(ids: Sequence[str], key: Mapping[str, float], *, descending: bool = False) -> list[str]:
    """``ids`` sorted by ``key`` (ties keep the given order)."""
    order = sorted(range(len(ids)), key=lambda i: (-key[ids[i]] if descending else key[ids[i]], i))
    return [ids[i] for i in order]


def half_of_room(
    room_xy: tuple[float, float, float, float],
    points: Sequence[tuple[float, float]],
) -> float:
    """The distance to ``points`` that splits the room's area in two halves [m].

    Args:
        room_xy: ``(xmin, ymin, xmax, ymax)`` of the room [m].
        points: The reference points (the door, the windows).
    """
    xmin, ymin, xmax, ymax = room_xy
    xs = np.arange(xmin + REGION_GRID_M / 2, xmax, REGION_GRID_M)
    ys = np.arange(ymin + REGION_GRID_M / 2, ymax, REGION_GRID_M)
    gx, gy = np.meshgrid(xs, ys)
    grid = np.stack([gx.ravel(), gy.ravel()], axis=1)
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    d = np.min(np.linalg.norm(grid[:, None, :] - pts[None, :, :], axis=2), axis=1)
    return float(np.median(d))
