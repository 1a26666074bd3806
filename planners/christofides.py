"""Christofides' algorithm (N. Christofides, 1976, ref. [13] of the GAT paper).

Steps: minimum spanning tree (``scipy.sparse.csgraph``), the tree's odd-degree vertices, an
*exact* minimum-weight perfect matching on them, the Euler circuit of tree + matching
(Hierholzer), and shortcutting repeated vertices. On a metric matrix the closed tour is at most
3/2 of the optimum.

Matching: scipy has no general (non-bipartite) blossom algorithm, and networkx's pure-Python
``min_weight_matching`` is slow for ~100 odd vertices. We solve the matching as the integer
programme  min Σ w_e x_e  s.t.  Σ_{e ∋ v} x_e = 1 for every odd vertex v,  x_e ∈ {0, 1}  over all
pairs, with HiGHS through ``scipy.optimize.milp`` and a zero optimality gap. Every integer
feasible point of that programme is a perfect matching, so its optimum *is* the minimum-weight
perfect matching: this is Christofides proper, not a greedy approximation. (The LP relaxation is
half-integral; branch and bound closes the odd cycles, typically in well under 0.1 s for ~100
vertices.)

Open paths (fixed start, free end): we build the closed Christofides tour, start it at ``start``
and drop the longer of the two tour edges at ``start`` (walking the tour in the direction that
keeps the shorter one). This is a heuristic start for the local search, not Hoogeveen's 5/3
path variant; its only guarantee is that it is no longer than the closed tour.
"""

from __future__ import annotations

import logging

import numpy as np
from scipy.optimize import Bounds, LinearConstraint, milp
from scipy.sparse import coo_array
from scipy.sparse.csgraph import minimum_spanning_tree

from gat_sim.errors import PlanningError
from planners.tour import tour_length, validate_distance_matrix, validate_start

__all__ = ["christofides", "min_weight_perfect_matching"]

_log = logging.getLogger(__name__)


def min_weight_perfect_matching(dist: np.ndarray, nodes: np.ndarray) -> list[tuple[int, int]]:
    """Exact minimum-weight perfect matching of ``nodes`` under ``dist`` (complete graph).

    Args:
        dist: n×n symmetric distance matrix.
        nodes: An even number of distinct node indices.

    Returns:
        The matched pairs ``(u, v)``, each node in exactly one pair.

    Raises:
        PlanningError: If HiGHS does not return an optimal matching (never expected: the
            programme is always feasible for an even node count).
    """
    k = len(nodes)
    if k % 2:
        raise PlanningError(f"perfect matching needs an even node count; got {k}")
    if k == 0:
        return []
    if k == 2:
        return [(int(nodes[0]), int(nodes[1]))]
    iu, ju = np.triu_indices(k, 1)
    weights = dist[np.ix_(nodes, nodes)][iu, ju]
    m = iu.size
    cols = np.arange(m)
    incidence = coo_array(
        (np.ones(2 * m), (np.concatenate([iu, ju]), np.concatenate([cols, cols]))),
        shape=(k, m),
    ).tocsr()
    res = milp(
        c=weights,
        constraints=LinearConstraint(incidence, lb=1.0, ub=1.0),
        integrality=np.ones(m),
        bounds=Bounds(0.0, 1.0),
        options={"mip_rel_gap": 0.0, "presolve": True},
    )
    if res.status != 0 or res.x is None:
        raise PlanningError(f"matching MILP failed: status {res.status}, {res.message}")
    chosen = np.flatnonzero(res.x > 0.5)
    pairs = [(int(nodes[iu[e]]), int(nodes[ju[e]])) for e in chosen]
    if len(pairs) != k // 2:
        raise PlanningError(f"matching MILP returned {len(pairs)} pairs for {k} nodes")
    return pairs


def _mst_edges(dist: np.ndarray) -> list[tuple[int, int]]:
    """Edges of a minimum spanning tree of the complete graph ``dist``.

    scipy treats zero entries as missing edges, so duplicate points (zero distance) would split
    the tree into a forest. Adding the same constant to every off-diagonal entry changes every
    spanning tree's weight by the same (n-1)·c, so the minimum tree is unchanged.
    """
    n = dist.shape[0]
    offset = max(float(dist.max()), 1.0)
    shifted = dist + offset
    np.fill_diagonal(shifted, 0.0)
    tree = minimum_spanning_tree(shifted).tocoo()
    edges = [(int(u), int(v)) for u, v in zip(tree.row, tree.col, strict=True)]
    if len(edges) != n - 1:
        raise PlanningError(f"MST has {len(edges)} edges for {n} nodes")
    return edges


def _euler_circuit(n: int, edges: list[tuple[int, int]], start: int) -> list[int]:
    """Hierholzer's algorithm on a connected multigraph whose degrees are all even."""
    adj: list[list[tuple[int, int]]] = [[] for _ in range(n)]
    for e, (u, v) in enumerate(edges):
        adj[u].append((v, e))
        adj[v].append((u, e))
    used = [False] * len(edges)
    ptr = [0] * n
    stack = [start]
    circuit: list[int] = []
    while stack:
        u = stack[-1]
        lst = adj[u]
        while ptr[u] < len(lst) and used[lst[ptr[u]][1]]:
            ptr[u] += 1
        if ptr[u] == len(lst):
            circuit.append(stack.pop())
        else:
            v, e = lst[ptr[u]]
            used[e] = True
            stack.append(v)
    circuit.reverse()
    return circuit


def christofides(
    dist: object, start: int = 0, *, closed: bool = True
) -> tuple[list[int], float]:
    """Christofides' tour, the GAT loop's approximate solution L_approx (Algorithm 2, line 2).

    Args:
        dist: n×n symmetric, finite, non-negative distance matrix with a zero diagonal.
        start: Node the tour begins at.
        closed: True for a closed tour (returns to ``start``); False for an open path from
            ``start`` with a free end (see the module docstring for how it is derived).

    Returns:
        ``(order, length)``: ``order`` is a permutation of ``range(n)`` with ``order[0] ==
        start``; ``length`` its length under ``dist`` (closed: including the return edge).

    Raises:
        InvalidArgumentError: Bad matrix or start.
    """
    d = validate_distance_matrix(dist)
    n = d.shape[0]
    start = validate_start(start, n)
    if n <= 2:
        order = [start] + [v for v in range(n) if v != start]
        return order, tour_length(d, order, closed=closed)
    tree = _mst_edges(d)
    degree = np.zeros(n, dtype=np.intp)
    for u, v in tree:
        degree[u] += 1
        degree[v] += 1
    odd = np.flatnonzero(degree % 2 == 1)
    matching = min_weight_perfect_matching(d, odd)
    _log.debug("christofides: n=%d, %d odd-degree vertices", n, odd.size)
    circuit = _euler_circuit(n, tree + matching, start)
    seen = [False] * n
    order: list[int] = []
    for v in circuit:
        if not seen[v]:
            seen[v] = True
            order.append(v)
    if not closed and d[order[1], start] > d[order[-1], start]:
        # Keep the cheaper edge at start: walk the tour the other way round.
        order = [start, *reversed(order[1:])]
    return order, tour_length(d, order, closed=closed)
