"""Candidates for objects the map lacks, from the LiDAR (the with-prior scenario).

The people tracker (:class:`gat_sim.people_tracking.PeopleTracker`) keeps every person-sized
cluster of returns that lies off the believed map, and separates those that move (people) from
those that stay (:meth:`gat_sim.people_tracking.Track.walking`). A cluster that stays, has been
seen on several scans, and still lies off the believed map as it is now (the tracker's static map
follows the knowledge view: a PERCEIVE that found a known object at a new pose makes its returns
part of the map) is an obstacle the map lacks: an object added since the map was made, or a
person standing still. :func:`unmapped_candidates` lists them; the closed loop reports each once
(an ``unmapped_obstacle`` event with its position).

This is a small, replaceable stage: the vision pipeline (:mod:`gat_sim.perception`, wired into
PERCEIVE for the no-prior and zero-shot scenarios) is what turns a candidate into a known object;
until a PERCEIVE of a region adds objects to the knowledge view, a candidate is reported, not
planned on.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from gat_sim.people_tracking import PeopleTracker

__all__ = ["MIN_SCANS", "SAME_CANDIDATE_M", "new_candidates", "unmapped_candidates"]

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
