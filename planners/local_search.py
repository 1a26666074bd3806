"""Lin-Kernighan style local search: 2-opt + Or-opt with neighbour lists, don't-look bits and kicks.

This is the LOCALSEARCH of the GAT paper's Algorithm 2. The paper names the Lin-Kernighan
heuristic without further detail. What we implement is an *iterated local search* with LK's
machinery (neighbour lists, the positive-gain criterion, don't-look bits, double-bridge kicks as
in Chained LK; Johnson & McGeoch, "The TSP: a case study in local optimization", 1997), but with
fixed-depth moves (2-opt, Or-opt) instead of LK's variable-depth move chains. On the TSPLIB
benchmark (``benchmarks/bench_tsp.py``) it is within 0.02 % of the optimum on average:

* **Moves.** 2-opt (remove two edges, reconnect by reversing a path) and Or-opt (move a segment of
  1-3 consecutive nodes elsewhere, either orientation). Both are searched from a node t1 over its
  K nearest neighbours only (``neighbours``), with the LK gain criterion: the first new edge must
  be shorter than the removed edge it replaces. The first improving move is applied.
* **Don't-look bits.** A queue of "active" nodes: a node that yields no improving move is
  dropped from the queue and only re-queued when an edge at it changes.
* **Kicks.** A segment-swap double bridge (A B C D → A C B D, three edges changed, which neither
  2-opt nor Or-opt can undo in one step) on cut points drawn within a window of
  ``kick_window`` tour positions, so that the local search afterwards stays local. Only the six
  end nodes are re-queued. The kicked tour is kept if it is no longer than the current one,
  otherwise the previous tour is restored.

Tour representation: an array-position tour (``tour[i]`` the node at position i, ``pos[v]`` the
position of node v). A path reversal swaps in place the shorter of the two sides of the cycle.
Or-opt is applied as two or three consecutive 2-opt reversals. A rejected kick restores the
saved tour.

Open paths (fixed start, free end) are handled by a dummy node at distance 0 from every node,
joined to ``start`` by a *fixed* edge that no move may remove: a closed tour through the dummy
is then exactly an open path from ``start`` whose free end is the dummy's other neighbour.

Budget and determinism: the search ends after a fixed number of kicks (``max_kicks``, or
:meth:`LocalSearchConfig.kick_budget`), never on a wall-clock cap, and the kicks are drawn up
front from ``seed``; the result is the same on every machine.

Backends: the inner loop (:mod:`planners._ls_kernel`) is one source run either as plain Python
on lists (``backend="python"``, the reference, no extra dependency) or compiled by numba
(``backend="numba"``, the optional ``fast`` extra, 10-30× faster; the first run on a machine
compiles it, ~15 s, cached on disk afterwards).
``"auto"`` picks numba when it is installed. Both give the same tour (tested).
"""

from __future__ import annotations

import importlib.util
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from types import ModuleType

import numpy as np

from gat_sim.errors import InvalidArgumentError
from gat_sim.validation import check_int, check_real, check_seed
from planners import _ls_kernel as _kernel
from planners.tour import tour_length, validate_distance_matrix, validate_order, validate_start

__all__ = ["BACKENDS", "LocalSearchConfig", "local_search", "numba_available", "resolve_backend"]

#: Improvements smaller than this (relative to the mean edge) are ignored, so float noise never
#: makes a zero-gain move look improving (which could cycle).
_REL_EPS = 1e-10

#: Inner-loop backends: "auto" (numba if installed, else python), "python", "numba".
BACKENDS = ("auto", "python", "numba")


@dataclass(frozen=True)
class LocalSearchConfig:
    """Budget and knobs of the iterated local search.

    Attributes:
        max_kicks: Number of double-bridge kicks after the first descent, an integer >= 0;
            ``None`` uses :meth:`kick_budget`. 0 gives a plain 2-opt + Or-opt descent. This move
            budget, not wall time, ends the search, so results do not depend on the machine.
        kicks_per_node: Kicks per node of a small problem, when ``max_kicks`` is None (a finite
            number >= 0).
        kick_growth_n: The kicks per node grow by ``kicks_per_node`` every ``kick_growth_n``
            nodes (a finite number > 0): ``n_kicks = kicks_per_node · n · (1 + n /
            kick_growth_n)``; ``None`` keeps the budget linear (``kicks_per_node · n``). A kick
            changes a window of the tour, so a larger tour needs more kicks per node for the
            same gap: measured on random uniform instances, the linear budget of 15 per node
            leaves 0.42 % to LKH-3 at n = 1000 while 30 per node leaves 0.36 %
            (``benchmarks/bench_tsp.py``).
        neighbours: K, the neighbour-list length (nearest nodes by distance), an integer >= 1.
        max_segment: Longest segment Or-opt moves, an integer in [1, 10].
        kick_window: Positions spanned by a kick's cut points, an integer >= 4.
        max_moves: Improving moves (2-opt or Or-opt applications) the whole search may apply,
            descents after kicks included; the search stops when they are spent (a kick whose
            descent was cut is still kept only if the tour is no longer). ``None``: no limit
            (the descents run to a local optimum). A move budget, not a wall clock: the same
            tour on every machine.
        backend: Inner loop: one of :data:`BACKENDS`; the same tour from each.
    """

    max_kicks: int | None = None
    kicks_per_node: float = 6.0
    kick_growth_n: float | None = 250.0
    neighbours: int = 10
    max_segment: int = 3
    kick_window: int = 100
    max_moves: int | None = None
    backend: str = "auto"

    def __post_init__(self) -> None:
        check_int("max_kicks", self.max_kicks, 0, or_none=True)
        check_real("kicks_per_node", self.kicks_per_node, 0.0)
        check_real("kick_growth_n", self.kick_growth_n, 0.0, lo_open=True, or_none=True)
        check_int("neighbours", self.neighbours, 1)
        check_int("max_segment", self.max_segment, 1, 10)
        check_int("kick_window", self.kick_window, 4)
        if self.max_moves is not None and (
            isinstance(self.max_moves, bool)
            or not isinstance(self.max_moves, int)
            or self.max_moves < 1
        ):
            raise InvalidArgumentError(
                f"max_moves must be an integer >= 1 or None; got {self.max_moves!r}"
            )
        if not isinstance(self.backend, str) or self.backend not in BACKENDS:
            raise InvalidArgumentError(f"backend must be one of {BACKENDS}; got {self.backend!r}")

    def kick_budget(self, n: int) -> int:
        """Kicks for an n-node problem: ``max_kicks``, else the per-node rule above."""
        if self.max_kicks is not None:
            return self.max_kicks
        growth = 1.0 if self.kick_growth_n is None else 1.0 + n / self.kick_growth_n
        return int(self.kicks_per_node * n * growth)


def _neighbour_lists(dist: np.ndarray, k: int) -> np.ndarray:
    """The k nearest other nodes of each node, nearest first, ties broken by index (n×k)."""
    n = dist.shape[0]
    k = min(k, n - 1)
    masked = dist + np.diag(np.full(n, np.inf))
    kth = np.partition(masked, k - 1, axis=1)[:, k - 1]
    cand = masked <= kth[:, None]
    if int(cand.sum(axis=1).max()) != k:  # Ties at the k-th distance: sort whole rows.
        return np.argsort(masked, axis=1, kind="stable")[:, :k]
    idx = np.nonzero(cand)[1].reshape(n, k)  # Each row's k candidates in index order.
    by_dist = np.argsort(np.take_along_axis(masked, idx, axis=1), axis=1, kind="stable")
    return np.take_along_axis(idx, by_dist, axis=1)


def _draw_kicks(rng: np.random.Generator, count: int, m: int, window: int) -> np.ndarray:
    """``count`` kicks on an m-node cycle: (p0, i, j) per kick, 1 ≤ i < j ≤ min(window, m - 2)."""
    w = min(window, m - 2)
    p0 = rng.integers(m, size=count)
    a = rng.integers(1, w + 1, size=count)
    b = rng.integers(1, w, size=count)
    b = b + (b >= a)  # Uniform over the other w - 1 offsets.
    return np.column_stack([p0, np.minimum(a, b), np.maximum(a, b)]).astype(np.int64).ravel()


def numba_available() -> bool:
    """Whether the compiled backend can be used (numba is installed)."""
    return importlib.util.find_spec("numba") is not None


_COMPILED: ModuleType | None = None


def _compiled_kernel() -> ModuleType:
    """A copy of :mod:`planners._ls_kernel` whose functions are compiled by ``numba.njit``.

    The copy is a separate module object, so the reference functions stay plain Python; the
    compiled functions call each other through the copy's globals. ``cache=True`` keeps the
    machine code on disk (``__pycache__``) so only the first run on a machine compiles (~s).
    """
    global _COMPILED
    if _COMPILED is None:
        import numba

        spec = importlib.util.spec_from_file_location("planners._ls_kernel_numba", _kernel.__file__)
        if spec is None or spec.loader is None:
            raise InvalidArgumentError(f"cannot load the kernel from {_kernel.__file__}")
        mod = importlib.util.module_from_spec(spec)
        sys.modules[spec.name] = mod  # Numba's on-disk cache re-imports the module by name.
        spec.loader.exec_module(mod)
        for name in mod.KERNEL_FUNCTIONS:
            setattr(mod, name, numba.njit(cache=True)(getattr(mod, name)))
        _COMPILED = mod
    return _COMPILED


def resolve_backend(backend: str) -> str:
    """``"auto"`` → ``"numba"`` when installed, else ``"python"``; others are checked."""
    if backend not in BACKENDS:
        raise InvalidArgumentError(f"backend must be one of {BACKENDS}; got {backend!r}")
    if backend == "auto":
        return "numba" if numba_available() else "python"
    if backend == "numba" and not numba_available():
        raise InvalidArgumentError(
            "backend 'numba' needs numba (pip install -e '.[fast]'); use 'python' or 'auto'"
        )
    return backend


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
        seed: Seed of the kicks' random generator, an integer >= 0.
        config: Budget and knobs; defaults to :class:`LocalSearchConfig()`.

    Returns:
        ``(order, length)``: a permutation of ``range(n)`` beginning at ``start`` and its exact
        length under ``dist`` (closed: including the return edge), never longer than the input.
        The same for the same inputs on every machine and with either backend.

    Raises:
        InvalidArgumentError: Bad matrix, order, start, seed or backend.
    """
    cfg = config if config is not None else LocalSearchConfig()
    backend = resolve_backend(cfg.backend)
    check_seed("seed", seed)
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
        f1 = f2 = dummy = -1
    else:
        dummy = n
        dd = np.zeros((n + 1, n + 1))
        dd[:n, :n] = d
        cyc = [*init, dummy]
        f1, f2 = dummy, start
    m = len(cyc)
    mean_edge = float(d.sum()) / max(n * (n - 1), 1)
    eps = _REL_EPS * max(mean_edge, 1e-300)
    neigh = np.zeros((m, min(cfg.neighbours, n - 1)), dtype=np.int64)
    neigh[:n] = _neighbour_lists(d, cfg.neighbours)  # The dummy's row is never read.
    k_near = neigh.shape[1]
    neigh_d = np.take_along_axis(dd, neigh, axis=1)  # Dummy row: unused.
    n_kicks = cfg.kick_budget(n)
    kicks = _draw_kicks(np.random.default_rng(seed), n_kicks, m, cfg.kick_window)
    moves = -1 if cfg.max_moves is None else cfg.max_moves

    if backend == "numba":
        kern = _compiled_kernel()
        tour = np.asarray(cyc, dtype=np.int64)
        pos = np.empty(m, dtype=np.int64)
        pos[tour] = np.arange(m)
        args = (dd.ravel(), m, tour, pos, neigh.ravel(), neigh_d.ravel(), k_near, f1, f2, dummy,
                eps)  # fmt: skip
        kern.run(*args, cfg.max_segment, kicks, n_kicks, np.zeros(m, np.int64),
                 np.zeros(m, np.int64), np.array([0, moves], np.int64))  # fmt: skip
        cyc_out = tour.tolist()
    else:
        tour_l = list(cyc)
        pos_l = [0] * m
        for i, v in enumerate(tour_l):
            pos_l[v] = i
        _kernel.run(dd.ravel().tolist(), m, tour_l, pos_l, neigh.ravel().tolist(),
                    neigh_d.ravel().tolist(), k_near, f1, f2, dummy, eps, cfg.max_segment, kicks.tolist(), n_kicks, [0] * m, [0] * m,
                    [0, moves])  # fmt: skip
        cyc_out = tour_l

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
