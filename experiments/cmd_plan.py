"""``gat-sim plan``: plan a task sequence with GAT (Algorithm 1) and write it with its history.

Problem sources (exactly one):

- ``--seed S`` alone: the scene ``gat-sim scene --seed S`` samples, every surface of every object
  as a target unless ``--instruction`` narrows them (through the scene adapter
  ``experiments.problems``), each surface timed by the executor's IK-checked sweep plan, the one
  ``rollout`` executes (``--analytic-sweeps``: the faster analytic estimate, up to 40 % short),
  within ``--time-budget`` (default :data:`gat_sim.budget.DEFAULT_TIME_BUDGET_S`) less
  ``--pause-reserve`` of it for the interlock's pauses (default
  :data:`experiments.problems.OPEN_LOOP_PAUSE_RESERVE_FRACTION`, measured for an open-loop
  ``rollout --plan``; the temporal level drops targets to meet it);
  ``--prior-moved/--prior-added/--prior-removed N`` plan on the prior map of a room that has
  changed since (``--move-events`` is accepted for symmetry with ``demo``/``rollout``: moves
  during the episode cannot be planned for);
- ``--problem FILE``: a planning problem as plain JSON (``planners.problem.problem_to_json``);
- ``--patrol N``: an E1 patrol of N waypoints drawn uniformly in a ``--room`` metres square from
  ``--seed`` (Euclidean distances, closed cycle).

``--scenario no_prior|zero_shot`` (scene only): the planner knows no object, so the plan begins
by perceiving them: the perception stages (:mod:`experiments.perception_stage`) run in
``gat_sim/Disinfection-v0`` (kinematic, the room without people), and the plan is their PERCEIVE
subtasks followed by GAT's sequence on the perceived objects (ids ``<label>_p<kk>``);
``requested`` holds the true surfaces the instruction names (the evaluator's, for ``rollout
--plan --scenario ...``, which replays the perception on the same seed).

The JSON written by ``--json OUT``::

    {"sequence": [...], "path_length_m": ..., "planned_time_s": ..., "converged": ...,
     "L_approx": ..., "L_0": ..., "dropped": [...],
     "dwell_basis_s": {surface id: the lamp-on time [s] its dwell was estimated with},
     "history": [{"k", "L_nn", "L_am", "violations": {"logic", "spatial", "temporal"},
                  "nn_loss", ...}, ...],
     "seed": S, "scenario": ..., "pathogen": ...,
     "prior_moved": N, "prior_added": N, "prior_removed": N,   (a sampled scene only)
     "baseline": {...}}            (only with --baseline)

The scene fields (:data:`experiments.plan_files.PLAN_SCENE_KEYS`) say which room the plan is for:
``rollout --plan`` refuses the file when its own flags name another (a plan file without them is
executed unchecked). Nothing left to plan is an error, and no file is written: a problem without
targets, or a time budget that the temporal level meets only by dropping every target.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import logging
import math
import sys
from pathlib import Path
from typing import Any, cast

import numpy as np

from experiments.arguments import (
    MAX_TIME_BUDGET_MINUTES,
    add_pathogen_argument,
    add_progress_argument,
    add_scenario_argument,
    finite_positive_float,
    instruction_text,
    pathogen_criterion,
    pathogen_executor_config,
    pause_reserve_fraction,
    seed_value,
    time_budget_minutes,
    writes_to_stdout,
)
from experiments.plan_files import plan_scene
from experiments.problems import OPEN_LOOP_PAUSE_RESERVE_FRACTION
from experiments.results import output_dir, write_json_atomic
from experiments.rollout import add_scene_dynamics_arguments
from gat_sim.budget import DEFAULT_TIME_BUDGET_S, SECONDS_PER_MINUTE, check_time_budget_s
from gat_sim.errors import InvalidArgumentError, PlanningError
from planners.gat import GATConfig, GATResult, IterationRecord, run_gat, run_generator_only
from planners.generators.registry import GENERATOR_NAMES, make_generator
from planners.problem import PlanningProblem, problem_from_json

__all__ = ["add_arguments", "load_problem", "run"]

log = logging.getLogger(__name__)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The command's arguments."""
    parser.add_argument("--seed", type=seed_value, default=0, help="scene / patrol / planner seed")
    src = parser.add_mutually_exclusive_group()
    src.add_argument("--problem", type=Path, help="planning problem JSON file")
    src.add_argument("--patrol", type=int, metavar="N", help="random E1 patrol of N waypoints")
    parser.add_argument(
        "--room", type=finite_positive_float, default=20.0, help="patrol area side in [m]"
    )
    parser.add_argument(
        "--instruction",
        type=instruction_text,
        default=None,
        help="narrow the targets (None: every surface of the scene)",
    )
    add_pathogen_argument(parser)
    sweeps = parser.add_mutually_exclusive_group()
    sweeps.add_argument(
        "--exact-sweeps",
        dest="analytic_sweeps",
        action="store_false",
        help="scene: time each surface by the executor's IK-checked sweep plan (the default)",
    )
    sweeps.add_argument(
        "--analytic-sweeps",
        dest="analytic_sweeps",
        action="store_true",
        help="scene: the analytic dwell estimate instead (faster; not what rollout executes)",
    )
    parser.set_defaults(analytic_sweeps=False)
    parser.add_argument(
        "--time-budget",
        type=time_budget_minutes,
        default=None,
        help="scene: the time budget T_max [min] the temporal level enforces, at most "
        f"{MAX_TIME_BUDGET_MINUTES:g} (default: the "
        f"instruction's limit, else {DEFAULT_TIME_BUDGET_S / SECONDS_PER_MINUTE:g} min)",
    )
    parser.add_argument(
        "--pause-reserve",
        type=pause_reserve_fraction,
        default=OPEN_LOOP_PAUSE_RESERVE_FRACTION,
        help="scene: share of the time budget the plan leaves free for the pauses for people "
        "(the default is measured for a plan that `rollout --plan` executes open loop)",
    )
    add_scene_dynamics_arguments(parser)
    add_scenario_argument(parser)
    parser.add_argument(
        "--generator", choices=GENERATOR_NAMES, default=GENERATOR_NAMES[0], help="the NN of GAT"
    )
    parser.add_argument("--k-max", type=int, default=GATConfig().k_max, help="K_max")
    parser.add_argument("--baseline", action="store_true", help="also run the generator alone")
    parser.add_argument(
        "--json",
        type=Path,
        default=None,
        help="write the plan JSON here ('-' for stdout, in place of the summary; None: print "
        "only the summary)",
    )
    add_progress_argument(parser)


#: The options that describe a sampled scene (dest -> flag, what it does there): with
#: ``--problem`` or ``--patrol`` they would be ignored, so a value other than the default is
#: refused.
_SCENE_OPTIONS = {
    "instruction": ("--instruction", "narrows a sampled scene's targets"),
    "pathogen": ("--pathogen", "sets the dwell times of a sampled scene's surfaces"),
    "time_budget": ("--time-budget", "sets a sampled scene's T_max"),
    "pause_reserve": ("--pause-reserve", "keeps part of a sampled scene's budget for pauses"),
    "analytic_sweeps": ("--analytic-sweeps", "estimates a sampled scene's dwell times"),
    "prior_moved": ("--prior-moved", "changes a sampled scene's prior map"),
    "prior_added": ("--prior-added", "changes a sampled scene's prior map"),
    "prior_removed": ("--prior-removed", "changes a sampled scene's prior map"),
    "move_events": ("--move-events", "moves a sampled scene's objects"),
    "scenario": ("--scenario", "sets what the planner knows of a sampled scene"),
}


def _check_scene_options(args: argparse.Namespace) -> None:
    """Refuse an option of a sampled scene given with ``--problem`` or ``--patrol``, and
    ``--room`` without ``--patrol``."""
    defaults = argparse.ArgumentParser()
    add_arguments(defaults)
    if args.patrol is None and args.room != defaults.get_default("room"):
        raise InvalidArgumentError("--room sets a --patrol's area; it does nothing without one")
    if args.problem is None and args.patrol is None:
        return
    for dest, (flag, what) in _SCENE_OPTIONS.items():
        if getattr(args, dest) != defaults.get_default(dest):
            source = "--problem file" if args.problem is not None else "--patrol"
            raise InvalidArgumentError(f"{flag} {what}; it does nothing with a {source}")


def load_problem(args: argparse.Namespace) -> PlanningProblem:
    """The planning problem the arguments name."""
    if args.problem is not None:
        try:
            data = json.loads(Path(args.problem).read_bytes().decode("utf-8"))
        except OSError as err:
            raise InvalidArgumentError(
                f"cannot read problem {args.problem}: {err.strerror or err}"
            ) from None
        except UnicodeDecodeError as err:
            raise InvalidArgumentError(
                f"cannot read problem {args.problem}: not UTF-8 text (byte {err.start})"
            ) from None
        except (json.JSONDecodeError, RecursionError) as err:
            raise InvalidArgumentError(f"cannot read problem {args.problem}: {err}") from None
        return problem_from_json(data)
    if args.patrol is not None:
        if args.patrol < 1 or not (math.isfinite(args.room) and args.room > 0):
            raise InvalidArgumentError(
                f"--patrol must be >= 1 and --room > 0, got {args.patrol}, {args.room}"
            )
        rng = np.random.default_rng(args.seed)
        return PlanningProblem.patrol(rng.uniform(0.0, args.room, (args.patrol, 2)))
    from experiments.problems import planning_budget_s, problem_from_scene

    budget_s = (
        None
        if args.time_budget is None
        else check_time_budget_s(args.time_budget * SECONDS_PER_MINUTE, "--time-budget [s]")
    )
    from gat_sim.executor import Executor
    from gat_sim.knowledge import knowledge_from_prior
    from gat_sim.scene import sample_scene

    # The room as its prior map has it (the planner never sees the truth): with the dynamics
    # flags, the prior differs from the room ``rollout`` then executes in.
    truth = sample_scene(
        args.seed,
        prior_moved=args.prior_moved,
        prior_added=args.prior_added,
        prior_removed=args.prior_removed,
    )
    believed = knowledge_from_prior(truth).believed_scene(args.seed)
    executor = (
        None
        if args.analytic_sweeps
        else Executor(believed, pathogen_executor_config(args.pathogen))
    )
    problem = problem_from_scene(
        believed,
        instruction=args.instruction,
        criterion=pathogen_criterion(args.pathogen),
        executor=executor,
        time_budget_s=budget_s,
    )
    # The same default as the demo's, less the reserve for the interlock's pauses.
    budget = DEFAULT_TIME_BUDGET_S if problem.time_budget_s is None else problem.time_budget_s
    return dataclasses.replace(problem, time_budget_s=planning_budget_s(budget, args.pause_reserve))


def _plan_perceived(args: argparse.Namespace, config: GATConfig) -> tuple[Any, dict[str, Any]]:
    """``--scenario no_prior|zero_shot``: perceive, then plan (module docstring)."""
    import gymnasium as gym
    from tqdm import tqdm

    from envs.disinfection import DisinfectionEnv
    from envs.perceived import perception_report
    from experiments.perception_stage import perceive_and_plan, requested_true_surfaces
    from gat_sim.tasks import Subtask, sequence_to_json

    env = gym.make(
        "gat_sim/Disinfection-v0", lidar=False, track_all_surfaces=True, pathogen=args.pathogen
    )
    u = cast(DisinfectionEnv, env.unwrapped)
    options: dict[str, Any] = {"scene_seed": args.seed, "scenario": args.scenario}
    if args.time_budget is not None:
        options["time_budget_min"] = args.time_budget
    u.reset(seed=args.seed, options=options)
    truth = requested_true_surfaces(u, args.instruction)
    u.set_requested(truth.surface_ids)
    # The perception's steps (how many depends on what it finds), then GAT on what it found.
    with tqdm(desc="perceiving", unit="step", disable=args.no_progress) as bar:

        def perceived(k: int, subtask: Subtask, info: dict[str, Any]) -> None:
            bar.set_postfix_str(" ".join(filter(None, (subtask.op.value, subtask.target))))
            bar.update(1)

        stage = perceive_and_plan(
            u,
            make_generator(args.generator),
            instruction=args.instruction,
            config=config,
            pause_reserve=args.pause_reserve,
            on_step=perceived,
        )
    if stage.planned is None:
        env.close()
        raise InvalidArgumentError(f"nothing to plan after perception: {stage.message}")
    result = stage.planned.result
    doc = result.to_json()
    doc["sequence"] = sequence_to_json([*stage.steps, *result.sequence])
    doc.update(
        plan_scene(args),
        requested=list(truth.surface_ids),
        planned_surfaces=list(stage.planned.spec.surface_ids),
        dwell_basis_s=stage.planned.problem.surface_dwell_s(),
        unplanned=stage.planned.unplanned,
        perception=perception_report(u.episode),
    )
    env.close()
    return result, doc


def _run_gat_with_progress(
    problem: PlanningProblem, args: argparse.Namespace, config: GATConfig
) -> GATResult:
    """GAT on ``problem`` with a bar of its iterations (at most K_max + 1; a large patrol's take
    seconds each), ``L_am`` [m] beside it."""
    from tqdm import tqdm

    with tqdm(
        total=config.k_max + 1, desc="GAT iterations", unit="it", disable=args.no_progress
    ) as bar:

        def advance(record: IterationRecord) -> None:
            bar.set_postfix(L_am=f"{record.L_am:.1f} m", refresh=False)
            bar.update(1)

        return run_gat(problem, make_generator(args.generator), config, on_iteration=advance)


def _source(args: argparse.Namespace) -> str:
    """Where the problem comes from, for a message."""
    if args.problem is not None:
        return f"the problem {args.problem}"
    if args.patrol is not None:
        return f"the patrol of {args.patrol} waypoints"
    return f"the scene of --seed {args.seed}" + (
        f" with --instruction {args.instruction!r}" if args.instruction is not None else ""
    )


def _budget(args: argparse.Namespace, problem: PlanningProblem) -> str:
    """The time budget a problem was planned against and where it comes from, for a message."""
    t_max = f"the time budget T_max {problem.time_budget_s:.3g} s"
    if args.problem is not None:
        return f"{t_max} (time_budget_s of {args.problem}); give a larger one"
    asked = (
        f"--time-budget {args.time_budget:g} min"
        if args.time_budget is not None
        else "the instruction's or the default time budget"
    )
    return (
        f"{t_max} ({asked} less --pause-reserve {args.pause_reserve:g} of it); give a larger "
        "--time-budget"
    )


def run(args: argparse.Namespace) -> int:
    """Plan and report.

    Raises:
        PlanningError: nothing to plan (no targets, or every target dropped by the budget); no
            file is written.
    """
    config = GATConfig(k_max=args.k_max, seed=args.seed)  # checked before the problem is built
    _check_scene_options(args)
    to_stdout = writes_to_stdout(args.json)
    if args.json is not None and not to_stdout:  # checked before the work, not after it
        if args.json.is_dir():
            raise InvalidArgumentError(f"cannot write --json {args.json}: it is a folder")
        output_dir(args.json.parent)
    from gat_sim.knowledge import PERCEPTION_SCENARIOS, Scenario

    if Scenario(args.scenario) in PERCEPTION_SCENARIOS:
        if args.baseline:
            raise InvalidArgumentError(
                "--baseline runs on a prior map; not with --scenario " + args.scenario
            )
        result, doc = _plan_perceived(args, config)
        problem = None
    else:
        problem = load_problem(args)
        if problem.n_targets == 0:
            raise PlanningError(f"nothing to plan: {_source(args)} has no targets")
        result = _run_gat_with_progress(problem, args, config)
        if not result.sequence:
            n = problem.n_targets
            dropped = "its only target" if n == 1 else f"all {n} targets"
            raise PlanningError(
                f"nothing to plan: the temporal level dropped {dropped} to meet "
                f"{_budget(args, problem)}"
            )
        doc = result.to_json()
        doc["dwell_basis_s"] = problem.surface_dwell_s()
        if args.problem is None and args.patrol is None:
            doc.update(plan_scene(args))
    if args.baseline:
        assert problem is not None
        base = run_generator_only(
            problem, make_generator(args.generator), result.generator_calls, seed=args.seed
        )
        doc["baseline"] = {
            "path_length_m": base.path_length_m,
            "calls": len(base.lengths_m),
            "raw_violations_of_best": base.raw_violations,
            "violations_per_call": base.violations_per_call,
        }
    n_targets = len(result.sequence) if problem is None else problem.n_targets
    if problem is None:
        n_targets = len({s.object_id for s in result.sequence if s.object_id})
    summary = (
        f"{n_targets} targets: path {result.path_length_m:.2f} m, planned time "
        f"{result.time.total_s:.1f} s, {len(result.history)} iterations "
        f"({'converged' if result.converged else 'K > K_max'})"
    )
    if args.baseline:
        summary += f"; generator alone: {doc['baseline']['path_length_m']:.2f} m"
    if result.dropped:
        summary += f"; dropped {[d.object_id for d in result.dropped]}"
    if to_stdout:
        json.dump(doc, sys.stdout, indent=1, allow_nan=False)
        sys.stdout.write("\n")
        return 0
    if args.json is not None:
        write_json_atomic(args.json, doc, indent=1)
        summary += f"; wrote {args.json}"
    print(summary, file=sys.stdout)
    return 0
