"""Patrol waypoints in the public area (experiment E1) and the geodesic paths between them.

The paper's E1 (Sec. III-B): "in the public areas of an elderly care center, the robot is assigned
substantial daily patrolling tasks"; 51 and 125 waypoints, "all waypoints are reachable navigation
goals", path length the metric. The paper publishes neither the venue nor the waypoints, so they
are sampled here:

- **Where**: uniformly in the public area of the venue, :attr:`gat_sim.room.Room.patrol_area`
  (corridor and lounge), on cells of the occupancy grid where the robot's whole footprint disk is
  free (:attr:`gat_sim.navigation.OccupancyGrid.free`), and in the grid component of the first
  waypoint, so that every waypoint is reachable from every other.
- **Spacing**: any two waypoints at least ``min_spacing_m`` apart (straight line). The default
  0.30 m is the robot's footprint radius: two waypoints closer than that would be the same stop.
  Rejection sampling with a capped number of proposals (``max_attempts``), then
  :class:`~gat_sim.errors.SamplingError`. Random sequential packing of disks jams near 55 %
  coverage; the free public area of the default venue is about 65 m², which limits the spacing
  for 125 waypoints to roughly 0.6 m (the default is well below that).
- **Paths**: :func:`geodesic_paths` gives, for every pair, the path the base drives (8-connected
  Dijkstra on the grid, collinear pruning, greedy line-of-sight shortcutting: the same procedure
  as :func:`gat_sim.navigation.distance_matrix` with ``method="smoothed"``) and the matrix of
  their lengths. The path from j to i is the path from i to j reversed, so the matrix is
  symmetric and a tour driven along these paths is exactly as long as the tour on the matrix.
  :func:`patrol_distance_matrix` returns the matrix only (it calls the navigation module).

Assumptions the paper leaves open: waypoints are 2D positions (no yaw: the base is holonomic and
patrolling has no heading requirement). The public area's obstacles are the walls, the door leaf
and the fixed lounge furniture (:attr:`gat_sim.room.Room.furniture`); scenes place their sampled
objects in the training room only, so the default grid is the room's own footprints.
"""

from __future__ import annotations

import functools
import logging
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.sparse.csgraph import dijkstra

from gat_sim.errors import InvalidArgumentError, SamplingError, UnreachableError
from gat_sim.footprints import Rect
from gat_sim.navigation import (
    DEFAULT_GRID_RESOLUTION_M,
    OccupancyGrid,
    Path2D,
    distance_matrix,
    room_grid,
    tree_path,
)
from gat_sim.robot import LIMITS
from gat_sim.room import Room, default_room

__all__ = [
    "DEFAULT_GRID_RESOLUTION_M",
    "DEFAULT_MIN_SPACING_M",
    "RSA_JAMMING_COVERAGE",
    "GeodesicPaths",
    "geodesic_paths",
    "max_patrol_waypoints",
    "patrol_distance_matrix",
    "sample_patrol_waypoints",
    "tour_length_m",
]

log = logging.getLogger(__name__)

#: Default minimum distance between two waypoints [m]: the robot's footprint radius.
DEFAULT_MIN_SPACING_M = LIMITS.footprint_radius_m
#: Default proposals per waypoint before :class:`SamplingError`.
DEFAULT_ATTEMPTS_PER_WAYPOINT = 200
#: Random sequential addition of disks jams at 54.7 % coverage (Feder, J. Theor. Biol. 87 (1980)
#: 237-254), the limit of :func:`sample_patrol_waypoints`' rejection sampling.
RSA_JAMMING_COVERAGE = 0.547


def _as_rng(rng: np.random.Generator | int) -> np.random.Generator:
    if isinstance(rng, np.random.Generator):
        return rng
    if isinstance(rng, bool) or not isinstance(rng, (int, np.integer)) or rng < 0:
        raise InvalidArgumentError(
            f"rng must be a numpy Generator or a non-negative integer seed, got {rng!r}"
        )
    return np.random.default_rng(int(rng))


def sample_patrol_waypoints(
    room: Room,
    n: int,
    rng: np.random.Generator | int,
    grid: OccupancyGrid,
    *,
    min_spacing_m: float = DEFAULT_MIN_SPACING_M,
    max_attempts: int | None = None,
    regions: Sequence[Rect] | None = None,
) -> np.ndarray:
    """``n`` reachable waypoints in the public area, at least ``min_spacing_m`` apart.

    Proposals are uniform over the union of the regions (a region is picked with probability
    proportional to its area, then a point uniform in it) and accepted when the robot may stand
    there (free grid cell), the point is in the grid component of the first accepted waypoint,
    and it is at least ``min_spacing_m`` from every accepted waypoint.

    Args:
        room: The venue (its ``patrol_area``: corridor and lounge).
        n: Number of waypoints (>= 1).
        rng: A ``np.random.Generator`` (e.g. an env's ``np_random``) or an integer seed.
        grid: The occupancy grid the robot navigates on (:func:`gat_sim.navigation.room_grid` of the room).
        min_spacing_m: Minimum distance between two waypoints [m] (>= 0).
        max_attempts: Cap on proposals in total (default ``200 · n``).
        regions: Regions to sample in (default ``room.patrol_area``).

    Returns:
        (n, 2) float64 positions [m], world frame, in the order they were drawn.

    Raises:
        InvalidArgumentError: bad ``n``, spacing or attempts.
        SamplingError: fewer than ``n`` waypoints were accepted within ``max_attempts``.
    """
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
        raise InvalidArgumentError(f"n must be an integer >= 1, got {n!r}")
    if not (isinstance(min_spacing_m, (int, float)) and math.isfinite(min_spacing_m)):
        raise InvalidArgumentError(f"min_spacing_m must be a finite number, got {min_spacing_m!r}")
    if min_spacing_m < 0:
        raise InvalidArgumentError(f"min_spacing_m must be >= 0 m, got {min_spacing_m!r}")
    attempts = DEFAULT_ATTEMPTS_PER_WAYPOINT * int(n) if max_attempts is None else max_attempts
    if isinstance(attempts, bool) or not isinstance(attempts, (int, np.integer)) or attempts < n:
        raise InvalidArgumentError(f"max_attempts must be an integer >= n ({n}), got {attempts!r}")
    gen = _as_rng(rng)
    rects = tuple(room.patrol_area if regions is None else regions)
    if not rects:
        raise InvalidArgumentError("regions must hold at least one rectangle")
    areas = np.array([r.area_m2 for r in rects])
    probs = areas / areas.sum()
    labels = grid.labels()
    out = np.empty((int(n), 2))
    count = 0
    component = 0
    spacing2 = float(min_spacing_m) ** 2
    for _ in range(int(attempts)):
        r = rects[int(gen.choice(len(rects), p=probs))]
        xy = np.array([gen.uniform(r.xmin, r.xmax), gen.uniform(r.ymin, r.ymax)])
        if not grid.is_free(xy):
            continue
        label = int(labels[grid.cell_of(xy)])
        if component and label != component:
            continue
        if count and np.min(np.sum((out[:count] - xy) ** 2, axis=1)) < spacing2:
            continue
        out[count] = xy
        count += 1
        component = component or label
        if count == n:
            return out
    raise SamplingError(
        f"placed only {count} of {n} patrol waypoints {min_spacing_m} m apart in "
        f"{attempts} attempts (free public area about {_free_area_m2(grid, rects):.1f} m²); "
        f"ask for fewer waypoints or a smaller min_spacing_m"
    )


@functools.lru_cache(maxsize=8)
def max_patrol_waypoints(min_spacing_m: float = DEFAULT_MIN_SPACING_M) -> int | None:
    """The most waypoints :func:`sample_patrol_waypoints` can place ``min_spacing_m`` [m] apart
    in the default venue's public area; None (no bound) for a spacing of 0.

    Disks of diameter ``min_spacing_m`` (two waypoints closer than that are refused) on the free
    public area (grid cells of :attr:`Room.patrol_area` where the robot's footprint fits) cover
    at most :data:`RSA_JAMMING_COVERAGE` of it when placed at random: about 450 on the default
    venue at :data:`DEFAULT_MIN_SPACING_M` (65 m² free, 0.30 m spacing). Beyond this count the
    sampler spends its capped proposals and fails (minutes for large counts); below it, an E1
    suite's time grows faster than N² (125 waypoints about 23 s per instance, 400 about 110 s).
    """
    if min_spacing_m <= 0:
        return None
    room = default_room()
    disk_m2 = math.pi * (min_spacing_m / 2) ** 2
    return int(RSA_JAMMING_COVERAGE * _free_area_m2(room_grid(room), room.patrol_area) / disk_m2)


def _free_area_m2(grid: OccupancyGrid, rects: Sequence[Rect]) -> float:
    nx, ny = grid.shape
    xs = grid.origin_xy[0] + (np.arange(nx) + 0.5) * grid.resolution_m
    ys = grid.origin_xy[1] + (np.arange(ny) + 0.5) * grid.resolution_m
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    inside = np.zeros(grid.shape, dtype=bool)
    for r in rects:
        inside |= (gx >= r.xmin) & (gx <= r.xmax) & (gy >= r.ymin) & (gy <= r.ymax)
    return float(np.sum(inside & grid.free)) * grid.resolution_m**2


def patrol_distance_matrix(waypoints: np.ndarray, grid: OccupancyGrid | None = None) -> np.ndarray:
    """Geodesic distances [m] between waypoints: :func:`gat_sim.navigation.distance_matrix`
    (``method="smoothed"``), the graph G of the planner's spatial level for E1.

    Args:
        waypoints: (n, 2) positions [m].
        grid: The occupancy grid (default: :func:`gat_sim.navigation.room_grid` of the default venue).

    Raises:
        UnreachableError: a waypoint is blocked (names it).
    """
    grid = room_grid(default_room()) if grid is None else grid
    pts = _check_points(waypoints)
    names = [f"waypoint {k}" for k in range(len(pts))]
    return distance_matrix(grid, list(pts), method="smoothed", names=names)


def _check_points(waypoints: np.ndarray) -> np.ndarray:
    pts = np.asarray(waypoints, dtype=float)
    if pts.ndim != 2 or pts.shape[1] != 2 or not np.all(np.isfinite(pts)):
        raise InvalidArgumentError(f"waypoints must be a finite (n, 2) array, got {pts.shape}")
    return pts


@dataclass(frozen=True, eq=False)
class GeodesicPaths:
    """The driven paths between every pair of waypoints and their lengths.

    Attributes:
        waypoints: (n, 2) positions [m].
        matrix_m: (n, n) path lengths [m], symmetric, zero diagonal.
        paths: ``paths[i][j]`` for i < j: (m, 2) polyline [m] from waypoint i to waypoint j.
    """

    waypoints: np.ndarray
    matrix_m: np.ndarray
    paths: tuple[tuple[np.ndarray, ...], ...]

    def path(self, i: int, j: int) -> np.ndarray:
        """The polyline [m] from waypoint ``i`` to waypoint ``j`` (a copy; (1, 2) when i == j)."""
        n = len(self.waypoints)
        for name, k in (("i", i), ("j", j)):
            if not 0 <= k < n:
                raise InvalidArgumentError(f"{name} must be in [0, {n}), got {k}")
        if i == j:
            return self.waypoints[i : i + 1].copy()
        if i < j:
            return self.paths[i][j - i - 1].copy()
        return self.paths[j][i - j - 1][::-1].copy()


def geodesic_paths(grid: OccupancyGrid, waypoints: np.ndarray) -> GeodesicPaths:
    """Smoothed shortest paths between all pairs of waypoints (see the module docstring).

    One Dijkstra per waypoint on the grid graph; for i < j the grid path from i to j is pruned,
    its ends set to the exact waypoints and shortcut by line of sight. Lengths agree with
    :func:`gat_sim.navigation.distance_matrix` (``method="smoothed"``).

    Raises:
        UnreachableError: a waypoint is not on a free cell, or two are not connected.
    """
    pts = _check_points(waypoints)
    n = len(pts)
    cells = []
    for k, xy in enumerate(pts):
        if not grid.is_free(xy):
            raise UnreachableError(f"waypoint {k} at ({xy[0]:.3f}, {xy[1]:.3f}) m is not free")
        cells.append(grid.cell_of(xy))
    ny = grid.shape[1]
    flat = np.asarray([c[0] * ny + c[1] for c in cells], dtype=np.int64)
    matrix = np.zeros((n, n))
    rows: list[tuple[np.ndarray, ...]] = []
    if n == 0:
        return GeodesicPaths(pts.copy(), matrix, ())
    dist, pred = dijkstra(grid.graph(), directed=False, indices=flat, return_predecessors=True)
    for i in range(n):
        row = []
        for j in range(i + 1, n):
            if not np.isfinite(dist[i, flat[j]]):
                raise UnreachableError(f"waypoints {i} and {j} are not connected on the grid")
            poly = tree_path(grid, pred[i], int(flat[i]), int(flat[j]), pts[i], pts[j])
            poly.setflags(write=False)
            row.append(poly)
            matrix[i, j] = matrix[j, i] = Path2D(poly).length_m
        rows.append(tuple(row))
    wp = pts.copy()
    for arr in (wp, matrix):
        arr.setflags(write=False)
    return GeodesicPaths(wp, matrix, tuple(rows))


def tour_length_m(matrix_m: np.ndarray, order: Sequence[int], *, closed: bool = True) -> float:
    """Length [m] of visiting ``order`` on a distance matrix (closed: back to the first)."""
    m = np.asarray(matrix_m, dtype=float)
    idx = np.asarray(order, dtype=np.int64)
    if idx.ndim != 1 or (len(idx) and (idx.min() < 0 or idx.max() >= len(m))):
        raise InvalidArgumentError(f"order must index rows of the {len(m)}x{len(m)} matrix")
    if len(idx) < 2:
        return 0.0
    total = float(m[idx[:-1], idx[1:]].sum())
    if closed:
        total += float(m[idx[-1], idx[0]])
    return total
