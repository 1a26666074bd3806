"""Connected components of points linked in pairs, numbered in the order of their first point.

Single linkage is how the testbed groups points: the people tracker's LiDAR returns
(:mod:`gat_sim.people_tracking`) and the perception's left-over points before the bar search
(:mod:`gat_sim.perception.bars`). Both ask it thousands of times an episode, mostly of a few
dozen points, where building a sparse matrix for ``scipy.sparse.csgraph`` cost ten times the
search itself: the search runs over the dense linkage matrix in whole-array steps
(:func:`linked_components`). The bar search's links come as pairs (:func:`pair_components`:
dense up to :data:`DENSE_MAX_POINTS` points, above in ``scipy``); the tracker's are points in
the plane within a gap (:func:`planar_components`: dense when few, binned in cells when many, a
person beside the LiDAR being 1,500 returns within half a metre, hundreds of thousands of linked
pairs). All number the components alike, so which search ran never shows.
"""

from __future__ import annotations

import math

import numpy as np

from gat_sim.errors import InvalidArgumentError

__all__ = [
    "CELL_MIN_POINTS",
    "DENSE_MAX_POINTS",
    "linked_components",
    "pair_components",
    "planar_components",
]

#: Most points :func:`pair_components` searches over a dense linkage matrix; above it,
#: ``scipy.sparse.csgraph``. The bar search's clusters of bench_perception seeds 0-2 (2,489
#: calls, median 28 points): 0.78 s against 1.09 s in scipy, the k-d tree's pairs included. On
#: three random walks, 1.6 ms at 300 points against scipy's 1.2 ms, 64 ms at 1,800 against 12 ms.
DENSE_MAX_POINTS = 300
#: Fewest points :func:`planar_components` bins in cells; below, the dense matrix. The demo's
#: 6,321 LiDAR clouds (seed 0): 100-300 points 620 µs a call dense, 300 µs in cells; over 300
#: points 13.5 ms from a k-d tree's pairs, 1.0 ms in cells; under 100 points the dense matrix
#: is two to three times faster.
CELL_MIN_POINTS = 100
# The cells' 12 neighbours ahead (each pair of cells once) that may hold a linked pair: of cells
# of side gap / sqrt(2), two apart on both axes may (their nearest corners are a side's diagonal,
# just under the gap, apart); three apart on either axis are two sides, over the gap, apart.
_CELL_NEIGHBOURS = tuple((dx, dy) for dx in range(3) for dy in range(-2, 3) if dx > 0 or dy > 0)


def linked_components(near: np.ndarray) -> tuple[np.ndarray, int]:
    """Components of the graph whose dense symmetric linkage matrix is ``near`` ((n, n) bool,
    every point linked to itself): (label per point, number of components), numbered in the
    order of their first point.

    Each point's label starts as its own index and becomes the smallest label among its
    neighbours and itself, then that label's label (pointer jumping), until no neighbour has a
    smaller one: every label is then its component's smallest index, whatever order the steps
    took (a chain listed from its far end takes a few steps more, not one per point).
    """
    n = len(near)
    label = np.arange(n)
    while True:
        low = np.where(near, label[None, :], n).min(axis=1) if n else label
        if np.array_equal(low, label):
            break
        label = low.take(low)
    first = label == np.arange(n)  # each component's first point
    return (np.cumsum(first) - 1).take(label), int(np.count_nonzero(first))


def pair_components(n: int, i: np.ndarray, j: np.ndarray) -> tuple[np.ndarray, int]:
    """Components of the graph on ``n`` points whose links are ``(i[k], j[k])``: as
    :func:`linked_components` (dense up to :data:`DENSE_MAX_POINTS` points, else ``scipy``)."""
    i, j = np.asarray(i, dtype=np.intp), np.asarray(j, dtype=np.intp)
    if n <= DENSE_MAX_POINTS:
        near = np.eye(n, dtype=bool)
        near[i, j] = near[j, i] = True
        return linked_components(near)
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    graph = coo_matrix((np.ones(len(i)), (i, j)), shape=(n, n))
    _, raw = connected_components(graph, directed=False)
    return _numbered_by_first_point(raw)


def _numbered_by_first_point(raw: np.ndarray) -> tuple[np.ndarray, int]:
    """Components given as any integer per point, numbered 0, 1, ... in the order of their first
    point, as :func:`linked_components` numbers them: (label per point, number of components)."""
    _, first, inverse = np.unique(raw, return_index=True, return_inverse=True)
    rank = np.empty(len(first), dtype=np.intp)
    rank[np.argsort(first)] = np.arange(len(first))
    return rank.take(inverse.reshape(-1)), len(first)


def planar_components(xy: np.ndarray, gap_m: float) -> tuple[np.ndarray, int]:
    """Single-linkage components of the points ``xy`` ((n, 2) [m]) linked where
    ``np.hypot(dx, dy) <= gap_m``: (label per point, number of components), numbered in the order
    of their first point, as :func:`linked_components` numbers the dense matrix's.

    Below :data:`CELL_MIN_POINTS` points, the dense matrix. From there, the points are binned in
    square cells of side ``gap_m / sqrt(2)`` (less a millionth, for the rounding of the binning),
    so that any two points of one cell are linked; two cells are joined (union-find) when a pair
    of their points is linked by the same test, and a pair of cells already joined through
    others is not tested. The links found are a subset of the dense matrix's and every link of
    the dense matrix joins cells that end up joined, so the components are the same
    (``tests/test_components.py`` checks them against the dense matrix).

    Raises:
        InvalidArgumentError: ``gap_m`` is not finite and positive, or a point is not finite.
    """
    xy = np.asarray(xy, dtype=float).reshape(-1, 2)
    n = len(xy)
    if not (math.isfinite(gap_m) and gap_m > 0):
        raise InvalidArgumentError(f"gap_m must be finite and > 0, got {gap_m!r}")
    if not np.isfinite(xy).all():
        bad = np.flatnonzero(~np.isfinite(xy).all(axis=1))
        raise InvalidArgumentError(
            f"points must be finite: {len(bad)} of {n} are not, the first row {int(bad[0])}"
        )
    x, y = xy[:, 0], xy[:, 1]
    if n < CELL_MIN_POINTS:
        return linked_components(
            np.hypot(x[None, :] - x[:, None], y[None, :] - y[:, None]) <= gap_m
        )
    side = gap_m / math.sqrt(2.0) * (1.0 - 1e-6)
    cx = np.floor((x - x.min()) / side).astype(np.int64)
    cy = np.floor((y - y.min()) / side).astype(np.int64)
    # A cell's number; a neighbour two rows beyond either edge maps to no occupied cell.
    width = int(cy.max()) + 5
    cells, cell_of = np.unique(cx * width + cy, return_inverse=True)
    m = len(cells)
    counts = np.bincount(cell_of, minlength=m)
    starts = np.concatenate([[0], np.cumsum(counts)]).tolist()
    grouped = xy.take(np.argsort(cell_of, kind="stable"), axis=0)
    number = {int(c): k for k, c in enumerate(cells.tolist())}
    parent = list(range(m))

    def root(k: int) -> int:
        while parent[k] != k:
            parent[k] = parent[parent[k]]
            k = parent[k]
        return k

    for a, cell in enumerate(cells.tolist()):
        for dx, dy in _CELL_NEIGHBOURS:
            b = number.get(cell + dx * width + dy)
            if b is None:
                continue
            ra, rb = root(a), root(b)
            if ra == rb:
                continue
            pa, pb = grouped[starts[a] : starts[a + 1]], grouped[starts[b] : starts[b + 1]]
            d = np.hypot(pa[:, None, 0] - pb[None, :, 0], pa[:, None, 1] - pb[None, :, 1])
            if np.any(d <= gap_m):
                parent[ra] = rb
    return _numbered_by_first_point(np.array([root(k) for k in range(m)]).take(cell_of))
