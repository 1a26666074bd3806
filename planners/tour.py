"""Shared pieces of the spatial level: distance-matrix validation, tour length, exact small solver.

A *tour* here is a list of node indices. A closed tour returns from its last node to its first;
an open path ends at its last node (free end). Lengths are in the unit of the distance matrix
(metres for the planner's geodesic matrix G, TSPLIB units in the benchmark).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from gat_sim.errors import InvalidArgumentError

__all__ = [
    "EXACT_MAX_N",
    "held_karp",
    "tour_length",
    "validate_distance_matrix",
    "validate_order",
    "validate_start",
]

#: Largest problem solved exactly by :func:`held_karp` inside ``solve_tour``: the DP has
#: 2^(n-1)·(n-1) states, about 2 300 at n = 9, a few milliseconds in Python.
EXACT_MAX_N = 9

#: Relative tolerance for the symmetry check (float matrices built as d[i, j] and d[j, i]
#: separately may differ in the last bits).
_SYMMETRY_RTOL = 1e-9


def validate_distance_matrix(dist: object) -> np.ndarray:
    """Checks a distance matrix and returns it as a C-contiguous float64 array.

    Args:
        dist: Square (n×n, n ≥ 1) array-like of finite, non-negative, symmetric distances with a
            zero diagonal, whose sum is finite too (every length computed from them is a partial
            sum of the matrix, so none then overflows).

    Returns:
        The matrix as ``np.float64``.

    Raises:
        InvalidArgumentError: Naming the first property the matrix violates.
    """
    try:
        d = np.array(dist, dtype=np.float64, order="C")
    except (TypeError, ValueError) as exc:
        raise InvalidArgumentError(f"distance matrix is not numeric: {exc}") from exc
    if d.ndim != 2 or d.shape[0] != d.shape[1]:
        raise InvalidArgumentError(f"distance matrix must be square n×n; got shape {d.shape}")
    if d.shape[0] == 0:
        raise InvalidArgumentError("distance matrix must have at least one node; got 0×0")
    if not np.all(np.isfinite(d)):
        i, j = np.argwhere(~np.isfinite(d))[0]
        raise InvalidArgumentError(f"distance matrix must be finite; entry [{i}, {j}] is {d[i, j]}")
    if np.any(d < 0.0):
        i, j = np.argwhere(d < 0.0)[0]
        raise InvalidArgumentError(f"distances must be non-negative; entry [{i}, {j}] is {d[i, j]}")
    with np.errstate(over="ignore"):
        total = float(d.sum())
    if not np.isfinite(total):
        i, j = np.unravel_index(int(np.argmax(d)), d.shape)
        raise InvalidArgumentError(
            f"distance matrix entries must have a finite sum (tour lengths, the matching and the "
            f"local search's gains are sums of them); they overflow float64, the largest entry "
            f"[{i}, {j}] is {d[i, j]:g}"
        )
    diag = np.diagonal(d)
    if np.any(diag != 0.0):
        i = int(np.flatnonzero(diag != 0.0)[0])
        raise InvalidArgumentError(
            f"distance matrix must have a zero diagonal; entry [{i}, {i}] is {diag[i]}"
        )
    scale = max(float(d.max()), 1.0)
    asym = np.abs(d - d.T)
    if np.any(asym > _SYMMETRY_RTOL * scale):
        i, j = np.unravel_index(int(np.argmax(asym)), asym.shape)
        raise InvalidArgumentError(
            f"distance matrix must be symmetric; [{i}, {j}] = {d[i, j]} but [{j}, {i}] = {d[j, i]}"
        )
    # Exact symmetry from here on, so that a move's gain is the same in both directions.
    return 0.5 * (d + d.T)


def validate_start(start: object, n: int) -> int:
    """Checks that ``start`` is a node index in ``range(n)`` and returns it as ``int``."""
    if isinstance(start, bool) or not isinstance(start, (int, np.integer)):
        raise InvalidArgumentError(f"start must be an integer node index; got {start!r}")
    if not 0 <= int(start) < n:
        raise InvalidArgumentError(f"start must be in range(0, {n}); got {start}")
    return int(start)


def validate_order(order: Sequence[int], n: int) -> list[int]:
    """Checks that ``order`` is a permutation of ``range(n)`` and returns it as a list of int."""
    try:
        out = [int(v) for v in order]
    except (TypeError, ValueError) as exc:
        raise InvalidArgumentError(f"order must be a sequence of node indices: {exc}") from exc
    if len(out) != n or sorted(out) != list(range(n)):
        missing = sorted(set(range(n)) - set(out))
        extra = sorted(v for v in set(out) if not 0 <= v < n)
        raise InvalidArgumentError(
            f"order must be a permutation of range({n}); got {len(out)} entries, "
            f"missing {missing[:10]}, out of range {extra[:10]}"
            + (", with repeats" if len(set(out)) != len(out) else "")
        )
    return out


def tour_length(dist: np.ndarray, order: Sequence[int], *, closed: bool) -> float:
    """Length of ``order`` under ``dist``; a closed tour includes the edge back to the start."""
    idx = np.asarray(order, dtype=np.intp)
    if idx.size < 2:
        return 0.0
    total = float(dist[idx[:-1], idx[1:]].sum())
    if closed:
        total += float(dist[idx[-1], idx[0]])
    return total


def held_karp(dist: np.ndarray, *, start: int, closed: bool) -> tuple[list[int], float]:
    """Exact shortest closed tour / open path from ``start`` by the Held-Karp dynamic programme.

    O(2^n · n²) time: meant for n ≤ :data:`EXACT_MAX_N` only.

    Args:
        dist: Validated n×n distance matrix.
        start: First node of the tour.
        closed: Whether the tour returns to ``start``.

    Returns:
        ``(order, length)`` with ``order[0] == start``.
    """
    n = dist.shape[0]
    if n > EXACT_MAX_N + 3:
        raise InvalidArgumentError(f"held_karp is exponential; n = {n} > {EXACT_MAX_N + 3}")
    if n == 1:
        return [start], 0.0
    others = [v for v in range(n) if v != start]
    m = len(others)
    d = dist.tolist()
    full = (1 << m) - 1
    inf = float("inf")
    # cost[mask][j]: shortest path from start through exactly the nodes of mask, to others[j].
    cost = [[inf] * m for _ in range(1 << m)]
    parent = [[-1] * m for _ in range(1 << m)]
    for j in range(m):
        cost[1 << j][j] = d[start][others[j]]
    for mask in range(1, 1 << m):
        row = cost[mask]
        for j in range(m):
            cj = row[j]
            if cj == inf or not (mask >> j) & 1:
                continue
            vj = others[j]
            dj = d[vj]
            for k in range(m):
                if (mask >> k) & 1:
                    continue
                nm = mask | (1 << k)
                c = cj + dj[others[k]]
                if c < cost[nm][k]:
                    cost[nm][k] = c
                    parent[nm][k] = j
    best_j, best = -1, inf
    for j in range(m):
        c = cost[full][j] + (d[others[j]][start] if closed else 0.0)
        if c < best:
            best, best_j = c, j
    path = []
    mask, j = full, best_j
    while j != -1:
        path.append(others[j])
        pj = parent[mask][j]
        mask ^= 1 << j
        j = pj
    order = [start, *reversed(path)]
    return order, tour_length(dist, order, closed=closed)
