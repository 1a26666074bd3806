"""The GAT-enhanced embodied framework on ``gat_sim/Disinfection-v0``: plan, then execute.

:func:`plan_episode` is the planner's side of one episode. It reads only what the scenario lets a
planner know (``env.knowledge``: the prior map and what was perceived), grounds the instruction
(the interaction level), asks the environment for the two inputs it computes on that believed map
(``planning_graph``: the geodesic graph G between the robot and the approach poses;
``sweep_estimates``: the IK-checked sweep of each surface, giving its dwell and arm time), builds
the :class:`planners.problem.PlanningProblem` and runs GAT (Algorithm 1). Surfaces for which no
sweep is feasible (the lamp cannot be placed without collision) cannot be planned: they stay
requested, so the episode reports them as not disinfected, and are listed in ``unplanned`` with
the reason.

:func:`execute_plan` is the execution side: one ``env.step`` per subtask, then END, with a
progress bar. :func:`episode_summary` writes what ``summary.json`` holds.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any, cast

import gymnasium as gym

from envs.disinfection import DisinfectionEnv
from experiments.problems import (
    executor_pose,
    ground_on_objects,
    open_problem,
    planning_budget_s,
    sweep_task,
)
from gat_sim.errors import PlanningError
from gat_sim.tasks import Subtask, object_of, sequence_to_json
from planners.gat import GATConfig, GATResult, run_gat
from planners.generators.base import Generator
from planners.interaction import TaskSpec
from planners.planning_cost import PlanningCostModel, PlanningWork
from planners.problem import PlanningProblem, SurfaceTask, TargetObject

__all__ = [
    "PlannedEpisode",
    "episode_summary",
    "execute_plan",
    "plan_episode",
    "plan_surfaces",
    "recorded_latency_s",
]

log = logging.getLogger(__name__)


@dataclass
class PlannedEpisode:
    """The planner's output for one episode.

    Attributes:
        spec: The grounded instruction.
        problem: The planning problem GAT solved.
        result: GAT's result (sequence, path length, planned time, history).
        unplanned: Requested surfaces no feasible sweep exists for: ``{"id", "reason"}``.
        planning_wall_s: Wall-clock time of grounding, problem building and GAT [s] (reported,
            never counted in the task time).
        work: What the planning did (sweeps, graph nodes, GAT iterations, recorded latency).
        planning_cost_s: The task time it counts, by the cost model [s].
    """

    spec: TaskSpec
    problem: PlanningProblem
    result: GATResult
    unplanned: list[dict[str, str]] = field(default_factory=list)
    planning_wall_s: float = 0.0
    work: PlanningWork = field(default_factory=PlanningWork)
    planning_cost_s: float = 0.0

    @property
    def sequence(self) -> list[Subtask]:
        return list(self.result.sequence)


def plan_episode(
    env: DisinfectionEnv,
    generator: Generator,
    *,
    instruction: str | None = None,
    config: GATConfig | None = None,
    cost_model: PlanningCostModel | None = None,
) -> PlannedEpisode:
    """Ground, build the problem and run GAT on a freshly reset environment.

    The planning's cost by the cost model (:mod:`planners.planning_cost`: per sweep plan, graph
    node and GAT iteration, plus a model service's recorded latency) is added to the episode's
    task time (``env.add_planning_time``), as the paper's average task time runs "from command
    input to the completion of the last subtask"; the measured wall time is only reported.

    Raises:
        GroundingError, UnknownNameError: the instruction names nothing known.
        PlanningError: no requested surface can be planned.
    """
    t0 = time.perf_counter()
    view = env.knowledge
    if view is None:
        raise PlanningError("reset the environment before planning")
    text = instruction if instruction is not None else view.instruction
    spec = ground_on_objects(text or None, view.present_objects(), view.room)
    env.set_requested(spec.surface_ids)
    return plan_surfaces(
        env,
        generator,
        spec,
        spec.surface_ids,
        config=config,
        cost_model=cost_model,
        started_s=t0,
    )


def plan_surfaces(
    env: DisinfectionEnv,
    generator: Generator,
    spec: TaskSpec,
    surface_ids: Sequence[str],
    *,
    config: GATConfig | None = None,
    cost_model: PlanningCostModel | None = None,
    warm_start: Sequence[Subtask] = (),
    started_s: float | None = None,
) -> PlannedEpisode:
    """Plan ``surface_ids`` from the robot's current pose within what is left of the budget.

    The first plan of an episode (:func:`plan_episode`) and every re-plan of the closed loop
    (:mod:`experiments.closed_loop`) go through here: the knowledge view as it is now (perceived
    poses, removed objects gone), IK-checked sweep estimates, the geodesic graph G from where the
    robot stands, the budget left (the episode's budget minus the task time so far), and GAT
    warm-started from ``warm_start`` (the current plan; its object order is S_0). Its cost by the
    cost model is added to the task time.

    Raises:
        PlanningError: none of ``surface_ids`` can be planned.
    """
    t0 = time.perf_counter() if started_s is None else started_s
    latency0 = float(getattr(generator, "total_latency_s", 0.0))
    view = env.knowledge
    if view is None:
        raise PlanningError("reset the environment before planning")
    present = set(view.surface_ids())
    ids = [s for s in surface_ids if s in present]
    sweeps = env.sweep_estimates(ids) if ids else {}
    unplanned = [
        {"id": sid, "reason": est["message"]} for sid, est in sweeps.items() if not est["reachable"]
    ]
    unplanned += [
        {"id": sid, "reason": "the object is not in the room"}
        for sid in surface_ids
        if sid not in present
    ]
    for item in unplanned:
        log.warning("cannot plan %s: %s", item["id"], item["reason"])
    plannable: dict[str, list[SurfaceTask]] = {}
    for sid in ids:
        est = sweeps[sid]
        if est["reachable"]:
            plannable.setdefault(object_of(sid), []).append(
                sweep_task(sid, est["dwell_s"], est["planned_time_s"])
            )
    if not plannable:
        raise PlanningError(f"none of the {len(surface_ids)} surfaces to plan has a feasible sweep")
    names, dist, poses = env.planning_graph(list(plannable))
    targets = tuple(
        TargetObject(
            oid,
            poses[oid],
            tuple(plannable[oid]),
            known=True,
            usage_history=tuple(view.object(oid).instance.usage.counts),
        )
        for oid in names[1:]
    )
    budget = spec.time_budget_s if spec.time_budget_s is not None else view.time_budget_s
    if budget is not None:
        budget = planning_budget_s(max(budget - env.episode.task_time_s(), 1e-3))
    problem = open_problem(targets, dist, robot_pose(env), budget)
    result = run_gat(problem, generator, config, warm_start=warm_start)
    wall = time.perf_counter() - t0
    work = PlanningWork(
        sweeps=len(sweeps),
        graph_nodes=len(plannable),
        gat_iterations=len(result.history),
        recorded_latency_s=recorded_latency_s(generator, since_s=latency0),
    )
    cost = (cost_model or PlanningCostModel()).cost_s(work)
    env.add_planning_time(cost)
    return PlannedEpisode(spec, problem, result, unplanned, wall, work, cost)


def recorded_latency_s(generator: Generator, *, since_s: float = 0.0) -> float:
    """The recorded latency [s] of a generator's model-service calls since ``since_s`` (its
    ``total_latency_s`` then): the LLM generator records each call's latency, and a replay from
    the record/replay cache reports the live call's; an in-process generator has none."""
    return max(0.0, float(getattr(generator, "total_latency_s", 0.0)) - since_s)


def robot_pose(env: DisinfectionEnv) -> tuple[float, float, float]:
    """The robot's pose now (node 0 of the planning graph)."""
    if env.executor is None:
        raise PlanningError("reset the environment before planning")
    return executor_pose(env.executor)


def execute_plan(
    env: gym.Env[Any, Any],
    sequence: Sequence[Subtask],
    *,
    progress: bool = True,
    on_step: Callable[[int, Subtask, dict[str, Any]], None] | None = None,
) -> dict[str, Any]:
    """Step the environment (``gat_sim/Disinfection-v0``, wrapped or not) through a sequence,
    then END; returns the last ``info``.

    Stops early when the episode terminates or is truncated (a failure, the time budget).
    """
    from tqdm import tqdm

    codec = cast(DisinfectionEnv, env.unwrapped)
    info: dict[str, Any] = {}
    done = False
    with tqdm(total=len(sequence), desc="executing", unit="subtask", disable=not progress) as bar:
        for k, subtask in enumerate(sequence):
            codec.encode(subtask)  # refuses a subtask the action space cannot carry
            # The subtask itself, at full precision (an action is float32).
            _, _, terminated, truncated, info = env.step(subtask)
            bar.set_postfix_str(f"{subtask.op.value} {subtask.target or ''}".strip(), refresh=False)
            bar.update(1)
            if on_step is not None:
                on_step(k, subtask, info)
            if terminated or truncated:
                done = True
                break
    if not done:
        _, _, _, _, info = env.step(codec.encode(None))
    return info


def episode_summary(
    metrics: dict[str, Any],
    plan: Sequence[Subtask],
    *,
    gat_history: Sequence[dict[str, Any]] = (),
    extra: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """The ``summary.json`` of a rollout (the fields of issue 7's public API first).

    ``rule_violation_count`` (the RVC) counts the violations of the plan and its execution;
    the interlock's stops are ``safety_stops``, apart; ``lamp_exposure_s`` is the lamp-on time
    with a person inside the safety radius beyond the interlock's reaction time (0 when safe).
    """
    return {
        "success": bool(metrics["success"]),
        "task_time_min": float(metrics["task_time_min"]),
        "rule_violation_count": int(metrics["rule_violation_count"]),
        "safety_stops": int(metrics["safety_stops"]),
        "lamp_exposure_s": float(metrics["lamp_exposure_s"]),
        "violations": [
            {"rule": v["rule"], "level": v["level"], "step": int(v["step"]), **_rest(v)}
            for v in metrics["violations"]
        ],
        "surfaces": [
            {
                "id": s["id"],
                "requested": bool(s["requested"]),
                "dose_min_mj_per_cm2": float(s["dose_min_mj_per_cm2"]),
                "target_mj_per_cm2": float(s["target_mj_per_cm2"]),
                "disinfected": bool(s["disinfected"]),
                "exists": bool(s.get("exists", True)),
            }
            for s in metrics["surfaces"]
        ],
        "plan": sequence_to_json(plan),
        "gat_history": list(gat_history),
        "metrics": metrics,
        **(extra or {}),
    }


def _rest(violation: dict[str, Any]) -> dict[str, Any]:
    return {k: v for k, v in violation.items() if k not in ("rule", "level", "step")}
