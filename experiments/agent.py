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

:func:`run_plan` is the execution side: it first checks every subtask (:func:`check_plan`,
so a malformed subtask anywhere in the plan is refused before the first step), then makes one
``env.step`` per subtask, then END, with a progress bar, and reports what it did not execute when
the episode ended before the plan did. :func:`execute_plan` is the same returning the last
``info`` only. :func:`episode_summary` writes what ``summary.json`` holds.

A subtask whose target is not in the episode's target table (an id the scene never had) is
not refused: as the env's docstring says of unknown targets, it is recorded as a ``known_target``
violation, not executed and takes no time. It is sent as an action whose target slot is empty
(the env's decoder records exactly that), and listed in :attr:`PlanExecution.unknown_targets`
with its id, since the env's message can only name the slot.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any, cast

import gymnasium as gym

from envs.actions import MAX_DWELL_S, ActionCodec
from envs.disinfection import DisinfectionEnv
from experiments.discovery import added_requested
from experiments.problems import (
    PAUSE_RESERVE_FRACTION,
    TOP_UP_MIN_RESERVE_S,
    executor_pose,
    ground_on_objects,
    open_problem,
    planning_budget_s,
    sweep_task,
)
from gat_sim.errors import GatSimError, PlanningError, SequenceFormatError, UnknownNameError
from gat_sim.fsm import ExecState
from gat_sim.rules import Rule
from gat_sim.tasks import Subtask, object_of, sequence_to_json
from planners.gat import GATConfig, GATResult
from planners.generators.base import Generator
from planners.interaction import TaskSpec
from planners.method_planning import plan_problem
from planners.planning_cost import PlanningCostModel, PlanningWork
from planners.policies import PlanningMode
from planners.problem import PlanningProblem, SurfaceTask, TargetObject

__all__ = [
    "PlanExecution",
    "PlannedEpisode",
    "TopUp",
    "cheapest_fitting",
    "check_plan",
    "episode_summary",
    "execute_plan",
    "plan_episode",
    "plan_surfaces",
    "recorded_latency_s",
    "run_plan",
    "time_budget_s",
    "time_left_s",
    "top_up",
    "top_up_reserve",
]

#: Bad subtasks named in full in the one-line error of :func:`check_plan` (then a count).
_SHOWN_ERRORS = 3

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
    planning: PlanningMode = PlanningMode.GAT,
    retries: int = 0,
) -> PlannedEpisode:
    """Ground, build the problem and run GAT on a freshly reset environment.

    ``planning`` and ``retries``: how the method plans (:mod:`planners.method_planning`; an E2
    baseline plans without the AM), GAT by default.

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
    # The episode is judged on the planner's grounding plus the evaluator's: what the instruction
    # covers of objects the prior map lacks (never shown to the planner; experiments.discovery).
    env.set_requested([*spec.surface_ids, *added_requested(env, text)])
    return plan_surfaces(
        env,
        generator,
        spec,
        spec.surface_ids,
        config=config,
        cost_model=cost_model,
        started_s=t0,
        planning=planning,
        retries=retries,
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
    planning: PlanningMode = PlanningMode.GAT,
    retries: int = 0,
    pause_reserve: float = PAUSE_RESERVE_FRACTION,
) -> PlannedEpisode:
    """Plan ``surface_ids`` from the robot's current pose within what is left of the budget
    (less ``pause_reserve`` of it: :func:`experiments.problems.planning_budget_s`).

    The first plan of an episode (:func:`plan_episode`) and every re-plan of the closed loop
    (:mod:`experiments.closed_loop`) go through here: the knowledge view as it is now (perceived
    poses, removed objects gone), IK-checked sweep estimates, the geodesic graph G from where the
    robot stands, the budget left (the episode's budget minus the task time so far), and GAT
    warm-started from ``warm_start`` (the current plan; its object order is S_0), or the
    method's own ``planning`` (:func:`planners.method_planning.plan_problem`). Its cost by the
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
    names, dist, poses, travel_s = env.planning_graph(list(plannable))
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
    budget = time_left_s(env, spec, pause_reserve)
    problem = open_problem(targets, dist, robot_pose(env), budget, travel_s)
    result = plan_problem(
        planning, problem, generator, config, warm_start=warm_start, retries=retries
    )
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


def time_budget_s(env: DisinfectionEnv, spec: TaskSpec) -> float | None:
    """The episode's time budget [s] for ``spec``: the instruction's own ("within 20 minutes"),
    else the knowledge view's (None: no budget)."""
    if spec.time_budget_s is not None:
        return spec.time_budget_s
    return None if env.knowledge is None else env.knowledge.time_budget_s


def time_left_s(
    env: DisinfectionEnv, spec: TaskSpec, pause_reserve: float = PAUSE_RESERVE_FRACTION
) -> float | None:
    """The T_max [s] of a plan made now: what is left of the episode's budget
    (:func:`time_budget_s`, less the task time so far) less ``pause_reserve`` of it
    (:func:`experiments.problems.planning_budget_s`); None: no budget."""
    budget = time_budget_s(env, spec)
    if budget is None:
        return None
    return planning_budget_s(max(budget - env.episode.task_time_s(), 1e-3), pause_reserve)


def top_up_reserve(env: DisinfectionEnv, spec: TaskSpec) -> float | None:
    """The share of the time left that a plan for it (the closed loop's ``time_left`` re-plan)
    keeps free for pauses: :data:`~experiments.problems.PAUSE_RESERVE_FRACTION`, and at least
    :data:`~experiments.problems.TOP_UP_MIN_RESERVE_S`; None when no more than that is left
    (no budget: the fraction)."""
    budget = time_budget_s(env, spec)
    if budget is None:
        return PAUSE_RESERVE_FRACTION
    left = budget - env.episode.task_time_s()
    if left <= TOP_UP_MIN_RESERVE_S:
        return None
    return max(PAUSE_RESERVE_FRACTION, TOP_UP_MIN_RESERVE_S / left)


def cheapest_fitting(
    env: DisinfectionEnv,
    surface_ids: Sequence[str],
    limit_s: float | None,
    at_most: int | None = None,
) -> list[str]:
    """Of ``surface_ids`` (known to the knowledge view), those with a feasible sweep whose
    estimated sweeps (``planned_time_s``), taken cheapest first, fit in ``limit_s`` [s]
    together (None: every feasible one), at most ``at_most`` of them (None: no cap), in the
    order given.

    What a plan for the time left asks for: the temporal level drops whole objects, so an
    object whose surfaces do not all fit would be dropped with the ones that do. The drives
    between the objects are not counted here; the temporal level still checks the plan.
    """
    sweeps = env.sweep_estimates(list(surface_ids)) if surface_ids else {}
    chosen: set[str] = set()
    total = 0.0
    for time_s, sid in sorted(
        (e["planned_time_s"], sid) for sid, e in sweeps.items() if e["reachable"]
    ):
        if limit_s is not None and total + time_s > limit_s:
            break
        if at_most is not None and len(chosen) >= at_most:
            break
        chosen.add(sid)
        total += time_s
    return [s for s in surface_ids if s in chosen]


@dataclass(frozen=True)
class TopUp:
    """What a plan for the time left (the closed loop's ``time_left`` re-plan) asks for: the
    surfaces (:func:`cheapest_fitting`) and the share of the time left it keeps free for pauses
    (:func:`top_up_reserve`)."""

    surface_ids: tuple[str, ...]
    pause_reserve: float


def top_up(
    env: DisinfectionEnv,
    spec: TaskSpec,
    surface_ids: Sequence[str],
    at_most: int | None = None,
) -> TopUp | None:
    """The plan for the time left of ``surface_ids`` (at most ``at_most`` of them), or None
    when none of them fits it."""
    reserve = top_up_reserve(env, spec)
    if reserve is None:
        return None
    fits = cheapest_fitting(env, surface_ids, time_left_s(env, spec, reserve), at_most)
    return TopUp(tuple(fits), reserve) if fits else None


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


def check_plan(codec: ActionCodec, sequence: Sequence[Subtask]) -> list[dict[str, Any]]:
    """Check every subtask of a plan against the action space before any is executed.

    Returns:
        For each subtask whose target is not in the codec's table, ``{"position", "subtask",
        "message"}`` (the env records it as ``known_target`` and does not execute it).

    Raises:
        SequenceFormatError: a subtask cannot be an action (a dwell above the action's maximum,
            a pose outside the venue); the one-line message names every bad subtask (the first
            few in full) and how many there are.
    """
    unknown: list[dict[str, Any]] = []
    errors: list[str] = []
    for k, sub in enumerate(sequence):
        what = f"subtask {k} ({sub.op.value}{' ' + sub.target if sub.target else ''})"
        try:
            codec.encode(sub)
            continue
        except UnknownNameError:
            pass
        except GatSimError as err:
            errors.append(f"{what}: {err}")
            continue
        # Unknown target: the rest of the subtask must still be a valid action.
        if sub.dwell_s is not None and sub.dwell_s > MAX_DWELL_S:
            errors.append(
                f"{what}: dwell_s {sub.dwell_s} s exceeds the action's maximum {MAX_DWELL_S} s"
            )
            continue
        unknown.append(
            {
                "position": k,
                "subtask": sub.to_json(),
                "message": f"{what}: {sub.target!r} is not a target of this episode",
            }
        )
    if errors:
        shown = "; ".join(errors[:_SHOWN_ERRORS])
        more = f"; and {len(errors) - _SHOWN_ERRORS} more" if len(errors) > _SHOWN_ERRORS else ""
        raise SequenceFormatError(
            f"{len(errors)} of {len(sequence)} subtask(s) cannot be executed, nothing was run: "
            f"{shown}{more}"
        )
    return unknown


@dataclass
class PlanExecution:
    """What :func:`run_plan` did with a plan.

    Attributes:
        info: The last step's ``info`` (with ``metrics``).
        executed: Subtasks of the plan that were stepped (END not counted).
        not_executed: The subtasks after the episode ended, in plan order (empty when the whole
            plan ran).
        end_reason: Why the episode ended before the plan did (None when the whole plan ran).
        unknown_targets: Subtasks whose target is not in the episode's table (see
            :func:`check_plan`).
    """

    info: dict[str, Any]
    executed: int
    not_executed: list[Subtask] = field(default_factory=list)
    end_reason: str | None = None
    unknown_targets: list[dict[str, Any]] = field(default_factory=list)


def run_plan(
    env: gym.Env[Any, Any],
    sequence: Sequence[Subtask],
    *,
    progress: bool = True,
    on_step: Callable[[int, Subtask, dict[str, Any]], None] | None = None,
    unknown_targets: list[dict[str, Any]] | None = None,
) -> PlanExecution:
    """Step the environment (``gat_sim/Disinfection-v0``, wrapped or not) through a sequence,
    then END.

    Every subtask is checked first (:func:`check_plan`; ``unknown_targets``: its result when the
    caller has checked the plan already): nothing runs when any is malformed.
    Stops early when the episode terminates or is truncated (every requested surface done with
    the lamp off, a failure, the time budget); the subtasks left are reported, not dropped.

    Raises:
        SequenceFormatError: a subtask cannot be an action (before any step).
    """
    from tqdm import tqdm

    codec = cast(DisinfectionEnv, env.unwrapped)
    if codec.codec is None:
        raise PlanningError("reset the environment before executing a plan")
    unknown = check_plan(codec.codec, sequence) if unknown_targets is None else unknown_targets
    info: dict[str, Any] = {}
    executed = 0
    reason: str | None = None
    with tqdm(total=len(sequence), desc="executing", unit="subtask", disable=not progress) as bar:
        for k, subtask in enumerate(sequence):
            # The subtask itself, at full precision (an action is float32); the env checks it as
            # it checks an action and records an unknown target as ``known_target``.
            _, _, terminated, truncated, info = env.step(subtask)
            executed = k + 1
            bar.set_postfix_str(f"{subtask.op.value} {subtask.target or ''}".strip(), refresh=False)
            bar.update(1)
            if on_step is not None:
                on_step(k, subtask, info)
            if terminated or truncated:
                reason = _end_reason(bool(terminated), info)
                break
    if reason is None:
        _, _, _, _, info = env.step(codec.encode(None))
    rest = list(sequence[executed:])
    if rest:
        log.warning(
            "the episode ended after subtask %d of %d (%s): %d subtask(s) not executed",
            executed - 1,
            len(sequence),
            reason,
            len(rest),
        )
    return PlanExecution(info, executed, rest, reason if rest else None, unknown)


def _end_reason(terminated: bool, info: dict[str, Any]) -> str:
    rules = {v["rule"] for v in info.get("violations", ())}
    if not terminated:
        return "time budget reached" if Rule.TIME_BUDGET.value in rules else "subtask limit reached"
    if info.get("fsm_state") == ExecState.FAILED.value:
        return "execution failed"
    return "every requested surface disinfected and the lamp off"


def execute_plan(
    env: gym.Env[Any, Any],
    sequence: Sequence[Subtask],
    *,
    progress: bool = True,
    on_step: Callable[[int, Subtask, dict[str, Any]], None] | None = None,
) -> dict[str, Any]:
    """:func:`run_plan`, returning the last ``info`` only."""
    return run_plan(env, sequence, progress=progress, on_step=on_step).info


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
