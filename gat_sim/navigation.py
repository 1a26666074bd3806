"""Navigation of the holonomic base: occupancy grid, paths, geodesic distances.

Where the base stands to irradiate a surface (approach poses) and the planner's graph G between
them are :mod:`gat_sim.approach`'s.

The room is a 2D grid of square cells of ``resolution_m`` (default 5 cm). Each cell stores its
*clearance*: the distance [m] from its center to the nearest obstacle (the exact signed distance to
the obstacle footprints and the room bounds, or, from a LiDAR scan, the distance to the nearest hit
cell). The robot is a disk of ``robot_radius_m``; a cell is *free* when its clearance exceeds the
robot radius plus half the cell diagonal, so that the robot's disk is collision free anywhere inside
a free cell, not only at its center (the clearance field is 1-Lipschitz). This conservative
inflation costs ``resolution_m / sqrt(2)`` of passage width (3.5 cm at 5 cm cells); a finer grid
gives it back.

Paths are planned with A* on the 8-connected grid (octile heuristic, no corner cutting), then
smoothed by greedy line-of-sight shortcutting. The line-of-sight test samples the segment every
quarter cell and requires every sample's cell to be free; a point between samples is within an
eighth of a cell of one, so the robot's true clearance along a smoothed path is at least
``robot_radius_m - resolution_m / 8`` in the worst case and ``robot_radius_m`` at the samples.

The geodesic distance matrix between poses (the graph G of the planner's spatial level) is computed
with one Dijkstra per source on the same graph (``scipy.sparse.csgraph``, in C), either as the
8-connected grid length or as the length of the smoothed path the executor will drive
(``method="smoothed"``, the default). Yaw does not enter the distance: the base is holonomic and
turns while it drives.

Assumptions the paper leaves open: the map is 2D (obstacle footprints are their floor projections;
the arm stays within the base footprint while driving, so only the base disk is checked), and the
robot footprint is the disk circumscribing the three-wheeled base.
"""

from __future__ import annotations

import heapq
import logging
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from gat_sim.errors import InvalidArgumentError, UnreachableError
from gat_sim.footprints import Footprint
from gat_sim.robot import LIMITS
from gat_sim.room import Room

__all__ = [
    "DEFAULT_GRID_RESOLUTION_M",
    "OccupancyGrid",
    "Path2D",
    "collinear_prune",
    "distance_matrix",
    "geodesic_legs",
    "plan_path",
    "room_grid",
    "smooth_path",
    "starting_at",
    "tree_path",
]

logger = logging.getLogger(__name__)

_SQRT2 = math.sqrt(2.0)
# 8-connected moves (dx, dy) and their lengths in cells.
_MOVES = ((1, 0), (-1, 0), (0, 1), (0, -1), (1, 1), (1, -1), (-1, 1), (-1, -1))
_MOVE_COST = (1.0, 1.0, 1.0, 1.0, _SQRT2, _SQRT2, _SQRT2, _SQRT2)
# Clearances beyond this are stored as this value [m]: planning only needs small clearances, and the
# cap lets each obstacle update only the cells near it.
MAX_CLEARANCE_M = 2.0
#: Default occupancy grid cell [m] of the executor's, the planner's and the patrol's grids (the
#: robot's 0.30 m footprint radius is 6 cells).
DEFAULT_GRID_RESOLUTION_M = 0.05
# How far a start pose that lies in an inflated cell may be snapped to the nearest free cell [m].
DEFAULT_SNAP_RADIUS_M = 0.15


def _check_xy(name: str, value: Sequence[float]) -> None:
    if len(value) != 2 or not all(math.isfinite(float(v)) for v in value):
        raise InvalidArgumentError(f"{name} must be two finite numbers, got {value!r}")


@dataclass(frozen=True)
class Path2D:
    """A planned base path.

    Attributes:
        waypoints: (n, 2) positions in [m], first the start, last the goal.
        start_yaw: Yaw at the start in [rad].
        goal_yaw: Yaw at the goal in [rad].
    """

    waypoints: np.ndarray
    start_yaw: float = 0.0
    goal_yaw: float = 0.0

    @property
    def length_m(self) -> float:
        """Total length in [m]."""
        return float(np.sum(np.linalg.norm(np.diff(self.waypoints, axis=0), axis=1)))


@dataclass(eq=False)
class OccupancyGrid:
    """A 2D grid of the room with a clearance field.

    Build one with :meth:`from_footprints` (the map) or :meth:`from_points` (a LiDAR scan); combine
    them with :meth:`add_points`. Cell ``(ix, iy)`` has its center at
    ``origin_xy + (ix + 0.5, iy + 0.5) * resolution_m``; arrays are indexed ``[ix, iy]``.

    Attributes:
        origin_xy: World position of the grid's lower-left corner in [m].
        resolution_m: Cell side in [m].
        clearance_m: (nx, ny) distance from each cell center to the nearest obstacle in [m]
            (<= 0 inside an obstacle or outside the room; capped at ``MAX_CLEARANCE_M`` = 2 m
            when built from footprints).
        robot_radius_m: Radius of the robot's footprint disk in [m].
    """

    origin_xy: np.ndarray
    resolution_m: float
    clearance_m: np.ndarray
    robot_radius_m: float
    _graph: csr_matrix | None = field(default=None, init=False, repr=False)
    _labels: np.ndarray | None = field(default=None, init=False, repr=False)

    def __post_init__(self) -> None:
        if not (math.isfinite(self.resolution_m) and self.resolution_m > 0):
            raise InvalidArgumentError(f"resolution_m must be > 0, got {self.resolution_m}")
        if not (math.isfinite(self.robot_radius_m) and self.robot_radius_m >= 0):
            raise InvalidArgumentError(f"robot_radius_m must be >= 0, got {self.robot_radius_m}")
        self.origin_xy = np.asarray(self.origin_xy, dtype=float)
        self.clearance_m = np.asarray(self.clearance_m, dtype=float)
        if self.clearance_m.ndim != 2 or min(self.clearance_m.shape) < 2:
            raise InvalidArgumentError(
                f"clearance_m must be a 2D array, got {self.clearance_m.shape}"
            )

    # ----------------------------------------------------------------- construction
    @staticmethod
    def _cell_centers(
        bounds: tuple[float, float, float, float], resolution_m: float
    ) -> tuple[np.ndarray, np.ndarray]:
        xmin, ymin, xmax, ymax = bounds
        if not (xmax > xmin and ymax > ymin):
            raise InvalidArgumentError(f"bounds must be (xmin, ymin, xmax, ymax), got {bounds}")
        nx = max(2, math.ceil((xmax - xmin) / resolution_m))
        ny = max(2, math.ceil((ymax - ymin) / resolution_m))
        xs = xmin + (np.arange(nx) + 0.5) * resolution_m
        ys = ymin + (np.arange(ny) + 0.5) * resolution_m
        return np.asarray([xmin, ymin]), np.stack(np.meshgrid(xs, ys, indexing="ij"), axis=-1)

    @classmethod
    def from_footprints(
        cls,
        footprints: Sequence[Footprint],
        bounds: tuple[float, float, float, float],
        robot_radius_m: float,
        resolution_m: float = 0.05,
    ) -> OccupancyGrid:
        """The grid of a room from its obstacle footprints (the map).

        Args:
            footprints: Obstacles' floor projections.
            bounds: The room's free interior (xmin, ymin, xmax, ymax) in [m]; walls lie outside.
            robot_radius_m: Radius of the robot's footprint in [m].
            resolution_m: Cell side in [m].
        """
        origin, centers = cls._cell_centers(bounds, resolution_m)
        xmin, ymin, xmax, ymax = bounds
        x, y = centers[..., 0], centers[..., 1]
        clearance = np.minimum.reduce([x - xmin, xmax - x, y - ymin, ymax - y])
        clearance = np.minimum(clearance, MAX_CLEARANCE_M)
        nx, ny = clearance.shape
        for fp in footprints:
            # Only cells within MAX_CLEARANCE_M of the footprint's bounding box can change.
            r = fp.bounding_radius_m + MAX_CLEARANCE_M
            cx, cy = fp.center_xy
            i0 = max(0, math.floor((cx - r - xmin) / resolution_m))
            i1 = min(nx, math.ceil((cx + r - xmin) / resolution_m) + 1)
            j0 = max(0, math.floor((cy - r - ymin) / resolution_m))
            j1 = min(ny, math.ceil((cy + r - ymin) / resolution_m) + 1)
            if i0 >= i1 or j0 >= j1:
                continue
            window = clearance[i0:i1, j0:j1]
            np.minimum(window, fp.signed_distance(centers[i0:i1, j0:j1]), out=window)
        return cls(origin, resolution_m, clearance, robot_radius_m)

    @classmethod
    def from_points(
        cls,
        points_xyz: np.ndarray,
        bounds: tuple[float, float, float, float],
        robot_radius_m: float,
        resolution_m: float = 0.05,
        z_range_m: tuple[float, float] = (0.05, 2.0),
    ) -> OccupancyGrid:
        """The grid of a room from a LiDAR point cloud alone (the map is not trusted).

        Args:
            points_xyz: (n, 3) hit points in the world frame [m] (non-finite rows, i.e. rays that
                hit nothing, are ignored).
            bounds: The region to map (xmin, ymin, xmax, ymax) in [m]; outside counts as occupied.
            robot_radius_m: Radius of the robot's footprint in [m].
            resolution_m: Cell side in [m].
            z_range_m: Only points with z in this range are obstacles (drops floor hits and the
                ceiling) [m].
        """
        origin, centers = cls._cell_centers(bounds, resolution_m)
        xmin, ymin, xmax, ymax = bounds
        x, y = centers[..., 0], centers[..., 1]
        clearance = np.minimum.reduce([x - xmin, xmax - x, y - ymin, ymax - y])
        grid = cls(origin, resolution_m, clearance, robot_radius_m)
        grid.add_points(points_xyz, z_range_m=z_range_m)
        return grid

    def add_points(
        self, points_xyz: np.ndarray, z_range_m: tuple[float, float] = (0.05, 2.0)
    ) -> int:
        """Mark the cells hit by a point cloud (world frame) as obstacles; returns how many cells.

        A hit cell's clearance becomes 0; every other cell's clearance is lowered to the distance
        to the nearest hit cell minus half a cell diagonal (a hit may lie anywhere in its cell).
        """
        pts = np.asarray(points_xyz, dtype=float)
        if pts.ndim != 2 or pts.shape[1] != 3:
            raise InvalidArgumentError(f"points_xyz must be (n, 3), got {pts.shape}")
        pts = pts[np.all(np.isfinite(pts), axis=1)]
        pts = pts[(pts[:, 2] >= z_range_m[0]) & (pts[:, 2] <= z_range_m[1])]
        idx = np.floor((pts[:, :2] - self.origin_xy) / self.resolution_m).astype(int)
        nx, ny = self.shape
        inside = (idx[:, 0] >= 0) & (idx[:, 0] < nx) & (idx[:, 1] >= 0) & (idx[:, 1] < ny)
        idx = idx[inside]
        if len(idx) == 0:
            return 0
        hit = np.zeros(self.shape, dtype=bool)
        hit[idx[:, 0], idx[:, 1]] = True
        from scipy import ndimage  # here: commands that never build a grid skip its import

        dist = ndimage.distance_transform_edt(~hit) * self.resolution_m
        dist = np.where(hit, 0.0, np.maximum(dist - self.resolution_m / _SQRT2, 0.0))
        self.clearance_m = np.minimum(self.clearance_m, dist)
        self._graph = None
        self._labels = None
        return int(hit.sum())

    # ----------------------------------------------------------------- queries
    @property
    def shape(self) -> tuple[int, int]:
        return (int(self.clearance_m.shape[0]), int(self.clearance_m.shape[1]))

    @property
    def free(self) -> np.ndarray:
        """(nx, ny) bool: cells where the robot's whole disk is collision free."""
        return self.clearance_m > self.robot_radius_m + self.resolution_m / _SQRT2

    def cell_of(self, xy: Sequence[float] | np.ndarray) -> tuple[int, int]:
        """The cell index (ix, iy) containing a world point; raises if outside the grid."""
        ix, iy = (
            int(v) for v in np.floor((np.asarray(xy[:2]) - self.origin_xy) / self.resolution_m)
        )
        nx, ny = self.shape
        if not (0 <= ix < nx and 0 <= iy < ny):
            raise InvalidArgumentError(
                f"point {tuple(float(v) for v in xy[:2])} is outside the grid "
                f"[{self.origin_xy[0]:.2f}, {self.origin_xy[0] + nx * self.resolution_m:.2f}] x "
                f"[{self.origin_xy[1]:.2f}, {self.origin_xy[1] + ny * self.resolution_m:.2f}] m"
            )
        return ix, iy

    def center_of(self, cell: tuple[int, int]) -> np.ndarray:
        """World position [m] of a cell's center."""
        return self.origin_xy + (np.asarray(cell, dtype=float) + 0.5) * self.resolution_m

    def is_free(self, xy: Sequence[float] | np.ndarray) -> bool:
        """Whether the robot may stand with its center at ``xy`` [m]."""
        try:
            ix, iy = self.cell_of(xy)
        except InvalidArgumentError:
            return False
        return bool(self.free[ix, iy])

    def clearance_at(self, xy: np.ndarray) -> np.ndarray:
        """Clearance [m] of the cells containing points ``xy`` (..., 2); -inf outside the grid."""
        idx = np.floor((np.asarray(xy) - self.origin_xy) / self.resolution_m).astype(int)
        nx, ny = self.shape
        ix, iy = idx[..., 0], idx[..., 1]
        ok = (ix >= 0) & (ix < nx) & (iy >= 0) & (iy < ny)
        out = np.full(idx.shape[:-1], -np.inf)
        # Flat cell numbers, not a boolean index of the (..., 2) cells: the tracker asks this of
        # every LiDAR return of every scan.
        out[ok] = self.clearance_m.take(ix[ok] * ny + iy[ok])
        return out

    def line_of_sight(self, a: np.ndarray, b: np.ndarray) -> bool:
        """Whether the straight segment a→b [m] stays in free cells (sampled every quarter cell)."""
        a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
        n = max(2, math.ceil(float(np.linalg.norm(b - a)) / (0.25 * self.resolution_m)) + 1)
        pts = a + np.linspace(0.0, 1.0, n)[:, None] * (b - a)
        return bool(
            np.all(self.clearance_at(pts) > self.robot_radius_m + self.resolution_m / _SQRT2)
        )

    def labels(self) -> np.ndarray:
        """(nx, ny) int: connected component of each free cell (0 for blocked cells).

        Without corner cutting, 8-connected moves reach exactly the 4-connected components.
        """
        if self._labels is None:
            from scipy import ndimage

            self._labels, _ = ndimage.label(self.free)
        return self._labels

    def connected(self, a_xy: Sequence[float], b_xy: Sequence[float]) -> bool:
        """Whether a free path exists between two free points."""
        la, lb = self.labels()[self.cell_of(a_xy)], self.labels()[self.cell_of(b_xy)]
        return bool(la != 0 and la == lb)

    def graph(self) -> csr_matrix:
        """The 8-connected graph of free cells (flat index ``ix * ny + iy``), edge weights in [m].

        A diagonal edge needs both cells it cuts the corner of to be free (no corner cutting).
        """
        if self._graph is None:
            free = self.free
            nx, ny = self.shape
            flat = np.arange(nx * ny).reshape(nx, ny)
            rows, cols, weights = [], [], []
            for (dx, dy), cost in zip(_MOVES, _MOVE_COST, strict=True):
                sx = slice(max(0, -dx), nx - max(0, dx))
                sy = slice(max(0, -dy), ny - max(0, dy))
                tx = slice(max(0, dx), nx - max(0, -dx))
                ty = slice(max(0, dy), ny - max(0, -dy))
                ok = free[sx, sy] & free[tx, ty]
                if dx and dy:
                    ok &= free[tx, sy] & free[sx, ty]
                rows.append(flat[sx, sy][ok])
                cols.append(flat[tx, ty][ok])
                weights.append(np.full(int(ok.sum()), cost * self.resolution_m))
            self._graph = csr_matrix(
                (np.concatenate(weights), (np.concatenate(rows), np.concatenate(cols))),
                shape=(nx * ny, nx * ny),
            )
        return self._graph

    def nearest_free_cell(self, xy: ArrayLike, max_distance_m: float) -> tuple[int, int] | None:
        """The free cell nearest to ``xy`` within ``max_distance_m``, or None."""
        xy = np.asarray(xy, dtype=float)
        cx, cy = self.cell_of(xy)
        r = math.ceil(max_distance_m / self.resolution_m)
        nx, ny = self.shape
        x0, x1, y0, y1 = max(0, cx - r), min(nx, cx + r + 1), max(0, cy - r), min(ny, cy + r + 1)
        window = self.free[x0:x1, y0:y1]
        if not window.any():
            return None
        ii, jj = np.nonzero(window)
        centers = self.origin_xy + (np.stack([ii + x0, jj + y0], axis=1) + 0.5) * self.resolution_m
        d = np.linalg.norm(centers - np.asarray(xy[:2]), axis=1)
        k = int(np.argmin(d))
        if d[k] > max_distance_m:
            return None
        return int(ii[k] + x0), int(jj[k] + y0)


def _pose_xy(pose: ArrayLike) -> np.ndarray:
    pose = np.asarray(pose, dtype=float).reshape(-1)
    if len(pose) < 2 or not all(math.isfinite(float(v)) for v in pose):
        raise InvalidArgumentError(f"pose must be (x, y[, yaw]) finite numbers, got {pose!r}")
    return np.asarray([float(pose[0]), float(pose[1])])


def _yaw(pose: ArrayLike) -> float:
    p = np.asarray(pose, dtype=float).reshape(-1)
    return float(p[2]) if len(p) > 2 else 0.0


def _goal_name(goal: ArrayLike, name: str | None) -> str:
    goal = np.asarray(goal, dtype=float).reshape(-1)
    where = f"({float(goal[0]):.3f}, {float(goal[1]):.3f}) m"
    return f"{name} at {where}" if name else where


def _start_cell(grid: OccupancyGrid, start_xy: np.ndarray, snap_radius_m: float) -> tuple[int, int]:
    if grid.is_free(start_xy):
        return grid.cell_of(start_xy)
    cell = grid.nearest_free_cell(start_xy, snap_radius_m)
    if cell is None:
        raise UnreachableError(
            f"start ({start_xy[0]:.3f}, {start_xy[1]:.3f}) m is not free and no free cell lies "
            f"within {snap_radius_m} m"
        )
    logger.debug("start %s not free; snapped to cell %s", start_xy, cell)
    return cell


def _astar(
    grid: OccupancyGrid, start: tuple[int, int], goal: tuple[int, int]
) -> list[tuple[int, int]]:
    """A* on the 8-connected free cells (octile heuristic, no corner cutting). Empty if none."""
    free = grid.free
    nx, ny = grid.shape
    gx, gy = goal

    def h(x: int, y: int) -> float:
        dx, dy = abs(x - gx), abs(y - gy)
        return (dx + dy) + (_SQRT2 - 2.0) * min(dx, dy)

    g = np.full((nx, ny), np.inf)
    parent = np.full((nx, ny, 2), -1, dtype=np.int64)
    closed = np.zeros((nx, ny), dtype=bool)
    g[start] = 0.0
    heap: list[tuple[float, float, int, int]] = [(h(*start), 0.0, start[0], start[1])]
    while heap:
        _, gc, x, y = heapq.heappop(heap)
        if closed[x, y]:
            continue
        closed[x, y] = True
        if (x, y) == goal:
            out = [(x, y)]
            while (x, y) != start:
                x, y = (int(v) for v in parent[x, y])
                out.append((x, y))
            return out[::-1]
        for (dx, dy), cost in zip(_MOVES, _MOVE_COST, strict=True):
            u, v = x + dx, y + dy
            if not (0 <= u < nx and 0 <= v < ny) or not free[u, v] or closed[u, v]:
                continue
            if dx and dy and not (free[u, y] and free[x, v]):
                continue
            ng = gc + cost
            if ng < g[u, v]:
                g[u, v] = ng
                parent[u, v] = (x, y)
                heapq.heappush(heap, (ng + h(u, v), ng, u, v))
    return []


def smooth_path(grid: OccupancyGrid, waypoints: np.ndarray) -> np.ndarray:
    """Greedy line-of-sight shortcutting: from each kept point, jump to the farthest visible one.

    Args:
        grid: The grid the path was planned on.
        waypoints: (n, 2) positions in [m].

    Returns:
        (m, 2) positions, m <= n, same first and last point.
    """
    pts = np.asarray(waypoints, dtype=float)
    if len(pts) <= 2:
        return pts.copy()
    out = [pts[0]]
    i = 0
    while i < len(pts) - 1:
        # Binary-free scan from the far end: the first visible point is the farthest one.
        j = len(pts) - 1
        while j > i + 1 and not grid.line_of_sight(pts[i], pts[j]):
            j -= 1
        out.append(pts[j])
        i = j
    return np.asarray(out)


def collinear_prune(cells: list[tuple[int, int]]) -> list[tuple[int, int]]:
    """Keep only the cells where the grid path changes direction (cheaper smoothing)."""
    if len(cells) <= 2:
        return cells
    out = [cells[0]]
    for k in range(1, len(cells) - 1):
        d0 = (cells[k][0] - cells[k - 1][0], cells[k][1] - cells[k - 1][1])
        d1 = (cells[k + 1][0] - cells[k][0], cells[k + 1][1] - cells[k][1])
        if d0 != d1:
            out.append(cells[k])
    out.append(cells[-1])
    return out


def plan_path(
    grid: OccupancyGrid,
    start: ArrayLike,
    goal: ArrayLike,
    *,
    goal_name: str | None = None,
    smooth: bool = True,
    snap_radius_m: float = DEFAULT_SNAP_RADIUS_M,
) -> Path2D:
    """A collision-free base path from ``start`` to ``goal`` poses (x, y[, yaw]).

    The first waypoint is the exact start and the last the exact goal; between them the path runs
    through free cell centers (then shortcut when ``smooth``).

    Args:
        grid: The occupancy grid.
        start: Start pose (x [m], y [m], yaw [rad]); if its cell is not free (the robot was
            pushed into the inflation band), the path starts from the nearest free cell within
            ``snap_radius_m``.
        goal: Goal pose (x [m], y [m], yaw [rad]); must be free.
        goal_name: What the goal is (an object id), for the error message.
        smooth: Apply line-of-sight shortcutting.
        snap_radius_m: See ``start``.

    Raises:
        UnreachableError: the goal is blocked, outside the grid, or not connected to the start; the
            message names the goal. The search visits each cell at most once, so it never loops.
    """
    s_xy, g_xy = _pose_xy(start), _pose_xy(goal)
    try:
        g_cell = grid.cell_of(g_xy)
    except InvalidArgumentError as err:
        raise UnreachableError(
            f"goal {_goal_name(goal, goal_name)} is unreachable: {err}"
        ) from None
    if not grid.free[g_cell]:
        raise UnreachableError(
            f"goal {_goal_name(goal, goal_name)} is unreachable: it lies within "
            f"{grid.robot_radius_m + grid.resolution_m / _SQRT2:.3f} m of an obstacle "
            f"(clearance {grid.clearance_m[g_cell]:.3f} m)"
        )
    s_cell = _start_cell(grid, s_xy, snap_radius_m)
    labels = grid.labels()
    if labels[s_cell] != labels[g_cell]:
        raise UnreachableError(
            f"goal {_goal_name(goal, goal_name)} is unreachable: no free path connects it to the "
            f"start ({s_xy[0]:.3f}, {s_xy[1]:.3f}) m"
        )
    cells = _astar(grid, s_cell, g_cell)
    if not cells:  # Cannot happen when the labels agree; kept as a guard, not a loop.
        raise UnreachableError(f"goal {_goal_name(goal, goal_name)} is unreachable (A* exhausted)")
    cells = collinear_prune(cells)
    pts = np.asarray([grid.center_of(c) for c in cells])
    pts[0], pts[-1] = s_xy, g_xy
    if smooth:
        pts = smooth_path(grid, pts)
    return Path2D(pts, start_yaw=_yaw(start), goal_yaw=_yaw(goal))


def tree_path(
    grid: OccupancyGrid,
    predecessors: np.ndarray,
    source: int,
    target: int,
    source_xy: np.ndarray,
    target_xy: np.ndarray,
) -> np.ndarray:
    """The smoothed path the base drives between two poses, from a Dijkstra shortest-path tree.

    Args:
        grid: The occupancy grid.
        predecessors: One row of ``scipy.sparse.csgraph.dijkstra``'s predecessors, rooted at
            ``source`` (flat cell indices).
        source, target: Flat cell indices of the two poses' cells (``x * ny + y``).
        source_xy, target_xy: The poses themselves [m]; they replace their cells' centers as
            the path's end points.

    Returns:
        (k, 2) polyline [m]: the grid path, collinear cells pruned, line-of-sight shortcut.
    """
    ny = grid.shape[1]
    chain = [target]
    while chain[-1] != source:
        chain.append(int(predecessors[chain[-1]]))
    cells = collinear_prune([(c // ny, c % ny) for c in chain[::-1]])
    pts = np.asarray([grid.center_of(c) for c in cells])
    pts[0], pts[-1] = source_xy, target_xy
    return smooth_path(grid, pts)


def distance_matrix(
    grid: OccupancyGrid,
    poses: Sequence[Sequence[float]],
    *,
    method: Literal["grid", "smoothed"] = "smoothed",
    names: Sequence[str] | None = None,
    snap_radius_m: float = DEFAULT_SNAP_RADIUS_M,
) -> np.ndarray:
    """Geodesic distances [m] between poses (the graph G of the planner's spatial level).

    One Dijkstra per pose over the grid graph. ``method="grid"`` gives the 8-connected grid length
    (exact shortest path on the grid, up to ~8 % longer than the any-angle path);
    ``method="smoothed"`` gives the length of the shortcut path the executor drives (the matrix is
    then symmetrised by taking the shorter direction). Unreachable pairs are ``inf``.

    Args:
        grid: The occupancy grid.
        poses: (x, y[, yaw]) poses in [m], [rad].
        method: ``"grid"`` or ``"smoothed"``.
        names: Labels of the poses for error messages.
        snap_radius_m: Poses in an inflated cell are snapped to a free cell within this radius.

    Raises:
        UnreachableError: a pose is blocked with no free cell within ``snap_radius_m`` (names it).
    """
    if method not in ("grid", "smoothed"):
        raise InvalidArgumentError(f"method must be 'grid' or 'smoothed', got {method!r}")
    return _geodesics(grid, poses, method, names, snap_radius_m)[0]


def geodesic_legs(
    grid: OccupancyGrid,
    poses: Sequence[Sequence[float]],
    *,
    names: Sequence[str] | None = None,
    snap_radius_m: float = DEFAULT_SNAP_RADIUS_M,
) -> tuple[np.ndarray, dict[tuple[int, int], np.ndarray]]:
    """:func:`distance_matrix` (``method="smoothed"``) and the paths whose lengths it holds.

    Returns:
        ``(matrix [m], legs)``: ``legs[(i, j)]`` for i < j is the (k, 2) polyline [m] from pose
        i to pose j (the matrix's entry (i, j) and (j, i) is its length); pairs with no path
        have no leg.

    Raises:
        UnreachableError: as :func:`distance_matrix`.
    """
    return _geodesics(grid, poses, "smoothed", names, snap_radius_m)


def _geodesics(
    grid: OccupancyGrid,
    poses: Sequence[Sequence[float]],
    method: Literal["grid", "smoothed"],
    names: Sequence[str] | None,
    snap_radius_m: float,
) -> tuple[np.ndarray, dict[tuple[int, int], np.ndarray]]:
    n = len(poses)
    if names is not None and len(names) != n:
        raise InvalidArgumentError(f"names has {len(names)} entries for {n} poses")
    xys = [_pose_xy(p) for p in poses]
    cells = []
    for k, xy in enumerate(xys):
        try:
            cells.append(_start_cell(grid, xy, snap_radius_m))
        except (UnreachableError, InvalidArgumentError) as err:
            label = names[k] if names is not None else f"pose {k}"
            raise UnreachableError(f"{label}: {err}") from None
    legs: dict[tuple[int, int], np.ndarray] = {}
    if n == 0:
        return np.zeros((0, 0)), legs
    ny = grid.shape[1]
    flat = np.asarray([c[0] * ny + c[1] for c in cells])
    dist, pred = dijkstra(grid.graph(), directed=False, indices=flat, return_predecessors=True)
    out = np.zeros((n, n))
    for i in range(n):
        for j in range(n):
            if i == j:
                continue
            d_grid = dist[i, flat[j]]
            if not np.isfinite(d_grid):
                out[i, j] = np.inf
                continue
            # Endpoints off their cell centers: add the offsets (exact at the poses).
            d_grid += float(np.linalg.norm(xys[i] - grid.center_of(cells[i])))
            d_grid += float(np.linalg.norm(xys[j] - grid.center_of(cells[j])))
            if method == "grid" or j < i:
                out[i, j] = d_grid
                continue
            path = tree_path(grid, pred[i], int(flat[i]), int(flat[j]), xys[i], xys[j])
            legs[(i, j)] = path
            out[i, j] = Path2D(path).length_m
    if method == "smoothed":
        upper = np.triu(out, 1)
        out = upper + upper.T
    return out, legs


def room_grid(
    room: Room,
    footprints: Sequence[Footprint] | None = None,
    *,
    resolution_m: float = DEFAULT_GRID_RESOLUTION_M,
    robot_radius_m: float = LIMITS.footprint_radius_m,
) -> OccupancyGrid:
    """The occupancy grid of a venue and its obstacles: the grid of patrols (E1), of the
    executor (:class:`gat_sim.executor.Executor`) and of the planner's knowledge view.

    Args:
        room: The venue.
        footprints: Obstacles (default: the room's walls and door leaf; pass
            ``scene.footprints()`` to include the objects of a scene).
        resolution_m: Cell side [m].
        robot_radius_m: Radius of the robot's footprint disk [m].
    """
    fps = room.footprints() if footprints is None else tuple(footprints)
    b = room.bounds
    bounds = (b.xmin, b.ymin, b.xmax, b.ymax)
    key = (fps, bounds, float(robot_radius_m), float(resolution_m))
    try:
        made = _ROOM_GRIDS.get(key)
    except TypeError:  # a footprint with unhashable fields: build it every time
        return OccupancyGrid.from_footprints(fps, bounds, robot_radius_m, resolution_m)
    if made is None:
        made = OccupancyGrid.from_footprints(fps, bounds, robot_radius_m, resolution_m)
        made.clearance_m.flags.writeable = False
        if len(_ROOM_GRIDS) >= _ROOM_GRIDS_KEPT:
            del _ROOM_GRIDS[next(iter(_ROOM_GRIDS))]  # the oldest
        _ROOM_GRIDS[key] = made
    # A grid of its own: callers add LiDAR points to theirs (OccupancyGrid.add_points).
    return OccupancyGrid(
        made.origin_xy.copy(), resolution_m, made.clearance_m.copy(), robot_radius_m
    )


#: The grids :func:`room_grid` made last, by their footprints, bounds, radius and resolution:
#: an episode asks again and again for the grid of a believed map that has not changed (each
#: plan, re-plan and tracker map), and building one takes 0.1-0.2 s. A handful are kept.
_ROOM_GRIDS: dict[tuple, OccupancyGrid] = {}
_ROOM_GRIDS_KEPT = 8


def starting_at(xy: np.ndarray, waypoints: np.ndarray) -> np.ndarray:
    """``waypoints`` ((n, 2) [m]) from exactly ``xy``: a path planned from a pose in the
    inflation band starts at the nearest free cell, a few centimetres off
    (:func:`plan_path`), so the drive begins with that short move (a sweep that ended there
    made the chained trajectory of :meth:`gat_sim.sweep_planning.SweepPlanner.planned` jump)."""
    w = np.asarray(waypoints, dtype=float).reshape(-1, 2)
    start = np.asarray(xy, dtype=float)[:2]
    return w if np.array_equal(w[0], start) else np.vstack([start, w])
