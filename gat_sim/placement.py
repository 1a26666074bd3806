"""Object placement under the clearance rules: the rejection sampler the scene sampler uses.

See :mod:`gat_sim.scene` for the rules (robot clearance between objects and from the walls,
objects against walls, the door's keep-out zone) and the category and usage assumptions.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from gat_sim.catalog import Category, ObjectGeometry, UsageHistory
from gat_sim.errors import SamplingError
from gat_sim.footprints import Pose2D, Rect, obb_gap_ok, obb_overlap
from gat_sim.robot import LIMITS
from gat_sim.room import Room
from gat_sim.streams import Stream, stream_rng

__all__ = [
    "AGAINST_WALL_PROBABILITY",
    "CATEGORY_WEIGHTS",
    "CLEARANCE_M",
    "MAX_ATTEMPTS_PER_OBJECT",
    "MAX_LAYOUTS",
    "USAGE_MEAN_PER_DAY",
    "ObjectIds",
    "Placer",
    "draw_categories",
    "draw_usage",
    "place_layout",
]

#: Minimum gap between object footprints, and between free-standing objects and walls [m]:
#: the robot's footprint diameter (2 × 0.30 m) plus 0.14 m margin.
CLEARANCE_M = 2 * LIMITS.footprint_radius_m + 0.14
#: Pose proposals per object before :class:`~gat_sim.errors.SamplingError`.
MAX_ATTEMPTS_PER_OBJECT = 200
#: Whole layouts tried (each from a fresh sub-stream) before giving up.
MAX_LAYOUTS = 20
#: Probability that an object stands with its back against a wall (assumption: racks mostly do,
#: in care-home training rooms chairs and devices often line the walls too).
AGAINST_WALL_PROBABILITY: dict[Category, float] = {
    Category.CHAIR: 0.4,
    Category.TABLE: 0.3,
    Category.RACK: 0.8,
    Category.HAND_TRAINER: 0.3,
    Category.LEG_TRAINER: 0.3,
}
WALL_GAP_M = 0.02  # gap between a wall and the back of an object standing against it [m]
#: Relative frequency of categories beyond the first of each (assumption: chairs dominate).
CATEGORY_WEIGHTS: dict[Category, float] = {
    Category.CHAIR: 0.4,
    Category.TABLE: 0.15,
    Category.RACK: 0.15,
    Category.HAND_TRAINER: 0.15,
    Category.LEG_TRAINER: 0.15,
}
#: Mean uses per day by category (assumption; the paper gives no usage data).
USAGE_MEAN_PER_DAY: dict[Category, float] = {
    Category.CHAIR: 6.0,
    Category.TABLE: 4.0,
    Category.RACK: 1.5,
    Category.HAND_TRAINER: 3.0,
    Category.LEG_TRAINER: 3.0,
}
#: Placement order: large objects first, which makes packing succeed more often.
_PLACE_ORDER = (
    Category.TABLE,
    Category.LEG_TRAINER,
    Category.RACK,
    Category.HAND_TRAINER,
    Category.CHAIR,
)


def _obb(
    geom: ObjectGeometry, pose: Pose2D
) -> tuple[tuple[float, float], tuple[float, float], float]:
    c = pose.transform(np.array(geom.bbox_center))
    return (float(c[0]), float(c[1])), geom.bbox_half, pose.yaw


def _rect_inside(corners: np.ndarray, rect: Rect) -> bool:
    return bool(
        np.all(corners[:, 0] >= rect.xmin)
        and np.all(corners[:, 0] <= rect.xmax)
        and np.all(corners[:, 1] >= rect.ymin)
        and np.all(corners[:, 1] <= rect.ymax)
    )


def _corners(
    geom: ObjectGeometry, pose: Pose2D, grow_front: float, grow_back: float, grow_side: float
) -> np.ndarray:
    cx, cy = geom.bbox_center
    hx, hy = geom.bbox_half
    x0, x1 = cx - hx - grow_back, cx + hx + grow_front
    y0, y1 = cy - hy - grow_side, cy + hy + grow_side
    return pose.transform(np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]]))


class Placer:
    """Rejection sampler of object poses under the clearance rules (capped attempts)."""

    def __init__(self, room: Room, rng: np.random.Generator) -> None:
        self.room = room
        self.rng = rng
        self.placed: dict[str, tuple[tuple[float, float], tuple[float, float], float]] = {}
        ko = room.door_keepout
        self.keepout = (ko.center, (ko.width / 2, ko.depth / 2), 0.0)

    def free(
        self, geom: ObjectGeometry, pose: Pose2D, against_wall: bool, ignore: str = ""
    ) -> bool:
        interior = self.room.training_room
        if against_wall:
            corners = _corners(geom, pose, CLEARANCE_M, 0.0, CLEARANCE_M)
        else:
            corners = _corners(geom, pose, CLEARANCE_M, CLEARANCE_M, CLEARANCE_M)
        if not _rect_inside(corners, interior):
            return False
        c, h, yaw = _obb(geom, pose)
        kc, kh, kyaw = self.keepout
        if obb_overlap(c, (h[0] + 0.05, h[1] + 0.05), yaw, kc, kh, kyaw):
            return False
        for oid, (oc, oh, oyaw) in self.placed.items():
            if oid != ignore and not obb_gap_ok(c, h, yaw, oc, oh, oyaw, CLEARANCE_M):
                return False
        return True

    def propose(self, geom: ObjectGeometry) -> tuple[Pose2D, bool]:
        rng = self.rng
        interior = self.room.training_room
        if rng.random() < AGAINST_WALL_PROBABILITY[Category(geom.category)]:
            # Back against a wall, front into the room; racks not under the south windows.
            walls = 3 if geom.category is Category.RACK else 4
            wall = int(rng.integers(walls))
            depth = geom.bbox_half[0] - geom.bbox_center[0] + WALL_GAP_M
            if wall == 0:
                y = float(rng.uniform(interior.ymin, interior.ymax))
                return Pose2D(interior.xmin + depth, y, 0.0), True
            if wall == 1:
                x = float(rng.uniform(interior.xmin, interior.xmax))
                return Pose2D(x, interior.ymax - depth, -math.pi / 2), True
            if wall == 2:
                y = float(rng.uniform(interior.ymin, interior.ymax))
                return Pose2D(interior.xmax - depth, y, math.pi), True
            x = float(rng.uniform(interior.xmin, interior.xmax))
            return Pose2D(x, interior.ymin + depth, math.pi / 2), True
        x = float(rng.uniform(interior.xmin, interior.xmax))
        y = float(rng.uniform(interior.ymin, interior.ymax))
        yaw = float(rng.uniform(-math.pi, math.pi))
        return Pose2D(x, y, yaw), False

    def place(self, oid: str, geom: ObjectGeometry, ignore: str = "") -> Pose2D:
        for _ in range(MAX_ATTEMPTS_PER_OBJECT):
            pose, wall = self.propose(geom)
            if self.free(geom, pose, wall, ignore):
                self.placed.pop(ignore, None)
                self.placed[oid] = _obb(geom, pose)
                return pose
        raise SamplingError(
            f"could not place {oid} ({geom.category.value}/{geom.variant}) after "
            f"{MAX_ATTEMPTS_PER_OBJECT} attempts with {len(self.placed)} objects placed; "
            f"ask for fewer objects"
        )

    def add(self, oid: str, geom: ObjectGeometry, pose: Pose2D) -> None:
        self.placed[oid] = _obb(geom, pose)


def place_layout(
    room: Room, seed: int, kinds: Sequence[tuple[str, ObjectGeometry]]
) -> tuple[Placer, dict[str, Pose2D]]:
    """Place the objects in order; on failure restart the whole layout (capped)."""
    last: SamplingError | None = None
    for attempt in range(MAX_LAYOUTS):
        placer = Placer(room, stream_rng(seed, Stream.OBJECTS, 1, attempt))
        try:
            poses = {oid: placer.place(oid, geom) for oid, geom in kinds}
        except SamplingError as err:
            last = err
            continue
        return placer, poses
    raise SamplingError(f"no layout found in {MAX_LAYOUTS} tries; last failure: {last}")


def draw_usage(category: Category, rng: np.random.Generator, days: int) -> UsageHistory:
    rate = USAGE_MEAN_PER_DAY[category] * float(rng.lognormal(0.0, 0.5))
    counts = tuple(int(c) for c in rng.poisson(rate, size=days))
    return UsageHistory(rate_per_day=rate, counts=counts)


def draw_categories(n: int, rng: np.random.Generator) -> list[Category]:
    cats = list(Category)
    chosen = list(cats) if n >= len(cats) else []
    weights = np.array([CATEGORY_WEIGHTS[c] for c in cats])
    extra = rng.choice(len(cats), size=n - len(chosen), p=weights / weights.sum())
    chosen += [cats[int(i)] for i in extra]
    return sorted(chosen, key=_PLACE_ORDER.index)


class ObjectIds:
    def __init__(self) -> None:
        self.counts: dict[Category, int] = {}

    def next(self, cat: Category) -> str:
        k = self.counts.get(cat, 0)
        self.counts[cat] = k + 1
        return f"{cat.value}_{k:02d}"
