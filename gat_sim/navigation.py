"""Navigation of the holonomic base: paths and geodesic distances on the occupancy grid.

The grid itself (:class:`~gat_sim.occupancy.OccupancyGrid`, :func:`~gat_sim.occupancy.room_grid`)
is :mod:`gat_sim.occupancy`'s; they and ``DEFAULT_GRID_RESOLUTION_M`` are re-exported here, where
the planner and the executor have always imported them. Where the base stands to irradiate a
surface (approach poses) and the planner's graph G between them are :mod:`gat_sim.approach`'s.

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
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike
from scipy.sparse.csgraph import dijkstra

from gat_sim.errors import InvalidArgumentError, UnreachableError
from gat_sim.occupancy import (
    DEFAULT_GRID_RESOLUTION_M,
    GRID_MOVE_COSTS,
    GRID_MOVES,
    OccupancyGrid,
    room_grid,
)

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
        for (dx, dy), cost in zip(GRID_MOVES, GRID_MOVE_COSTS, strict=True):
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


def starting_at(xy: np.ndarray, waypoints: np.ndarray) -> np.ndarray:
    """``waypoints`` ((n, 2) [m]) from exactly ``xy``: a path planned from a pose in the
    inflation band starts at the nearest free cell, a few centimetres off
    (:func:`plan_path`), so the drive begins with that short move (a sweep that ended there
    made the chained trajectory of :meth:`gat_sim.sweep_planning.SweepPlanner.planned` jump)."""
    w = np.asarray(waypoints, dtype=float).reshape(-1, 2)
    start = np.asarray(xy, dtype=float)[:2]
    return w if np.array_equal(w[0], start) else np.vstack([start, w])
