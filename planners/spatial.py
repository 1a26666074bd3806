"""The spatial level of the analytical model (GAT paper, Algorithm 2).

``solve_tour`` orders the waypoints (robot start and approach poses) to minimise path length over
any symmetric distance matrix G: Christofides' tour as the initial solution
(:mod:`planners.christofides`, exact minimum-weight perfect matching up to
:data:`~planners.christofides.EXACT_MATCHING_MAX_N` nodes, greedy above), then the iterated
2-opt + Or-opt local search (:mod:`planners.local_search`; compiled by numba when the ``fast``
extra is installed, the same tour either way). The search ends on a kick budget, never on wall
time, so a result is the same on every machine. ``improve_tour`` is Algorithm 2 as written:
given the current sequence S_c, it takes Christofides' tour instead when that is shorter, runs
the local search, and returns the result.

Problems with n ≤ :data:`planners.tour.EXACT_MAX_N` nodes are solved exactly by Held-Karp
dynamic programming instead (cheaper than the heuristics there, and optimal).

Example::

    order, length = solve_tour(dist, start=0, closed=False, seed=0)
"""

from __future__ import annotations

from collections.abc import Sequence

from gat_sim.validation import check_seed
from planners.christofides import christofides
from planners.local_search import LocalSearchConfig, local_search
from planners.tour import (
    EXACT_MAX_N,
    held_karp,
    tour_length,
    validate_distance_matrix,
    validate_order,
    validate_start,
)

__all__ = [
    "LocalSearchConfig",
    "christofides",
    "improve_tour",
    "local_search",
    "solve_tour",
    "tour_length",
]


def solve_tour(
    dist: object,
    *,
    start: int = 0,
    closed: bool = True,
    seed: int = 0,
    config: LocalSearchConfig | None = None,
) -> tuple[list[int], float]:
    """Shortest tour heuristic: Christofides, then iterated 2-opt + Or-opt local search.

    Args:
        dist: n×n symmetric, finite, non-negative distance matrix with a zero diagonal (a numpy
            array or nested sequence), in any length unit (metres for the planner's G).
        start: Node the tour begins at (the robot's start).
        closed: True for a closed tour back to ``start``; False for an open path from ``start``
            whose end is free.
        seed: Seed of the local search's kicks, an integer >= 0; same seed and budget, same
            result.
        config: Local-search budget; defaults to :class:`LocalSearchConfig()`.

    Returns:
        ``(order, length)``: ``order`` is a permutation of ``range(n)`` with ``order[0] ==
        start``; ``length`` is its length under ``dist`` (closed: including the return edge)
        [unit of ``dist``]. Never longer than Christofides' tour.

    Raises:
        InvalidArgumentError: The matrix is not square, finite (its sum included), non-negative,
            symmetric with a zero diagonal, ``start`` is not a node, or ``seed`` is not an
            integer >= 0.
    """
    d = validate_distance_matrix(dist)
    n = d.shape[0]
    start = validate_start(start, n)
    check_seed("seed", seed)  # also where Held-Karp leaves it unused: one rule for every size
    if n <= EXACT_MAX_N:
        return held_karp(d, start=start, closed=closed)
    init, _ = christofides(d, start, closed=closed)
    return local_search(d, init, start=start, closed=closed, seed=seed, config=config)


def improve_tour(
    dist: object,
    order: Sequence[int],
    *,
    start: int = 0,
    closed: bool = True,
    seed: int = 0,
    config: LocalSearchConfig | None = None,
) -> tuple[list[int], float]:
    """Algorithm 2 (MAIN): improve the current sequence S_c on the spatial level.

    Christofides' tour replaces S_c when it is shorter (line 3), then LOCALSEARCH runs from the
    better of the two (line 6). The result is never longer than either.

    Args:
        dist: n×n distance matrix, as for :func:`solve_tour`.
        order: S_c, a permutation of ``range(n)``; for an open path it must begin at ``start``.
        start: Node the result begins at.
        closed: Closed tour or open path with a free end.
        seed: Seed of the local search's kicks.
        config: Local-search budget.

    Returns:
        ``(order, length)`` as for :func:`solve_tour`.

    Raises:
        InvalidArgumentError: As for :func:`solve_tour`, or ``order`` is not a permutation.
    """
    d = validate_distance_matrix(dist)
    n = d.shape[0]
    start = validate_start(start, n)
    check_seed("seed", seed)
    current = validate_order(order, n)
    current_len = tour_length(d, current, closed=closed)
    chris, chris_len = christofides(d, start, closed=closed)
    init = chris if chris_len < current_len else current
    return local_search(d, init, start=start, closed=closed, seed=seed, config=config)
