"""Benchmark: one E2 suite inline, on a local Dask cluster of 1 worker and of N, side by side.

Runs the same E2 trials (``--methods``, with_prior, the first ``--instructions`` of the shipped
set, ``--seeds``) three ways through :func:`experiments.e2.run_suite`: inline (``--workers 1``,
this process), ``--dask local:1`` and ``--dask local:N``. Prints the wall time of each, the
speed-up of N Dask workers over one (``near-linear`` is N), Dask-1 against inline (the cost of
the cluster itself), and whether every record is the same in all three (the fields that are
wall-clock times, ``planning_wall_s`` and ``trial_wall_s``, left out).

Run on idle cores: ``python benchmarks/bench_dask.py [--workers 2] [--instructions 6]
[--seeds 0] [--methods gat llm_dyn]``. Needs the dask extra (``pip install -e '.[dask]'``).
Load imbalance counts: with few trials per worker, the last long trial sets the wall time.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from collections.abc import Hashable
from pathlib import Path
from typing import Any

from experiments.arguments import non_negative_int, positive_int
from experiments.e2 import E2Options, run_suite, trial_key
from experiments.instructions import load_instructions
from experiments.results import ResultsLog

#: Record fields that are wall-clock measurements (they differ run to run by nature).
WALL_FIELDS = ("planning_wall_s", "trial_wall_s")


def records(path: Path) -> dict[Hashable, dict[str, Any]]:
    """The suite's records by trial, without their wall-clock fields."""
    return {
        trial_key(r): {k: v for k, v in r.items() if k not in WALL_FIELDS}
        for r in ResultsLog(path, trial_key).records()
    }


def timed(options: E2Options) -> tuple[float, dict[Hashable, dict[str, Any]]]:
    t0 = time.perf_counter()
    path = run_suite(options)
    return time.perf_counter() - t0, records(path)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--workers", type=positive_int, default=2, help="Dask workers N to compare")
    parser.add_argument(
        "--instructions", type=positive_int, default=6, help="the first K instructions"
    )
    parser.add_argument("--seeds", type=non_negative_int, nargs="+", default=[0])
    parser.add_argument("--methods", nargs="+", default=["gat", "llm_dyn"])
    args = parser.parse_args()
    instructions = tuple(load_instructions()[: args.instructions])
    runs: dict[str, dict[str, Any]] = {"inline": {"workers": 1}, "dask-1": {"dask": "local:1"}}
    runs[f"dask-{args.workers}"] = {"dask": f"local:{args.workers}"}
    walls: dict[str, float] = {}
    recs: dict[str, Any] = {}
    with tempfile.TemporaryDirectory() as tmp:
        for name, how in runs.items():
            options = E2Options(
                methods=tuple(args.methods),
                scenarios=("with_prior",),
                instructions=instructions,
                seeds=tuple(args.seeds),
                out=Path(tmp) / name,
                progress=False,
                **how,
            )
            walls[name], recs[name] = timed(options)
            print(f"{name:>8}: {walls[name]:7.1f} s for {len(recs[name])} trials", flush=True)
    n = f"dask-{args.workers}"
    same = all(recs[name] == recs["inline"] for name in runs)
    print(
        f"speed-up {n} / dask-1: {walls['dask-1'] / walls[n]:.2f} (linear: {args.workers}); "
        f"dask-1 / inline: {walls['dask-1'] / walls['inline']:.2f}; "
        f"records identical: {same}"
    )
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
