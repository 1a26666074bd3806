"""Surfaces the closed loop cannot plan: whom to look at first, and saying when it gives up.

A re-plan on the believed map can find no feasible sweep for a surface whose object is where
the robot saw it, because a *neighbour* the map still holds blocks the lamp: one removed or moved
since the map was made (E2, scene seed 2: ``chair_03`` moved beside the removed ``table_01``;
its seat and left armrest had no lamp pose on the believed map, the re-plan left them out and
the loop ended with them undone and no word). :func:`look_around` names the objects to PERCEIVE
before giving up on such surfaces; :func:`given_up_events` reports the requested surfaces the
loop never swept, with why, so none vanishes silently.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Collection, Mapping, Sequence
from typing import Any

import numpy as np

from gat_sim.execution_config import ExecutorConfig
from gat_sim.knowledge import KnowledgeView
from gat_sim.robot import LIMITS
from gat_sim.tasks import object_of

__all__ = ["given_up_events", "look_around", "working_reach_m"]


def working_reach_m(config: ExecutorConfig) -> float:
    """How far from a surface's centre the robot's body and arm can be while it sweeps it [m]:
    the largest lamp stand-off plus the base-to-lamp reach plus the base's footprint radius."""
    return max(config.sweep.standoffs_m) + config.approach_reach_m + LIMITS.footprint_radius_m


def look_around(
    view: KnowledgeView, surface_ids: Sequence[str], reach_m: float, skip: Collection[str] = ()
) -> list[str]:
    """The present objects of ``view`` to PERCEIVE before giving up on ``surface_ids`` (no
    feasible sweep on the believed map), none of ``skip``: each surface's own object, then the
    neighbours whose believed footprint comes within ``reach_m`` [m] of a surface's centre
    (:func:`working_reach_m`), nearest first."""
    by_id = {o.id: o for o in view.present_objects()}
    near: dict[str, float] = {}
    for sid in surface_ids:
        oid = object_of(sid)
        centres = (
            [s.center[:2] for s in by_id[oid].surfaces() if s.id == sid] if oid in by_id else []
        )
        if not centres:
            continue
        near[oid] = -math.inf
        xy = np.asarray(centres[0], dtype=float)
        for other, inst in by_id.items():
            if other == oid:
                continue
            d = min(float(f.signed_distance(xy)) for f in inst.footprints())
            if d < reach_m:
                near[other] = min(near.get(other, math.inf), d)
    return [o for o in sorted(near, key=near.__getitem__) if o not in skip]


def given_up_events(
    remaining: Sequence[str],
    swept: Collection[str],
    present: Callable[[str], bool],
    unplannable: Mapping[str, str],
    *,
    ended: bool,
    t_s: float,
) -> list[dict[str, Any]]:
    """A ``surface_given_up`` event (``{"kind", "t_s", "object", "surface", "reason"}``) for each
    of ``remaining`` (requested, below the dose) whose object is ``present`` and that no
    DISINFECT was sent for (not in ``swept``): the reason the last plan gave for leaving it out
    (``unplannable``), else that the episode ``ended`` first or that no plan reached it."""
    out = []
    for sid in remaining:
        if sid in swept or not present(object_of(sid)):
            continue
        why = unplannable.get(sid) or (
            "the episode ended before it was reached" if ended else "no plan reached it"
        )
        out.append(
            {
                "kind": "surface_given_up",
                "t_s": round(t_s, 3),
                "object": object_of(sid),
                "surface": sid,
                "reason": why,
            }
        )
    return out
