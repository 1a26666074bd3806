"""``gat-sim demo``: the main job. Plan a disinfection with GAT and execute it, recorded.

On the embedded default (a sampled training room, the with-prior scenario, GAT with the offline
neural generator) it plans, executes in ``gat_sim/Disinfection-v0`` and writes
``OUT/summary.json`` (success, task time, rule violations, per-surface dose, the plan, the GAT
history), ``OUT/overview.png`` (the run from above) and ``OUT/rollout.rrd`` (watch it with
``gat-sim view OUT/rollout.rrd``).
"""

from __future__ import annotations

import argparse
import dataclasses
from collections.abc import Sequence
from pathlib import Path

from experiments.arguments import instruction_text, seed_value
from experiments.rollout import DEMO_DYNAMICS, RolloutOptions, add_rollout_arguments, run_rollout

#: The demo's instruction: the kinds of target the paper's E2 instructions name (chairs and
#: their parts, tables, training devices). Rack shelves are left out to keep the demo within its
#: 60 min budget: on seed 0, "disinfect everything" (45 surfaces) plans to 56.6 min and the
#: pauses for the two bystanders push execution past the budget (``--instruction`` to try it).
DEFAULT_INSTRUCTION = (
    "disinfect the seats, backs and armrests of all chairs, the table tops, "
    "and the handles and pedals of the training devices"
)


#: The demo's instruction in the zero-shot scenario: the default's, and the two categories the
#: catalog has no template for (named by the detector's open-vocabulary label).
ZERO_SHOT_INSTRUCTION = DEFAULT_INSTRUCTION + ", the walker and the bedside cabinet"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--seed", type=seed_value, default=0, help="scene and planner seed")
    parser.add_argument("--out", type=Path, default=Path("out/demo"), help="output folder")
    parser.add_argument(
        "--instruction",
        type=instruction_text,
        default=DEFAULT_INSTRUCTION,
        help="what to disinfect (zero_shot: the default and the walker and the bedside cabinet)",
    )
    add_rollout_arguments(parser, DEMO_DYNAMICS)


def options_of(args: argparse.Namespace) -> RolloutOptions:
    """The rollout the demo runs for its parsed arguments."""
    options = RolloutOptions.from_args(args)
    if options.scenario == "zero_shot" and options.instruction == DEFAULT_INSTRUCTION:
        options = dataclasses.replace(options, instruction=ZERO_SHOT_INSTRUCTION)
    return options


def demo_options(argv: Sequence[str] = ()) -> RolloutOptions:
    """The rollout ``gat-sim demo ARGV`` runs (for benchmarks that time the demo itself)."""
    parser = argparse.ArgumentParser(prog="gat-sim demo")
    add_arguments(parser)
    return options_of(parser.parse_args(list(argv)))


def run(args: argparse.Namespace) -> int:
    summary = run_rollout(options_of(args), plan_path=None)
    del summary  # the outcome is in summary.json and the printed summary; the demo itself ran
    return 0
