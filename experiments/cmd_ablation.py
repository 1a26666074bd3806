"""``gat-sim ablation``: GAT vs the AM alone under a per-call move budget (E1's ablation).

Writes ``OUT/ablation.jsonl`` (one record per waypoints, seed, budget and arm; resumable) and
``OUT/ablation.md``, and prints the table. :mod:`experiments.ablation` describes the arms.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from experiments.ablation import (
    ABLATION_ARMS,
    DEFAULT_ITERATIONS,
    DEFAULT_MOVES_PER_NODE,
    DEFAULT_SIZES,
    run_suite,
    write_summary,
)
from experiments.arguments import finite_positive_float, non_negative_int, positive_int


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--waypoints",
        type=positive_int,
        nargs="+",
        default=list(DEFAULT_SIZES),
        help="patrol sizes N (>= 3; above 200 uniform random instances)",
    )
    parser.add_argument(
        "--seeds", type=non_negative_int, nargs="+", default=[0], help="instance seeds"
    )
    parser.add_argument(
        "--moves-per-node",
        type=finite_positive_float,
        nargs="+",
        default=list(DEFAULT_MOVES_PER_NODE),
        help="per-call move budgets b: each AM call applies at most ceil(b·N) improving moves",
    )
    parser.add_argument(
        "--iterations",
        type=positive_int,
        default=DEFAULT_ITERATIONS,
        help="AM calls per run (every arm makes exactly this many)",
    )
    parser.add_argument(
        "--arms",
        nargs="+",
        default=None,
        metavar="ARM",
        help=f"arms to run, of: {' '.join(ABLATION_ARMS)} (default: all)",
    )
    parser.add_argument("--out", type=Path, default=Path("out/ablation"), help="output folder")


def run(args: argparse.Namespace) -> int:
    jsonl = run_suite(
        args.waypoints,
        args.seeds,
        args.moves_per_node,
        args.out,
        iterations=args.iterations,
        arms=args.arms,
    )
    md = write_summary(jsonl, args.out)
    print(md.read_text())
    print(f"wrote {jsonl}, {md}")
    return 0
