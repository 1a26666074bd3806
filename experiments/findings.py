"""What the closed loop reads from a step (:mod:`experiments.closed_loop`).

- :func:`trigger_of`: the first event of a step that can make the agent re-plan;
- :func:`after_perceive`, :func:`judge_look`: what a verification found (the object gone, moved
  beyond :data:`MOVED_TOLERANCE_M` or :data:`MOVED_TOLERANCE_RAD`, or where the plan thought);
- :func:`after_discovery`: what a PERCEIVE of a LiDAR candidate found (an object the map lacked,
  and the instruction's surfaces of it);
- :func:`remaining_surfaces`: the requested surfaces not yet disinfected, by the env's dose map where it
  tracks them and by the agent's own record where it does not;
- :func:`believed_pose`, :func:`absent`: an object as the knowledge view has it now.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Sequence, Set
from typing import Any

from envs.disinfection import DisinfectionEnv
from experiments.agent import PlannedEpisode
from experiments.problems import ground_on_objects
from gat_sim.errors import UnknownNameError
from gat_sim.tasks import object_of
from planners.grounding.errors import GroundingError
from planners.policies import Trigger

__all__ = [
    "MOVED_TOLERANCE_M",
    "MOVED_TOLERANCE_RAD",
    "absent",
    "after_discovery",
    "after_perceive",
    "believed_pose",
    "judge_look",
    "remaining_surfaces",
    "target_object",
    "trigger_of",
]

log = logging.getLogger(__name__)

#: A perceived pose this far from the believed one is a moved object [m] (the placement's
#: clearance is larger; below it the approach pose and sweep do not change).
MOVED_TOLERANCE_M = 0.05
#: ... or turned this much [rad] (about 5°).
MOVED_TOLERANCE_RAD = math.radians(5.0)

_EVENT_TRIGGERS = {
    "object_missing": Trigger.OBJECT_MISSING,
    "path_blocked": Trigger.PATH_BLOCKED,
    "ik_failed": Trigger.SWEEP_INFEASIBLE,
    "object_added": Trigger.OBJECT_ADDED,
}


def believed_pose(u: DisinfectionEnv, oid: str) -> tuple[float, float, float] | None:
    """The object's pose (x [m], y [m], yaw [rad]) in the knowledge view now; None when the view
    does not hold it or holds it absent."""
    view = u.knowledge
    if view is None or oid not in view.object_ids:
        return None
    known = view.object(oid)
    if known.absent:
        return None
    p = known.instance.pose
    return (float(p.x), float(p.y), float(p.yaw))


def absent(u: DisinfectionEnv, oid: str) -> bool:
    """Whether the knowledge view has no present object ``oid``."""
    return believed_pose(u, oid) is None


def after_perceive(
    u: DisinfectionEnv,
    oid: str,
    believed: dict[str, tuple[float, float, float] | None],
    info: dict[str, Any],
    events: list[dict[str, Any]],
    *,
    once: bool = False,
) -> Trigger | None:
    """What a verification found: the object gone, moved, or where the plan thought.
    ``once``: a move found is taken as believed from now (a repeated look reports it once)."""
    now = believed_pose(u, oid)
    if now is None:
        return Trigger.OBJECT_MISSING  # the env reported ``object_missing``
    before = believed.get(oid)
    if before is None:
        return None
    moved = math.hypot(now[0] - before[0], now[1] - before[1]) > MOVED_TOLERANCE_M
    turned = abs(math.remainder(now[2] - before[2], 2 * math.pi)) > MOVED_TOLERANCE_RAD
    if moved or turned:
        if once:
            believed[oid] = now
        events.append(
            {
                "kind": "object_moved",
                "t_s": round(float(info["execution_time_s"]), 3),
                "object": oid,
            }
        )
        return Trigger.OBJECT_MOVED
    return None


def after_discovery(
    u: DisinfectionEnv,
    planned: PlannedEpisode,
    info: dict[str, Any],
    targets: list[str],
    verified: set[str],
) -> Trigger | None:
    """What a PERCEIVE of a candidate found: for an object the map lacked (``object_added``),
    the instruction is re-grounded on the grown knowledge view; the surfaces it covers of the
    new object join ``targets`` and the loop re-plans on OBJECT_ADDED (None: nothing to add).
    Another event of the step is returned as :func:`trigger_of` would."""
    added = [str(e["object_id"]) for e in info["events"] if e.get("kind") == "object_added"]
    verified.update(added)
    view = u.knowledge
    if not added or view is None:
        return trigger_of(info, verified)
    try:
        spec = ground_on_objects(
            planned.spec.instruction or None, view.present_objects(), view.room
        )
    except (GroundingError, UnknownNameError) as err:
        log.info("re-grounding after discovering %s selects nothing: %s", added, err)
        return None
    new = [s for s in spec.surface_ids if object_of(s) in added and s not in targets]
    targets.extend(new)
    log.info("discovered %s: %d requested surface(s) to add", added, len(new))
    return Trigger.OBJECT_ADDED if new else None


def judge_look(
    u: DisinfectionEnv,
    oid: str,
    believed: dict[str, tuple[float, float, float] | None],
    events: list[dict[str, Any]],
    verified: set[str],
    info: dict[str, Any],
) -> Trigger | None:
    """What a PERCEIVE while waiting found: the object moved or gone, or another event."""
    return after_perceive(u, oid, believed, info, events, once=True) or trigger_of(info, verified)


def trigger_of(info: dict[str, Any], verified: set[str]) -> Trigger | None:
    """The first event of a step that can make the agent re-plan."""
    trigger: Trigger | None = None
    for e in info["events"]:
        kind = e.get("kind")
        if kind == "object_moved":
            # Moved during the episode: look again before going there.
            verified.discard(str(e.get("object_id") or target_object(e.get("target"))))
            if e.get("source") == "fsm":  # it moved under the robot's current subtask
                trigger = trigger or Trigger.OBJECT_MOVED
        elif kind in _EVENT_TRIGGERS:
            trigger = trigger or _EVENT_TRIGGERS[kind]
    if trigger is None and any(v["rule"] == "dwell_meets_dose" for v in info["violations"]):
        trigger = Trigger.SWEEP_INFEASIBLE
    return trigger


def remaining_surfaces(
    info: dict[str, Any], targets: Sequence[str], completed: Set[str]
) -> list[str]:
    """The ``targets`` not yet disinfected: a surface the env's dose integrator tracks (with a
    prior map the believed surfaces are the true ones) by its dose; a measured one (the
    perception scenarios), which no integrator tracks, by the agent's own record: it is done when
    a sweep of it ran to its end (``completed``; the executor doses a sweep by its exact dwell,
    so on the measured geometry that is Φ_target)."""
    dose = info["dose_map"]
    return [s for s in targets if not (dose[s]["disinfected"] if s in dose else s in completed)]


def target_object(target: object) -> str | None:
    return None if target is None else object_of(str(target))
