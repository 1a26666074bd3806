"""``gat-sim rollout --seed S --plan PLAN.json [--out DIR] [--record FILE.rrd]``: execute a plan.

``PLAN.json`` is the subtask JSON list of a planner, or the whole output of ``gat-sim plan``. The
requested surfaces are the plan file's ``requested`` list when it has one, else the known surfaces
its DISINFECT subtasks name. Writes ``DIR/summary.json`` and the recording.

A ``gat-sim plan`` file records the scene it was planned on
(:data:`experiments.plan_files.PLAN_SCENE_KEYS`: seed, scenario, pathogen, prior-map changes); a
rollout whose flags name another is refused with the flag to pass, before anything runs. A file
without that record (a bare subtask list, a hand-written or older plan) is executed unchecked.
"""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

from experiments.arguments import seed_value
from experiments.rollout import RolloutOptions, add_rollout_arguments, run_rollout
from gat_sim.errors import InvalidArgumentError


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--seed", type=seed_value, required=True, help="scene seed")
    parser.add_argument("--plan", type=Path, required=True, help="plan JSON file")
    parser.add_argument("--out", type=Path, default=Path("out/rollout"), help="output folder")
    parser.add_argument(
        "--record",
        type=Path,
        default=None,
        help="write the recording here (None: OUT/rollout.rrd)",
    )
    add_rollout_arguments(parser)


def run(args: argparse.Namespace) -> int:
    args.instruction = None
    options = RolloutOptions.from_args(args)
    if args.record is not None:
        if args.no_record:
            raise InvalidArgumentError("--record FILE and --no-record contradict: give one")
        options = dataclasses.replace(options, recording=args.record)
    summary = run_rollout(options, plan_path=args.plan)
    return 0 if summary["success"] else 1
