"""``gat-sim e1``: the paper's experiment E1 (patrol orderings, every arm).

Writes ``OUT/e1.jsonl`` (one record per (waypoints, seed, arm), resumable), ``OUT/e1.md`` and
``OUT/fig4.png``. The LLM arms replay the committed recordings (no model needed);
``--record-llm`` records them with the local model (the ``llm-local`` extra, ``docs/llm.md``).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from experiments.arguments import add_llm_threads_argument, add_progress_argument
from experiments.e1 import ARMS, run_suite, write_summary


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--waypoints", type=int, nargs="+", default=[51, 125], help="sizes N (3 to about 450)"
    )
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2], help="instance seeds")
    parser.add_argument("--out", type=Path, default=Path("out/e1"), help="output folder")
    parser.add_argument("--workers", type=int, default=1, help="local worker processes")
    parser.add_argument(
        "--dask",
        default=None,
        metavar="ADDRESS",
        help="run the instances on Dask: local:N (a local cluster of N workers) or a scheduler's "
        "tcp://HOST:PORT (the dask extra; None: --workers)",
    )
    parser.add_argument(
        "--k-max", type=int, default=None, help="override gat_nn's K_max (None: GAT's default)"
    )
    add_progress_argument(parser)
    parser.add_argument(
        "--arms",
        nargs="+",
        default=None,
        metavar="ARM",
        help=f"arms to run, of: {' '.join(ARMS)} (default: per instance, every arm that can run offline; "
        "the LLM arms where their replays are committed)",
    )
    parser.add_argument(
        "--record-llm",
        action="store_true",
        help="record the LLM arms with the local model instead of replaying them",
    )
    parser.add_argument(
        "--llm-replays",
        type=Path,
        default=None,
        help="LLM replay folder (default: the committed experiments/data/llm_replays/e1)",
    )
    add_llm_threads_argument(parser, records_with="--record-llm")


def run(args: argparse.Namespace) -> int:
    jsonl = run_suite(
        args.waypoints,
        args.seeds,
        args.out,
        workers=args.workers,
        k_max=args.k_max,
        progress=not args.no_progress,
        arms=args.arms,
        record_llm=args.record_llm,
        llm_replays=args.llm_replays,
        dask=args.dask,
        llm_threads=args.llm_threads,
    )
    md, fig = write_summary(jsonl, args.out)
    print(md.read_text())
    print(f"wrote {jsonl}, {md}, {fig}")
    return 0
