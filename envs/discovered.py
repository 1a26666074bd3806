"""The env's side of discovering objects the prior map lacks (the ``with_prior`` scenario).

The agent finds a candidate from the LiDAR (a static cluster off the believed map:
:mod:`experiments.discovery`) and hands its position to :func:`add_candidate`, which makes it a
candidate region of the knowledge view (:meth:`gat_sim.knowledge.KnowledgeView.with_regions`,
ids ``region_<kk>``) and a slot of the target table, so that ``PERCEIVE region_<kk>`` is an
action. :func:`absorb_discovery` runs after that PERCEIVE: as the with-prior PERCEIVE of a known
object does (:mod:`gat_sim.knowledge`'s ground-truth stand-in), it reveals the true object whose
footprint the candidate falls in, with its true pose, when the knowledge view lacks it. The view
gains it (:meth:`~gat_sim.knowledge.KnowledgeView.with_perceived`, source ``"perceived"``, no
usage history: the planner never had one), the target table its id and surfaces
(:func:`envs.perceived.grow_table`), and the requested surfaces of it (the evaluator's request
named them from the start: :class:`envs.ledger.RequestedSurfaces`) become visible to the planner
(``knowledge.requested`` and the observation's mask). Reported events: ``object_added`` (with
``object_id``), or ``candidate_dropped`` with the reason (no object there, or an object the view
already has).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from typing import Any

import numpy as np

from envs.episode import Episode
from envs.perceived import grow_table
from gat_sim.catalog import ObjectInstance, UsageHistory
from gat_sim.errors import InvalidArgumentError
from gat_sim.knowledge import PERCEPTION_SCENARIOS
from gat_sim.people_tracking import TrackerConfig
from gat_sim.perception.viewpoints import Region

__all__ = ["CANDIDATE_HALF_M", "CANDIDATE_TOP_M", "absorb_discovery", "add_candidate", "explains"]

#: Half size of a candidate region [m]: half the largest cluster the tracker keeps
#: (:attr:`gat_sim.people_tracking.TrackerConfig.max_extent_m`, 0.9 m).
CANDIDATE_HALF_M = TrackerConfig().max_extent_m / 2.0
#: Top of a candidate region [m]: the highest LiDAR return the tracker keeps
#: (:attr:`gat_sim.people_tracking.TrackerConfig.max_z_m`).
CANDIDATE_TOP_M = TrackerConfig().max_z_m


def add_candidate(ep: Episode, xy: Sequence[float] | np.ndarray) -> str:
    """Make the candidate at ``xy`` (x, y) [m] a region to PERCEIVE; its id.

    Raises:
        InvalidArgumentError: outside ``with_prior`` (the perception scenarios find their own
            regions), or ``xy`` is not two finite numbers.
    """
    if ep.scenario in PERCEPTION_SCENARIOS:
        raise InvalidArgumentError(
            f"candidates of objects the map lacks are for the with_prior scenario, not "
            f"{ep.scenario.value!r} (its perception explores the room itself)"
        )
    p = np.asarray(xy, dtype=float)
    if p.shape != (2,) or not np.all(np.isfinite(p)):
        raise InvalidArgumentError(f"a candidate position is (x, y) [m], got {xy!r}")
    region = Region((float(p[0]), float(p[1])), (CANDIDATE_HALF_M,) * 2, 0.0, CANDIDATE_TOP_M)
    ep.knowledge = ep.knowledge.with_regions((*ep.knowledge.regions, region))
    rid = ep.knowledge.region_ids[-1]
    grow_table(ep, [rid])
    return rid


def explains(objects: Sequence[ObjectInstance], xy: Sequence[float]) -> ObjectInstance | None:
    """The object whose footprint is nearest to ``xy`` [m], when ``xy`` lies in it or within
    :data:`CANDIDATE_HALF_M` of it (a cluster's centre lies on or inside the faces the LiDAR
    saw); None when no object is that close."""
    best: tuple[float, ObjectInstance] | None = None
    point = np.asarray(xy, dtype=float)[None, :]
    for o in objects:
        d = min(float(f.signed_distance(point)[0]) for f in o.footprints())
        if d <= CANDIDATE_HALF_M and (best is None or d < best[0]):
            best = (d, o)
    return None if best is None else best[1]


def absorb_discovery(ep: Episode, region_id: str, events: list[dict[str, Any]]) -> None:
    """After ``PERCEIVE region_id`` in ``with_prior``: the knowledge, table and request of the
    object found there, or the candidate dropped (module docstring); ``events`` appended to."""
    view, t = ep.knowledge, ep.executor.time_s
    xy = view.region(region_id).center_xy
    found = explains(ep.scene.objects_at(t), xy)
    base = {"source": "env", "time_s": t, "region": region_id, "xy": [round(v, 3) for v in xy]}
    if found is None:
        reason = (
            f"no object of the room within {CANDIDATE_HALF_M} m of the candidate (a person "
            "standing still, or clutter)"
        )
        events.append({"kind": "candidate_dropped", "object_id": None, "reason": reason, **base})
        return
    if found.id in view.object_ids and not view.object(found.id).absent:
        reason = f"the returns are of {found.id}, which the map has (where it is now: PERCEIVE it)"
        events.append(
            {"kind": "candidate_dropped", "object_id": found.id, "reason": reason, **base}
        )
        return
    # Perception gives the object and its pose; the planner has no usage history of it.
    seen = ObjectInstance(found.id, found.geometry, found.pose, UsageHistory(0.0, ()))
    ep.knowledge = view.with_perceived([seen], t, replace_earlier=False)
    grow_table(ep, [seen.id, *(s.id for s in seen.surfaces())])
    request = ep.ledger.request.with_mask(ep.table)
    ep.ledger.request = request
    ep.knowledge = dataclasses.replace(ep.knowledge, requested=request.visible(ep.table))
    events.append({"kind": "object_added", "object_id": found.id, **base})
