"""The object catalog: parametric furniture and training devices with semantic surfaces.

Five categories (the objects of the paper's venue, Sec. III-B: "hand/leg training devices, tables,
chairs, and racks"), each with shape variants. An object is built in its own frame: origin on the
floor at the center of its footprint, z up, **+x is the front** (where a person sits or stands to
use it, and the side a robot approaches from first). :class:`ObjectInstance` poses it in the world
and adds it to an ``mujoco.MjSpec``:

- one **mocap** body named after the object id (``chair_03``), so that the scene's event schedule
  can move it during an episode by writing ``data.mocap_pos`` / ``data.mocap_quat``;
- per part a visual geom ``chair_03/seat`` (group 2, no contacts) and a collision geom
  ``chair_03/seat/collision`` (group 3, collides with the robot only: ``contype=2,
  conaffinity=1``, while the robot uses 1/1, so objects never touch the floor, walls or each
  other).

Semantic surfaces are planar patches on parts (``chair_03/back``: the front face of the back
rest), with outward normals. Curved grips are approximated by the rectangle of their top half
(width = diameter) with an upward normal; this is stated per part below.

Dimensions are typical values, not one product. Sources:
- Chairs: seat height 0.46 m, seat 0.46 × 0.46 m, armrest 0.22 m above the seat. ANSI/HFES
  100-2007 §8 gives seat height 0.38-0.51 m and armrest height 0.18-0.27 m above the seat;
  seating guides for older adults recommend the upper part of the range (≈0.45-0.48 m).
  Back tops of 0.78 / 0.88 / 1.05 m stand for low, mid and high (head-rest) backs.
- Tables: height 0.75 m, 1.2 × 0.8 m and 1.6 × 0.8 m rectangles and a 0.9 m round top
  (Neufert, *Architects' Data*, dining/work tables 0.72-0.76 m high; 0.8 m depth, 0.6 m width
  per place).
- Racks: open steel shelving 0.9 m wide, 0.4 m deep, 1.0 / 1.35 / 1.6 m high with 3 / 4 / 5
  shelves (typical boltless shelving catalogue sizes); the lowest shelf is 0.30 m above the floor
  because health-care storage keeps supplies at least 8-10 in (0.20-0.25 m) off the floor
  (AAMI ST79 storage guidance). Only the top shelf is open from above; the lower ones are seen
  from the front, between the shelves above them.
- Hand training devices: an arm-crank ergometer (column with the crank axle at 1.05 m, within the
  0.8-1.3 m adjustment range typical of upper-body ergometers) and a hand-therapy table (0.78 m
  top with a raised grip bar).
- Leg training devices: a recumbent cycle (1.5 m long, 0.6 m wide, seat 0.55 m high, pedals
  about 0.3 m high) and a seated pedal exerciser (floor unit, pedals at 0.2-0.35 m).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import Enum
from typing import Literal

import mujoco
import numpy as np

from gat_sim.errors import InvalidArgumentError, UnknownNameError
from gat_sim.footprints import Footprint, FootprintKind, Pose2D
from gat_sim.rotations import yaw_to_quat_wxyz
from gat_sim.surfaces import SemanticSurface

__all__ = [
    "CATEGORY_LABELS",
    "SEEN_GROUPS",
    "VARIANTS",
    "Category",
    "DetectedCategory",
    "ObjectGeometry",
    "ObjectInstance",
    "Part",
    "SurfaceDecl",
    "UsageHistory",
    "ZeroShotCategory",
    "make_geometry",
]

#: Collision bits (see module docstring): robot 1/1, objects and walls 2/1, people 0/0.
OBJECT_CONTYPE = 2
OBJECT_CONAFFINITY = 1
VISUAL_GROUP = 2
COLLISION_GROUP = 3
#: Geom groups a ray sees (the LiDAR's beams, the dose's occlusion rays): MuJoCo's default visible
#: groups 0-2, what the cameras render. Every collision geom (group 3) of an object part, a wall,
#: a person and the robot is the twin of a visual geom of the same shape at the same pose
#: (``tests/test_scene.py`` checks sampled rooms), so a ray's first hit over these groups is at
#: its first hit over all four, and casting group 3 too tests each surface twice.
SEEN_GROUPS: tuple[int, ...] = (0, 1, VISUAL_GROUP)


class Category(str, Enum):
    """Object categories of the paper's venue."""

    CHAIR = "chair"
    TABLE = "table"
    RACK = "rack"
    HAND_TRAINER = "hand_trainer"
    LEG_TRAINER = "leg_trainer"


class ZeroShotCategory(str, Enum):
    """Categories the planner never gets templates for (the zero-shot scenario): their geometry
    is in :mod:`gat_sim.catalog_zero_shot`, their surfaces come from plane fitting alone, and
    scenes get them only on request (:func:`gat_sim.catalog_zero_shot.with_zero_shot_objects`)."""

    WALKER = "walker"
    BEDSIDE_CABINET = "bedside_cabinet"


class DetectedCategory(str):
    """A category *name* the detector reported (open vocabulary): the category of a perceived
    object (:mod:`gat_sim.perception.instances`), which may be one the catalog has no template
    for. It behaves as the name itself (``.value`` is the name, as for the enums)."""

    @property
    def value(self) -> str:
        return str(self)


#: Words an instruction may use for each category (for the interaction level's grounding).
CATEGORY_LABELS: dict[Category, tuple[str, ...]] = {
    Category.CHAIR: ("chair", "seat"),
    Category.TABLE: ("table", "desk"),
    Category.RACK: ("rack", "shelf", "shelving"),
    Category.HAND_TRAINER: ("hand training device", "hand trainer", "arm ergometer"),
    Category.LEG_TRAINER: ("leg training device", "leg trainer", "exercise bike", "pedal trainer"),
}

_CHAIR_BACKS = {"low": 0.78, "mid": 0.88, "high": 1.05}  # back-rest top above floor [m]

#: Variants per category.
VARIANTS: dict[Category, tuple[str, ...]] = {
    Category.CHAIR: tuple(
        f"{back}_back{arms}" for back in _CHAIR_BACKS for arms in ("", "_armrests")
    ),
    Category.TABLE: ("rect_120x80", "rect_160x80", "round_90"),
    Category.RACK: ("shelves_3", "shelves_4", "shelves_5"),
    Category.HAND_TRAINER: ("arm_crank", "grip_table"),
    Category.LEG_TRAINER: ("recumbent_bike", "pedal_trainer"),
}

Rgba = tuple[float, float, float, float]
_WOOD: Rgba = (0.62, 0.45, 0.3, 1.0)
_FABRIC: Rgba = (0.25, 0.42, 0.6, 1.0)
_STEEL: Rgba = (0.55, 0.57, 0.6, 1.0)
_DARK: Rgba = (0.15, 0.15, 0.17, 1.0)
_WHITE: Rgba = (0.88, 0.88, 0.86, 1.0)
_RUBBER: Rgba = (0.1, 0.1, 0.1, 1.0)
_GREEN: Rgba = (0.3, 0.6, 0.4, 1.0)


@dataclass(frozen=True)
class Part:
    """One rigid primitive of an object, in the object frame.

    Attributes:
        name: Part name (``seat``, ``leg_0``); the geom is ``<object id>/<name>``.
        shape: ``box`` or ``cylinder``.
        center: Center in the object frame [m].
        size: Box: half sizes (x, y, z) [m]. Cylinder: (radius, half length, unused) [m].
        axis: Cylinder axis in the object frame (``z`` upright, ``x``/``y`` lying).
        rgba: Color.
    """

    name: str
    shape: Literal["box", "cylinder"]
    center: tuple[float, float, float]
    size: tuple[float, float, float]
    axis: Literal["x", "y", "z"] = "z"
    rgba: Rgba = _STEEL

    def local_footprint(self) -> tuple[FootprintKind, tuple[float, float], tuple[float, float]]:
        """(kind, center_xy, half_xy) of the part's floor projection in the object frame."""
        cx, cy, _ = self.center
        if self.shape == "box":
            return FootprintKind.RECT, (cx, cy), (self.size[0], self.size[1])
        r, h = self.size[0], self.size[1]
        if self.axis == "z":
            return FootprintKind.CIRCLE, (cx, cy), (r, r)
        if self.axis == "x":
            return FootprintKind.RECT, (cx, cy), (h, r)
        return FootprintKind.RECT, (cx, cy), (r, h)

    def z_range(self) -> tuple[float, float]:
        """Lowest and highest point above the floor [m]."""
        z = self.center[2]
        if self.shape == "box":
            half = self.size[2]
        elif self.axis == "z":
            half = self.size[1]
        else:
            half = self.size[0]
        return (z - half, z + half)


@dataclass(frozen=True)
class SurfaceDecl:
    """A semantic surface in the object frame (see :class:`gat_sim.surfaces.SemanticSurface`)."""

    part: str
    center: tuple[float, float, float]
    normal: tuple[float, float, float]
    u_axis: tuple[float, float, float]
    half_u: float
    half_v: float
    shape: Literal["rect", "disk"] = "rect"


@dataclass(frozen=True)
class ObjectGeometry:
    """The shape of one category variant: parts, semantic surfaces and bounding rectangle.

    ``bbox_center`` / ``bbox_half`` give the object's footprint rectangle in its own frame [m],
    the union of its parts' projections; ``height`` is its top [m].
    """

    category: Category | ZeroShotCategory | DetectedCategory
    variant: str
    parts: tuple[Part, ...]
    surfaces: tuple[SurfaceDecl, ...]
    bbox_center: tuple[float, float] = field(init=False)
    bbox_half: tuple[float, float] = field(init=False)
    height: float = field(init=False)

    def __post_init__(self) -> None:
        names = [p.name for p in self.parts]
        if len(set(names)) != len(names):
            raise InvalidArgumentError(f"{self.variant}: duplicate part names {names}")
        for s in self.surfaces:
            if s.part not in names:
                raise InvalidArgumentError(f"{self.variant}: surface on unknown part {s.part!r}")
        lo = np.array([np.inf, np.inf])
        hi = -lo
        top = 0.0
        for p in self.parts:
            _, c, h = p.local_footprint()
            lo = np.minimum(lo, np.subtract(c, h))
            hi = np.maximum(hi, np.add(c, h))
            top = max(top, p.z_range()[1])
        object.__setattr__(self, "bbox_center", tuple(float(v) for v in 0.5 * (lo + hi)))
        object.__setattr__(self, "bbox_half", tuple(float(v) for v in 0.5 * (hi - lo)))
        object.__setattr__(self, "height", float(top))

    def part(self, name: str) -> Part:
        for p in self.parts:
            if p.name == name:
                return p
        raise UnknownNameError("part", name, [p.name for p in self.parts])


@dataclass(frozen=True)
class UsageHistory:
    """Daily usage counts of one object, the data of the temporal level's Poisson prior.

    Attributes:
        rate_per_day: The true Poisson rate the counts were drawn from [uses/day] (ground truth,
            for evaluating an estimator; a planner should use the counts).
        counts: Uses per day over the history window, oldest first.
    """

    rate_per_day: float
    counts: tuple[int, ...]

    @property
    def mean_per_day(self) -> float:
        """Maximum-likelihood Poisson rate from the counts [uses/day]."""
        return float(np.mean(self.counts)) if self.counts else 0.0


_AXIS_QUAT = {
    "z": [1.0, 0.0, 0.0, 0.0],
    "x": [math.sqrt(0.5), 0.0, math.sqrt(0.5), 0.0],
    "y": [math.sqrt(0.5), -math.sqrt(0.5), 0.0, 0.0],
}


@dataclass(frozen=True)
class ObjectInstance:
    """An object of the catalog placed in the world.

    Attributes:
        id: Object id, ``<category>_<nn>`` (``chair_03``); the MuJoCo body name.
        geometry: Its :class:`ObjectGeometry`.
        pose: Planar pose of the object frame in the world.
        usage: Its usage history.
    """

    id: str
    geometry: ObjectGeometry
    pose: Pose2D
    usage: UsageHistory

    @property
    def category(self) -> Category | ZeroShotCategory | DetectedCategory:
        return self.geometry.category

    @property
    def variant(self) -> str:
        return self.geometry.variant

    def moved_to(self, pose: Pose2D) -> ObjectInstance:
        return ObjectInstance(self.id, self.geometry, pose, self.usage)

    def obb(self) -> tuple[tuple[float, float], tuple[float, float], float]:
        """World footprint rectangle: (center [m], half sizes [m], yaw [rad])."""
        c = self.pose.transform(np.array(self.geometry.bbox_center))
        return (float(c[0]), float(c[1])), self.geometry.bbox_half, self.pose.yaw

    def aabb_xy(self) -> tuple[float, float, float, float]:
        """World axis-aligned bounds ``(xmin, ymin, xmax, ymax)`` [m] of all parts."""
        boxes = [f.aabb() for f in self.footprints()]
        return (
            min(b[0] for b in boxes),
            min(b[1] for b in boxes),
            max(b[2] for b in boxes),
            max(b[3] for b in boxes),
        )

    def footprints(self) -> tuple[Footprint, ...]:
        """One footprint per part, in the world frame (see :class:`Footprint`)."""
        out = []
        for p in self.geometry.parts:
            kind, c, h = p.local_footprint()
            wc = self.pose.transform(np.array(c))
            z0, z1 = p.z_range()
            out.append(
                Footprint(
                    name=f"{self.id}/{p.name}",
                    kind=kind,
                    center_xy=(float(wc[0]), float(wc[1])),
                    half_xy=h,
                    yaw=0.0 if kind is FootprintKind.CIRCLE else self.pose.yaw,
                    z_min=z0,
                    z_max=z1,
                    source=self.id,
                )
            )
        return tuple(out)

    def surfaces(self) -> tuple[SemanticSurface, ...]:
        """The semantic surfaces in the world frame."""
        c, s = math.cos(self.pose.yaw), math.sin(self.pose.yaw)
        rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        offset = np.array([self.pose.x, self.pose.y, 0.0])
        out = []
        for d in self.geometry.surfaces:
            out.append(
                SemanticSurface(
                    id=f"{self.id}/{d.part}",
                    part=d.part,
                    center=rot @ np.array(d.center) + offset,
                    normal=rot @ np.array(d.normal),
                    u_axis=rot @ np.array(d.u_axis),
                    half_u=d.half_u,
                    half_v=d.half_v,
                    shape=d.shape,
                )
            )
        return tuple(out)

    def add_to_spec(self, spec: mujoco.MjSpec) -> mujoco.MjsBody:
        """Add the object as a mocap body with a visual and a collision geom per part."""
        body = spec.worldbody.add_body(
            name=self.id,
            pos=[self.pose.x, self.pose.y, 0.0],
            quat=yaw_to_quat_wxyz(self.pose.yaw),
            mocap=True,
        )
        for p in self.geometry.parts:
            if p.shape == "box":
                gtype, size = mujoco.mjtGeom.mjGEOM_BOX, list(p.size)
            else:
                gtype, size = mujoco.mjtGeom.mjGEOM_CYLINDER, [p.size[0], p.size[1], 0.0]
            common = dict(type=gtype, size=size, pos=list(p.center), quat=_AXIS_QUAT[p.axis])
            body.add_geom(
                name=f"{self.id}/{p.name}",
                group=VISUAL_GROUP,
                contype=0,
                conaffinity=0,
                density=0,
                rgba=list(p.rgba),
                **common,
            )
            body.add_geom(
                name=f"{self.id}/{p.name}/collision",
                group=COLLISION_GROUP,
                contype=OBJECT_CONTYPE,
                conaffinity=OBJECT_CONAFFINITY,
                density=0,
                rgba=[0.5, 0.5, 0.5, 0.3],
                **common,
            )
        return body

    def to_json(self) -> dict[str, object]:
        return {
            "id": self.id,
            "category": self.category.value,
            "variant": self.variant,
            "pose": self.pose.to_json(),
            "aabb_xy": [round(v, 6) for v in self.aabb_xy()],
            "height_m": round(self.geometry.height, 6),
            "surfaces": [s.to_json() for s in self.surfaces()],
            "usage_per_day": round(self.usage.mean_per_day, 6),
            "usage_history": list(self.usage.counts),
            "usage_rate_true_per_day": round(self.usage.rate_per_day, 6),
        }


# --------------------------------------------------------------------------------------------
# Builders. Each returns parts and surfaces in the object frame (+x front, origin on the floor).

_UP = (0.0, 0.0, 1.0)
_FRONT = (1.0, 0.0, 0.0)
_X = (1.0, 0.0, 0.0)
_Y = (0.0, 1.0, 0.0)


def _top(part: str, center: tuple[float, float, float], hx: float, hy: float) -> SurfaceDecl:
    """An upward rectangle: u along object x (half ``hx``), v along y (half ``hy``)."""
    return SurfaceDecl(part, center, _UP, _X, hx, hy)


def _chair(variant: str) -> tuple[list[Part], list[SurfaceDecl]]:
    back_name, _, rest = variant.partition("_back")
    back_top = _CHAIR_BACKS[back_name]
    armrests = rest == "_armrests"
    seat_top, seat_t, half = 0.46, 0.04, 0.23  # seat height, thickness, half width/depth [m]
    leg = 0.0175
    parts = [
        Part(
            "seat", "box", (0.0, 0.0, seat_top - seat_t / 2), (half, half, seat_t / 2), rgba=_FABRIC
        )
    ]
    leg_h = (seat_top - seat_t) / 2
    for i, (sx, sy) in enumerate(((1, 1), (1, -1), (-1, 1), (-1, -1))):
        parts.append(
            Part(
                f"leg_{i}",
                "box",
                (sx * (half - 0.03), sy * (half - 0.03), leg_h),
                (leg, leg, leg_h),
            )
        )
    back_t = 0.03
    back_x = -half + back_t / 2
    back_half_h = (back_top - seat_top) / 2
    parts.append(
        Part(
            "back",
            "box",
            (back_x, 0.0, seat_top + back_half_h),
            (back_t / 2, half - 0.01, back_half_h),
            rgba=_FABRIC,
        )
    )
    surfaces = [
        # The seat in front of the back rest (the back stands on the seat's rear strip, which is
        # covered and cannot be irradiated).
        _top("seat", (back_t / 2, 0.0, seat_top), half - back_t / 2, half),
        # Front face of the back rest; u along y, v = normal × u = up.
        SurfaceDecl(
            "back",
            (back_x + back_t / 2, 0.0, seat_top + back_half_h),
            _FRONT,
            _Y,
            half - 0.01,
            back_half_h,
        ),
    ]
    if armrests:
        arm_top, arm_t, arm_w, arm_half_len = seat_top + 0.22, 0.025, 0.025, 0.2
        for side, sign in (("left", 1.0), ("right", -1.0)):
            y = sign * (half + arm_w)
            parts.append(
                Part(
                    f"armrest_{side}",
                    "box",
                    (0.0, y, arm_top - arm_t / 2),
                    (arm_half_len, arm_w, arm_t / 2),
                    rgba=_WOOD,
                )
            )
            post_h = (arm_top - arm_t - seat_top + seat_t) / 2
            parts.append(
                Part(
                    f"armrest_{side}_post",
                    "box",
                    (0.15, y, seat_top - seat_t + post_h),
                    (0.015, 0.015, post_h),
                )
            )
            surfaces.append(_top(f"armrest_{side}", (0.0, y, arm_top), arm_half_len, arm_w))
    return parts, surfaces


def _table(variant: str) -> tuple[list[Part], list[SurfaceDecl]]:
    top_z, top_t = 0.75, 0.03
    if variant == "round_90":
        r = 0.45
        parts = [
            Part("top", "cylinder", (0.0, 0.0, top_z - top_t / 2), (r, top_t / 2, 0.0), rgba=_WOOD),
            Part(
                "column",
                "cylinder",
                (0.0, 0.0, (top_z - top_t) / 2),
                (0.04, (top_z - top_t) / 2, 0.0),
            ),
            Part("foot", "cylinder", (0.0, 0.0, 0.015), (0.28, 0.015, 0.0), rgba=_DARK),
        ]
        surfaces = [SurfaceDecl("top", (0.0, 0.0, top_z), _UP, _X, r, r, "disk")]
        return parts, surfaces
    length = {"rect_120x80": 1.2, "rect_160x80": 1.6}[variant]
    hx, hy = length / 2, 0.4
    parts = [Part("top", "box", (0.0, 0.0, top_z - top_t / 2), (hx, hy, top_t / 2), rgba=_WOOD)]
    leg_h = (top_z - top_t) / 2
    for i, (sx, sy) in enumerate(((1, 1), (1, -1), (-1, 1), (-1, -1))):
        parts.append(
            Part(
                f"leg_{i}",
                "box",
                (sx * (hx - 0.06), sy * (hy - 0.06), leg_h),
                (0.025, 0.025, leg_h),
            )
        )
    return parts, [_top("top", (0.0, 0.0, top_z), hx, hy)]


def _rack(variant: str) -> tuple[list[Part], list[SurfaceDecl]]:
    n = int(variant.split("_")[1])
    height = {3: 1.0, 4: 1.35, 5: 1.6}[n]
    hx, hy, shelf_t, post = 0.2, 0.45, 0.02, 0.015
    parts = []
    for i, (sx, sy) in enumerate(((1, 1), (1, -1), (-1, 1), (-1, -1))):
        parts.append(
            Part(
                f"post_{i}",
                "box",
                (sx * (hx - post), sy * (hy - post), height / 2),
                (post, post, height / 2),
            )
        )
    surfaces = []
    for k, z in enumerate(np.linspace(0.30, height, n)):
        z = float(z)
        parts.append(
            Part(
                f"shelf_{k}", "box", (0.0, 0.0, z - shelf_t / 2), (hx, hy, shelf_t / 2), rgba=_WHITE
            )
        )
        surfaces.append(_top(f"shelf_{k}", (0.0, 0.0, z), hx - 2 * post, hy - 2 * post))
    return parts, surfaces


def _hand_trainer(variant: str) -> tuple[list[Part], list[SurfaceDecl]]:
    if variant == "arm_crank":
        axle = 1.05
        parts = [
            Part("base_plate", "box", (0.0, 0.0, 0.02), (0.35, 0.28, 0.02), rgba=_DARK),
            Part("column", "box", (-0.1, 0.0, 0.5), (0.05, 0.05, 0.46)),
            Part("head", "box", (0.0, 0.0, axle), (0.15, 0.12, 0.1), rgba=_WHITE),
            Part("crank_arm_left", "box", (0.08, 0.14, axle), (0.1, 0.015, 0.02)),
            Part("crank_arm_right", "box", (0.08, -0.14, axle), (0.1, 0.015, 0.02)),
            # Grips: cylinders along y; their surface is the top half's projection.
            Part("handle_left", "cylinder", (0.18, 0.21, axle), (0.016, 0.06, 0.0), "y", _RUBBER),
            Part("handle_right", "cylinder", (0.18, -0.21, axle), (0.016, 0.06, 0.0), "y", _RUBBER),
        ]
        surfaces = [
            _top("head", (0.0, 0.0, axle + 0.1), 0.15, 0.12),
            SurfaceDecl("handle_left", (0.18, 0.21, axle + 0.016), _UP, _Y, 0.06, 0.016),
            SurfaceDecl("handle_right", (0.18, -0.21, axle + 0.016), _UP, _Y, 0.06, 0.016),
        ]
        return parts, surfaces
    # grip_table: hand-therapy table with a raised grip bar along its front.
    top_z, top_t, hx, hy = 0.78, 0.03, 0.3, 0.45
    parts = [Part("top", "box", (0.0, 0.0, top_z - top_t / 2), (hx, hy, top_t / 2), rgba=_GREEN)]
    leg_h = (top_z - top_t) / 2
    for i, (sx, sy) in enumerate(((1, 1), (1, -1), (-1, 1), (-1, -1))):
        parts.append(
            Part(
                f"leg_{i}", "box", (sx * (hx - 0.05), sy * (hy - 0.05), leg_h), (0.02, 0.02, leg_h)
            )
        )
    bar_z = top_z + 0.1
    parts += [
        Part("grip_bar", "cylinder", (0.18, 0.0, bar_z), (0.018, 0.35, 0.0), "y", _RUBBER),
        Part("bar_post_left", "box", (0.18, 0.33, (top_z + bar_z) / 2), (0.012, 0.012, 0.05)),
        Part("bar_post_right", "box", (0.18, -0.33, (top_z + bar_z) / 2), (0.012, 0.012, 0.05)),
    ]
    surfaces = [
        # The top behind the bar (the bar shadows a strip in front of it).
        _top("top", (-0.07, 0.0, top_z), hx - 0.07, hy),
        SurfaceDecl("grip_bar", (0.18, 0.0, bar_z + 0.018), _UP, _Y, 0.3, 0.018),
    ]
    return parts, surfaces


def _leg_trainer(variant: str) -> tuple[list[Part], list[SurfaceDecl]]:
    if variant == "recumbent_bike":
        seat_z = 0.55
        parts = [
            Part("frame", "box", (0.0, 0.0, 0.12), (0.7, 0.05, 0.05), rgba=_DARK),
            Part("stabilizer_front", "box", (0.65, 0.0, 0.03), (0.05, 0.3, 0.03), rgba=_DARK),
            Part("stabilizer_rear", "box", (-0.65, 0.0, 0.03), (0.05, 0.3, 0.03), rgba=_DARK),
            Part("seat_post", "box", (-0.3, 0.0, 0.33), (0.04, 0.04, 0.17)),
            Part("seat", "box", (-0.3, 0.0, seat_z - 0.04), (0.2, 0.22, 0.04), rgba=_FABRIC),
            Part("backrest", "box", (-0.52, 0.0, 0.82), (0.03, 0.2, 0.22), rgba=_FABRIC),
            Part("crank_housing", "box", (0.45, 0.0, 0.33), (0.14, 0.08, 0.17), rgba=_WHITE),
            Part("pedal_left", "box", (0.55, 0.14, 0.3), (0.06, 0.05, 0.015), rgba=_RUBBER),
            Part("pedal_right", "box", (0.55, -0.14, 0.3), (0.06, 0.05, 0.015), rgba=_RUBBER),
            Part("handle_left", "cylinder", (-0.3, 0.27, 0.6), (0.016, 0.12, 0.0), "x", _RUBBER),
            Part("handle_right", "cylinder", (-0.3, -0.27, 0.6), (0.016, 0.12, 0.0), "x", _RUBBER),
        ]
        surfaces = [
            _top("seat", (-0.3, 0.0, seat_z), 0.2, 0.22),
            SurfaceDecl("backrest", (-0.49, 0.0, 0.82), _FRONT, _Y, 0.2, 0.22),
            _top("pedal_left", (0.55, 0.14, 0.315), 0.06, 0.05),
            _top("pedal_right", (0.55, -0.14, 0.315), 0.06, 0.05),
            _top("handle_left", (-0.3, 0.27, 0.616), 0.12, 0.016),
            _top("handle_right", (-0.3, -0.27, 0.616), 0.12, 0.016),
        ]
        return parts, surfaces
    # pedal_trainer: floor stand, column and crank housing; pedals at 0.32 m.
    parts = [
        Part("stand", "box", (0.0, 0.0, 0.02), (0.28, 0.24, 0.02), rgba=_DARK),
        Part("column", "box", (-0.15, 0.0, 0.45), (0.04, 0.04, 0.41)),
        Part("console", "box", (-0.12, 0.0, 0.9), (0.08, 0.15, 0.04), rgba=_WHITE),
        Part("crank_housing", "box", (0.0, 0.0, 0.32), (0.12, 0.07, 0.1), rgba=_WHITE),
        Part("pedal_left", "box", (0.12, 0.13, 0.3), (0.06, 0.05, 0.015), rgba=_RUBBER),
        Part("pedal_right", "box", (0.12, -0.13, 0.3), (0.06, 0.05, 0.015), rgba=_RUBBER),
    ]
    surfaces = [
        _top("console", (-0.12, 0.0, 0.94), 0.08, 0.15),
        _top("pedal_left", (0.12, 0.13, 0.315), 0.06, 0.05),
        _top("pedal_right", (0.12, -0.13, 0.315), 0.06, 0.05),
    ]
    return parts, surfaces


_BUILDERS = {
    Category.CHAIR: _chair,
    Category.TABLE: _table,
    Category.RACK: _rack,
    Category.HAND_TRAINER: _hand_trainer,
    Category.LEG_TRAINER: _leg_trainer,
}

_CACHE: dict[tuple[Category, str], ObjectGeometry] = {}


def make_geometry(category: Category | str, variant: str) -> ObjectGeometry:
    """The geometry of a category variant (cached; geometries are immutable).

    Raises:
        UnknownNameError: unknown category or variant; the message lists the valid ones.
    """
    try:
        cat = Category(category)
    except ValueError:
        raise UnknownNameError("category", category, [c.value for c in Category]) from None
    if variant not in VARIANTS[cat]:
        raise UnknownNameError(f"{cat.value} variant", variant, VARIANTS[cat])
    key = (cat, variant)
    if key not in _CACHE:
        parts, surfaces = _BUILDERS[cat](variant)
        _CACHE[key] = ObjectGeometry(cat, variant, tuple(parts), tuple(surfaces))
    return _CACHE[key]
