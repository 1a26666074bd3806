"""The scene → planning-problem adapter: what the planner is told about a sampled scene.

:func:`problem_from_scene` turns ``gat_sim.scene.sample_scene(seed)`` into a
:class:`planners.problem.PlanningProblem` on plain data:

- **Targets**: the objects of the *prior map* (what the planner knows), every semantic surface of
  each, unless an instruction narrows them (``planners.interaction.ground_instruction``, with the
  room's doors and windows as landmarks for "near"; an instruction's time limit becomes T_max). Objects are "known" (no PERCEIVE needed) unless
  ``prior="none"`` (the paper's no-prior scenario: every object must be perceived first).
- **Approach poses**: ``gat_sim.navigation.object_approach_pose`` on the occupancy grid of the
  prior map, with the executor's stand-off, reach and grid resolution
  (``gat_sim.executor.ExecutorConfig``) and the robot's start as the preferred side. The executor
  recomputes the pose from wherever the robot is when it gets there, so its pose can differ from
  the planner's by the choice of side.
- **G**: ``gat_sim.navigation.distance_matrix`` between the start and the approach poses
  (geodesic: lengths of the smoothed A* paths the executor drives).
- **Dwell**: the dose model's analytic dwell (``gat_sim.dwell``), Φ_target of the pathogen preset
  (``gat_sim.pathogens``), the lamp at the executor's stand-off on the normal, over the best grid
  of 1×1 to 3×3 viewpoints (the sweep planner's range, ``gat_sim.sweep.SweepConfig.max_grid``),
  the grid with the least dwell plus arm-move time; the dwell of a surface is the total over its
  viewpoints.
- **Arm time**: ``MOVE_ESTIMATE_S`` per arm move (the sweep planner's own ranking estimate,
  ``SweepConfig.move_estimate_s``), one move to each viewpoint and one back to the stowed pose.
- **Speed**: half the base's speed limit (``gat_sim.robot.LIMITS.base_speed_mps``): the
  trajectories are jerk-limited and stop at every target, so the mean speed over a leg of a few
  metres is well below the peak (an assumption, not a measurement).
- **Usage history**: the scene's daily counts per object.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Sequence
from typing import Literal

import numpy as np

from gat_sim.errors import InvalidArgumentError, UnreachableError
from gat_sim.scene import Scene, sample_scene
from gat_sim.surfaces import SemanticSurface
from planners.interaction import GroundingObject, ground_instruction
from planners.problem import PlanningProblem, SurfaceTask, TargetObject

__all__ = ["MOVE_ESTIMATE_S", "problem_from_scene", "surface_dwell_s"]

log = logging.getLogger(__name__)

#: Time of one arm move in [s]: the sweep planner's ranking estimate (SweepConfig.move_estimate_s).
MOVE_ESTIMATE_S = 3.0
#: Largest viewpoint grid per surface axis (SweepConfig.max_grid).
MAX_VIEWPOINT_GRID = 3
#: Mean travel speed as a fraction of the base's speed limit (see the module docstring).
MEAN_SPEED_FRACTION = 0.5


def surface_dwell_s(
    surface: SemanticSurface, target_mj_per_cm2: float, standoff_m: float
) -> tuple[float, int]:
    """(Total dwell [s], number of viewpoints) of the best 1×1..3×3 viewpoint grid."""
    from gat_sim.dwell import analytic_dwell, viewpoints_over_surface

    best = (math.inf, 1)
    for cu in range(1, MAX_VIEWPOINT_GRID + 1):
        for cv in range(1, MAX_VIEWPOINT_GRID + 1):
            vps = viewpoints_over_surface(surface, standoff_m, cu, cv)
            total = analytic_dwell(surface, target_mj_per_cm2, viewpoints=vps).total_s
            if total + (cu * cv) * MOVE_ESTIMATE_S < best[0] + best[1] * MOVE_ESTIMATE_S:
                best = (total, cu * cv)
    return best


def problem_from_scene(
    seed: int | Scene,
    *,
    instruction: str | None = None,
    prior: Literal["instance", "none"] = "instance",
    pathogen: str | None = None,
    time_budget_s: float | None = None,
) -> PlanningProblem:
    """The planning problem of a sampled scene (see the module docstring).

    Args:
        seed: Scene seed (``sample_scene(seed)`` with its defaults, as ``gat-sim scene --seed``),
            or a scene.
        instruction: Text narrowing the targets ("disinfect the chair backs near the window");
            None: every surface of every object.
        prior: ``"instance"``: the prior map's objects are known; ``"none"``: each must be
            perceived before it is disinfected.
        pathogen: Pathogen preset name for Φ_target (default preset when None).
        time_budget_s: T_max [s]; overrides a time limit in the instruction.

    Raises:
        UnknownNameError, GroundingError: the instruction names things the scene lacks.
        UnreachableError: an object has no free approach pose or cannot be reached.
    """
    from gat_sim.executor import ExecutorConfig
    from gat_sim.navigation import (
        OccupancyGrid,
        distance_matrix,
        object_approach_pose,
        obstacles_from_footprints,
    )
    from gat_sim.pathogens import DEFAULT_PRESET, target_dose
    from gat_sim.robot import LIMITS

    if prior not in ("instance", "none"):
        raise InvalidArgumentError(f"prior must be 'instance' or 'none', got {prior!r}")
    scene = seed if isinstance(seed, Scene) else sample_scene(seed)
    objects = scene.prior.objects
    grounding = [
        GroundingObject(
            o.id,
            o.category.value,
            tuple(s.id.split("/", 1)[1] for s in o.surfaces()),
            (float(o.pose.x), float(o.pose.y)),
        )
        for o in objects
    ]
    landmarks: dict[str, list[tuple[float, float]]] = {}
    for op in scene.room.openings:
        r = op.rect
        landmarks.setdefault(op.kind, []).append((0.5 * (r.xmin + r.xmax), 0.5 * (r.ymin + r.ymax)))
    spec = ground_instruction(instruction, grounding, landmarks=landmarks)
    wanted = set(spec.surface_ids)
    budget = time_budget_s if time_budget_s is not None else spec.time_budget_s
    cfg = ExecutorConfig()
    b = scene.room.bounds
    grid = OccupancyGrid.from_footprints(
        obstacles_from_footprints(scene.footprints(objects=objects)),
        (b.xmin, b.ymin, b.xmax, b.ymax),
        LIMITS.footprint_radius_m,
        cfg.grid_resolution_m,
    )
    start = scene.robot_start
    start_pose = (float(start.x), float(start.y), float(start.yaw))
    phi = target_dose(pathogen or DEFAULT_PRESET)
    targets: list[TargetObject] = []
    for o in objects:
        surfaces = [s for s in o.surfaces() if s.id in wanted]
        if not surfaces:
            continue
        pose = object_approach_pose(
            grid,
            list(o.surfaces()),
            cfg.approach_standoff_m,
            reach_m=cfg.approach_reach_m,
            prefer_xy=start_pose[:2],
        )
        tasks = []
        for s in surfaces:
            dwell, n_vp = surface_dwell_s(s, phi, cfg.approach_standoff_m)
            if not math.isfinite(dwell):
                raise UnreachableError(f"{s.id}: the lamp cannot light it from any viewpoint grid")
            tasks.append(SurfaceTask(s.id, dwell, (n_vp + 1) * MOVE_ESTIMATE_S))
        targets.append(
            TargetObject(
                o.id,
                pose,
                tuple(tasks),
                known=(prior == "instance"),
                usage_history=tuple(o.usage.counts),
            )
        )
    poses: Sequence[Sequence[float]] = [start_pose, *[t.approach_pose for t in targets]]
    dist = distance_matrix(grid, poses, names=["start", *[t.object_id for t in targets]])
    if not np.all(np.isfinite(dist)):
        bad = sorted({targets[j - 1].object_id for j in np.argwhere(~np.isfinite(dist))[:, 1] if j})
        raise UnreachableError(f"no path to the approach poses of {bad}")
    log.info(
        "problem of scene %d: %d targets, %d surfaces",
        scene.seed,
        len(targets),
        sum(len(t.surfaces) for t in targets),
    )
    return PlanningProblem(
        targets=tuple(targets),
        distance_m=dist,
        start_pose=start_pose,
        base_speed_m_per_s=MEAN_SPEED_FRACTION * LIMITS.base_speed_mps,
        time_budget_s=budget,
        closed=False,
    )
