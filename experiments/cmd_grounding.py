"""``gat-sim grounding``: LLM grounding against the grammar on the E2 instruction set.

Grounds every instruction of ``experiments/data/e2_instructions.json`` on each scene seed with
the grammar and with the LLM (replayed from ``experiments/data/llm_replays/grounding`` unless
``--record-llm``), writes ``OUT/ground_eval.json`` and ``OUT/ground_eval.md`` and prints the
table. :mod:`experiments.llm_grounding` describes the measurement.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from experiments.arguments import add_llm_threads_argument, non_negative_int
from experiments.llm_grounding import DEFAULT_SEEDS, REPLAY_DIR, evaluate, write_summary


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--seeds",
        type=non_negative_int,
        nargs="+",
        default=list(DEFAULT_SEEDS),
        help="scene seeds (the prior map of `gat-sim scene --seed S`)",
    )
    parser.add_argument("--out", type=Path, default=Path("out/grounding"), help="output folder")
    parser.add_argument(
        "--record-llm",
        action="store_true",
        help="record the replies with the local model (llm-local extra) instead of replaying",
    )
    parser.add_argument(
        "--llm-replays", type=Path, default=REPLAY_DIR, help="the grounding replay folder"
    )
    add_llm_threads_argument(parser, records_with="--record-llm")


def run(args: argparse.Namespace) -> int:
    records = evaluate(
        args.seeds, record=args.record_llm, folder=args.llm_replays, threads=args.llm_threads
    )
    md = write_summary(records, args.out)
    print(md.read_text())
    print(f"wrote {md}, {md.with_suffix('.json')}")
    return 0
