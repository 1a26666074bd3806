"""Lin-Kernighan style local search: 2-opt + Or-opt with neighbour lists, don't-look bits and kicks.

This is the LOCALSEARCH of the GAT paper's Algorithm 2. The paper names the Lin-Kernighan
heuristic without further detail. What we implement is an *iterated local search* with LK's
machinery (neighbour lists, the positive-gain criterion, don't-look bits, double-bridge kicks as
in Chained LK; Johnson & McGeoch, "The TSP: a case study in local optimization", 1997), but with
fixed-depth moves (2-opt, Or-opt) instead of LK's variable-depth move chains. On the TSPLIB
benchmark (``benchmarks/bench_tsp.py``) it is within 1 % of the optimum on average:

* **Moves.** 2-opt (remove two edges, reconnect by reversing a path) and Or-opt (move a segment of
  1-3 consecutive nodes elsewhere, either orientation). Both are searched from a node t1 over its
  K nearest neighbours only (``neighbours``), with the LK gain criterion: the first new edge must
  be shorter than the removed edge it replaces. The first improving move is applied.
* **Don't-look bits.** A queue of "active" nodes: a node that yields no improving move is
  dropped from the queue and only re-queued when an edge at it changes.
* **Kicks.** A segment-swap double bridge (A B C D → A C B D, three edges changed, which neither
  2-opt nor Or-opt can undo in one step) on three cut points drawn within a window of
  ``kick_window`` tour positions, so that the local search afterwards stays local. Only the six
  end nodes are re-queued. The kicked tour is kept if it is no longer than the current one,
  otherwise the previous tour is restored.

Tour representation: an array-position tour (``tour[i]`` the node at position i, ``pos[v]`` the
position of node v) held in Python lists, which are several times faster than numpy arrays for
the scalar reads that dominate here. A path reversal swaps in place the shorter of the two sides
of the cycle. Or-opt is applied as two or three consecutive 2-opt reversals.

Open paths (fixed start, free end) are handled by a dummy node at distance 0 from every node,
joined to ``start`` by a *fixed* edge that no move may remove: a closed tour through the dummy
is then exactly an open path from ``start`` whose free end is the dummy's other neighbour.

Determinism: for a given ``seed`` and ``max_kicks`` the result is reproducible; ``time_budget_s``
is a safety cap only (if it binds, the result depends on the machine's speed, and a warning is
logged).
"""

from __future__ import annotations

import logging
import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from gat_sim.errors import InvalidArgumentError
from planners.tour import tour_length, validate_distance_matrix, validate_order, validate_start

__all__ = ["LocalSearchConfig", "local_search"]

_log = logging.getLogger(__name__)

#: Improvements smaller than this (relative to the mean edge) are ignored, so float noise never
#: makes a zero-gain move look improving (which could cycle).
_REL_EPS = 1e-10


@dataclass(frozen=True)
class LocalSearchConfig:
    """Budget and knobs of the iterated local search.

    Attributes:
        max_kicks: Number of double-bridge kicks after the first descent; ``None`` uses
            ``kicks_per_node · n``. 0 gives a plain 2-opt + Or-opt descent.
        kicks_per_node: Kicks per node when ``max_kicks`` is None.
        time_budget_s: Safety cap on the wall time of the kicks [s]; ``None`` for no cap. The
            result is only reproducible if the kick budget, not this cap, ends the search.
        neighbours: K, the neighbour-list length (nearest nodes by distance).
        max_segment: Longest segment Or-opt moves.
        kick_window: Positions spanned by a kick's three cut points.
    """

    max_kicks: int | None = None
    kicks_per_node: float = 8.0
    time_budget_s: float | None = 5.0
    neighbours: int = 10
    max_segment: int = 3
    kick_window: int = 50

    def __post_init__(self) -> None:
        if self.max_kicks is not None and self.max_kicks < 0:
            raise InvalidArgumentError(f"max_kicks must be ≥ 0 or None; got {self.max_kicks}")
        if self.kicks_per_node < 0:
            raise InvalidArgumentError(f"kicks_per_node must be ≥ 0; got {self.kicks_per_node}")
        if self.time_budget_s is not None and not self.time_budget_s > 0:
            raise InvalidArgumentError(
                f"time_budget_s must be > 0 or None; got {self.time_budget_s}"
            )
        if self.neighbours < 1:
            raise InvalidArgumentError(f"neighbours must be ≥ 1; got {self.neighbours}")
        if not 1 <= self.max_segment <= 10:
            raise InvalidArgumentError(f"max_segment must be in [1, 10]; got {self.max_segment}")
        if self.kick_window < 4:
            raise InvalidArgumentError(f"kick_window must be ≥ 4; got {self.kick_window}")


class _Tour:
    """Array-position cyclic tour with an optional fixed edge, and the moves on it."""

    def __init__(
        self,
        d: list[list[float]],
        order: list[int],
        neigh: list[list[int]],
        fixed: tuple[int, int],
        dummy: int,
        eps: float,
        max_segment: int,
    ) -> None:
        self.d = d
        self.m = len(order)
        self.tour = list(order)
        self.pos = [0] * self.m
        for i, v in enumerate(self.tour):
            self.pos[v] = i
        self.neigh = neigh
        self.f1, self.f2 = fixed
        self.dummy = dummy
        self.eps = eps
        self.max_segment = max_segment
        self.queue: list[int] = []
        self.active = [False] * self.m

    # -- primitives ------------------------------------------------------------------------
    def succ(self, v: int) -> int:
        p = self.pos[v] + 1
        return self.tour[p if p < self.m else 0]

    def pred(self, v: int) -> int:
        return self.tour[self.pos[v] - 1]

    def is_fixed(self, u: int, v: int) -> bool:
        return (u == self.f1 and v == self.f2) or (u == self.f2 and v == self.f1)

    def push(self, v: int) -> None:
        if not self.active[v]:
            self.active[v] = True
            self.queue.append(v)

    def reverse_path(self, u: int, v: int) -> None:
        """Reverses the path u → ... → v (in successor order), or equivalently its complement."""
        tour, pos, m = self.tour, self.pos, self.m
        i, j = pos[u], pos[v]
        length = (j - i) % m + 1
        if 2 * length > m:  # Reverse the other side: same cycle, fewer swaps.
            i, j = (j + 1) % m, (i - 1) % m
            length = m - length
        for _ in range(length // 2):
            a, b = tour[i], tour[j]
            tour[i], tour[j] = b, a
            pos[b], pos[a] = i, j
            i += 1
            if i == m:
                i = 0
            j -= 1
            if j < 0:
                j = m - 1

    def exchange(self, x1: int, x2: int, y1: int, y2: int) -> None:
        """2-opt: replaces edges (x1,x2), (y1,y2) by (x1,y1), (x2,y2).

        Valid when, in one orientation of the cycle, x2 follows x1 and y2 follows y1.
        """
        if self.succ(x1) == x2:
            self.reverse_path(x2, y1)
        else:
            self.reverse_path(x1, y2)

    # -- moves -----------------------------------------------------------------------------
    def try_two_opt(self, t1: int) -> float:
        """First improving 2-opt move from t1; returns its (negative) delta or 0."""
        d, eps, dummy, tour, pos, m = self.d, self.eps, self.dummy, self.tour, self.pos, self.m
        f1, f2 = self.f1, self.f2
        d1 = d[t1]
        p1 = pos[t1]
        for forward in (True, False):
            t2 = tour[p1 + 1 if p1 + 1 < m else 0] if forward else tour[p1 - 1]
            if (t1 == f1 and t2 == f2) or (t1 == f2 and t2 == f1):
                continue
            d12 = d1[t2]
            d2 = d[t2]
            for t3 in self.neigh[t1]:
                d13 = d1[t3]
                if d12 - d13 <= eps and t2 != dummy:
                    break  # Neighbours are sorted: no later t3 passes the gain criterion.
                p3 = pos[t3]
                t4 = tour[p3 + 1 if p3 + 1 < m else 0] if forward else tour[p3 - 1]
                if t3 == t2 or t4 == t1 or (t3 == f1 and t4 == f2) or (t3 == f2 and t4 == f1):
                    continue
                delta = d13 + d2[t4] - d12 - d[t3][t4]
                if delta < -eps:
                    if forward:
                        self.exchange(t1, t2, t3, t4)
                    else:
                        self.exchange(t2, t1, t4, t3)
                    for v in (t1, t2, t3, t4):
                        self.push(v)
                    return delta
        return 0.0

    def try_move_end(self) -> float:
        """Best 2-opt move at the dummy node (open paths): choose a new free end.

        Removing the dummy's free edge (dummy, e) and a path edge (t3, t4), and adding
        (dummy, t3), (e, t4), makes t3 the new end: delta = d(e, t4) - d(t3, t4). Long edges
        anywhere on the path are candidates, not just e's neighbours, so every node is scanned
        (O(n), only when the dummy's edges changed).
        """
        d, eps, dummy = self.d, self.eps, self.dummy
        for forward in (True, False):
            e = self.succ(dummy) if forward else self.pred(dummy)
            if self.is_fixed(dummy, e):
                continue
            de = d[e]
            best, best_t3, best_t4 = -eps, -1, -1
            for t3 in range(self.m):
                if t3 == dummy or t3 == e:
                    continue
                t4 = self.succ(t3) if forward else self.pred(t3)
                if t4 == dummy or self.is_fixed(t3, t4):
                    continue
                delta = de[t4] - d[t3][t4]
                if delta < best:
                    best, best_t3, best_t4 = delta, t3, t4
            if best_t3 >= 0:
                if forward:
                    self.exchange(dummy, e, best_t3, best_t4)
                else:
                    self.exchange(e, dummy, best_t4, best_t3)
                for v in (dummy, e, best_t3, best_t4):
                    self.push(v)
                return best
        return 0.0

    def try_or_opt(self, t1: int) -> float:
        """First improving Or-opt move of a segment with t1 at one end; returns delta or 0."""
        d, eps, m, tour, pos = self.d, self.eps, self.m, self.tour, self.pos
        f1, f2 = self.f1, self.f2
        dt = d[t1]
        neigh = self.neigh[t1]
        p1 = pos[t1]
        for seg_len in range(1, min(self.max_segment, m - 3) + 1):
            for t1_first in (True, False) if seg_len > 1 else (True,):
                # Segment s1 → ... → s2 in successor order, with t1 at one end.
                ps1 = p1 if t1_first else (p1 - seg_len + 1) % m
                if ps1 + seg_len <= m:
                    inside = tuple(tour[ps1 : ps1 + seg_len])
                else:
                    inside = tuple(tour[(ps1 + k) % m] for k in range(seg_len))
                s1, s2 = inside[0], inside[-1]
                a = tour[ps1 - 1]
                b = tour[(ps1 + seg_len) % m]
                if (a == f1 or a == f2 or b == f1 or b == f2) and (
                    self.is_fixed(a, s1) or self.is_fixed(s2, b)
                ):
                    continue
                g_remove = d[a][s1] + d[s2][b] - d[a][b]
                if g_remove <= eps:
                    continue
                ds1, ds2 = d[s1], d[s2]
                for c in neigh:
                    if dt[c] >= g_remove:
                        break
                    if c in inside:
                        continue
                    pc = pos[c]
                    # Insertion edges (p, q), q = succ(p), at c. Edges next to the segment
                    # ((a, s1), (s2, b)) are excluded because s1 / s2 are inside.
                    for p, q in ((c, tour[pc + 1 if pc + 1 < m else 0]), (tour[pc - 1], c)):
                        if p in inside or q in inside:
                            continue
                        if (p == f1 and q == f2) or (p == f2 and q == f1):
                            continue
                        dpq = d[p][q]
                        delta_rev = ds2[p] + ds1[q] - dpq - g_remove  # p s2 .. s1 q
                        delta_fwd = ds1[p] + ds2[q] - dpq - g_remove  # p s1 .. s2 q
                        if delta_rev < -eps or delta_fwd < -eps:
                            rev = delta_rev <= delta_fwd
                            self._apply_or(a, s1, s2, b, p, q, reverse=rev)
                            for v in (a, b, s1, s2, p, q):
                                self.push(v)
                            return delta_rev if rev else delta_fwd
        return 0.0

    def _apply_or(self, a: int, s1: int, s2: int, b: int, p: int, q: int, *, reverse: bool) -> None:
        """Moves segment s1..s2 (between a and b) between p and q = succ(p) by 2-opt steps."""
        # a s1..s2 b ... p q  →(1) a p ... b s2..s1 q  →(2) a b ... p s2..s1 q  [→(3) p s1..s2 q]
        self.exchange(a, s1, p, q)
        self.exchange(a, p, b, s2)
        if not reverse:
            self.exchange(p, s2, s1, q)

    def double_bridge(self, rng: np.random.Generator, window: int) -> list[int] | None:
        """Segment-swap kick inside a window; returns the six end nodes, or None if refused."""
        m, tour, pos = self.m, self.tour, self.pos
        w = min(window, m - 1)
        p0 = int(rng.integers(m))
        i, j, k = sorted(int(x) for x in rng.choice(np.arange(1, w + 1), size=3, replace=False))
        # Positions p0 | p0+1 .. p0+i | p0+i+1 .. p0+j | p0+j+1 .. p0+k | p0+k+1:
        # swap the second and third blocks (B and C); the rest is untouched.
        idx = [(p0 + t) % m for t in range(k + 2)]
        nodes = [tour[t] for t in idx]
        ends = [nodes[0], nodes[1], nodes[i], nodes[i + 1], nodes[j], nodes[j + 1]]
        removed = ((nodes[0], nodes[1]), (nodes[i], nodes[i + 1]), (nodes[j], nodes[j + 1]))
        if any(self.is_fixed(u, v) for u, v in removed):
            return None
        new = [nodes[0], *nodes[i + 1 : j + 1], *nodes[1 : i + 1], *nodes[j + 1 :]]
        for t, v in zip(idx, new, strict=True):
            tour[t] = v
            pos[v] = t
        return ends

    def descend(self) -> float:
        """Runs 2-opt + Or-opt until no queued node improves; returns the total delta."""
        total = 0.0
        queue, active = self.queue, self.active
        while queue:
            t1 = queue.pop()
            active[t1] = False
            while True:
                if t1 == self.dummy:
                    delta = self.try_move_end()
                    if delta == 0.0:
                        break
                    total += delta
                    continue
                delta = self.try_two_opt(t1)
                if delta == 0.0:
                    delta = self.try_or_opt(t1)
                if delta == 0.0:
                    break
                total += delta
        return total


def _neighbour_lists(dist: np.ndarray, k: int) -> list[list[int]]:
    """The k nearest other nodes of each node, nearest first (ties broken by index)."""
    n = dist.shape[0]
    k = min(k, n - 1)
    masked = dist + np.diag(np.full(n, np.inf))
    idx = np.argsort(masked, axis=1, kind="stable")[:, :k]
    return idx.tolist()


def local_search(
    dist: object,
    order: Sequence[int],
    *,
    start: int = 0,
    closed: bool = True,
    seed: int = 0,
    config: LocalSearchConfig | None = None,
) -> tuple[list[int], float]:
    """Improves a tour by iterated 2-opt + Or-opt local search (Algorithm 2, LOCALSEARCH).

    Args:
        dist: n×n symmetric, finite, non-negative distance matrix with a zero diagonal.
        order: Initial tour, a permutation of ``range(n)``. For a closed tour any rotation is
            accepted; for an open path it must begin at ``start``.
        start: Node the result begins at.
        closed: Closed tour (True) or open path from ``start`` with a free end (False).
        seed: Seed of the kicks' random generator.
        config: Budget and knobs; defaults to :class:`LocalSearchConfig()`.

    Returns:
        ``(order, length)``: a permutation of ``range(n)`` beginning at ``start`` and its exact
        length under ``dist`` (closed: including the return edge), never longer than the input.

    Raises:
        InvalidArgumentError: Bad matrix, order or start.
    """
    cfg = config if config is not None else LocalSearchConfig()
    d = validate_distance_matrix(dist)
    n = d.shape[0]
    start = validate_start(start, n)
    init = validate_order(order, n)
    if closed:
        r = init.index(start)
        init = init[r:] + init[:r]
    elif init[0] != start:
        raise InvalidArgumentError(
            f"an open path must begin at start={start}; order begins at {init[0]}"
        )
    init_len = tour_length(d, init, closed=closed)
    if n <= 3:
        return _best_small(d, init, start=start, closed=closed)

    if closed:
        dd = d
        cyc = init
        fixed = (-1, -1)
        dummy = -1
    else:
        dummy = n
        dd = np.zeros((n + 1, n + 1))
        dd[:n, :n] = d
        cyc = [*init, dummy]
        fixed = (dummy, start)
    mean_edge = float(d.sum()) / max(n * (n - 1), 1)
    eps = _REL_EPS * max(mean_edge, 1e-300)
    neigh = _neighbour_lists(d, cfg.neighbours)
    if not closed:
        neigh.append([])  # The dummy's moves are found from its neighbours' side.
    dl = dd.tolist()
    t = _Tour(dl, cyc, neigh, fixed, dummy, eps, cfg.max_segment)
    for v in t.tour:
        t.push(v)
    t.descend()

    max_kicks = cfg.max_kicks if cfg.max_kicks is not None else int(cfg.kicks_per_node * n)
    rng = np.random.default_rng(seed)
    cur_len = tour_length(dd, t.tour, closed=True)
    t0 = time.perf_counter()
    kicks = 0
    for kicks in range(1, max_kicks + 1):
        saved_tour = t.tour[:]
        ends = None
        for _ in range(10):
            ends = t.double_bridge(rng, cfg.kick_window)
            if ends is not None:
                break
        if ends is None:
            continue
        # The kick's delta from its three removed and three added edges (ends = a0 a1 b0 b1 c0 c1:
        # removed a0-a1, b0-b1, c0-c1; added a0-b1, c0-a1, b0-c1).
        a0, a1, b0, b1, c0, c1 = ends
        kicked = (
            cur_len + dl[a0][b1] + dl[c0][a1] + dl[b0][c1] - dl[a0][a1] - dl[b0][b1] - dl[c0][c1]
        )
        for v in ends:
            t.push(v)
        new_len = kicked + t.descend()
        if new_len <= cur_len + eps:
            cur_len = new_len
        else:
            t.tour = saved_tour
            for i, v in enumerate(saved_tour):
                t.pos[v] = i
        if cfg.time_budget_s is not None and time.perf_counter() - t0 > cfg.time_budget_s:
            _log.warning(
                "local_search: time cap %.3g s hit after %d of %d kicks; result is not "
                "reproducible across machines",
                cfg.time_budget_s,
                kicks,
                max_kicks,
            )
            break

    cyc_out = t.tour
    if closed:
        r = cyc_out.index(start)
        out = cyc_out[r:] + cyc_out[:r]
    else:
        r = cyc_out.index(dummy)
        rot = cyc_out[r + 1 :] + cyc_out[:r]
        out = rot if rot[0] == start else rot[::-1]
    length = tour_length(d, out, closed=closed)
    if length > init_len:  # Cannot happen with improving moves only; guard against float drift.
        return init, init_len
    return out, length


def _best_small(
    d: np.ndarray, init: list[int], *, start: int, closed: bool
) -> tuple[list[int], float]:
    """n ≤ 3: a closed tour is unique; an open path has at most two candidates."""
    if closed or len(init) < 3:
        return init, tour_length(d, init, closed=closed)
    a = [start, init[1], init[2]]
    b = [start, init[2], init[1]]
    la, lb = tour_length(d, a, closed=False), tour_length(d, b, closed=False)
    return (a, la) if la <= lb else (b, lb)
