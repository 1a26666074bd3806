"""TSPLIB benchmark of the spatial level (``planners.spatial.solve_tour``).

Prints, per instance: size, proven optimum, Christofides' length and gap, our length, gap and
wall time, and, when installed (the optional ``bench`` extra), LKH-3 through ``elkai`` and
OR-Tools' routing solver (guided local search under a time limit) with their gaps and times.
Ends with the mean and worst gap of each solver. Distances follow the TSPLIB EUC_2D metric:
``nint(sqrt(dx² + dy²))`` (see the data's README), so the optimum is comparable.

Then a random-instance table (uniform points, n = 51 ... 2000, closed tours) side by side with
LKH-3 (runs = 1) and fast-tsp (0.1 s budget) when they are installed: gaps to LKH-3's tour and
the time ratio ours / LKH-3, measured in the same run.

Usage (from anywhere; the TSPLIB data is found in ``../shared`` beside the repository root)::

    python benchmarks/bench_tsp.py [--tsplib DIR] [--seed 0] [--repeat 1] [--open]
                                   [--no-reference] [--no-tsplib]
                                   [--random-sizes 51 125 ...] [--random-seeds 0 1 2]

``--open`` benchmarks open paths from node 0 with a free end (what the planner mostly solves);
TSPLIB has no proven optimum for those, so gaps are then relative to LKH-3's path (the closed
solver run on a matrix with a dummy end node) and only printed when elkai is installed.

Wall times are of this process on this machine (single thread); they include Christofides and
the validation of the matrix. Reproducible: fixed seeds and kick budgets, not time budgets.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import statistics
import sys
import time
from pathlib import Path

import numpy as np

from experiments.arguments import non_negative_int, positive_int
from planners.christofides import christofides
from planners.local_search import BACKENDS, resolve_backend
from planners.spatial import LocalSearchConfig, solve_tour, tour_length

REPO_ROOT = Path(__file__).resolve().parents[1]
#: The project's shared folder sits beside the repository root (``../shared``), wherever the
#: benchmark is run from.
SHARED = REPO_ROOT.parent / "shared"
DEFAULT_TSPLIB = SHARED / "benchmarks" / "tsplib"
#: Sizes of the random-instance table (uniform points in a square).
RANDOM_SIZES = (51, 125, 250, 500, 1000, 2000)
#: Side of the square the random points are drawn in [TSPLIB units]; with EUC_2D rounding the
#: edges are integers up to ~14 000, well inside LKH-3's fixed-point range.
RANDOM_SIDE = 10_000.0
#: fast-tsp's wall-clock budget per instance [s] (it is a time-budgeted solver by design).
FAST_TSP_BUDGET_S = 0.1


def euc_2d(coords: np.ndarray) -> np.ndarray:
    """TSPLIB EUC_2D distance matrix: Euclidean distance rounded to the nearest integer."""
    diff = coords[:, None, :] - coords[None, :, :]
    return np.floor(np.sqrt((diff**2).sum(-1)) + 0.5)


def load_instances(folder: Path, names: list[str] | None) -> list[dict]:
    files = sorted(folder.glob("*.json"))
    if not files:
        raise SystemExit(f"no TSPLIB *.json files in {folder} (use --tsplib DIR)")
    out = []
    available = []
    for f in files:
        inst = json.loads(f.read_text())
        if inst.get("edge_weight_type") != "EUC_2D":
            continue
        available.append(inst["name"])
        if names and inst["name"] not in names:
            continue
        out.append(inst)
    unknown = sorted(set(names or ()) - set(available))
    if unknown:
        raise SystemExit(
            f"unknown TSPLIB instances {unknown} in {folder}; valid: {', '.join(sorted(available))}"
        )
    return sorted(out, key=lambda i: (i["dimension"], i["name"]))


def with_dummy_end(d: np.ndarray, penalty: float) -> np.ndarray:
    """Open path from node 0 as a closed tour: a dummy node at 0 from node 0, ``penalty`` else.

    A tour that puts the dummy next to node 0 pays ``penalty`` once (at the path's free end);
    any other placement pays it twice, so a good solver keeps it next to node 0.
    """
    n = d.shape[0]
    out = np.full((n + 1, n + 1), penalty)
    out[:n, :n] = d
    out[n, n] = 0.0
    out[n, 0] = out[0, n] = 0.0
    return out


def path_from_cycle_with_dummy(cycle: list[int], dummy: int) -> list[int] | None:
    """Reads the open path out of a closed tour through the dummy; None if it is not at 0."""
    r = cycle.index(dummy)
    path = cycle[r + 1 :] + cycle[:r]
    if path[0] == 0:
        return path
    if path[-1] == 0:
        return path[::-1]
    return None


def run_elkai(d: np.ndarray, runs: int, closed: bool) -> tuple[float, float] | None:
    try:
        import elkai
    except ImportError:
        return None
    n = d.shape[0]
    # LKH needs integers; the penalty is kept small (4·max + 1) because large weights overflow
    # LKH-3's fixed-point gains (an assertion in LinKernighan.c).
    m = d if closed else with_dummy_end(d, 4.0 * float(d.max()) + 1.0)
    t0 = time.perf_counter()
    tour = elkai.DistanceMatrix(m.astype(int).tolist()).solve_tsp(runs=runs)
    dt = time.perf_counter() - t0
    if tour[0] == tour[-1]:
        tour = tour[:-1]
    if closed:
        return tour_length(d, tour, closed=True), dt
    path = path_from_cycle_with_dummy(tour, n)
    return None if path is None else (tour_length(d, path, closed=False), dt)


def run_ortools(d: np.ndarray, time_limit_s: int, closed: bool) -> tuple[float, float] | None:
    try:
        from ortools.constraint_solver import pywrapcp, routing_enums_pb2
    except ImportError:
        return None
    n = d.shape[0]
    di = d.astype(int).tolist()
    if closed:
        manager = pywrapcp.RoutingIndexManager(n, 1, 0)
    else:  # Start at node 0, end at a dummy node n reached at zero cost from anywhere.
        for row in di:
            row.append(0)
        di.append([0] * (n + 1))
        manager = pywrapcp.RoutingIndexManager(n + 1, 1, [0], [n])
    routing = pywrapcp.RoutingModel(manager)

    def cost(i: int, j: int) -> int:
        return di[manager.IndexToNode(i)][manager.IndexToNode(j)]

    routing.SetArcCostEvaluatorOfAllVehicles(routing.RegisterTransitCallback(cost))
    params = pywrapcp.DefaultRoutingSearchParameters()
    params.first_solution_strategy = routing_enums_pb2.FirstSolutionStrategy.PATH_CHEAPEST_ARC
    params.local_search_metaheuristic = (
        routing_enums_pb2.LocalSearchMetaheuristic.GUIDED_LOCAL_SEARCH
    )
    params.time_limit.seconds = time_limit_s
    t0 = time.perf_counter()
    sol = routing.SolveWithParameters(params)
    dt = time.perf_counter() - t0
    if sol is None:
        return None
    idx, tour = routing.Start(0), []
    while not routing.IsEnd(idx):
        tour.append(manager.IndexToNode(idx))
        idx = sol.Value(routing.NextVar(idx))
    return tour_length(d, tour, closed=closed), dt


def run_fast_tsp(d: np.ndarray, budget_s: float, closed: bool) -> tuple[float, float] | None:
    """fast-tsp (closed tours only) under its wall-clock budget; None when not installed."""
    if not closed:
        return None
    try:
        import fast_tsp
    except ImportError:
        return None
    t0 = time.perf_counter()
    tour = fast_tsp.find_tour(d.astype(int).tolist(), duration_seconds=budget_s)
    dt = time.perf_counter() - t0
    return tour_length(d, list(tour), closed=True), dt


def random_instance(n: int, seed: int) -> np.ndarray:
    """EUC_2D matrix of ``n`` uniform points in a ``RANDOM_SIDE`` square, from ``seed``."""
    rng = np.random.default_rng([n, seed])
    return euc_2d(rng.uniform(0.0, RANDOM_SIDE, size=(n, 2)))


def timed_solve(
    d: np.ndarray, closed: bool, seed: int, cfg: LocalSearchConfig, repeat: int
) -> tuple[list[int], float, float]:
    """``solve_tour`` from node 0; returns (order, length, best wall time [s])."""
    best_t = float("inf")
    order: list[int] = []
    length = 0.0
    for _ in range(max(repeat, 1)):
        t0 = time.perf_counter()
        order, length = solve_tour(d, start=0, closed=closed, seed=seed, config=cfg)
        best_t = min(best_t, time.perf_counter() - t0)
    valid = sorted(order) == list(range(len(d))) and order[0] == 0
    if not valid or abs(tour_length(d, order, closed=closed) - length) > 1e-6:
        raise SystemExit(f"n={len(d)}: solve_tour returned an invalid tour")
    return order, length, best_t


def random_table(args: argparse.Namespace, cfg: LocalSearchConfig) -> None:
    """Closed tours on random instances, side by side with LKH-3 and fast-tsp (when installed).

    Gaps are to LKH-3's tour (no proven optimum exists); the time ratio is ours / LKH-3's, each
    the best of ``--repeat`` runs.
    """
    use_lkh = not args.no_reference and importlib.util.find_spec("elkai") is not None
    use_fast = not args.no_reference and importlib.util.find_spec("fast_tsp") is not None
    print(
        f"random uniform instances (closed tours, EUC_2D on a {RANDOM_SIDE:.0f} square); "
        f"gaps to LKH-3 (runs={args.elkai_runs}); fast-tsp budget {FAST_TSP_BUDGET_S} s"
    )
    print(
        f"{'n':>5}{'seed':>5}{'ours':>11}{'time s':>8}{'LKH-3':>11}{'time s':>8}"
        f"{'gap%':>7}{'t/tLKH':>7}{'fast-tsp':>11}{'gap%':>7}"
    )
    rows: dict[int, list[tuple[float | None, float | None]]] = {}
    for n in args.random_sizes:
        for s in args.random_seeds:
            d = random_instance(n, s)
            _, length, t_ours = timed_solve(d, True, args.seed, cfg, args.repeat)
            lkh = None
            for _ in range(max(args.repeat, 1) if use_lkh else 0):  # Best time, as for ours.
                res = run_elkai(d, args.elkai_runs, True)
                if res is not None and (lkh is None or res[1] < lkh[1]):
                    lkh = res
            fast = run_fast_tsp(d, FAST_TSP_BUDGET_S, True) if use_fast else None
            gap = None if lkh is None else 100.0 * (length / lkh[0] - 1.0)
            ratio = None if lkh is None else t_ours / lkh[1]
            fgap = None if lkh is None or fast is None else 100.0 * (fast[0] / lkh[0] - 1.0)
            rows.setdefault(n, []).append((gap, ratio))
            print(
                f"{n:>5}{s:>5}{length:>11.0f}{t_ours:>8.3f}"
                f"{fmt(lkh[0] if lkh else None, 11, 0)}{fmt(lkh[1] if lkh else None, 8, 3)}"
                f"{fmt(gap, 7, 3)}{fmt(ratio, 7, 2)}"
                f"{fmt(fast[0] if fast else None, 11, 0)}{fmt(fgap, 7, 3)}",
                flush=True,
            )
    if use_lkh and len(args.random_seeds) > 1:
        print("mean over seeds:")
        for n, vals in rows.items():
            gaps = [g for g, _ in vals if g is not None]
            ratios = [r for _, r in vals if r is not None]
            print(
                f"  n={n:>5}: gap {statistics.fmean(gaps):6.3f} %, "
                f"time ratio {statistics.fmean(ratios):5.2f}"
            )
    if not use_lkh and not args.no_reference:
        print("LKH-3 not installed (pip install -e '.[bench]'): no gaps")


def fmt(value: float | None, width: int, digits: int) -> str:
    return f"{'n/a':>{width}}" if value is None else f"{value:>{width}.{digits}f}"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--tsplib", type=Path, default=DEFAULT_TSPLIB, help="folder of TSPLIB JSON")
    ap.add_argument("--instances", nargs="*", help="instance names (default: all)")
    ap.add_argument("--seed", type=non_negative_int, default=0, help="seed of solve_tour's kicks")
    ap.add_argument("--kicks-per-node", type=float, default=None, help="kick budget per node")
    ap.add_argument(
        "--repeat", type=positive_int, default=1, help="timing repeats (best time shown)"
    )
    ap.add_argument(
        "--open",
        action="store_true",
        help="open path from node 0 (free end); gaps are then to LKH-3's path, not an optimum",
    )
    ap.add_argument("--no-reference", action="store_true", help="skip elkai, OR-Tools, fast-tsp")
    ap.add_argument("--elkai-runs", type=positive_int, default=1, help="LKH runs per instance")
    ap.add_argument(
        "--ortools-time-s", type=positive_int, default=1, help="OR-Tools time limit [s]"
    )
    ap.add_argument("--no-tsplib", action="store_true", help="skip the TSPLIB table")
    ap.add_argument(
        "--backend", choices=BACKENDS, default="auto", help="local-search inner loop (same tours)"
    )
    ap.add_argument(
        "--random-sizes",
        type=positive_int,
        nargs="*",
        default=list(RANDOM_SIZES),
        help="sizes of the random-instance table (none: skip it)",
    )
    ap.add_argument(
        "--random-seeds",
        type=non_negative_int,
        nargs="+",
        default=[0],
        help="random instances per size",
    )
    args = ap.parse_args(argv)
    cfg = (
        LocalSearchConfig(backend=args.backend)
        if args.kicks_per_node is None
        else LocalSearchConfig(kicks_per_node=args.kicks_per_node, backend=args.backend)
    )
    # Warm-up: loads (or, on a machine's first run, compiles) the numba inner loop, so that no
    # row's time includes it.
    solve_tour(random_instance(20, 0), config=cfg)
    print(f"local search backend: {resolve_backend(cfg.backend)}")
    if not args.no_tsplib:
        tsplib_table(args, cfg)
    if args.random_sizes and not args.open:
        print()
        random_table(args, cfg)
    return 0


def tsplib_table(args: argparse.Namespace, cfg: LocalSearchConfig) -> None:
    """The TSPLIB table: gaps to the proven optimum (closed) or to LKH-3's path (``--open``)."""
    closed = not args.open
    instances = load_instances(args.tsplib.resolve(), args.instances)
    use_lkh = not args.no_reference and importlib.util.find_spec("elkai") is not None
    use_ort = not args.no_reference and importlib.util.find_spec("ortools") is not None
    gaps: dict[str, list[float]] = {"chris": [], "ours": [], "lkh": [], "ort": []}
    times: dict[str, list[float]] = {"ours": [], "lkh": [], "ort": []}
    ref_name = "optimum" if closed else "LKH-3 ref"
    print(f"{'closed tours' if closed else 'open paths from node 0'}; gaps to {ref_name}")
    header = (
        f"{'instance':<10}{'n':>5}{ref_name:>10}{'chris':>10}{'gap%':>7}"
        f"{'ours':>10}{'gap%':>7}{'time s':>8}"
    )
    if not args.no_reference:
        header += f"{'LKH-3':>10}{'gap%':>7}{'time s':>8}{'OR-Tools':>10}{'gap%':>7}{'time s':>8}"
    print(header)
    for inst in instances:
        d = euc_2d(np.asarray(inst["coords"], dtype=np.float64))
        lkh = run_elkai(d, args.elkai_runs, closed) if use_lkh else None
        ort = run_ortools(d, args.ortools_time_s, closed) if use_ort else None
        ref = float(inst["best_known_cost"]) if closed else (lkh[0] if lkh else None)
        _, chris_len = christofides(d, 0, closed=closed)
        _, length, best_t = timed_solve(d, closed, args.seed, cfg, args.repeat)

        def gap(value: float | None, key: str, ref: float | None = ref) -> float | None:
            if value is None or ref is None:
                return None
            g = 100.0 * (value / ref - 1.0)
            gaps[key].append(g)
            return g

        times["ours"].append(best_t)
        line = (
            f"{inst['name']:<10}{len(d):>5}{fmt(ref, 10, 0)}{chris_len:>10.0f}"
            f"{fmt(gap(chris_len, 'chris'), 7, 2)}{length:>10.0f}{fmt(gap(length, 'ours'), 7, 2)}"
            f"{best_t:>8.3f}"
        )
        if not args.no_reference:
            for key, res in (("lkh", lkh), ("ort", ort)):
                if res is None:
                    line += f"{'n/a':>10}{'':>7}{'':>8}"
                else:
                    times[key].append(res[1])
                    line += f"{res[0]:>10.0f}{fmt(gap(res[0], key), 7, 2)}{res[1]:>8.3f}"
        print(line, flush=True)

    print()
    labels = {
        "chris": "Christofides",
        "ours": "solve_tour",
        "lkh": "LKH-3 (elkai)",
        "ort": "OR-Tools GLS",
    }
    for key, label in labels.items():
        tt = times.get(key)
        extra = f", time mean {statistics.fmean(tt):.3f} s, max {max(tt):.3f} s" if tt else ""
        if gaps[key]:
            print(
                f"{label:<14} gap mean {statistics.fmean(gaps[key]):6.3f} %, "
                f"worst {max(gaps[key]):6.3f} %{extra}"
            )
        elif key == "lkh" and not use_lkh and not args.no_reference:
            print(f"{label:<14} not installed (pip install -e '.[bench]')")
        elif key == "ort" and not use_ort and not args.no_reference:
            print(f"{label:<14} not installed (pip install -e '.[bench]')")
    if closed:
        ok = statistics.fmean(gaps["ours"]) <= 1.0 and max(gaps["ours"]) <= 2.0
        print(f"quality target (mean ≤ 1 %, worst ≤ 2 %): {'met' if ok else 'NOT met'}")


if __name__ == "__main__":
    sys.exit(main())
