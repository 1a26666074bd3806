"""The scene → planning-problem adapter: what the planner is told about a sampled scene.

:func:`problem_from_scene` turns ``gat_sim.scene.sample_scene(seed)`` into a
:class:`planners.problem.PlanningProblem` on plain data:

- **Targets**: the objects of the *prior map* (what the planner knows), every semantic surface of
  each, unless an instruction narrows them (``planners.interaction.ground_instruction``, with the
  room's doors and windows as landmarks for "near"; an instruction's time limit becomes T_max). Objects are "known" (no PERCEIVE needed) unless
  ``prior="none"`` (the paper's no-prior scenario: every object must be perceived first).
- **Approach poses**: ``gat_sim.approach.object_approach_pose`` on the occupancy grid of the
  prior map, with the executor's stand-off, reach and grid resolution
  (``gat_sim.executor.ExecutorConfig``) and the robot's start as the preferred side. The executor
  recomputes the pose from wherever the robot is when it gets there, so its pose can differ from
  the planner's by the choice of side.
- **G**: ``gat_sim.navigation.distance_matrix`` between the start and the approach poses
  (geodesic: lengths of the smoothed A* paths the executor drives), and the travel time of each
  leg (``gat_sim.approach.PlanningGraph.travel_time_s``: the jerk-limited base trajectory over
  that path, from yaw to yaw, with the robot's limits), which the temporal level uses.
- **Dwell**: the dose model's analytic dwell (``gat_sim.dwell``) for Φ_target of the pathogen
  preset (``gat_sim.pathogens``), over the sweep planner's stand-offs and viewpoint grids, the
  candidate it would rank first (:func:`surface_dwell_s`); the dwell of a surface is the total
  over its viewpoints, with the sweep's dwell margin. The executor plans the sweep exactly (IK,
  collisions) and may fall back on a lower-ranked candidate; its ``SweepPlan.planned_time_s`` is
  then the exact time, which this plain-data adapter does not compute (it needs the MuJoCo
  model).
- **Arm time**: the sweep planner's move estimate (``SweepConfig.move_estimate_s``) per move:
  one to each viewpoint and one back to the stowed pose.
- **Speed**: half the base's speed limit (``gat_sim.robot.LIMITS.base_speed_mps``), only for a
  problem without travel times (``open_problem`` without ``travel_time_s``): the trajectories are
  jerk-limited and stop at every target, so the mean speed over a leg of a few metres is well
  below the peak (an assumption, not a measurement).
- **Usage history**: the scene's daily counts per object.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, Literal

import numpy as np

from gat_sim.catalog import ObjectInstance
from gat_sim.errors import InvalidArgumentError, UnreachableError
from gat_sim.pathogens import DoseCriterion
from gat_sim.room import Room
from gat_sim.scene import Scene, sample_scene
from gat_sim.surfaces import SemanticSurface
from planners.interaction import GroundingObject, TaskSpec, ground_instruction
from planners.problem import PlanningProblem, SurfaceTask, TargetObject

if TYPE_CHECKING:
    from gat_sim.executor import Executor

__all__ = [
    "OPEN_LOOP_PAUSE_RESERVE_FRACTION",
    "PAUSE_RESERVE_FRACTION",
    "TOP_UP_MIN_RESERVE_S",
    "check_pause_reserve",
    "executor_pose",
    "ground_on_objects",
    "grounding_inputs",
    "open_problem",
    "planning_budget_s",
    "problem_from_scene",
    "surface_dwell_s",
    "sweep_task",
]

log = logging.getLogger(__name__)

#: Mean travel speed as a fraction of the base's speed limit (see the module docstring).
MEAN_SPEED_FRACTION = 0.5
#: Share of the time budget a plan for the closed loop (``demo``, E2) leaves free for the pauses
#: for people (the agent's holds and the interlock's stops), which no plan can predict: the
#: planner's T_max is the budget less this reserve. Measured on ``gat-sim demo`` seeds 0-9 (2
#: people, commit 5693485): the pauses were 2-38 % of the execution time (seed 0: 216 of 1,814 s,
#: 12 %; seed 7, whose walkers cross its chairs on every loop: 1,338 of 3,501 s); executed time
#: less the pauses equalled the planned time within 0.2 %. Kept at 10 % (set on seed 0 at 6 %
#: before the holds): a larger reserve drops targets from budgeted plans that fit, and E2 was
#: run with this value (README: E2's i10 seeds 2-4 ran out with GAT's holds, so it is low there).
PAUSE_RESERVE_FRACTION = 0.10
#: The reserve of a plan executed open loop (``gat-sim plan`` → ``rollout --plan``): nothing
#: re-plans, so the interlock's stops must fit in it. Measured, open loop with the interlock alone
#: (no holds), 2 people, every surface of scene seeds 0-29 at commit f18cade
#: (``README``: plan → rollout): the pauses were 0.6-10.0 min, 0-16.7 % of the task time
#: (median 4.3 %; seed 7: 10.0 of 59.9 min), and seeds 15 and 24 ran past 60 min with a 10 %
#: reserve. 17 % covers the largest share measured.
OPEN_LOOP_PAUSE_RESERVE_FRACTION = 0.17
#: The least time [s] a plan for the time left (the closed loop's ``time_left`` re-plan) keeps
#: free for pauses. A share of a few minutes left is a few seconds, less than one hold for a
#: person (a walker at 0.5-1.2 m/s crosses the interlock's 4 m disk in 3-8 s; 20 s lets two
#: pass, as :attr:`planners.policies.ReplanOnEvents.people_wait_s`). Without it, E2 with_prior,
#: ``gat``, i07 seed 0 (a 30 min budget): 120 s left, a 12 s reserve, and the 103 s the re-plan
#: planned ran past the budget (a ``time_budget`` violation).
TOP_UP_MIN_RESERVE_S = 20.0


def check_pause_reserve(fraction: float, name: str = "pause reserve") -> float:
    """``fraction`` if it is a share of the budget in [0, 1).

    Raises:
        InvalidArgumentError: anything else, with the valid range.
    """
    if not (math.isfinite(fraction) and 0.0 <= fraction < 1.0):
        raise InvalidArgumentError(f"{name} must be in [0, 1) of the budget, got {fraction!r}")
    return fraction


def planning_budget_s(
    time_budget_s: float | None, reserve: float = PAUSE_RESERVE_FRACTION
) -> float | None:
    """The T_max [s] a plan for execution is made against: the budget less ``reserve`` of it
    (:data:`PAUSE_RESERVE_FRACTION` for the closed loop, :data:`OPEN_LOOP_PAUSE_RESERVE_FRACTION`
    for a plan file; None: no budget)."""
    check_pause_reserve(reserve)
    return None if time_budget_s is None else time_budget_s * (1.0 - reserve)


def surface_dwell_s(surface: SemanticSurface, criterion: DoseCriterion) -> tuple[float, int]:
    """(Total dwell [s], number of viewpoints held) of a surface, as the sweep planner ranks them.

    The untilted candidate the sweep planner would try first (``gat_sim.sweep_candidates.ranked_candidates``
    over its stand-offs and 1×1..max_grid² viewpoint grids, without its IK and collision checks,
    which need the MuJoCo model); the dwell is the executed one (the analytic dwells times the
    dwell margin).
    """
    from gat_sim.sweep import SweepConfig
    from gat_sim.sweep_candidates import ranked_candidates, viewpoint_candidates

    cfg = SweepConfig()
    best = next(ranked_candidates([viewpoint_candidates(surface, cfg, criterion)], 1), None)
    if best is None:
        return math.inf, 1
    dwells = best.allocation().dwells_s
    return float(dwells.sum()) * (1.0 + cfg.dwell_margin), int(np.count_nonzero(dwells))


def sweep_task(surface_id: str, lamp_on_s: float, planned_time_s: float) -> SurfaceTask:
    """A surface's task from an exact sweep plan: the lamp-on time is the dwell, the rest of the
    planned time (moves between viewpoints, drives of a repositioned sweep) the arm time [s]."""
    return SurfaceTask(surface_id, lamp_on_s, max(0.0, planned_time_s - lamp_on_s))


def executor_pose(executor: Executor) -> tuple[float, float, float]:
    """The robot's base pose ``(x [m], y [m], yaw [rad])`` in an executor now."""
    q = executor.robot_q()
    return (float(q[0]), float(q[1]), float(q[2]))


def open_problem(
    targets: Sequence[TargetObject],
    distance_m: np.ndarray,
    start_pose: tuple[float, float, float],
    time_budget_s: float | None,
    travel_time_s: np.ndarray | None = None,
) -> PlanningProblem:
    """A disinfection problem: an open path from the robot's pose; each leg takes its
    ``travel_time_s`` [s] (the planning graph's), or without them the length at the assumed mean
    speed (:data:`MEAN_SPEED_FRACTION` of the base's speed limit)."""
    from gat_sim.robot import LIMITS

    return PlanningProblem(
        targets=tuple(targets),
        distance_m=distance_m,
        start_pose=start_pose,
        base_speed_m_per_s=MEAN_SPEED_FRACTION * LIMITS.base_speed_mps,
        time_budget_s=time_budget_s,
        closed=False,
        travel_time_s=travel_time_s,
    )


def grounding_inputs(
    objects: Sequence[ObjectInstance], room: Room
) -> tuple[
    list[GroundingObject], dict[str, list[tuple[float, float]]], tuple[float, float, float, float]
]:
    """What grounding reads of known objects in their room: each object as a
    :class:`~planners.interaction.GroundingObject` (id, category, part names, position [m],
    variant, mean daily usage), the centres [m] of the doors and windows by kind (the landmarks
    of relations) and the training room's box (xmin, ymin, xmax, ymax) [m] (the room a region
    divides)."""
    grounding = [
        GroundingObject(
            o.id,
            o.category.value,
            tuple(s.id.split("/", 1)[1] for s in o.surfaces()),
            (float(o.pose.x), float(o.pose.y)),
            o.variant,
            o.usage.mean_per_day,
        )
        for o in objects
    ]
    landmarks: dict[str, list[tuple[float, float]]] = {}
    for op in room.openings:
        r = op.rect
        landmarks.setdefault(op.kind, []).append((0.5 * (r.xmin + r.xmax), 0.5 * (r.ymin + r.ymax)))
    t = room.training_room
    return grounding, landmarks, (t.xmin, t.ymin, t.xmax, t.ymax)


def ground_on_objects(
    instruction: str | None, objects: Sequence[ObjectInstance], room: Room
) -> TaskSpec:
    """Ground an instruction on known objects (``planners.interaction``) and their room
    (:func:`grounding_inputs`)."""
    grounding, landmarks, room_xy = grounding_inputs(objects, room)
    return ground_instruction(instruction, grounding, landmarks=landmarks, room_xy=room_xy)


def problem_from_scene(
    seed: int | Scene,
    *,
    instruction: str | None = None,
    prior: Literal["instance", "none"] = "instance",
    criterion: DoseCriterion | None = None,
    time_budget_s: float | None = None,
    executor: Executor | None = None,
) -> PlanningProblem:
    """The planning problem of a sampled scene (see the module docstring).

    Args:
        seed: Scene seed (``sample_scene(seed)`` with its defaults, as ``gat-sim scene --seed``),
            or a scene. With an executor, a seed must be that of the executor's scene.
        instruction: Text narrowing the targets ("disinfect the chair backs near the window");
            None: every surface of every object.
        prior: ``"instance"``: the prior map's objects are known; ``"none"``: each must be
            perceived before it is disinfected.
        criterion: Φ_target and the area fraction (default: the default pathogen preset, all
            of the area).
        time_budget_s: T_max [s]; overrides a time limit in the instruction.
        executor: An executor on this scene (``gat_sim.executor.Executor``). When given, the
            approach poses, G (from the robot's current pose) and the times come from it: each
            surface's dwell and arm time are those of the exact sweep it will execute
            (``SweepPlanner.planned``: the lamp-on time, and the rest of ``planned_time_s``),
            with its own criterion (``ExecutorConfig.criterion``; giving another one is an error). Exact, and slower (an
            IK-checked sweep plan per surface, which the executor caches for execution).

    Raises:
        InvalidArgumentError: a bad ``prior``, or an executor on another scene.
        UnknownNameError, GroundingError: the instruction names things the scene lacks.
        UnreachableError: an object has no free approach pose or cannot be reached (with an
            executor, a surface with no feasible sweep is left out with a warning instead).
    """
    from gat_sim.executor import ExecutorConfig
    from gat_sim.knowledge import knowledge_from_prior
    from gat_sim.sweep import SweepConfig

    if prior not in ("instance", "none"):
        raise InvalidArgumentError(f"prior must be 'instance' or 'none', got {prior!r}")
    if executor is not None and criterion is not None and criterion != executor.config.criterion:
        raise InvalidArgumentError(
            f"criterion {criterion} differs from the executor's {executor.config.criterion}; "
            "the executor plans its sweeps for its own"
        )
    if executor is not None and not isinstance(seed, Scene):
        if seed != executor.scene.seed:
            raise InvalidArgumentError(
                f"seed {seed} names another scene than the executor's (seed {executor.scene.seed})"
            )
        scene = executor.scene
    else:
        scene = seed if isinstance(seed, Scene) else sample_scene(seed)
    objects = scene.prior.objects
    spec = ground_on_objects(instruction, objects, scene.room)
    wanted = set(spec.surface_ids)
    budget = time_budget_s if time_budget_s is not None else spec.time_budget_s
    if executor is not None:
        if executor.scene is not scene:
            raise InvalidArgumentError("the executor runs another scene than the one given")
        start_pose = executor_pose(executor)
    else:
        start = scene.robot_start
        start_pose = (float(start.x), float(start.y), float(start.yaw))
        cfg = ExecutorConfig()
        graph = knowledge_from_prior(scene).planning_graph(
            start_pose,
            [o.id for o in objects if any(s.id in wanted for s in o.surfaces())],
            standoff_m=cfg.approach_standoff_m,
            reach_m=cfg.approach_reach_m,
            resolution_m=cfg.grid_resolution_m,
        )
        crit = criterion if criterion is not None else DoseCriterion()
        move_s = SweepConfig().move_estimate_s
    targets: list[TargetObject] = []
    for o in objects:
        surfaces = [s for s in o.surfaces() if s.id in wanted]
        if not surfaces:
            continue
        tasks = []
        if executor is not None:
            pose = executor.approach_pose_of(o.id)
            for s in surfaces:
                try:
                    plan = executor.sweeps.planned(s.id)
                except UnreachableError as err:
                    # As the agent does: the surface cannot be planned, the rest can.
                    log.warning("cannot plan %s: %s", s.id, err)
                    continue
                tasks.append(sweep_task(s.id, plan.irradiation_time_s, plan.planned_time_s))
            if not tasks:
                continue
        else:
            pose = graph.poses[o.id]
            for s in surfaces:
                dwell, n_vp = surface_dwell_s(s, crit)
                if not math.isfinite(dwell):
                    raise UnreachableError(f"{s.id}: the lamp cannot light it from any viewpoint")
                tasks.append(SurfaceTask(s.id, dwell, (n_vp + 1) * move_s))
        targets.append(
            TargetObject(
                o.id,
                pose,
                tuple(tasks),
                known=(prior == "instance"),
                usage_history=tuple(o.usage.counts),
            )
        )
    ids = [t.object_id for t in targets]
    if executor is not None:
        graph = executor.planning_graph(ids)
    dist = graph.distance_m
    if not np.all(np.isfinite(dist)):
        bad = sorted({ids[j - 1] for j in np.argwhere(~np.isfinite(dist))[:, 1] if j})
        raise UnreachableError(f"no path to the approach poses of {bad}")
    log.info(
        "problem of scene %d: %d targets, %d surfaces",
        scene.seed,
        len(targets),
        sum(len(t.surfaces) for t in targets),
    )
    return open_problem(targets, dist, start_pose, budget, graph.travel_time_s)
