"""``gat-sim ground``: ground an instruction on a sampled scene and write the task it names.

The scene is ``gat-sim scene --seed S``'s; the grounding sees what the scenario lets the planner
know (``gat_sim.knowledge``: the prior map in ``with_prior``) and reads the instruction with the
offline grounding (``planners.interaction``, through ``experiments.problems.ground_on_objects``).
The perception scenarios (``no_prior``, ``zero_shot``) are refused with what to run instead: there
the planner knows no object until it perceives, which this command does not do (``gat-sim plan
--scenario no_prior`` perceives, then grounds and plans). The JSON written by ``--json OUT``
(``-``: stdout)::

    {"instruction": ..., "surface_ids": [...], "time_budget_s": ... | null, "notes": [...],
     "object_ids": [...], "priority": [...], "seed": S, "scenario": ...}

An instruction that cannot be grounded (it names nothing known, only excludes, selects no surface,
or asks for another command or a change of the rules) is a one-line error, exit 2.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from experiments.arguments import (
    add_scenario_argument,
    instruction_text,
    seed_value,
    writes_to_stdout,
)
from experiments.results import output_dir, write_json_atomic
from gat_sim.errors import InvalidArgumentError
from gat_sim.knowledge import PERCEPTION_SCENARIOS, Scenario

__all__ = ["add_arguments", "run"]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The command's arguments."""
    parser.add_argument("--seed", type=seed_value, required=True, help="scene seed (>= 0)")
    add_scenario_argument(parser)
    parser.add_argument(
        "--instruction", type=instruction_text, required=True, help="the text to ground"
    )
    parser.add_argument(
        "--json",
        type=Path,
        default=None,
        metavar="OUT",
        help="write the task JSON here ('-': stdout)",
    )


def run(args: argparse.Namespace) -> int:
    from experiments.problems import ground_on_objects
    from gat_sim.knowledge import knowledge_from_prior
    from gat_sim.scene import sample_scene

    if Scenario(args.scenario) in PERCEPTION_SCENARIOS:
        raise InvalidArgumentError(
            f"--scenario {args.scenario}: the planner knows no object before it perceives, and "
            "ground does not perceive; `gat-sim plan --seed S --scenario "
            f"{args.scenario} --instruction TEXT` perceives, then grounds and plans"
        )
    to_stdout = writes_to_stdout(args.json)
    if args.json is not None and not to_stdout and args.json.is_dir():
        raise InvalidArgumentError(f"cannot write --json {args.json}: it is a folder")
    view = knowledge_from_prior(sample_scene(args.seed), args.scenario)
    spec = ground_on_objects(args.instruction, [k.instance for k in view.objects], view.room)
    doc = {
        "instruction": spec.instruction,
        "surface_ids": list(spec.surface_ids),
        "time_budget_s": spec.time_budget_s,
        "notes": list(spec.notes),
        "object_ids": list(spec.object_ids),
        "priority": list(spec.priority),
        "seed": args.seed,
        "scenario": view.scenario.value,
    }
    if to_stdout:
        json.dump(doc, sys.stdout, indent=1)
        sys.stdout.write("\n")
        return 0
    budget = "no budget" if spec.time_budget_s is None else f"budget {spec.time_budget_s:g} s"
    summary = (
        f"{len(spec.surface_ids)} surfaces of {len(spec.object_ids)} objects "
        f"({', '.join(spec.object_ids)}); {budget}"
    )
    if args.json is not None:
        output_dir(args.json.parent)
        write_json_atomic(args.json, doc, indent=1)
        summary += f"; wrote {args.json}"
    print(summary)
    for note in spec.notes:
        print(f"  note: {note}")
    return 0
