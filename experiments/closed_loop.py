"""The closed-loop embodied agent: execute a plan, watch for events, re-plan the rest.

:func:`run_closed_loop` is the paper's logic control model on the agent's side, an event-driven
FSM (:class:`AgentState`)::

    EXECUTING --(next subtask is a NAVIGATE to an unverified target, policy verifies)--> VERIFYING
    VERIFYING --(PERCEIVE: where it is / that it is gone)--> EXECUTING or REPLANNING
    EXECUTING --(event: object moved/missing, path blocked, sweep infeasible, overrun)-->
              REPLANNING  (when the policy re-plans on it)
    REPLANNING --(lamp off; GAT on the surfaces left, from the robot's pose, warm-started
                  from the current plan; its cost counts in the task time)--> EXECUTING
    EXECUTING --(next is a NAVIGATE to a target whose whole dwell a person tracked by the LiDAR
              is predicted to walk into, the next target's is clear now and the first's is clear
              after it)--> EXECUTING with the two targets swapped (deferred: do the other first,
              come back; :mod:`experiments.people_aware`)
    EXECUTING --(next is a DISINFECT and a tracked person is predicted inside the safety radius
              of the lamp's reach during its dwell)--> WAITING (lamp off, 1 s holds, up to the
              policy's ``people_wait_s``) --> EXECUTING
    During a dwell, the sweep holds (lamp shuttered) while a tracked person is predicted within
    the radius of the lamp in the next seconds (:class:`experiments.people_aware.DwellHold`),
    before the interlock has to act; the interlock stays the last line of defence.
    REPLANNING --(a surface has no feasible sweep on the believed map)--> VERIFYING its object
              and the unverified neighbours that may block it (:mod:`experiments.look_around`;
              one found gone or moved re-plans), then gives it up: a ``surface_given_up`` event
              with the plan's reason, named in :func:`end_reason`, never a silent drop
    EXECUTING --(a static LiDAR cluster off the map, between two objects, when the policy
              re-plans on OBJECT_ADDED)--> VERIFYING (PERCEIVE it as a candidate region:
              :mod:`experiments.discovery`) --(an object the map lacked, and the instruction,
              re-grounded on the grown view, covers surfaces of it)--> REPLANNING
    EXECUTING --(plan done with requested surfaces left, not given up, and time in the budget;
              once per such set, when the policy re-plans on TIME_LEFT)--> REPLANNING (on those
              whose estimated sweeps fit the time left together, cheapest first:
              :func:`experiments.agent.cheapest_fitting`; none fits: DONE; when the temporal
              level drops all of it, the drives not fitting, again with one surface fewer)
    EXECUTING --(plan done, episode over, or nothing left to plan)--> DONE

What is left is judged by the env's dose map where it tracks the surface (the believed surfaces
are the true ones with a prior map), and by the agent's own record where it does not (the
perception scenarios' measured surfaces: done when a sweep of it ran to its end). Which events
re-plan and whether targets are verified is the method's policy
(:mod:`planners.policies`); every E2 method runs through this one loop. Each subtask's planned
time (the planner's temporal model: the difference its prefix makes to
:func:`planners.temporal.sequence_time`) is kept beside its executed time.
"""

from __future__ import annotations

import dataclasses
import functools
import logging
from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from enum import Enum
from typing import Any, TypeVar, cast

import gymnasium as gym
import numpy as np

from envs.discovered import add_candidate
from envs.disinfection import DisinfectionEnv
from experiments.agent import (
    PlannedEpisode,
    TopUp,
    check_plan,
    plan_surfaces,
    time_budget_s,
    top_up,
)
from experiments.discovery import new_candidates, unmapped_candidates
from experiments.findings import (
    absent,
    after_discovery,
    after_perceive,
    believed_pose,
    judge_look,
    remaining_surfaces,
    target_object,
    trigger_of,
)
from experiments.lidar_tracking import Tracking, attach_tracker
from experiments.look_around import given_up_events, working_reach_m
from experiments.look_around import look_around as look_around_for
from experiments.people_aware import (
    PEOPLE_MARGIN_M,
    DwellHold,
    clear_start_s,
    defer_block,
    lamp_reach_xy,
)
from experiments.problems import PAUSE_RESERVE_FRACTION
from gat_sim.errors import PlanningError
from gat_sim.executor import Executor
from gat_sim.fsm import ExecState
from gat_sim.knowledge import PERCEPTION_SCENARIOS
from gat_sim.tasks import Op, Subtask, object_of
from planners.gat import GATConfig
from planners.generators.base import Generator
from planners.methods import Method
from planners.planning_cost import PlanningCostModel
from planners.policies import LoopSnapshot, OpenLoop, Policy, ReplanOnEvents, Trigger
from planners.problem import PlanningProblem
from planners.temporal import sequence_time

__all__ = [
    "PERCEPTION_TRIGGERS",
    "AgentState",
    "LoopRun",
    "SubtaskTiming",
    "clear_start_s",
    "end_reason",
    "on_measured_objects",
    "planned_subtask_times_s",
    "run_closed_loop",
]

log = logging.getLogger(__name__)

#: The triggers the loop acts on when the plan's objects are measured ones (the perception
#: scenarios): re-perceiving a moved object is not built, and the env's dose integrator tracks
#: the true surfaces only, so the agent judges a measured surface by its own record (its sweep ran
#: to its end) and tops the plan up when it is done with time left.
PERCEPTION_TRIGGERS: frozenset[Trigger] = frozenset({Trigger.TIME_LEFT})

_Policy = TypeVar("_Policy", ReplanOnEvents, Method)


def on_measured_objects(policy: _Policy) -> _Policy:
    """``policy`` as it runs on measured objects (the perception scenarios): re-planning only on
    its :data:`PERCEPTION_TRIGGERS`, no verification before an approach (re-perceiving a moved
    object is not built)."""
    return dataclasses.replace(
        policy, triggers=policy.triggers & PERCEPTION_TRIGGERS, verify_before_approach=False
    )


class AgentState(str, Enum):
    """The agent's FSM states (module docstring)."""

    EXECUTING = "executing"
    VERIFYING = "verifying"
    WAITING = "waiting"
    REPLANNING = "replanning"
    DONE = "done"


@dataclass(frozen=True)
class SubtaskTiming:
    """One executed subtask: the planner's time for it against what execution took [s]
    (``paused_s`` of it paused for people); ``completed``: it ran to its end (False: an event
    cut it short, such as its object moving under it, and the loop re-planned, or the episode
    failed under it: the time budget ran out, the physics failed)."""

    step: int
    subtask: dict[str, Any]
    planned_s: float
    executed_s: float
    paused_s: float
    completed: bool = True

    def to_json(self) -> dict[str, Any]:
        return {
            "step": self.step,
            "subtask": self.subtask,
            "planned_s": round(self.planned_s, 3),
            "executed_s": round(self.executed_s, 3),
            "paused_s": round(self.paused_s, 3),
            "completed": self.completed,
        }


@dataclass
class LoopRun:
    """What one closed-loop episode did.

    Attributes:
        info: The last step's ``info`` (with ``metrics``).
        executed: Every subtask stepped, in order (verifications and lamp-offs included).
        events: ``{"kind", "t_s", "object"}`` per event the agent saw (an ``unmapped_obstacle``,
            a static cluster off the believed map, adds its ``"xy"`` [m]:
            :mod:`experiments.discovery`; ``object_added`` and ``candidate_dropped``, what a
            PERCEIVE of one found, add ``"xy"``, the latter its ``"reason"``).
        replans: The re-plans (each a :class:`experiments.agent.PlannedEpisode`).
        timings: Planned vs executed time per subtask of a plan.
        states: The agent FSM's states, in order of entry.
        end_reason: Why an unsuccessful episode ended (:func:`end_reason`); None on success.
    """

    info: dict[str, Any] = field(default_factory=dict)
    executed: list[Subtask] = field(default_factory=list)
    events: list[dict[str, Any]] = field(default_factory=list)
    replans: list[PlannedEpisode] = field(default_factory=list)
    timings: list[SubtaskTiming] = field(default_factory=list)
    states: list[AgentState] = field(default_factory=list)
    end_reason: str | None = None


def planned_subtask_times_s(sequence: Sequence[Subtask], problem: PlanningProblem) -> list[float]:
    """Each subtask's planned time [s]: what it adds to the planner's time of its prefix."""
    out, before = [], 0.0
    for k in range(len(sequence)):
        total = sequence_time(sequence[: k + 1], problem).total_s
        out.append(total - before)
        before = total
    return out


def run_closed_loop(
    env: gym.Env[Any, Any],
    generator: Generator,
    planned: PlannedEpisode,
    *,
    policy: Policy | None = None,
    config: GATConfig | None = None,
    cost_model: PlanningCostModel | None = None,
    progress: bool = True,
    on_step: Callable[[int, Subtask, dict[str, Any]], None] | None = None,
) -> LoopRun:
    """Execute ``planned`` in ``env`` (``gat_sim/Disinfection-v0``, wrapped or not) under
    ``policy`` (default :class:`planners.policies.OpenLoop`), re-planning where it says; END at
    the end. See the module docstring."""
    from tqdm import tqdm

    policy = policy or OpenLoop()
    u = cast(DisinfectionEnv, env.unwrapped)
    ex = u.executor
    if ex is None:
        raise PlanningError("reset the environment before running the loop")
    run = LoopRun()
    queue: deque[Subtask] = deque(planned.sequence)
    times: deque[float] = deque(planned_subtask_times_s(planned.sequence, planned.problem))
    # The plan's surfaces and those it could not plan on the believed map (the map may be wrong).
    infeasible = [x["id"] for x in planned.unplanned if not absent(u, object_of(x["id"]))]
    # Requested surfaces the current plan leaves out, with why: never dropped silently.
    unplannable = {x["id"]: x["reason"] for x in planned.unplanned if x["id"] in infeasible}
    targets = [s.surface_id for t in planned.problem.targets for s in t.surfaces] + infeasible
    believed = {oid: believed_pose(u, oid) for oid in {object_of(s) for s in targets}}
    verified: set[str] = set()
    completed: set[str] = set()  # surfaces whose DISINFECT ran to its end (the agent's record)
    topped_up: frozenset[str] = frozenset()  # what was left when the plan was last done
    asked: TopUp | None = None  # ... and what a TIME_LEFT re-plan asks for of it
    budget_s = time_budget_s(u, planned.spec)
    planned_clock = u.episode.task_time_s()
    current = planned
    done = False
    bar = tqdm(desc="executing", unit="subtask", disable=not progress)

    def step(sub: Subtask) -> dict[str, Any]:
        nonlocal done
        # Refuses a subtask the action space cannot carry; one whose target the env does not
        # know (a generator's plan executed as written, e.g. an LLM's "chair_02/seat 48.1") is
        # stepped, and the env records it as known_target, not executed.
        check_plan(u.episode.codec, [sub])  # the codec grows as perception adds targets
        _, _, terminated, truncated, info = env.step(sub)
        run.executed.append(sub)
        run.info = info
        bar.set_postfix_str(f"{sub.op.value} {sub.target or ''}".strip(), refresh=False)
        bar.update(1)
        for e in info["events"]:
            if e.get("kind") in ("bystander_entered", "bystander_cleared"):
                continue
            run.events.append(
                {
                    "kind": e["kind"],
                    "t_s": round(float(e.get("time_s", 0.0)), 3),
                    "object": e.get("object_id") or target_object(e.get("target")),
                    **{k: e[k] for k in ("xy", "reason") if k in e},  # envs.discovered
                }
            )
        if tracker is not None:
            for c in new_candidates(unmapped_candidates(tracker.tracker), unmapped):
                unmapped.append(c)
                if discovers:
                    pending.append(c)
                run.events.append(
                    {
                        "kind": "unmapped_obstacle",
                        "t_s": round(ex.time_s, 3),
                        "object": None,
                        "xy": [round(float(c[0]), 3), round(float(c[1]), 3)],
                    }
                )
        if on_step is not None:
            on_step(len(run.executed) - 1, sub, info)
        done = bool(terminated or truncated)
        return info

    def enter(state: AgentState) -> None:
        if not run.states or run.states[-1] is not state:
            run.states.append(state)

    # A method that re-plans on objects the map lacks PERCEIVEs each candidate (between objects,
    # lamp off) in with_prior (the perception scenarios find objects by their own exploration).
    discovers = (
        Trigger.OBJECT_ADDED in policy.triggers and u.episode.scenario not in PERCEPTION_SCENARIOS
    )
    pending: deque[np.ndarray] = deque()
    tracker = attach_tracker(u, ex) if policy.people_wait_s > 0 or discovers else None
    people = tracker if policy.people_wait_s > 0 else None  # people-aware scheduling
    unmapped: list[np.ndarray] = []  # obstacles off the map seen so far (experiments.discovery)
    radius = ex.config.safety.radius_m + PEOPLE_MARGIN_M
    if people is not None:
        ex.control.hold = DwellHold(people.tracker, radius)
    deferred: set[str] = set()
    # Surfaces with no feasible sweep where the map has them: look at their objects and at the
    # unverified neighbours that may block them (a removed or moved one still on its old pose).
    reach_m = working_reach_m(ex.config)

    def look_around(surface_ids: Sequence[str]) -> list[str]:
        """Objects to look at before giving up on ``surface_ids`` (their believed poses kept)."""
        view = u.knowledge
        found = [] if view is None else look_around_for(view, surface_ids, reach_m, skip())
        believed.update({o: believed_pose(u, o) for o in found if o not in believed})
        return found

    def skip() -> set[str]:
        return verified | set(look_first)

    def replan(left: list[str], ask: TopUp | None, warm_start: list[Subtask]) -> PlannedEpisode:
        """A plan of ``left`` (a TIME_LEFT one keeps ``ask``'s reserve for pauses)."""
        return plan_surfaces(
            u,
            generator,
            planned.spec,
            left,
            config=config,
            cost_model=cost_model,
            warm_start=warm_start,
            # How the method plans (an E2 baseline without the AM): plain data on the policy.
            planning=policy.planning,
            retries=policy.retries,
            pause_reserve=PAUSE_RESERVE_FRACTION if ask is None else ask.pause_reserve,
        )

    look_first: deque[str] = deque()
    if policy.verify_before_approach:  # infeasible where the map has them: look around
        look_first.extend(look_around(infeasible))
    enter(AgentState.EXECUTING)
    while (queue or look_first or pending) and not done:
        sub = queue[0] if queue else Subtask(Op.UVC_OFF)
        trigger: Trigger | None = None
        oid = sub.object_id
        if pending and sub.op is not Op.DISINFECT and not ex.fsm.lamp_on:
            enter(AgentState.VERIFYING)
            info = step(Subtask(Op.PERCEIVE, target=add_candidate(u.episode, pending.popleft())))
            trigger = after_discovery(u, planned, info, targets, verified)
            enter(AgentState.EXECUTING)
        elif policy.verify_before_approach and look_first:
            enter(AgentState.VERIFYING)
            oid = look_first.popleft()
            info = step(Subtask(Op.PERCEIVE, target=oid))
            verified.add(oid)
            trigger = after_perceive(u, oid, believed, info, run.events)
            enter(AgentState.EXECUTING)
        elif not queue:
            break
        elif (
            policy.verify_before_approach
            and sub.op is Op.NAVIGATE
            and oid is not None
            and oid not in verified
        ):
            enter(AgentState.VERIFYING)
            info = step(Subtask(Op.PERCEIVE, target=oid))
            verified.add(oid)
            trigger = after_perceive(u, oid, believed, info, run.events)
            enter(AgentState.EXECUTING)
        else:
            if (
                people is not None
                and sub.op is Op.NAVIGATE
                and oid is not None
                and oid not in deferred
                and _defer(queue, times, people, ex, u, radius, policy)
            ):
                deferred.update((oid, str(queue[0].object_id)))  # no swapping back
                run.events.append(
                    {"kind": "deferred_for_person", "t_s": round(ex.time_s, 3), "object": oid}
                )
                continue
            waited: Trigger | None = None
            if people is not None and sub.op is Op.DISINFECT and oid is not None:
                where = _lamp_region(ex, u, str(sub.target))
                waited = _wait_for_people(
                    step,
                    people,
                    ex,
                    where,
                    oid,
                    radius,
                    times[0],
                    policy,
                    run,
                    enter,
                    functools.partial(judge_look, u, oid, believed, run.events, verified),
                )
                if done:
                    break
            if waited is not None:  # the target moved while the robot waited: do not sweep it
                info, trigger = run.info, waited
            else:
                queue.popleft()
                planned_s = times.popleft()
                # The executor re-plans each sweep from the robot's actual state and may pick
                # another viewpoint candidate than the estimate did (seed 12,
                # hand_trainer_00/grip_bar: a 0.20 m stand-off at 9.8 s per viewpoint instead of
                # the estimate's 0.15 m at 7.2 s); the plan's total dwell would then under-dose
                # it, so the loop lets the executor dose by the exact dwell of the sweep it runs.
                # A method with its own dwell table (rule-based) keeps it: under-dosing is its
                # error.
                by_sweep = sub.op is Op.DISINFECT and policy.executor_dwell
                info = step(dataclasses.replace(sub, dwell_s=None) if by_sweep else sub)
                res = info["subtask_result"]
                trigger = trigger_of(info, verified)
                timing = SubtaskTiming(
                    len(run.executed) - 1,
                    sub.to_json(),
                    planned_s,
                    float(res["end_time_s"]) - float(res["start_time_s"]),
                    float(res["paused_s"]),
                    completed=trigger is None and res["state"] != ExecState.FAILED.value,
                )
                run.timings.append(timing)
                if sub.op is Op.DISINFECT and timing.completed:
                    completed.add(str(sub.target))
                # Pauses for people (the interlock's and the agent's own holds) are not the
                # plan's overrun: a re-plan cannot make them shorter.
                planned_clock += planned_s + float(res["paused_s"])
        if done:
            break
        remaining = remaining_surfaces(info, targets, completed)
        snap = LoopSnapshot(
            task_time_s=u.episode.task_time_s(),
            planned_task_time_s=planned_clock,
            time_budget_s=budget_s,
            remaining=tuple(remaining),
            events=tuple(run.events),
            replans=len(run.replans),
        )
        if trigger is None and queue and policy.overrun(snap):
            trigger = Trigger.TIME_OVERRUN
            run.events.append({"kind": "time_overrun", "t_s": round(ex.time_s, 3), "object": None})
        if trigger is not None and not policy.replan_on(trigger, snap):
            trigger = None  # an event this method does not re-plan on
        if trigger is None and not (queue or look_first or pending):
            # The plan is done: what it left that a plan may still reach, once per such set.
            wanted = frozenset(
                s for s in remaining if s not in unplannable and not absent(u, object_of(s))
            )
            if wanted and wanted != topped_up and policy.replan_on(Trigger.TIME_LEFT, snap):
                topped_up, asked = wanted, top_up(u, planned.spec, sorted(wanted))
                if asked is not None:  # else nothing left fits: no re-plan, no planning cost
                    trigger = Trigger.TIME_LEFT
                    run.events.append(
                        {"kind": "time_left", "t_s": round(ex.time_s, 3), "object": None}
                    )
        if trigger is None:
            continue
        ask = asked if trigger is Trigger.TIME_LEFT else None  # a TIME_LEFT re-plan's request
        enter(AgentState.REPLANNING)
        if u.executor is not None and u.executor.fsm.lamp_on:
            step(Subtask(Op.UVC_OFF))
            if done:
                break
        left = [
            s
            for s in remaining
            if not absent(u, object_of(s)) and (ask is None or s in ask.surface_ids)
        ]
        if not left:
            queue.clear()
            break
        look_first = deque(o for o in look_first if not absent(u, o))
        log.info("re-planning on %s: %d surfaces left", trigger.value, len(left))
        try:
            current = replan(left, ask, list(queue))
            while ask is not None and len(ask.surface_ids) > 1 and not _sweeps(current):
                # The temporal level dropped all a TIME_LEFT request asked for: the estimates
                # fit the time left, the plan with its drives did not, and it drops whole
                # objects. Ask again for one surface fewer, the costliest left out.
                fewer = top_up(u, planned.spec, ask.surface_ids, len(ask.surface_ids) - 1)
                if fewer is None:
                    break
                run.replans.append(current)
                ask = fewer
                left = [s for s in left if s in ask.surface_ids]
                current = replan(left, ask, list(queue))
        except PlanningError as err:
            log.warning("re-planning found nothing to plan: %s", err)
            unplannable.update({s: str(err) for s in left})
            queue.clear()
            if policy.verify_before_approach:
                look_first.extend(look_around(left))
            continue
        run.replans.append(current)
        reasons = {x["id"]: x["reason"] for x in current.unplanned}
        for s in left:
            if s in reasons:
                unplannable[s] = reasons[s]
            else:
                unplannable.pop(s, None)
        if policy.verify_before_approach:  # infeasible where the map has them: look around
            look_first.extend(look_around(list(reasons)))
        queue = deque(current.sequence)
        times = deque(planned_subtask_times_s(current.sequence, current.problem))
        planned_clock = u.episode.task_time_s()
        believed.update({o: believed_pose(u, o) for o in {object_of(s) for s in left}})
        enter(AgentState.EXECUTING)
    if tracker is not None:
        ex.observers.remove(tracker.observer)
        ex.control.hold = None
    if run.info:  # the requested surfaces the loop never swept, with why
        swept = {str(s.target) for s in run.executed if s.op is Op.DISINFECT}
        run.events += given_up_events(
            remaining_surfaces(run.info, targets, completed),
            swept,
            lambda o: not absent(u, o),
            unplannable,
            ended=done,
            t_s=ex.time_s,
        )
    if not done:
        _, _, _, _, run.info = env.step(u.encode(None))
    bar.close()
    enter(AgentState.DONE)
    run.end_reason = end_reason(run.info, run.executed, run.events)
    return run


def _sweeps(planned: PlannedEpisode) -> bool:
    """Whether a plan sweeps anything (the temporal level may have dropped all it was asked)."""
    return any(s.op is Op.DISINFECT for s in planned.sequence)


def end_reason(
    info: dict[str, Any],
    executed: Sequence[Subtask],
    events: Sequence[dict[str, Any]] = (),
) -> str | None:
    """Why the episode of ``info`` (its last step's, with ``metrics``) was unsuccessful, in one
    line; None when it succeeded. A DISINFECT the interlock held paused past the executor's
    ``max_pause_s`` (a person standing at the target) is named as such: the lamp stayed off.
    The surfaces the agent gave up on (``surface_given_up`` among ``events``) are named with
    the first one's reason."""
    metrics = info.get("metrics") or {}
    if metrics.get("success", False):
        return None
    last = next((s for s in reversed(executed) if s.op is Op.DISINFECT), None)
    for v in reversed(metrics.get("violations", [])):
        if v["rule"] == "time_budget" and "paused" in v["message"]:
            where = f" at {last.target}" if last is not None else ""
            return (
                f"a person stayed within the safety radius{where}: {v['message']} (the lamp "
                "stayed off; the task could not go on)"
            )
        if v["rule"] == "time_budget":
            return f"time budget: {v['message']}"
    missing = [
        s["id"] for s in metrics.get("surfaces", []) if s["requested"] and not s["disinfected"]
    ]
    if missing:
        why = f"{len(missing)} requested surface(s) below the target dose: {', '.join(missing)}"
        gave_up = [e for e in events if e["kind"] == "surface_given_up" and e["surface"] in missing]
        if gave_up:
            ids = ", ".join(e["surface"] for e in gave_up)
            why += f"; given up, never swept: {ids} ({gave_up[0]['reason']})"
        return why
    return "unsuccessful (see the violations)"


def _wait_for_people(
    step: Callable[[Subtask], dict[str, Any]],
    tracking: Tracking,
    ex: Executor,
    where: np.ndarray,
    oid: str,
    radius_m: float,
    dwell_s: float,
    policy: Policy,
    run: LoopRun,
    enter: Callable[[AgentState], None],
    judge: Callable[[dict[str, Any]], Trigger | None],
) -> Trigger | None:
    """Hold (1 s PERCEIVEs, lamp off) until the next DISINFECT's dwell is predicted clear of
    tracked people (:func:`clear_start_s`), when such a start lies within the policy's
    ``people_wait_s``; otherwise go at once (the interlock handles what cannot be avoided).
    Each PERCEIVE is ``judge``d: what it finds (the object moved meanwhile) ends the wait and is
    returned."""
    t0 = ex.time_s
    waited = False
    while ex.time_s - t0 < policy.people_wait_s:
        start = clear_start_s(
            tracking.tracker, where, radius_m, ex.time_s, dwell_s, policy.people_wait_s
        )
        if start is None or start <= ex.time_s:
            break
        if not waited:
            waited = True
            enter(AgentState.WAITING)
            run.events.append({"kind": "waited_for_person", "t_s": round(t0, 3), "object": oid})
        info = step(Subtask(Op.PERCEIVE, target=oid))
        if run.info.get("metrics") is not None:
            return None
        found = judge(info)
        if found is not None:
            enter(AgentState.EXECUTING)
            return found
    enter(AgentState.EXECUTING)
    return None


def _lamp_region(ex: Executor, u: DisinfectionEnv, surface_id: str) -> np.ndarray:
    """Where the lamp will be while it sweeps ``surface_id`` (believed pose), (k, 2) [m]."""
    view = u.knowledge
    oid = object_of(surface_id)
    if view is None or absent(u, oid):
        return ex.robot_q()[None, :2]
    surfaces = [s for s in view.object(oid).instance.surfaces() if s.id == surface_id]
    return (
        lamp_reach_xy(surfaces, max(ex.config.sweep.standoffs_m))
        if surfaces
        else ex.robot_q()[None, :2]
    )


def _defer(
    queue: deque[Subtask],
    times: deque[float],
    tracking: Tracking,
    ex: Executor,
    u: DisinfectionEnv,
    radius_m: float,
    policy: Policy,
) -> bool:
    """Swap the next two targets when the first's dwell meets a person and the second's does not
    (:func:`experiments.people_aware.defer_block`), the queue rewritten in place."""
    view = u.knowledge
    if view is None:
        return False
    reach = {
        oid: lamp_reach_xy(view.object(oid).instance.surfaces(), max(ex.config.sweep.standoffs_m))
        for oid in dict.fromkeys(s.object_id for s in queue if s.op is Op.NAVIGATE)
        if oid is not None and not absent(u, oid)
    }
    q, t = list(queue), list(times)
    if not defer_block(q, t, tracking.tracker, reach, radius_m, ex.time_s, policy.people_wait_s):
        return False
    queue.clear()
    queue.extend(q)
    times.clear()
    times.extend(t)
    return True
