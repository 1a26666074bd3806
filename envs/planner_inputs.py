"""What ``gat_sim/Disinfection-v0`` offers a planner, computed on the believed room only.

- :func:`planning_graph`: the spatial level's graph G from the robot to approach poses;
- :func:`sweep_estimates`: per surface the planned sweep's irradiation and total time, the
  temporal level's inputs.

Neither reads the true scene: both use the episode's knowledge view (the prior map and what was
perceived), the robot's own pose and the executor's configuration.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from envs.episode import BelievedRoom, Episode
from gat_sim.approach import PlanningGraph
from gat_sim.errors import UnknownNameError, UnreachableError
from gat_sim.executor import Executor, ExecutorConfig
from gat_sim.robot import BASE
from gat_sim.tasks import object_of

__all__ = ["planning_graph", "sweep_estimates"]


def planning_graph(
    ep: Episode, config: ExecutorConfig, object_ids: Sequence[str] | None = None
) -> PlanningGraph:
    """The graph G of the planner's spatial level, on the believed map only.

    Node 0 is the robot where it stands now, then the approach poses of ``object_ids``
    (default: the known, present objects with a requested surface), computed on the knowledge
    view's grid with the executor's stand-off and reach
    (:meth:`gat_sim.knowledge.KnowledgeView.planning_graph`).

    Returns:
        ``(names, distance matrix [m], approach poses by object id, travel times [s])``, the
        travel times with the executor's base limits (the robot's, ``gat_sim.robot``).
    """
    view = ep.knowledge
    if object_ids is None:
        present = {o.id for o in view.present_objects()}
        wanted = {object_of(s) for s in ep.requested}
        object_ids = [o for o in view.object_ids if o in present and o in wanted]
    return view.planning_graph(
        tuple(ep.executor.robot_q()[BASE]),
        list(object_ids),
        standoff_m=config.approach_standoff_m,
        reach_m=config.approach_reach_m,
        resolution_m=config.grid_resolution_m,
    )


def sweep_estimates(
    ep: Episode, config: ExecutorConfig, surface_ids: Sequence[str] | None = None
) -> dict[str, dict[str, Any]]:
    """Planning-time estimates of each DISINFECT, on the believed room only.

    An executor is built on :meth:`gat_sim.knowledge.KnowledgeView.believed_scene` (the known
    objects at their believed poses, no people; kept in ``ep.believed`` until the knowledge
    changes) and plans the sweep of each surface from its object's approach pose with the arm
    stowed (:meth:`gat_sim.sweep_planning.SweepPlanner.planned`).

    Args:
        ep: The episode.
        config: The executor's configuration.
        surface_ids: Surfaces to estimate (default: the requested ones that are known).

    Returns:
        Per surface id: ``{"reachable": bool, "dwell_s": total irradiation time [s],
        "planned_time_s": the sweep's duration [s], "viewpoints": int, "standoff_m": [m],
        "message": why not, when unreachable}``.

    Raises:
        UnknownNameError: a surface not in the knowledge view (lists the known ones).
    """
    view = ep.knowledge
    known = set(view.surface_ids())
    ids = [s for s in ep.requested if s in known] if surface_ids is None else list(surface_ids)
    for sid in ids:
        if sid not in known:
            raise UnknownNameError("surface", sid, sorted(known))
    if ep.believed is None or ep.believed.view is not view:
        scene = view.believed_scene()
        # Dose is not integrated there; the executor wants one surface to hold patches.
        one = (scene.surfaces()[0].id,)
        # Sweeps planned here serve the execution too (gat_sim.sweep_store), and back.
        believed = Executor(
            scene, config, surfaces_tracked=one, sweep_store=ep.executor.sweeps.store
        )
        believed.sweeps.fallback = ep.executor.sweeps.fallback  # the measured planes, shared
        ep.believed = BelievedRoom(view, believed)
    ex = ep.believed.executor
    out: dict[str, dict[str, Any]] = {}
    for sid in ids:
        try:
            plan = ex.sweeps.planned(sid)
        except UnreachableError as err:
            out[sid] = {
                "reachable": False,
                "dwell_s": float("inf"),
                "planned_time_s": float("inf"),
                "viewpoints": 0,
                "standoff_m": float("nan"),
                "message": str(err),
            }
            continue
        out[sid] = {
            "reachable": True,
            "dwell_s": float(plan.irradiation_time_s),
            "planned_time_s": float(plan.planned_time_s),
            "viewpoints": len(plan.viewpoints),
            "standoff_m": float(plan.standoff_m),
            "message": "",
        }
    return out
