"""Perception judged against the truth: object recall and precision, per-surface plane errors.

For benchmarks and tests (and the env's perception summary); the pipeline never reads this.

- **Objects**: a confirmed track is a true positive when its ground-truth id (the majority of
  its detections' instance) is a true object not already matched by an earlier track; every other
  confirmed track (a false positive from clutter, a duplicate) lowers precision. Recall is the
  fraction of the true objects matched.
- **Surfaces**: the true semantic surfaces of each matched object are paired with its measured
  planes by a linear assignment on the centroid distance [m], pairs with normals more than
  ``max_angle_deg`` apart (signed: the underside of a shelf is not its top) or centroids more than ``max_centroid_m`` apart excluded; an unpaired
  true surface is *not fitted*. Per pair: the normal error [deg], the centroid error [m] (the
  distance between the shapes' centres), and the area IoU of the measured shape projected into
  the true surface's plane (rasterised at ``iou_cell_m``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import cv2
import numpy as np
from scipy.optimize import linear_sum_assignment

from gat_sim.catalog import ObjectInstance
from gat_sim.perception.perceiver import PerceivedObject
from gat_sim.perception.planes import MeasuredPlane
from gat_sim.surfaces import SemanticSurface, shape_polygon

__all__ = ["ObjectScore", "SurfaceScore", "area_iou", "score_objects"]


@dataclass(frozen=True)
class SurfaceScore:
    """One true surface against its measured plane (``None`` errors: not fitted)."""

    id: str
    category: str
    fitted: bool
    normal_err_deg: float | None = None
    centroid_err_m: float | None = None
    area_iou: float | None = None
    name_ok: bool | None = None
    #: Measured area over true area [-] (below 1: the fitted shape is smaller).
    area_ratio: float | None = None

    def to_json(self) -> dict[str, object]:
        def r(v: float | None) -> float | None:
            return None if v is None else round(v, 6)

        return {
            "id": self.id,
            "category": self.category,
            "fitted": self.fitted,
            "normal_err_deg": r(self.normal_err_deg),
            "centroid_err_m": r(self.centroid_err_m),
            "area_iou": r(self.area_iou),
            "name_ok": self.name_ok,
            "area_ratio": r(self.area_ratio),
        }


@dataclass(frozen=True)
class ObjectScore:
    """Objects found: true positives, false positives, misses, and the surfaces."""

    true_objects: int
    detected: int
    true_positives: int
    missed: tuple[str, ...]
    surfaces: tuple[SurfaceScore, ...]

    @property
    def recall(self) -> float:
        return self.true_positives / self.true_objects if self.true_objects else 1.0

    @property
    def precision(self) -> float:
        return self.true_positives / self.detected if self.detected else 1.0


def area_iou(true: SemanticSurface, plane: MeasuredPlane, cell_m: float = 0.005) -> float:
    """IoU of the measured shape, projected into the true surface's plane, and the true shape."""
    tp = shape_polygon(true, true.center)
    mp = shape_polygon(plane, plane.center)
    to2d = np.stack([true.u_axis, true.v_axis], axis=1)
    a = (tp - true.center) @ to2d
    b = (mp - true.center) @ to2d
    lo = np.minimum(a.min(axis=0), b.min(axis=0))
    hi = np.maximum(a.max(axis=0), b.max(axis=0))
    size = np.ceil((hi - lo) / cell_m).astype(int) + 2
    ga = np.zeros((size[1], size[0]), np.uint8)
    gb = np.zeros_like(ga)
    cv2.fillPoly(ga, [np.round((a - lo) / cell_m).astype(np.int32)], 1)
    cv2.fillPoly(gb, [np.round((b - lo) / cell_m).astype(np.int32)], 1)
    union = np.count_nonzero(ga | gb)
    return float(np.count_nonzero(ga & gb) / union) if union else 0.0


def score_objects(
    truth: Sequence[ObjectInstance],
    perceived: Sequence[PerceivedObject],
    *,
    max_angle_deg: float = 30.0,
    max_centroid_m: float = 0.25,
) -> ObjectScore:
    """Score perceived objects against the true ones (see the module docstring)."""
    by_id = {o.id: o for o in truth}
    matched: dict[str, PerceivedObject] = {}
    for p in perceived:
        if p.truth_id in by_id and p.truth_id not in matched:
            matched[p.truth_id] = p
    surfaces: list[SurfaceScore] = []
    for o in truth:
        found = matched.get(o.id)
        true_s = o.surfaces()
        if found is None:
            surfaces += [SurfaceScore(s.id, o.category.value, False) for s in true_s]
            continue
        p = found
        cost = np.full((len(true_s), max(len(p.planes), 1)), 1e6)
        for i, s in enumerate(true_s):
            for j, q in enumerate(p.planes):
                # Signed: a plane seen from the wrong side (a shelf's underside) is no match.
                ang = math.degrees(math.acos(float(np.clip(s.normal @ q.normal, -1.0, 1.0))))
                dist = float(np.linalg.norm(s.center - q.center))
                if ang <= max_angle_deg and dist <= max_centroid_m:
                    cost[i, j] = dist
        rows, cols = linear_sum_assignment(cost)
        pair = {int(r): int(c) for r, c in zip(rows, cols, strict=True) if cost[r, c] < 1e6}
        for i, s in enumerate(true_s):
            if i not in pair:
                surfaces.append(SurfaceScore(s.id, o.category.value, False))
                continue
            q = p.planes[pair[i]]
            ang = math.degrees(math.acos(float(np.clip(s.normal @ q.normal, -1.0, 1.0))))
            surfaces.append(
                SurfaceScore(
                    s.id,
                    o.category.value,
                    True,
                    ang,
                    float(np.linalg.norm(s.center - q.center)),
                    area_iou(s, q),
                    p.names[pair[i]] == s.part,
                    q.area_m2 / s.area_m2,
                )
            )
    return ObjectScore(
        true_objects=len(truth),
        detected=len(perceived),
        true_positives=len(matched),
        missed=tuple(o.id for o in truth if o.id not in matched),
        surfaces=tuple(surfaces),
    )
