"""The occupancy grid of the room: a clearance field on square cells, and the grid of a venue.

The room is a 2D grid of square cells of ``resolution_m`` (default 5 cm). Each cell stores its
*clearance*: the distance [m] from its center to the nearest obstacle (the exact signed distance to
the obstacle footprints and the room bounds, or, from a LiDAR scan, the distance to the nearest hit
cell). The robot is a disk of ``robot_radius_m``; a cell is *free* when its clearance exceeds the
robot radius plus half the cell diagonal, so that the robot's disk is collision free anywhere inside
a free cell, not only at its center (the clearance field is 1-Lipschitz). This conservative
inflation costs ``resolution_m / sqrt(2)`` of passage width (3.5 cm at 5 cm cells); a finer grid
gives it back. Paths on it are :mod:`gat_sim.navigation`'s.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike
from scipy.sparse import csr_matrix

from gat_sim.errors import InvalidArgumentError
from gat_sim.footprints import Footprint, FootprintKind
from gat_sim.robot import LIMITS
from gat_sim.room import Room

__all__ = [
    "DEFAULT_GRID_RESOLUTION_M",
    "GRID_MOVES",
    "GRID_MOVE_COSTS",
    "MAX_CLEARANCE_M",
    "OccupancyGrid",
    "room_grid",
]

_SQRT2 = math.sqrt(2.0)
#: The grid's 8-connected moves (dx, dy) and their lengths in cells.
GRID_MOVES = ((1, 0), (-1, 0), (0, 1), (0, -1), (1, 1), (1, -1), (-1, 1), (-1, -1))
GRID_MOVE_COSTS = (1.0, 1.0, 1.0, 1.0, _SQRT2, _SQRT2, _SQRT2, _SQRT2)
#: Clearances beyond this are stored as this value [m]: planning only needs small clearances,
#: and the cap lets each obstacle update only the cells near it.
MAX_CLEARANCE_M = 2.0
#: Footprint shapes whose nearby cells a grid build keeps (:func:`_footprint_near`): the demo's
#: 163 distinct shapes take 10.5 MB, so 512 (about three scenes) stay under 35 MB.
_FOOTPRINT_CACHE_SIZE = 512
#: Default occupancy grid cell [m] of the executor's, the planner's and the patrol's grids (the
#: robot's 0.30 m footprint radius is 6 cells).
DEFAULT_GRID_RESOLUTION_M = 0.05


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
        bounds: tuple[float, float, float, float],
        resolution_m: float,
        window: tuple[int, int, int, int] | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """The grid's origin and its cells' centres [m], (nx, ny, 2), or those of the cells
        ``window`` = (i0, i1, j0, j1) alone (rows i0:i1, columns j0:j1: the same values)."""
        xmin, ymin = bounds[0], bounds[1]
        nx, ny = OccupancyGrid._cell_counts(bounds, resolution_m)
        i0, i1, j0, j1 = (0, nx, 0, ny) if window is None else window
        xs = xmin + (np.arange(i0, i1) + 0.5) * resolution_m
        ys = ymin + (np.arange(j0, j1) + 0.5) * resolution_m
        return np.asarray([xmin, ymin]), np.stack(np.meshgrid(xs, ys, indexing="ij"), axis=-1)

    @staticmethod
    def _cell_counts(
        bounds: tuple[float, float, float, float], resolution_m: float
    ) -> tuple[int, int]:
        """Rows and columns (nx, ny) of the grid over ``bounds``."""
        xmin, ymin, xmax, ymax = bounds
        if not (xmax > xmin and ymax > ymin):
            raise InvalidArgumentError(f"bounds must be (xmin, ymin, xmax, ymax), got {bounds}")
        return (
            max(2, math.ceil((xmax - xmin) / resolution_m)),
            max(2, math.ceil((ymax - ymin) / resolution_m)),
        )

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
        key = (float(xmin), float(ymin), float(xmax), float(ymax))
        for fp in footprints:
            # Its shape alone, as plain floats (a footprint may hold arrays; names do not count).
            c, h = fp.center_xy, fp.half_xy
            shape = (fp.kind, (float(c[0]), float(c[1])), (float(h[0]), float(h[1])), float(fp.yaw))
            near = _footprint_near(*shape, key, resolution_m)
            if near is not None:
                i0, i1, j0, j1, distance = near
                window = clearance[i0:i1, j0:j1]
                np.minimum(window, distance, out=window)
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
        xy = np.asarray(xy, dtype=float)
        # Column by column: the same cells as the (..., 2) array's, in two thirds of the time.
        ix = np.floor((xy[..., 0] - self.origin_xy[0]) / self.resolution_m).astype(int)
        iy = np.floor((xy[..., 1] - self.origin_xy[1]) / self.resolution_m).astype(int)
        nx, ny = self.shape
        ok = (ix >= 0) & (ix < nx) & (iy >= 0) & (iy < ny)
        out = np.full(ix.shape, -np.inf)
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
            for (dx, dy), cost in zip(GRID_MOVES, GRID_MOVE_COSTS, strict=True):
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
#: plan, re-plan and tracker map). A handful are kept. Building one whose footprints
#: :func:`_footprint_near` keeps still costs about 30 ms (the demo: 14 asks, 8 of them kept
#: here, 6 builds in 0.21 s), so this memo of whole grids stays beside that one of footprints.
_ROOM_GRIDS: dict[tuple, OccupancyGrid] = {}
_ROOM_GRIDS_KEPT = 8


@functools.lru_cache(maxsize=_FOOTPRINT_CACHE_SIZE)
def _footprint_near(
    kind: FootprintKind,
    center_xy: tuple[float, float],
    half_xy: tuple[float, float],
    yaw: float,
    bounds: tuple[float, float, float, float],
    resolution_m: float,
) -> tuple[int, int, int, int, np.ndarray] | None:
    """The cells of the grid over ``bounds`` whose clearance a footprint of this shape can lower
    (those within :data:`MAX_CLEARANCE_M` of its bounding circle: rows i0:i1, columns j0:j1) and
    their signed distance [m] to it (read-only); None when there are none.

    Kept per shape (:data:`_FOOTPRINT_CACHE_SIZE` of them): an episode builds the grid of
    the same room several times (the believed map after every re-plan, the true room), and
    between two of them few footprints change (the demo: 6 grids of 139-150 footprints, 32 new
    after the first; its grids took 0.77 s, 0.22 s with this, the same cells).
    """
    fp = Footprint("", kind, center_xy, half_xy, yaw, 0.0, 0.0, "")
    nx, ny = OccupancyGrid._cell_counts(bounds, resolution_m)
    xmin, ymin = bounds[0], bounds[1]
    r = fp.bounding_radius_m + MAX_CLEARANCE_M
    cx, cy = fp.center_xy
    i0 = max(0, math.floor((cx - r - xmin) / resolution_m))
    i1 = min(nx, math.ceil((cx + r - xmin) / resolution_m) + 1)
    j0 = max(0, math.floor((cy - r - ymin) / resolution_m))
    j1 = min(ny, math.ceil((cy + r - ymin) / resolution_m) + 1)
    if i0 >= i1 or j0 >= j1:
        return None
    # The window's cell centres alone, not the whole grid's for every new shape.
    _, centers = OccupancyGrid._cell_centers(bounds, resolution_m, (i0, i1, j0, j1))
    distance = fp.signed_distance(centers)
    distance.flags.writeable = False
    return i0, i1, j0, j1, distance
