"""E1's GAT arms against LKH-3 on the same instances.

Run from the repository root (needs the ``bench`` extra for ``elkai``)::

    python benchmarks/bench_e1_lkh.py [--e1 docs/e1/e1.jsonl] [--runs 1 10]

Reads an E1 results file (each record carries its instance's distance matrix, 0.1 mm
resolution), solves every instance's closed tour with LKH-3 (``elkai``, on the matrix in units of
0.1 mm, so the integers are exact) at each ``--runs``, and prints per instance and arm the
arm's length, LKH-3's, and the gap ``arm / LKH-3 - 1``; then the worst gap per arm. The issue's
target: the GAT arms within 1 % of LKH-3.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from experiments.arguments import positive_int

GAT_ARMS = ("gat_nn", "gat_llm", "am_only")


def lkh_length(dist: np.ndarray, runs: int) -> tuple[float, float]:
    """LKH-3's closed tour length [m] on ``dist`` and its wall time [s]."""
    import elkai

    scaled = np.rint(dist * 1e4).astype(int)
    t0 = time.perf_counter()
    tour = elkai.DistanceMatrix(scaled.tolist()).solve_tsp(runs=runs)
    wall = time.perf_counter() - t0
    if tour[0] == tour[-1]:
        tour = tour[:-1]
    idx = np.asarray(tour)
    return float(dist[idx, np.roll(idx, -1)].sum()), wall


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--e1", type=Path, default=Path("docs/e1/e1.jsonl"))
    parser.add_argument("--runs", type=positive_int, nargs="+", default=[1, 10])
    args = parser.parse_args()
    try:
        import elkai  # noqa: F401
    except ImportError:
        raise SystemExit(
            "bench_e1_lkh.py needs LKH-3 through elkai: pip install -e '.[bench]'"
        ) from None
    records = [json.loads(line) for line in args.e1.read_text().splitlines() if line.strip()]
    instances: dict[tuple[int, int], dict[str, float]] = {}
    matrices: dict[tuple[int, int], np.ndarray] = {}
    for r in records:
        key = (int(r["waypoints"]), int(r["seed"]))
        if r["arm"] in GAT_ARMS:
            instances.setdefault(key, {})[r["arm"]] = float(r["length_m"])
        if key not in matrices and "distance_matrix" in r:
            matrices[key] = np.asarray(r["distance_matrix"], dtype=float)
    worst: dict[tuple[str, int], float] = {}
    print("| waypoints | seed | LKH-3 runs | LKH-3 [m] | LKH-3 wall [s] | arm | arm [m] | gap |")
    print("|---|---|---|---|---|---|---|---|")
    for key in sorted(instances):
        for runs in args.runs:
            lkh, wall = lkh_length(matrices[key], runs)
            for arm, length in sorted(instances[key].items()):
                gap = length / lkh - 1.0
                worst[(arm, runs)] = max(worst.get((arm, runs), -np.inf), gap)
                print(
                    f"| {key[0]} | {key[1]} | {runs} | {lkh:.4f} | {wall:.2f} | {arm} | "
                    f"{length:.4f} | {100 * gap:+.3f} % |"
                )
    print()
    for (arm, runs), gap in sorted(worst.items()):
        print(f"worst gap of {arm} to LKH-3 (runs = {runs}): {100 * gap:+.3f} %")


if __name__ == "__main__":
    main()
