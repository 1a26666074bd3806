"""The env's side of the vision system in the ``no_prior`` and ``zero_shot`` scenarios.

:func:`attach_perception` gives the episode's executor a
:class:`gat_sim.perception.driven.DrivenPerception` as its PERCEIVE hook (again after every
rebuild of the executor, since the perceiver renders the executor's model).
:func:`absorb_perception` runs after a PERCEIVE: the knowledge view takes the exploration's
candidate regions and the perceived objects (:func:`gat_sim.perception.instances.perceived_instance`:
the detector's label, the measured planes as surfaces), the executor plans on those measured
surfaces (:attr:`gat_sim.executor.Executor.measured_surfaces`), and the target table grows by
the new ids (appended, so earlier slots keep their meaning). Each measured surface, grown by
the coverage margin, has its plane as measured as its sweep's fallback
(:attr:`gat_sim.sweep_planning.SweepPlanner.fallback`). An object whose cloud gave no plane
is not in the view (nothing to plan on); :func:`perception_report` lists it with its rejections.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from typing import Any

from envs.actions import ActionCodec
from envs.episode import Episode
from gat_sim.knowledge import PERCEPTION_SCENARIOS
from gat_sim.perception.driven import DrivenPerception
from gat_sim.perception.evaluation import score_objects
from gat_sim.perception.instances import perceived_instance
from gat_sim.perception.perceiver import PerceiverConfig
from gat_sim.tasks import object_of

__all__ = ["absorb_perception", "attach_perception", "grow_table", "perception_report"]


def attach_perception(ep: Episode, config: PerceiverConfig | None = None) -> None:
    """Bind a fresh perception to the episode's executor (perception scenarios only)."""
    if ep.perception is not None:
        ep.perception.close()
        ep.perception = None
    if ep.scenario not in PERCEPTION_SCENARIOS:
        return
    labels = {o.id: o.category.value for o in ep.scene.objects}
    ep.perception = DrivenPerception(ep.executor, labels, config, ep.perception_interest)
    ep.executor.perceive_hook = ep.perception


def absorb_perception(ep: Episode) -> None:
    """The knowledge view, the executor's measured surfaces and the target table after a
    PERCEIVE (see the module docstring)."""
    perception = ep.perception
    if perception is None:
        return
    objects = perception.objects()
    instances = [i for i in (perceived_instance(o) for o in objects) if i is not None]
    # Where no sweep of a surface grown by the coverage margin is feasible, its measured plane.
    measured = [i for i in (perceived_instance(o, margin_m=0.0) for o in objects) if i is not None]
    view = ep.knowledge.with_regions(perception.regions)
    view = view.with_perceived(instances, ep.executor.time_s)
    ep.knowledge = view
    ep.executor.measured_surfaces = {s.id: s for o in instances for s in o.surfaces()}
    ep.executor.sweeps.fallback = {s.id: s for o in measured for s in o.surfaces()}
    ep.executor._approach.clear()  # measured objects' approach poses follow the measurement
    new = list(view.region_ids)
    for o in instances:
        new += [o.id, *(s.id for s in o.surfaces())]
    grow_table(ep, new)


def grow_table(ep: Episode, ids: Sequence[str]) -> None:
    """Append the ``ids`` the episode's target table lacks (earlier slots keep their meaning),
    and rebuild the action codec on the grown table."""
    new = [t for t in dict.fromkeys(ids) if t not in ep.table.ids]
    if new:
        ep.table = dataclasses.replace(ep.table, ids=(*ep.table.ids, *new))
        ep.codec = ActionCodec(ep.table, ep.codec.bounds)


def perception_report(ep: Episode) -> dict[str, Any] | None:
    """The summary's ``perception`` block (evaluation: perceived vs true objects), or None
    outside the perception scenarios.

    ``true_objects``, ``detected`` (confirmed tracks), ``recall`` and ``precision`` (by the
    evaluation's association, :func:`gat_sim.perception.evaluation.score_objects`), ``views``
    (captures), ``views_arm_on_the_way`` (views driven to with the arm folding and rising on the
    way, :mod:`gat_sim.perception.driven`), ``scans`` (exploration LiDAR scans),
    ``perception_time_s`` (simulated time of the PERCEIVEs of the room and regions [s]),
    ``perception_wall_s`` [s], ``not_found`` (true
    objects no track matched), ``no_plane`` (perceived objects without a fitted plane, with the
    reasons), ``unmeasured`` (each requested true surface perception gave no plane for, with
    the reason: its object was never detected, or no fitted plane matches it and why; it stays
    requested, and is judged not disinfected unless the lamp happened to cover it).
    """
    perception = ep.perception
    if perception is None:
        return None
    objects = perception.objects()
    score = score_objects(ep.scene.objects, objects)
    by_truth = {o.truth_id: o for o in objects}
    fitted = {s.id for s in score.surfaces if s.fitted}
    unmeasured = []
    for sid in ep.requested:
        if sid in fitted:
            continue
        found = by_truth.get(object_of(sid))
        if found is None:
            reason = "its object was never detected"
        else:
            why = "; ".join(sorted({f"{r.reason}: {r.detail}" for r in found.rejections})[:3])
            reason = f"no plane of {found.id} matches it" + (f" (rejected: {why})" if why else "")
        unmeasured.append({"id": sid, "reason": reason})
    return {
        "true_objects": score.true_objects,
        "detected": score.detected,
        "recall": score.recall,
        "precision": score.precision,
        "views": perception.views,
        "scans": perception.scans,
        "skipped_views": perception.skipped,
        "views_arm_on_the_way": perception.arm_on_the_way,
        "glanced_regions": perception.perceiver.glanced,
        "regions": len(perception.regions),
        "perception_time_s": perception.time_s,
        "perception_wall_s": perception.wall_s,
        "not_found": list(score.missed),
        "no_plane": [
            {"id": o.id, "reasons": [f"{r.reason}: {r.detail}" for r in o.rejections]}
            for o in objects
            if not o.planes
        ],
        "unmeasured": unmeasured,
        "objects": [
            {"id": o.id, "label": o.label, "planes": len(o.planes), "truth_id": o.truth_id}
            for o in objects
        ],
    }
