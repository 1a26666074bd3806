"""TSPLIB benchmark of the spatial level (``planners.spatial.solve_tour``).

Prints, per instance: size, proven optimum, Christofides' length and gap, our length, gap and
wall time, and, when installed (the optional ``bench`` extra), LKH-3 through ``elkai`` and
OR-Tools' routing solver (guided local search under a time limit) with their gaps and times.
Ends with the mean and worst gap of each solver. Distances follow the TSPLIB EUC_2D metric:
``nint(sqrt(dx² + dy²))`` (see the data's README), so the optimum is comparable.

Usage (from the repository root)::

    python benchmarks/bench_tsp.py [--tsplib DIR] [--seed 0] [--repeat 1] [--no-reference]

Wall times are of this process on this machine (single thread); they include Christofides and
the validation of the matrix. Reproducible: fixed seeds and kick budgets, not time budgets.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

import numpy as np

from planners.christofides import christofides
from planners.spatial import LocalSearchConfig, solve_tour, tour_length

REPO_ROOT = Path(__file__).resolve().parents[1]
TSPLIB_REL = Path("shared") / "benchmarks" / "tsplib"
#: ``../shared/benchmarks/tsplib`` relative to the repository root; a git worktree one level
#: deeper (``wt/<name>``) falls back to ``../../shared/...``.
DEFAULT_TSPLIB = next(
    (
        p
        for p in (REPO_ROOT.parent / TSPLIB_REL, REPO_ROOT.parent.parent / TSPLIB_REL)
        if p.is_dir()
    ),
    REPO_ROOT.parent / TSPLIB_REL,
)


def euc_2d(coords: np.ndarray) -> np.ndarray:
    """TSPLIB EUC_2D distance matrix: Euclidean distance rounded to the nearest integer."""
    diff = coords[:, None, :] - coords[None, :, :]
    return np.floor(np.sqrt((diff**2).sum(-1)) + 0.5)


def load_instances(folder: Path, names: list[str] | None) -> list[dict]:
    files = sorted(folder.glob("*.json"))
    if not files:
        raise SystemExit(f"no TSPLIB *.json files in {folder} (use --tsplib DIR)")
    out = []
    for f in files:
        inst = json.loads(f.read_text())
        if inst.get("edge_weight_type") != "EUC_2D":
            continue
        if names and inst["name"] not in names:
            continue
        out.append(inst)
    return sorted(out, key=lambda i: (i["dimension"], i["name"]))


def run_elkai(d: np.ndarray, runs: int) -> tuple[float, float] | None:
    try:
        import elkai
    except ImportError:
        return None
    t0 = time.perf_counter()
    tour = elkai.DistanceMatrix(d.astype(int).tolist()).solve_tsp(runs=runs)
    dt = time.perf_counter() - t0
    if tour[0] == tour[-1]:
        tour = tour[:-1]
    return tour_length(d, tour, closed=True), dt


def run_ortools(d: np.ndarray, time_limit_s: int) -> tuple[float, float] | None:
    try:
        from ortools.constraint_solver import pywrapcp, routing_enums_pb2
    except ImportError:
        return None
    n = d.shape[0]
    di = d.astype(int).tolist()
    manager = pywrapcp.RoutingIndexManager(n, 1, 0)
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
    return tour_length(d, tour, closed=True), dt


def gap_pct(length: float, opt: float) -> float:
    return 100.0 * (length / opt - 1.0)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--tsplib", type=Path, default=DEFAULT_TSPLIB, help="folder of TSPLIB JSON")
    ap.add_argument("--instances", nargs="*", help="instance names (default: all)")
    ap.add_argument("--seed", type=int, default=0, help="seed of solve_tour's kicks")
    ap.add_argument("--kicks-per-node", type=float, default=None, help="kick budget per node")
    ap.add_argument("--repeat", type=int, default=1, help="timing repeats (best time shown)")
    ap.add_argument("--no-reference", action="store_true", help="skip elkai and OR-Tools")
    ap.add_argument("--elkai-runs", type=int, default=1, help="LKH runs per instance")
    ap.add_argument("--ortools-time-s", type=int, default=1, help="OR-Tools time limit [s]")
    args = ap.parse_args(argv)

    cfg = (
        LocalSearchConfig()
        if args.kicks_per_node is None
        else LocalSearchConfig(kicks_per_node=args.kicks_per_node)
    )
    instances = load_instances(args.tsplib.resolve(), args.instances)
    have_elkai = have_ortools = not args.no_reference
    gaps: dict[str, list[float]] = {"chris": [], "ours": [], "lkh": [], "ort": []}
    times: dict[str, list[float]] = {"ours": [], "lkh": [], "ort": []}
    header = (
        f"{'instance':<10}{'n':>5}{'optimum':>10}{'chris':>10}{'gap%':>7}"
        f"{'ours':>10}{'gap%':>7}{'time s':>8}"
    )
    ref_header = f"{'LKH-3':>10}{'gap%':>7}{'time s':>8}{'OR-Tools':>10}{'gap%':>7}{'time s':>8}"
    print(header + ("" if args.no_reference else ref_header))
    for inst in instances:
        d = euc_2d(np.asarray(inst["coords"], dtype=np.float64))
        opt = float(inst["best_known_cost"])
        _, chris_len = christofides(d, 0)
        best_t = float("inf")
        order: list[int] = []
        length = 0.0
        for _ in range(max(args.repeat, 1)):
            t0 = time.perf_counter()
            order, length = solve_tour(d, start=0, closed=True, seed=args.seed, config=cfg)
            best_t = min(best_t, time.perf_counter() - t0)
        if abs(tour_length(d, order, closed=True) - length) > 1e-6 or sorted(order) != list(
            range(len(d))
        ):
            raise SystemExit(f"{inst['name']}: solve_tour returned an invalid tour")
        g_ch, g = gap_pct(chris_len, opt), gap_pct(length, opt)
        gaps["chris"].append(g_ch)
        gaps["ours"].append(g)
        times["ours"].append(best_t)
        line = (
            f"{inst['name']:<10}{len(d):>5}{opt:>10.0f}{chris_len:>10.0f}{g_ch:>7.2f}"
            f"{length:>10.0f}{g:>7.2f}{best_t:>8.3f}"
        )
        if not args.no_reference:
            lkh = run_elkai(d, args.elkai_runs) if have_elkai else None
            have_elkai = have_elkai and lkh is not None
            if lkh is not None:
                gaps["lkh"].append(gap_pct(lkh[0], opt))
                times["lkh"].append(lkh[1])
                line += f"{lkh[0]:>10.0f}{gaps['lkh'][-1]:>7.2f}{lkh[1]:>8.3f}"
            else:
                line += f"{'n/a':>10}{'':>7}{'':>8}"
            ort = run_ortools(d, args.ortools_time_s) if have_ortools else None
            have_ortools = have_ortools and ort is not None
            if ort is not None:
                gaps["ort"].append(gap_pct(ort[0], opt))
                times["ort"].append(ort[1])
                line += f"{ort[0]:>10.0f}{gaps['ort'][-1]:>7.2f}{ort[1]:>8.3f}"
            else:
                line += f"{'n/a':>10}{'':>7}{'':>8}"
        print(line, flush=True)

    print()
    labels = {
        "chris": "Christofides",
        "ours": "solve_tour",
        "lkh": "LKH-3 (elkai)",
        "ort": "OR-Tools GLS",
    }
    for key, label in labels.items():
        if gaps[key]:
            tt = times.get(key)
            extra = f", time mean {statistics.fmean(tt):.3f} s, max {max(tt):.3f} s" if tt else ""
            print(
                f"{label:<14} gap mean {statistics.fmean(gaps[key]):6.3f} %, "
                f"worst {max(gaps[key]):6.3f} %{extra}"
            )
        elif key in ("lkh", "ort") and not args.no_reference:
            print(f"{label:<14} not installed (pip install -e '.[bench]')")
    ok = statistics.fmean(gaps["ours"]) <= 1.0 and max(gaps["ours"]) <= 2.0
    print(f"quality target (mean ≤ 1 %, worst ≤ 2 %): {'met' if ok else 'NOT met'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
