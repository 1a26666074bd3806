"""``gat-sim e2``: the paper's experiment E2 (five methods, scenarios, instructions; Table I).

Writes ``OUT/e2.jsonl`` (one record per method x scenario x instruction x seed, resumable),
then ``OUT/table1.md`` and ``OUT/fig5.png`` over the trials selected by the arguments
(:mod:`experiments.e2`, :mod:`experiments.e2_report`).
"""

from __future__ import annotations

import argparse
import logging
from pathlib import Path

from experiments.arguments import add_llm_threads_argument, add_progress_argument, non_negative_int
from gat_sim.errors import GatSimError, InvalidArgumentError

#: Seeds when none are given: 2 per instruction, 30 trials per method and scenario.
DEFAULT_SEEDS = (0, 1)


def _method(text: str) -> str:
    from planners.methods import method_policy

    try:
        method_policy(text)
    except GatSimError as err:
        raise argparse.ArgumentTypeError(str(err)) from None
    return text


def _scenario(text: str) -> str:
    from gat_sim.knowledge import check_scenario

    try:
        return check_scenario(text).value
    except GatSimError as err:
        raise argparse.ArgumentTypeError(str(err)) from None


def _workers(text: str) -> int:
    value = non_negative_int(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected an integer >= 1, got {value}")
    return value


def _dask(text: str) -> str:
    from experiments.parallel import check_dask_address

    try:
        return check_dask_address(text)
    except GatSimError as err:
        raise argparse.ArgumentTypeError(str(err)) from None


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from experiments.e2_llm import LLM_SOURCES
    from gat_sim.knowledge import Scenario
    from planners.generators.registry import GENERATOR_NAMES
    from planners.methods import METHOD_NAMES

    parser.add_argument(
        "--methods",
        type=_method,
        nargs="+",
        default=list(METHOD_NAMES),
        metavar="METHOD",
        help=f"methods, of: {' '.join(METHOD_NAMES)}",
    )
    parser.add_argument(
        "--scenarios",
        type=_scenario,
        nargs="+",
        default=[s.value for s in Scenario],
        metavar="SCENARIO",
        help=f"scenarios, of: {' '.join(s.value for s in Scenario)}",
    )
    parser.add_argument(
        "--instructions",
        type=Path,
        default=None,
        metavar="FILE",
        help="instruction set, a JSON list of {id, text} (default: the shipped fifteen, "
        "experiments/data/e2_instructions.json)",
    )
    parser.add_argument(
        "--seeds",
        type=non_negative_int,
        nargs="+",
        default=list(DEFAULT_SEEDS),
        metavar="SEED",
        help="scene seeds (each instruction runs on each)",
    )
    parser.add_argument("--out", type=Path, default=Path("out/e2"), help="output folder")
    parser.add_argument("--workers", type=_workers, default=1, help="local worker processes")
    parser.add_argument(
        "--dask",
        type=_dask,
        default=None,
        metavar="ADDRESS",
        help="run the trials on Dask: local:N or a scheduler's tcp://HOST:PORT (the dask extra)",
    )
    parser.add_argument(
        "--generator",
        choices=GENERATOR_NAMES,
        default=GENERATOR_NAMES[0],
        help="the generator of every method that has one",
    )
    parser.add_argument(
        "--llm-source",
        choices=LLM_SOURCES,
        default=None,
        help="with --generator llm: replay the committed recording (offline; the default), record "
        "with the local model (llm-local extra), or any endpoint from GAT_SIM_LLM_* (docs/llm.md)",
    )
    parser.add_argument(
        "--llm-replays",
        type=Path,
        default=None,
        help="LLM replay folder (default: the committed experiments/data/llm_replays/e2)",
    )
    add_llm_threads_argument(parser, records_with="--llm-source record")
    parser.add_argument(
        "--recorded-only",
        action="store_true",
        help="with --generator llm (replay): run only the trials every method has recorded, "
        "instead of refusing the others",
    )
    parser.add_argument(
        "--mode",
        choices=("kinematic", "physics"),
        default="kinematic",
        help="execution mode",
    )
    add_progress_argument(parser)


def run(args: argparse.Namespace) -> int:
    from experiments.e2 import E2Options, run_suite, trial_key
    from experiments.e2_llm import E2LLM, LLM_SOURCES
    from experiments.e2_report import write_report
    from experiments.instructions import load_instructions
    from experiments.results import ResultsLog

    llm = None
    llm_flags = [
        flag
        for flag, value in (
            ("--llm-source", args.llm_source),
            ("--llm-replays", args.llm_replays),
            ("--llm-threads", args.llm_threads),
            ("--recorded-only", args.recorded_only or None),
        )
        if value is not None
    ]
    if llm_flags and args.generator != "llm":
        verb = "needs" if len(llm_flags) == 1 else "need"
        raise InvalidArgumentError(f"{', '.join(llm_flags)} {verb} --generator llm")
    if args.generator == "llm":
        if args.llm_source == "record" and args.dask is not None:
            raise InvalidArgumentError(
                "--llm-source record writes the recording on this machine: use --workers, not "
                "--dask"
            )
        llm = E2LLM.open(args.llm_source or LLM_SOURCES[0], args.llm_replays, args.llm_threads)
    options = E2Options(
        methods=tuple(dict.fromkeys(args.methods)),
        scenarios=tuple(dict.fromkeys(args.scenarios)),
        instructions=load_instructions(args.instructions),
        seeds=tuple(dict.fromkeys(args.seeds)),
        out=args.out,
        generator=args.generator,
        llm=llm,
        workers=args.workers,
        dask=args.dask,
        mode=args.mode,
        progress=not args.no_progress,
        recorded_only=args.recorded_only,
    )
    if not getattr(args, "verbose", False):
        # One line per re-plan from every trial would bury the progress bar.
        logging.getLogger("experiments.closed_loop").setLevel(logging.WARNING)
    jsonl = run_suite(options)
    wanted = set(options.trials())
    records = [r for r in ResultsLog(jsonl, trial_key).records() if trial_key(r) in wanted]
    table, fig = write_report(records, options.out)
    print(table.read_text(encoding="utf-8"))
    print(f"wrote {jsonl} ({len(records)} trials), {table}, {fig}")
    return 0
