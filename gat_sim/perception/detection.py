"""Detection and instance segmentation: the stand-in for YOLOv10 + SAM, with an error model.

The paper's robot detects objects with YOLOv10 and segments them with SAM (Sec. III-A). Here the
masks come from MuJoCo's segmentation render (geom id per pixel, mapped to the object instance
whose body owns the geom), and a seeded error model decides what the detector *reports*:

- **detection probability** falls with the visible size and the distance:
  ``p = p_max / (1 + (f50 / f)^k) * distance_factor``, ``f`` the mask's fraction of the image,
  ``distance_factor = exp(-(d - d_full) / d_decay)`` beyond ``d_full`` (1 below). The defaults
  ``f50 = 0.25 %`` of the image and ``k = 2`` put the 50 % point at the size of a COCO "small"
  object (< 32^2 px of a 640^2 input), where one-stage detectors' small-object AP is about half
  their large-object AP (YOLOv10 paper's COCO AP_S vs AP_L); ``p_max = 0.97`` stands for the
  misses of large, clear objects; ``d_full = 3 m`` and ``d_decay = 1.5 m``: assumptions (the
  depth camera ends at 4 m anyway). Size is a *fraction* of the image, so a test rendering at
  56 x 43 px sees the same probabilities as the native 224 x 172.
- **misses**: a visible object that fails its draw is not reported in this frame.
- **label confusion** between visually similar categories (:data:`SIMILAR`): with probability
  ``p_confuse`` (default 3 %, an assumption) the label is a similar category's name.
- **false positives from clutter**: per frame a Poisson number (mean ``fp_rate_per_frame``,
  default 0.05, an assumption) of detections on a non-object geom in view (a wall, the floor, room
  furniture), labelled with a random category name of the vocabulary.

The masks are rendered from the depth camera itself: a real system detects in the lamp-head RGB
image (12 cm beside it) and registers the masks to the depth image; here that registration is
perfect, and mask errors (SAM's boundary bleeding) are not modelled. Masks smaller than
``min_mask_px`` are never reported (SAM's small-region filter). The detector
reports a category *name* (an open vocabulary: any string, including categories the planner has
no template for). :attr:`Detection.truth_id` is the simulator's ground truth, kept for
evaluation (benchmarks, tests) only; planner-facing results drop it.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field

import mujoco
import numpy as np

from gat_sim.errors import InvalidArgumentError
from gat_sim.perception.sensing import DepthFrame

__all__ = ["SIMILAR", "Detection", "Detector", "DetectorConfig"]

#: Category names a detector may confuse with one another (similar shapes at a glance).
SIMILAR: dict[str, tuple[str, ...]] = {
    "chair": ("leg_trainer", "wheelchair"),
    "leg_trainer": ("chair",),
    "table": ("hand_trainer", "bedside_cabinet"),
    "hand_trainer": ("table",),
    "rack": ("bedside_cabinet",),
    "bedside_cabinet": ("rack", "table"),
    "walker": ("wheelchair",),
    "wheelchair": ("walker", "chair"),
}


@dataclass(frozen=True)
class DetectorConfig:
    """Parameters of the detector's error model (sources in the module docstring).

    Attributes:
        p_max: Detection probability of a large, near object [-].
        f50: Mask fraction of the image at which the probability is half of ``p_max`` [-].
        k: Steepness of the size dependence [-].
        d_full_m: Distance up to which distance does not lower the probability [m].
        d_decay_m: Decay length of the probability beyond ``d_full_m`` [m].
        p_confuse: Probability of reporting a similar category's name [-].
        fp_rate_per_frame: Mean number of false positives per frame [-].
        min_mask_px: Masks with fewer pixels are never reported [px].
    """

    p_max: float = 0.97
    f50: float = 0.0025
    k: float = 2.0
    d_full_m: float = 3.0
    d_decay_m: float = 1.5
    p_confuse: float = 0.03
    fp_rate_per_frame: float = 0.05
    min_mask_px: int = 4

    def __post_init__(self) -> None:
        for name in ("p_max", "p_confuse"):
            v = getattr(self, name)
            if not 0 <= v <= 1:
                raise InvalidArgumentError(f"{name} must be in [0, 1], got {v}")
        for name in ("f50", "k", "d_full_m", "d_decay_m"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise InvalidArgumentError(f"{name} must be > 0, got {v}")
        if not (math.isfinite(self.fp_rate_per_frame) and self.fp_rate_per_frame >= 0):
            raise InvalidArgumentError(
                f"fp_rate_per_frame must be >= 0, got {self.fp_rate_per_frame}"
            )
        if self.min_mask_px < 1:
            raise InvalidArgumentError(f"min_mask_px must be >= 1, got {self.min_mask_px}")

    def probability(self, fraction: float, distance_m: float) -> float:
        """Detection probability of a mask covering ``fraction`` of the image at ``distance_m``."""
        if fraction <= 0:
            return 0.0
        size = self.p_max / (1.0 + (self.f50 / fraction) ** self.k)
        excess = max(0.0, distance_m - self.d_full_m)
        return float(size * math.exp(-excess / self.d_decay_m))


@dataclass(frozen=True, eq=False)
class Detection:
    """One reported object in one frame.

    Attributes:
        label: Category name (open vocabulary).
        score: The detection probability the error model drew against [-].
        mask: Pixels of the instance, bool, shape (height, width).
        truth_id: The object instance the mask came from (ground truth, for evaluation only);
            ``None`` for a false positive.
    """

    label: str
    score: float
    mask: np.ndarray
    truth_id: str | None = field(default=None, repr=False)


class Detector:
    """Detects and segments objects in depth frames through the error model.

    Args:
        model: The compiled scene.
        labels: True category name per object id (the objects are the bodies of those names).
        rng: Generator of the error model's draws (:data:`gat_sim.streams.Stream.DETECTOR`).
        config: Error model parameters.
        robot_root: Name of the robot's root body, whose geoms are never detections.
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        labels: Mapping[str, str],
        rng: np.random.Generator,
        config: DetectorConfig | None = None,
        *,
        robot_root: str = "base",
    ) -> None:
        self.config = config if config is not None else DetectorConfig()
        self._rng = rng
        self.object_ids = tuple(sorted(labels))
        self.labels = dict(labels)
        body_obj = np.full(model.nbody, -1, dtype=np.int64)
        for k, oid in enumerate(self.object_ids):
            body_obj[model.body(oid).id] = k
        #: Object index per geom id (-1: not an object), shifted by one so that -1 (no geom) maps.
        self._geom_obj = np.concatenate([[-1], body_obj[model.geom_bodyid]])
        robot = model.body(robot_root).id
        root = model.body_rootid[model.geom_bodyid]
        clutter = (root != robot) & (body_obj[model.geom_bodyid] < 0)
        self._geom_clutter = np.concatenate([[False], clutter])
        self.vocabulary = tuple(sorted(set(self.labels.values()) | set(SIMILAR)))

    def instances(self, frame: DepthFrame) -> np.ndarray:
        """Object index per pixel (into :attr:`object_ids`), -1 for none (the true masks)."""
        return self._geom_obj[frame.segmentation + 1]

    def detect(self, frame: DepthFrame) -> list[Detection]:
        """The detections the error model reports for ``frame``."""
        cfg = self.config
        rng = self._rng
        inst = self.instances(frame)
        n_px = inst.size
        out: list[Detection] = []
        counts = np.bincount(inst.ravel() + 1, minlength=len(self.object_ids) + 1)[1:]
        for k in np.flatnonzero(counts >= cfg.min_mask_px):
            mask = inst == k
            depth = frame.depth_m[mask]
            depth = depth[np.isfinite(depth)]
            distance = float(np.median(depth)) if depth.size else math.inf
            p = cfg.probability(counts[k] / n_px, distance)
            if rng.random() >= p:
                continue
            oid = self.object_ids[k]
            label = self.labels[oid]
            similar = SIMILAR.get(label, ())
            if similar and rng.random() < cfg.p_confuse:
                label = similar[int(rng.integers(len(similar)))]
            out.append(Detection(label, p, mask, oid))
        for _ in range(int(rng.poisson(cfg.fp_rate_per_frame))):
            clutter = self._geom_clutter[frame.segmentation + 1]
            if clutter.sum() < cfg.min_mask_px:
                break
            rows, cols = np.nonzero(clutter)
            pick = int(rng.integers(len(rows)))
            mask = frame.segmentation == frame.segmentation[rows[pick], cols[pick]]
            label = self.vocabulary[int(rng.integers(len(self.vocabulary)))]
            out.append(Detection(label, 0.0, mask, None))
        return out
