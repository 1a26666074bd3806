"""``gat-sim e1``: the paper's experiment E1 (patrol orderings, GAT vs generator only).

Writes ``OUT/e1.jsonl`` (one record per run, resumable), ``OUT/e1.md`` and ``OUT/fig4.png``.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from experiments.e1 import run_suite, write_summary


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--waypoints", type=int, nargs="+", default=[51, 125], help="sizes N (3 to about 450)"
    )
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2], help="instance seeds")
    parser.add_argument("--out", type=Path, default=Path("out/e1"), help="output folder")
    parser.add_argument("--workers", type=int, default=1, help="local worker processes")
    parser.add_argument(
        "--k-max", type=int, default=None, help="override GAT's K_max (None: GAT's default)"
    )
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


def run(args: argparse.Namespace) -> int:
    jsonl = run_suite(
        args.waypoints,
        args.seeds,
        args.out,
        workers=args.workers,
        k_max=args.k_max,
        progress=not args.no_progress,
    )
    md, fig = write_summary(jsonl, args.out)
    print(md.read_text())
    print(f"wrote {jsonl}, {md}, {fig}")
    return 0
