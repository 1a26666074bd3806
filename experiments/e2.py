"""Experiment E2 of the paper: five methods, three scenarios, fifteen instructions (Table I).

A trial is (method, scenario, instruction, seed): :func:`run_trial` resets
``gat_sim/Disinfection-v0`` on scene ``seed`` in the scenario, with the room changed since its
map and people walking (the demo's dynamic room, :data:`experiments.rollout.DEMO_DYNAMICS`:
2 objects moved, 1 added, 1 removed since the map, 1 moving during the episode; and
:data:`E2_BYSTANDERS` people), grounds the instruction
(an instruction's own budget, "within 20 minutes", becomes the episode's budget, so success
means within it), plans the method's way and runs the closed-loop agent under the method's
policy (:mod:`planners.methods`). Every method sees the same scene, people, events and generator
for a seed; only the method differs.

In ``no_prior`` and ``zero_shot`` the robot knows the room only: the trial runs the perception
stages (:func:`experiments.perception_stage.perceive_and_plan`: explore, perceive every region,
ground the instruction on the perceived objects, plan the method's way on the measured planes)
and is judged on the instruction grounded on the true scene. The room is static there (no prior
to be out of date; re-perceiving a moved object is not built), and a method re-plans there only
when its plan is done with time left and it re-plans on TIME_LEFT
(:data:`experiments.closed_loop.PERCEPTION_TRIGGERS`; a limit, stated in the README). The record
adds ``perception``.
A record's ``given_up`` lists the requested surfaces the agent gave up on, never swept
(``surface_given_up`` events).

:func:`run_suite` maps the trials still to do over :func:`experiments.parallel.cell_map` (local
pool or Dask) and appends each record to ``e2.jsonl`` (:class:`experiments.results.ResultsLog`:
the key is method x scenario x instruction x seed, so a resume redoes a torn last line and
nothing else; a trial recorded with another instruction text, generator, mode or LLM is
refused, :func:`trial_settings`) with a progress bar, scenario by scenario and seed by seed with the methods
innermost (so a stopped run holds paired trials); :mod:`experiments.e2_report` writes ``table1.md`` and
``fig5.png`` from the file.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Hashable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal, cast

from experiments.e2_llm import E2LLM
from experiments.instructions import Instruction
from experiments.llm_replays import LLM_K_MAX
from experiments.parallel import cell_map, check_dask_address
from experiments.results import ResultsLog, output_dir
from gat_sim.errors import GatSimError, InvalidArgumentError, PlanningError
from gat_sim.knowledge import PERCEPTION_SCENARIOS, check_scenario
from gat_sim.rules import SAFETY_RULES, Level, Rule
from planners.methods import method_policy

__all__ = [
    "E2_BYSTANDERS",
    "E2_JSONL",
    "E2Options",
    "run_suite",
    "run_trial",
    "trial_key",
    "trial_settings",
]

log = logging.getLogger(__name__)

#: The suite's results file in ``--out``.
E2_JSONL = "e2.jsonl"
#: People walking in the room in every trial (the demo's two).
E2_BYSTANDERS = 2


@dataclass(frozen=True)
class E2Options:
    """What a suite runs.

    Attributes:
        methods: Method names (:data:`planners.methods.METHOD_NAMES`).
        scenarios: Scenario names (checked by :func:`gat_sim.knowledge.check_scenario`).
        instructions: The instruction set.
        seeds: Scene seeds (>= 0).
        out: Output folder.
        generator: ``nn`` or ``llm`` (:mod:`planners.generators.registry`).
        llm: Where ``llm`` comes from (:class:`experiments.e2_llm.E2LLM`; None: the committed
            replays).
        workers: Local worker processes (1: in this process).
        dask: ``local:N`` or a scheduler address (None: ``workers``).
        mode: Execution mode.
        progress: Show the progress bar.
        recorded_only: With the LLM's replay, run only the trials every method has recorded
            (:meth:`experiments.e2_llm.E2LLM.recorded_only`) instead of refusing the others.
    """

    methods: tuple[str, ...]
    scenarios: tuple[str, ...]
    instructions: tuple[Instruction, ...]
    seeds: tuple[int, ...]
    out: Path
    generator: str = "nn"
    llm: E2LLM | None = None
    workers: int = 1
    dask: str | None = None
    mode: Literal["kinematic", "physics"] = "kinematic"
    progress: bool = True
    recorded_only: bool = False

    def __post_init__(self) -> None:
        from planners.generators.registry import GENERATOR_NAMES

        for m in self.methods:
            method_policy(m)  # UnknownNameError with the valid names
        for s in self.scenarios:
            check_scenario(s)  # unknown, or not available yet: with its message
        if self.generator not in GENERATOR_NAMES:
            raise InvalidArgumentError(
                f"unknown generator {self.generator!r}; valid: {', '.join(GENERATOR_NAMES)}"
            )
        if not self.methods or not self.scenarios or not self.instructions or not self.seeds:
            raise InvalidArgumentError("methods, scenarios, instructions and seeds must be given")
        bad = [s for s in self.seeds if isinstance(s, bool) or not isinstance(s, int) or s < 0]
        if bad:
            raise InvalidArgumentError(f"seeds must be integers >= 0, got {bad}")
        if self.dask is not None:
            check_dask_address(self.dask)
        if self.recorded_only and self.generator != "llm":
            raise InvalidArgumentError("--recorded-only needs --generator llm")

    def trials(self) -> list[tuple[str, str, str, int]]:
        """The suite's trial keys (method, scenario, instruction id, seed): scenario, then seed,
        then instruction, the methods innermost (a run stopped part way has every method on the
        same trials, paired); with ``recorded_only``, those the LLM's replay holds for every
        method."""
        keys = [
            (m, s, ins.id, seed)
            for s in self.scenarios
            for seed in self.seeds
            for ins in self.instructions
            for m in self.methods
        ]
        if self.recorded_only:
            llm = self.llm or E2LLM.open()
            keys = cast(list[tuple[str, str, str, int]], llm.recorded_only(keys))
        return keys


def trial_key(record: Mapping[str, Any]) -> Hashable:
    """The resume key of a trial: (method, scenario, instruction_id, seed)."""
    return (record["method"], record["scenario"], record["instruction_id"], int(record["seed"]))


def trial_settings(
    options: E2Options,
    text: Mapping[str, str],
    record: Mapping[str, Any],
    *,
    model: str | None = None,
) -> dict[str, Any]:
    """What a suite run with ``options`` writes into the record of ``record``'s trial, of the
    settings its key leaves out (:class:`experiments.results.ResultsLog`): the instruction's
    text, the generator, the execution mode and, with the LLM, its ``model``; nothing for a
    trial the suite does not run."""
    if record["instruction_id"] not in text:
        return {}
    settings = {
        "instruction": text[record["instruction_id"]],
        "generator": options.generator,
        "mode": options.mode,
    }
    return settings if model is None else {**settings, "model": model}


def run_trial(
    method: str,
    scenario: str,
    instruction_id: str,
    text: str,
    seed: int,
    *,
    generator: str = "nn",
    llm: E2LLM | None = None,
    mode: Literal["kinematic", "physics"] = "kinematic",
) -> dict[str, Any]:
    """One trial (module docstring); its record. A trial the method cannot start (the
    instruction does not ground, nothing can be planned) is a failed trial with its reason.

    With ``generator="llm"`` the generator comes from ``llm`` (None: the committed replays),
    GAT's K_max is :data:`experiments.llm_replays.LLM_K_MAX`, and the record names the model
    and its weights' SHA-256."""
    import gymnasium as gym

    from envs.disinfection import DisinfectionEnv
    from envs.perceived import perception_report
    from experiments.agent import plan_episode
    from experiments.closed_loop import LoopRun, on_measured_objects, run_closed_loop
    from experiments.perception_stage import perceive_and_plan, requested_true_surfaces
    from experiments.problems import ground_on_objects
    from experiments.rollout import DEMO_DYNAMICS, STATIC_ROOM
    from planners.gat import GATConfig
    from planners.generators.registry import make_generator

    t0 = time.perf_counter()
    policy = method_policy(method)
    record: dict[str, Any] = {
        "method": method,
        "scenario": scenario,
        "instruction_id": instruction_id,
        "seed": int(seed),
        "generator": generator,
        "planning": policy.planning.value,
        "instruction": text,
        "mode": mode,
    }
    llm = (llm or E2LLM.open()) if generator == "llm" else None
    perceiving = check_scenario(scenario) in PERCEPTION_SCENARIOS
    env = gym.make("gat_sim/Disinfection-v0", mode=mode, lidar=False)
    u = cast(DisinfectionEnv, env.unwrapped)
    dynamics = STATIC_ROOM if perceiving else DEMO_DYNAMICS
    options: dict[str, Any] = {
        "scenario": scenario,
        "scene_seed": int(seed),
        "n_bystanders": E2_BYSTANDERS,
        "instruction": text,
        **{k if k != "move_events" else "n_events": v for k, v in dynamics.items()},
    }
    try:
        env.reset(seed=int(seed), options=options)
        view = u.knowledge
        if view is None:
            raise PlanningError("the environment did not reset")
        try:
            # The perception scenarios' request is the evaluator's (the instruction on the true
            # scene); the method grounds the same text on what it perceives.
            spec = (
                requested_true_surfaces(u, text)
                if perceiving
                else ground_on_objects(text, view.present_objects(), view.room)
            )
        except GatSimError as err:
            return _not_started(record, f"grounding: {err}", Level.INTERACTION, t0)
        if spec.time_budget_s is not None:  # the instruction's budget is the episode's
            options["time_budget_min"] = spec.time_budget_s / 60.0
            env.reset(seed=int(seed), options=options)
        record["time_budget_min"] = u.time_budget_s / 60.0
        if llm is not None:
            gen = llm.generator()
            record.update(model=gen.config.model, weights_sha256=gen.config.weights_sha256)
            config = GATConfig(seed=int(seed), k_max=LLM_K_MAX)
        else:
            gen = make_generator(generator)
            config = GATConfig(seed=int(seed))
        if perceiving:
            u.set_requested(spec.surface_ids)
            stage = perceive_and_plan(
                u,
                gen,
                instruction=text,
                config=config,
                planning=policy.planning,
                retries=policy.retries,
            )
            report = perception_report(u.episode) or {}
            record["perception"] = {k: v for k, v in report.items() if k != "objects"}
            if stage.planned is None:
                info = stage.info
                if not stage.ended:
                    _, _, _, _, info = env.step(u.encode(None))
                run = LoopRun(info=info)
                planned = None
            else:
                policy = on_measured_objects(policy)
                planned = stage.planned
                run = run_closed_loop(
                    env, gen, planned, policy=policy, config=config, progress=False
                )
        else:
            try:
                planned = plan_episode(
                    u,
                    gen,
                    instruction=text,
                    config=config,
                    planning=policy.planning,
                    retries=policy.retries,
                )
            except PlanningError as err:
                return _not_started(record, f"planning: {err}", Level.LOGIC, t0)
            run = run_closed_loop(env, gen, planned, policy=policy, config=config, progress=False)
    finally:
        env.close()
    metrics = run.info["metrics"]
    requested = [s for s in metrics["surfaces"] if s["requested"]]
    plans = [p for p in (planned, *run.replans) if p is not None]
    record.update(
        success=bool(metrics["success"]),
        task_time_min=float(metrics["task_time_min"]),
        rule_violation_count=int(metrics["rule_violation_count"]),
        violations_by_level=dict(metrics["violations_by_level"]),
        violations_by_rule={k: v for k, v in metrics["violations_by_rule"].items() if v},
        safety_stops=int(metrics["safety_stops"]),
        lamp_exposure_s=float(metrics["lamp_exposure_s"]),
        surfaces_requested=len(requested),
        surfaces_disinfected=sum(bool(s["disinfected"]) for s in requested),
        planning_time_s=float(metrics["planning_time_min"]) * 60.0,
        planning_wall_s=sum(p.planning_wall_s for p in plans),
        generator_calls=sum(p.result.generator_calls for p in plans),
        replans=len(run.replans),
        subtasks=int(metrics["subtasks"]),
        failure_reason=None if metrics["success"] else _failure_reason(metrics, requested),
        given_up=[e["surface"] for e in run.events if e["kind"] == "surface_given_up"],
        trial_wall_s=time.perf_counter() - t0,
    )
    return record


def _not_started(record: dict[str, Any], reason: str, level: Level, t0: float) -> dict[str, Any]:
    """The record of a trial that never executed: a failure, its error counted at ``level``."""
    by_level = {lv.value: 0 for lv in Level}
    by_level[level.value] = 1
    record.update(
        success=False,
        task_time_min=None,
        rule_violation_count=1,
        violations_by_level=by_level,
        violations_by_rule={},
        safety_stops=0,
        lamp_exposure_s=0.0,
        surfaces_requested=0,
        surfaces_disinfected=0,
        planning_time_s=0.0,
        planning_wall_s=0.0,
        generator_calls=0,
        replans=0,
        subtasks=0,
        failure_reason=reason,
        given_up=[],
        trial_wall_s=time.perf_counter() - t0,
    )
    return record


def _failure_reason(metrics: Mapping[str, Any], requested: Sequence[Mapping[str, Any]]) -> str:
    """Why an episode is not a success, most fundamental first."""
    rules = {v["rule"] for v in metrics["violations"]}
    unsafe = sorted(rules & SAFETY_RULES)
    missing = [s for s in requested if s.get("exists", True) and not s["disinfected"]]
    parts = []
    if unsafe:
        parts.append(f"lamp safety: {', '.join(unsafe)}")
    if Rule.TIME_BUDGET.value in rules:
        parts.append("time budget ran out")
    if missing:
        parts.append(f"{len(missing)} of {len(requested)} requested surfaces not disinfected")
    if not parts and metrics.get("fsm_state") == "failed":
        parts.append("execution failed")
    return "; ".join(parts) or "over the time budget"


def run_suite(options: E2Options) -> Path:
    """Run every trial of ``options`` not yet in ``OUT/e2.jsonl``; the file's path."""
    from planners.generators.registry import make_generator

    llm = None
    if options.generator == "llm":
        llm = options.llm or E2LLM.open()
    else:
        make_generator(options.generator)  # a generator that cannot be made fails here, once
    out = output_dir(options.out)
    text = {ins.id: ins.text for ins in options.instructions}
    model = None if llm is None else llm.model
    results = ResultsLog(
        out / E2_JSONL, trial_key, settings=lambda r: trial_settings(options, text, r, model=model)
    )
    done = results.done()
    keys = options.trials()
    cells = [(m, s, i, text[i], seed) for m, s, i, seed in keys if (m, s, i, seed) not in done]
    total = len(keys)
    if llm is not None:  # a trial that was never recorded is refused before any runs
        llm.check((m, s, i, seed) for m, s, i, _, seed in cells)
    if len(cells) < total:
        log.info("resuming: %d of %d trial(s) done", total - len(cells), total)
    bar = _progress(total, total - len(cells), options.progress)

    def append(cell: tuple[Any, ...], record: dict[str, Any]) -> None:
        results.append(record)
        if llm is not None:
            llm.done(trial_key(record), record)
        bar.set_postfix_str(f"{record['method']} {record['instruction_id']} s{record['seed']}")
        bar.update(1)

    try:
        cell_map(
            run_trial,
            cells,
            append,
            workers=options.workers,
            dask=options.dask,
            generator=options.generator,
            llm=llm,
            mode=options.mode,
        )
    finally:
        bar.close()
    return results.path


def _progress(total: int, initial: int, enabled: bool) -> Any:
    from tqdm import tqdm

    return tqdm(total=total, initial=initial, desc="E2 trials", unit="trial", disable=not enabled)
