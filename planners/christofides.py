"""Christofides' algorithm (N. Christofides, 1976, ref. [13] of the GAT paper).

Steps: minimum spanning tree (``scipy.sparse.csgraph``), the tree's odd-degree vertices, a
minimum-weight perfect matching on them, the Euler circuit of tree + matching (Hierholzer), and
shortcutting repeated vertices. On a metric matrix the closed tour is at most 3/2 of the
optimum. The matching is exact up to :data:`EXACT_MATCHING_MAX_N` nodes (the GAT paper's sizes,
51 and 125 waypoints); above, a greedy matching (:func:`greedy_perfect_matching`) replaces it,
which loses the 3/2 guarantee but not the local search's result (see the constant).

Matching: scipy has no general (non-bipartite) blossom algorithm, and networkx's pure-Python
``min_weight_matching`` is slow for ~100 odd vertices. We solve the matching as the integer
programme  min Σ w_e x_e  s.t.  Σ_{e ∋ v} x_e = 1 for every odd vertex v,  x_e ∈ {0, 1}  over all
pairs, with HiGHS through ``scipy.optimize.milp`` and a zero optimality gap. The LP relaxation is
solved by column generation (each node's nearest partners first, the other pairs priced in on
the duals), which gives the same optimum on fewer columns. Every integer
feasible point of that programme is a perfect matching, so its optimum *is* the minimum-weight
perfect matching: Christofides proper up to EXACT_MATCHING_MAX_N nodes. (The LP relaxation is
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
from scipy.optimize import Bounds, LinearConstraint, linprog, milp
from scipy.sparse import coo_array, csr_array, vstack
from scipy.sparse.csgraph import connected_components, minimum_spanning_tree

from gat_sim.errors import PlanningError
from planners.tour import tour_length, validate_distance_matrix, validate_start

__all__ = [
    "EXACT_MATCHING_MAX_N",
    "christofides",
    "greedy_perfect_matching",
    "min_weight_perfect_matching",
]

_log = logging.getLogger(__name__)

#: Largest problem (nodes) whose odd-degree vertices are matched exactly; above it the greedy
#: matching is used. The exact MILP grows fast (0.3 s at n = 250, 1.6 s at n = 500 and 93 % of
#: solve_tour at n = 2000, on 2 cores), while the local search afterwards makes up the loss
#: (issue 15 measured +0.13 % on the final tour at n = 2000 for a 13.7× faster solve).
EXACT_MATCHING_MAX_N = 200

#: Rounds of blossom cuts on the LP relaxation before branch and bound finishes the job.
_MAX_CUT_ROUNDS = 15
#: An LP value farther than this from 0 and 1 counts as fractional.
_FRAC_TOL = 1e-6
#: Relative slack of reduced-cost fixing, far above HiGHS' feasibility tolerances (1e-7).
_FIX_RTOL = 1e-6
#: A blossom inequality violated by less than this is not added as a cut.
_VIOLATION_TOL = 1e-4
#: Nearest partners per node the matching LP starts from (the others are priced in).
_LP_CANDIDATES = 8
#: A column enters the LP when its reduced cost is below -this × the mean pair length.
_PRICE_RTOL = 1e-9
#: Pairwise-exchange rounds per matched node of the heuristic upper bound (it stops earlier, at
#: a local optimum; the cap only bounds its cost).
_EXCHANGE_ROUNDS_PER_NODE = 10
#: An exchange that shortens the matching by less than this times the mean pair length is noise.
_GAIN_RTOL = 1e-12


def greedy_perfect_matching(dist: np.ndarray, nodes: np.ndarray) -> list[tuple[int, int]]:
    """Greedy perfect matching of ``nodes``: shortest pairs first (ties by node index).

    The heuristic matching of :func:`christofides` above :data:`EXACT_MATCHING_MAX_N` nodes;
    O(k² log k) for k nodes, no 3/2 guarantee for the tour (the greedy matching is at most
    O(log k) times the minimum; Reingold & Tarjan, 1981).

    Args:
        dist: n×n symmetric distance matrix.
        nodes: An even number of distinct node indices.

    Returns:
        The matched pairs ``(u, v)``, each node in exactly one pair.
    """
    k = len(nodes)
    if k % 2:
        raise PlanningError(f"perfect matching needs an even node count; got {k}")
    iu, ju = np.triu_indices(k, 1)
    weights = dist[np.ix_(nodes, nodes)][iu, ju]
    used = np.zeros(k, dtype=bool)
    pairs: list[tuple[int, int]] = []
    for e in np.lexsort((ju, iu, weights)).tolist():
        a, b = iu[e], ju[e]
        if not used[a] and not used[b]:
            used[a] = used[b] = True
            pairs.append((int(nodes[a]), int(nodes[b])))
            if 2 * len(pairs) == k:
                break
    return pairs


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
    sub_dist = dist[np.ix_(nodes, nodes)]
    weights = sub_dist[iu, ju]
    m = iu.size
    cols = np.arange(m)
    degree_rows = coo_array(
        (np.ones(2 * m), (np.concatenate([iu, ju]), np.concatenate([cols, cols]))),
        shape=(k, m),
    ).tocsr()
    # Edge index of the pair (a, b), a < b, in the upper-triangle enumeration.
    edge_of = np.full((k, k), -1, dtype=np.intp)
    edge_of[iu, ju] = cols
    edge_of[ju, iu] = cols
    # Column generation: the LP starts on each node's nearest partners plus a greedy perfect
    # matching (so it is feasible) and prices every other pair on the duals; a pair joins when
    # its reduced cost is negative. The LP optimum is then that of the complete graph.
    active = np.zeros(m, dtype=bool)
    near = np.argsort(sub_dist + np.diag(np.full(k, np.inf)), axis=1, kind="stable")
    near = near[:, : min(_LP_CANDIDATES, k - 1)]
    active[edge_of[np.repeat(np.arange(k), near.shape[1]), near.ravel()]] = True
    for a, b in greedy_perfect_matching(sub_dist, np.arange(k)):
        active[edge_of[a, b]] = True
    cut_rows: list[np.ndarray] = []
    cut_ub: list[float] = []
    x = reduced = np.zeros(0)
    lp_value = 0.0
    for _ in range(_MAX_CUT_ROUNDS):
        x, lp_value, reduced = _solve_lp(
            weights, _constraint_matrix(degree_rows, cut_rows, m), k, cut_ub, active
        )
        odd_sets = _odd_fractional_components(x, iu, ju, k)
        if odd_sets is None:
            break  # Integral: optimal over a relaxation of the matching polytope, hence exact.
        if not odd_sets:
            break  # Fractional, no violated blossom found: branch and bound finishes below.
        for s in odd_sets:
            sub = edge_of[np.ix_(s, s)]
            cut_rows.append(sub[np.triu_indices(len(s), 1)])
            cut_ub.append((len(s) - 1) / 2.0)
    if _odd_fractional_components(x, iu, ju, k) is not None:
        # Reduced-cost fixing: an edge whose LP reduced cost exceeds (upper bound - LP bound)
        # cannot be in any matching cheaper than the upper bound, so it is dropped before
        # branch and bound. The upper bound is a heuristic matching's weight.
        upper = _heuristic_matching_weight(sub_dist, reduced, iu, ju, k)
        slack = _FIX_RTOL * max(abs(upper), 1e-300)  # Keeps more edges when in doubt.
        keep = (reduced <= upper - lp_value + slack) | (x > _FRAC_TOL)
        _log.debug(
            "matching: B&B on %d of %d edges, gap %.6g",
            int(np.count_nonzero(keep)),
            m,
            upper - lp_value,
        )
        a_full = _constraint_matrix(degree_rows, cut_rows, m)
        cols = np.flatnonzero(keep)
        res = milp(
            c=weights[cols],
            constraints=LinearConstraint(
                a_full[:, cols],
                lb=np.concatenate([np.ones(k), np.full(len(cut_ub), -np.inf)]),
                ub=np.concatenate([np.ones(k), np.asarray(cut_ub)]),
            ),
            integrality=np.ones(cols.size),
            bounds=Bounds(0.0, 1.0),
            options={"mip_rel_gap": 0.0},
        )
        if res.status != 0 or res.x is None:
            raise PlanningError(f"matching MILP failed: status {res.status}, {res.message}")
        x = np.zeros(m)
        x[cols] = res.x
    chosen = np.flatnonzero(x > 0.5)
    pairs = [(int(nodes[iu[e]]), int(nodes[ju[e]])) for e in chosen]
    if len(pairs) != k // 2 or len({v for p in pairs for v in p}) != k:
        raise PlanningError(f"matching returned {len(pairs)} pairs for {k} nodes")
    return pairs


def _constraint_matrix(degree_rows: csr_array, cut_rows: list[np.ndarray], m: int) -> csr_array:
    """Degree rows (= 1) stacked over blossom-cut rows (≤ (|S|-1)/2)."""
    if not cut_rows:
        return degree_rows
    rows = np.concatenate([np.full(len(r), i) for i, r in enumerate(cut_rows)])
    cols = np.concatenate(cut_rows)
    cuts = coo_array((np.ones(cols.size), (rows, cols)), shape=(len(cut_rows), m))
    return vstack([degree_rows, cuts], format="csr")


def _solve_lp(
    weights: np.ndarray, a: csr_array, k: int, cut_ub: list[float], active: np.ndarray
) -> tuple[np.ndarray, float, np.ndarray]:
    """LP relaxation by HiGHS over the ``active`` columns, priced out over all of them.

    Adds (in place) every inactive column with a negative reduced cost and re-solves until
    there is none, so the result is the LP optimum over every column. Returns (x, objective,
    reduced costs c - Aᵀy of every column).
    """
    scale = max(float(weights.mean()), 1e-300)
    while True:
        cols = np.flatnonzero(active)
        sub = a[:, cols]
        res = linprog(
            weights[cols],
            A_ub=sub[k:] if cut_ub else None,
            b_ub=np.asarray(cut_ub) if cut_ub else None,
            A_eq=sub[:k],
            b_eq=np.ones(k),
            bounds=(0.0, 1.0),
            method="highs",
        )
        if res.status != 0 or res.x is None:
            raise PlanningError(f"matching LP failed: status {res.status}, {res.message}")
        duals = np.asarray(res.eqlin.marginals)
        if cut_ub:
            duals = np.concatenate([duals, np.asarray(res.ineqlin.marginals)])
        reduced = weights - a.T @ duals
        entering = ~active & (reduced < -_PRICE_RTOL * scale)
        if not np.any(entering):
            break
        active |= entering
    x = np.zeros(weights.size)
    x[cols] = res.x
    return x, float(res.fun), reduced


def _heuristic_matching_weight(
    dmat: np.ndarray, reduced: np.ndarray, iu: np.ndarray, ju: np.ndarray, k: int
) -> float:
    """Weight of a good perfect matching, an upper bound for reduced-cost fixing.

    Greedy on the LP's reduced costs (edges the LP likes first), then pairwise exchanges
    {a-b, c-d} → {a-c, b-d} or {a-d, b-c} while one shortens the matching.
    """
    used = np.zeros(k, dtype=bool)
    pairs = []
    for e in np.lexsort((dmat[iu, ju], np.round(reduced, 9))):
        a, b = iu[e], ju[e]
        if not used[a] and not used[b]:
            used[a] = used[b] = True
            pairs.append((a, b))
    pa = np.array([p[0] for p in pairs])
    pb = np.array([p[1] for p in pairs])
    for _ in range(_EXCHANGE_ROUNDS_PER_NODE * k):
        cur = dmat[pa, pb]
        base = cur[:, None] + cur[None, :]
        alt1 = dmat[pa[:, None], pa[None, :]] + dmat[pb[:, None], pb[None, :]]
        alt2 = dmat[pa[:, None], pb[None, :]] + dmat[pb[:, None], pa[None, :]]
        gain1 = base - alt1
        gain2 = base - alt2
        np.fill_diagonal(gain1, 0.0)
        np.fill_diagonal(gain2, 0.0)
        g1, g2 = gain1.max(), gain2.max()
        if max(g1, g2) <= _GAIN_RTOL * max(float(cur.mean()), 1e-300):
            break
        if g1 >= g2:
            i, j = np.unravel_index(int(np.argmax(gain1)), gain1.shape)
            pa[i], pb[i], pa[j], pb[j] = pa[i], pa[j], pb[i], pb[j]
        else:
            i, j = np.unravel_index(int(np.argmax(gain2)), gain2.shape)
            pa[i], pb[i], pa[j], pb[j] = pa[i], pb[j], pb[i], pa[j]
    return float(dmat[pa, pb].sum())


def _odd_fractional_components(
    x: np.ndarray, iu: np.ndarray, ju: np.ndarray, k: int
) -> list[np.ndarray] | None:
    """Odd node sets whose blossom inequality x(E(S)) ≤ (|S|-1)/2 the LP point ``x`` violates.

    Heuristic separation: the connected components of the edges with x > t, for every distinct
    value t the LP point takes, are the candidate sets; each is checked exactly. Returns None
    when ``x`` is integral (then it is a perfect matching and optimal), and an empty list when
    it is fractional but no candidate set is violated.
    """
    frac = (x > _FRAC_TOL) & (x < 1.0 - _FRAC_TOL)
    if not np.any(frac):
        return None
    support = np.flatnonzero(x > _FRAC_TOL)
    found: dict[tuple[int, ...], np.ndarray] = {}
    for t in np.unique(np.round(x[frac], 6)):
        keep = support[x[support] >= t - _FRAC_TOL]
        graph = coo_array((np.ones(keep.size), (iu[keep], ju[keep])), shape=(k, k))
        n_comp, labels = connected_components(graph, directed=False)
        # x(E(S)) per component: sum of x over edges with both ends in it.
        same = labels[iu[support]] == labels[ju[support]]
        inside = np.bincount(labels[iu[support][same]], weights=x[support][same], minlength=n_comp)
        sizes = np.bincount(labels, minlength=n_comp)
        for lab in np.flatnonzero((sizes % 2 == 1) & (sizes >= 3)):
            if inside[lab] > (sizes[lab] - 1) / 2.0 + _VIOLATION_TOL:
                members = np.flatnonzero(labels == lab)
                found.setdefault(tuple(members.tolist()), members)
    return list(found.values())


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


def christofides(dist: object, start: int = 0, *, closed: bool = True) -> tuple[list[int], float]:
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
        trivial = [start] + [v for v in range(n) if v != start]
        return trivial, tour_length(d, trivial, closed=closed)
    tree = _mst_edges(d)
    degree = np.zeros(n, dtype=np.intp)
    for u, v in tree:
        degree[u] += 1
        degree[v] += 1
    odd = np.flatnonzero(degree % 2 == 1)
    exact = n <= EXACT_MATCHING_MAX_N
    matching = (min_weight_perfect_matching if exact else greedy_perfect_matching)(d, odd)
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
