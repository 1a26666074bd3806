"""Connected components of points linked in pairs, numbered in the order of their first point.

Single linkage is how the testbed groups points: the people tracker's LiDAR returns
(:mod:`gat_sim.people_tracking`) and the perception's left-over points before the bar search
(:mod:`gat_sim.perception.bars`). Both ask it thousands of times an episode, mostly of a few
dozen points, where building a sparse matrix for ``scipy.sparse.csgraph`` cost ten times the
search itself: up to :data:`DENSE_MAX_POINTS` points the search runs over the dense linkage
matrix in whole-array steps (:func:`linked_components`), above it in ``scipy``. Both number the
components alike, so which one ran never shows.
"""

from __future__ import annotations

import numpy as np

__all__ = ["DENSE_MAX_POINTS", "linked_components", "pair_components"]

#: Most points searched over a dense linkage matrix; above it, ``scipy.sparse.csgraph``. The bar
#: search's clusters of bench_perception seeds 0-2 (2,489 calls, median 28 points): 0.78 s
#: against 1.09 s in scipy, the k-d tree's pairs included; the demo's LiDAR clouds (6,283,
#: median 20 points): 84 µs a call. On three random walks, 1.6 ms at 300 points against
#: scipy's 1.2 ms, 64 ms at 1,800 against 12 ms.
DENSE_MAX_POINTS = 300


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
    # Renumber in the order of each component's first point, as the dense search numbers them.
    _, first = np.unique(raw, return_index=True)
    order = np.argsort(first)
    rank = np.empty(len(order), dtype=np.intp)
    rank[order] = np.arange(len(order))
    return rank[raw], len(order)
