"""Candidates for objects the map lacks, from the LiDAR (the with-prior scenario).

The people tracker (:class:`gat_sim.people_tracking.PeopleTracker`) keeps every person-sized
cluster of returns that lies off the believed map, and separates those that move (people) from
those that stay (:meth:`gat_sim.people_tracking.Track.walking`). A cluster that stays, has been
seen on several scans, and still lies off the believed map as it is now (the tracker's static map
follows the knowledge view: a PERCEIVE that found a known object at a new pose makes its returns
part of the map) is an obstacle the map lacks: an object added since the map was made, or a
person standing still. :func:`unmapped_candidates` lists them; the closed loop reports each once
(an ``unmapped_obstacle`` event with its position).

A policy that re-plans on :attr:`planners.policies.Trigger.OBJECT_ADDED` then PERCEIVEs the
candidate (from where the robot stands: the tracker only sees what the robot's route passes) as
a candidate region (:func:`envs.discovered.add_candidate`); the with-prior PERCEIVE reveals the
object the map lacks there (``object_added``) or drops the candidate with the reason
(``candidate_dropped``), and the loop re-grounds the instruction on the grown knowledge view
and re-plans with the new object's surfaces (:mod:`experiments.closed_loop`).

The evaluator's request (:func:`added_requested`): in ``with_prior`` the episode is judged on the
instruction grounded on what the planner knew at the start, plus the surfaces the instruction
covers (grounded on the true scene) of the objects the prior map lacks. A method that never
discovers an added object the instruction covers is judged on it too, and fails.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from gat_sim.errors import UnknownNameError
from gat_sim.people_tracking import PeopleTracker
from gat_sim.tasks import object_of
from planners.grounding.errors import GroundingError

if TYPE_CHECKING:
    from envs.disinfection import DisinfectionEnv

__all__ = [
    "MIN_SCANS",
    "SAME_CANDIDATE_M",
    "added_requested",
    "new_candidates",
    "unmapped_candidates",
]

#: Fewest scans a static cluster must be seen on to be a candidate (one scan's cluster may be
#: a person's legs caught mid-stride).
MIN_SCANS = 4
#: Candidates closer than this are the same obstacle [m] (the largest person-sized cluster,
#: :attr:`gat_sim.people_tracking.TrackerConfig.max_extent_m`, is 0.9 m across).
SAME_CANDIDATE_M = 0.9


def unmapped_candidates(tracker: PeopleTracker, min_scans: int = MIN_SCANS) -> list[np.ndarray]:
    """Positions (x, y) [m] of the static clusters off the tracker's current static map, seen on
    at least ``min_scans`` scans (module docstring)."""
    cfg = tracker.config
    out = []
    for tr in tracker.tracks:
        if len(tr.history) < min_scans or tr.walking(cfg):
            continue
        xy = np.asarray(tr.xy, dtype=float)
        if float(tracker.static_map.clearance_at(xy[None, :])[0]) > cfg.static_margin_m:
            out.append(xy)
    return out


def new_candidates(
    found: Sequence[np.ndarray], known: Sequence[np.ndarray], same_m: float = SAME_CANDIDATE_M
) -> list[np.ndarray]:
    """The candidates of ``found`` farther than ``same_m`` [m] from every ``known`` one and from
    each other (first kept)."""
    kept: list[np.ndarray] = []
    for c in found:
        if all(float(np.hypot(*(c - k))) >= same_m for k in [*known, *kept]):
            kept.append(c)
    return kept


def added_requested(env: DisinfectionEnv, instruction: str | None) -> list[str]:
    """The evaluator's part of a with-prior request (module docstring): the surface ids the
    instruction covers, grounded on the true scene, of the objects the knowledge view lacks
    (added since the prior map was made); never shown to the planner. Empty when the
    instruction selects nothing on the true scene."""
    from experiments.problems import ground_on_objects

    scene, view = env.scene, env.knowledge
    if scene is None or view is None:
        return []
    lacks = {o.id for o in scene.objects if o.id not in view.object_ids}
    if not lacks:
        return []
    try:
        spec = ground_on_objects(instruction or None, scene.objects, scene.room)
    except (GroundingError, UnknownNameError):
        return []
    return [s for s in spec.surface_ids if object_of(s) in lacks]
