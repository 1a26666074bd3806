"""Seeded scenes: objects, usage history, bystanders, a prior map and an event schedule.

``sample_scene(seed)`` draws a :class:`Scene` (deterministic in ``seed`` and the arguments):

- **Objects**: 10-16 by default (uniform), at least one of each category when there are five or
  more, the rest drawn with :data:`CATEGORY_WEIGHTS`; variants uniform; poses uniform in the
  training room with a uniform yaw, or, with a per-category probability
  (:data:`AGAINST_WALL_PROBABILITY`: racks mostly, chairs and devices sometimes), with the back
  against a wall and the front facing into the room. Placement is collision-free *with robot
  clearance*: the footprint rectangles of any two objects are at least :data:`CLEARANCE_M` apart
  (the robot's footprint diameter plus a margin), and free-standing objects keep that distance
  from the walls, so the robot's base can stand on every free side of every object and pass
  between any two. Objects against a wall keep it on their front and sides. A layout that gets
  stuck is restarted from a fresh sub-stream (:data:`MAX_LAYOUTS`). Objects also stay out of the keep-out zone in front of the door,
  where the robot starts. Each object gets ``MAX_ATTEMPTS_PER_OBJECT`` tries, then
  :class:`~gat_sim.errors.SamplingError`.
- **Usage history**: per object a true Poisson rate (category mean × log-normal factor, σ = 0.5)
  and ``history_days`` daily counts drawn from it: the data of the temporal level's Poisson prior
  (paper, Algorithm 3). The paper publishes no usage data; the category means are assumptions
  (chairs are used most, racks least).
- **Bystanders**: mocap people ``person_<k>`` walking closed loops of waypoints at constant speed
  (0.5-1.2 m/s: older adults' comfortable gait speed is about 1.1-1.3 m/s in community samples,
  Bohannon 1997, *Age Ageing* 26:15-19; care-home residents walk slower), routed through the
  door and the lounge opening, avoiding objects.
- **Prior map**: what the planner is told. It differs from the true scene on request: ``added``
  objects exist in the truth but not in the prior, ``removed`` ones exist only in the prior,
  ``moved`` ones have another (older) pose in the prior (paper, Sec. III-B: "unknown number of
  objects, varying poses").
- **Events**: optionally, objects moving during the episode at seeded times (each new pose
  respects the same clearance rule against the state at that time). The env applies an event with
  :func:`apply_object_pose`; it should check the robot is not in the way.

Random streams: objects, usage, bystanders, prior and events each use their own generator seeded
from ``(seed, stream)``, so asking for more bystanders does not change the furniture.

The MuJoCo model (:meth:`Scene.build_spec`) is the robot (``robot.xml``) plus the room, one mocap
body per object and per person, lights and a ``home`` keyframe putting the robot at its start
pose. **Reset with the keyframe** (:func:`reset_data`): at ``qpos = 0`` the base would sit at the
world origin, a corner of the training room, inside the walls.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import cache
from typing import Any

import mujoco
import numpy as np

from gat_sim.catalog import (
    VARIANTS,
    Category,
    ObjectGeometry,
    ObjectInstance,
    UsageHistory,
    make_geometry,
)
from gat_sim.errors import InvalidArgumentError, ModelError, SamplingError, UnknownNameError
from gat_sim.footprints import Footprint, FootprintKind, Pose2D, Rect, obb_gap_ok, obb_overlap
from gat_sim.robot import CAMERAS, HOME_ARM, LIDAR, LIMITS, robot_xml_path
from gat_sim.room import Room, default_room
from gat_sim.rotations import yaw_to_quat_wxyz
from gat_sim.streams import Stream, stream_rng
from gat_sim.surfaces import SemanticSurface

__all__ = [
    "CATEGORY_WEIGHTS",
    "CLEARANCE_M",
    "MAX_OBJECTS",
    "PERSON_HEIGHT_M",
    "PERSON_RADIUS_M",
    "ROBOT_START",
    "Bystander",
    "MoveEvent",
    "PriorMap",
    "Scene",
    "apply_object_pose",
    "reset_data",
    "sample_scene",
]

log = logging.getLogger(__name__)

#: Minimum gap between object footprints, and between free-standing objects and walls [m]:
#: the robot's footprint diameter (2 × 0.30 m) plus 0.14 m margin.
CLEARANCE_M = 2 * LIMITS.footprint_radius_m + 0.14
MAX_ATTEMPTS_PER_OBJECT = 200
#: Objects tried per move event before giving up.
MAX_EVENT_CANDIDATES = 8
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
DEFAULT_N_OBJECTS = (10, 16)
MAX_OBJECTS = 20  # 20 placed for every seed tried (0-19); 24 failed for 1 seed in 4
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
#: Robot start: in front of the training-room door, facing into the room.
ROBOT_START = Pose2D(9.0, 7.2, -math.pi / 2)
PERSON_RADIUS_M = 0.18
PERSON_HEIGHT_M = 1.68
_PERSON_RGB = (0.8, 0.55, 0.45)  # skin-like colour of the bystander geoms


# --------------------------------------------------------------------------------------------
# Data


@dataclass(frozen=True)
class Bystander:
    """A person walking a closed loop of waypoints at constant speed.

    Attributes:
        id: Mocap body name, ``person_<k>``.
        waypoints: Loop corners (x, y) [m]; the last connects back to the first.
        speed_mps: Walking speed [m/s].
        phase_m: Distance along the loop at t = 0 [m].
    """

    id: str
    waypoints: tuple[tuple[float, float], ...]
    speed_mps: float
    phase_m: float = 0.0
    _cum: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        pts = np.array(self.waypoints + self.waypoints[:1], dtype=float)
        seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
        object.__setattr__(self, "_cum", np.concatenate([[0.0], np.cumsum(seg)]))

    @property
    def loop_length_m(self) -> float:
        return float(self._cum[-1])

    def position_at(self, t_s: float) -> tuple[float, float, float]:
        """(x [m], y [m], heading [rad]) at time ``t_s`` [s]."""
        pts = self.waypoints + self.waypoints[:1]
        s = (self.phase_m + self.speed_mps * t_s) % self.loop_length_m
        k = int(np.searchsorted(self._cum, s, side="right") - 1)
        k = min(k, len(self.waypoints) - 1)
        a, b = np.array(pts[k]), np.array(pts[k + 1])
        seg = self._cum[k + 1] - self._cum[k]
        p = a + (b - a) * ((s - self._cum[k]) / seg if seg > 0 else 0.0)
        heading = math.atan2(b[1] - a[1], b[0] - a[0])
        return float(p[0]), float(p[1]), heading

    def to_json(self) -> dict[str, object]:
        return {
            "id": self.id,
            "waypoints": [[round(x, 6), round(y, 6)] for x, y in self.waypoints],
            "speed_mps": round(self.speed_mps, 6),
            "phase_m": round(self.phase_m, 6),
            "loop_length_m": round(self.loop_length_m, 6),
            "radius_m": PERSON_RADIUS_M,
            "height_m": PERSON_HEIGHT_M,
        }


@dataclass(frozen=True)
class PriorMap:
    """The map the planner is given.

    Attributes:
        objects: Objects as the prior knows them (ids shared with the true scene).
        moved: Ids whose prior pose differs from the true one.
        added: Ids in the true scene that the prior lacks.
        removed: Ids in the prior that the true scene lacks.
    """

    objects: tuple[ObjectInstance, ...]
    moved: tuple[str, ...] = ()
    added: tuple[str, ...] = ()
    removed: tuple[str, ...] = ()

    def to_json(self) -> dict[str, object]:
        return {
            "objects": [o.to_json() for o in self.objects],
            "moved": list(self.moved),
            "added": list(self.added),
            "removed": list(self.removed),
        }


@dataclass(frozen=True)
class MoveEvent:
    """An object moving during the episode (teleported at ``time_s``)."""

    time_s: float
    object_id: str
    before: Pose2D
    after: Pose2D

    def to_json(self) -> dict[str, object]:
        return {
            "time_s": round(self.time_s, 6),
            "object_id": self.object_id,
            "before": self.before.to_json(),
            "after": self.after.to_json(),
        }


# --------------------------------------------------------------------------------------------
# Placement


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


class _Placer:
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
        if rng.random() < AGAINST_WALL_PROBABILITY[geom.category]:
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


def _layout(
    room: Room, seed: int, kinds: Sequence[tuple[str, ObjectGeometry]]
) -> tuple[_Placer, dict[str, Pose2D]]:
    """Place the objects in order; on failure restart the whole layout (capped)."""
    last: SamplingError | None = None
    for attempt in range(MAX_LAYOUTS):
        placer = _Placer(room, stream_rng(seed, Stream.OBJECTS, 1, attempt))
        try:
            poses = {oid: placer.place(oid, geom) for oid, geom in kinds}
        except SamplingError as err:
            last = err
            continue
        return placer, poses
    raise SamplingError(f"no layout found in {MAX_LAYOUTS} tries; last failure: {last}")


def _usage(category: Category, rng: np.random.Generator, days: int) -> UsageHistory:
    rate = USAGE_MEAN_PER_DAY[category] * float(rng.lognormal(0.0, 0.5))
    counts = tuple(int(c) for c in rng.poisson(rate, size=days))
    return UsageHistory(rate_per_day=rate, counts=counts)


def _draw_categories(n: int, rng: np.random.Generator) -> list[Category]:
    cats = list(Category)
    chosen = list(cats) if n >= len(cats) else []
    weights = np.array([CATEGORY_WEIGHTS[c] for c in cats])
    extra = rng.choice(len(cats), size=n - len(chosen), p=weights / weights.sum())
    chosen += [cats[int(i)] for i in extra]
    return sorted(chosen, key=_PLACE_ORDER.index)


class _Ids:
    def __init__(self) -> None:
        self.counts: dict[Category, int] = {}

    def next(self, cat: Category) -> str:
        k = self.counts.get(cat, 0)
        self.counts[cat] = k + 1
        return f"{cat.value}_{k:02d}"


# --------------------------------------------------------------------------------------------
# Bystanders


def _obb_footprint(o: ObjectInstance) -> Footprint:
    """The whole object's footprint rectangle (people do not walk under tables)."""
    c, h, yaw = o.obb()
    return Footprint(o.id, FootprintKind.RECT, c, h, yaw, 0.0, o.geometry.height, o.id)


_DOOR_PORTAL = ((9.2, 7.45), (9.2, 8.75))  # room side, corridor side
_LOUNGE_PORTAL = ((13.0, 7.45), (13.0, 8.75))


def _region_of(room: Room, x: float, y: float) -> str:
    if room.training_room.contains(x, y):
        return "room"
    if room.lounge.contains(x, y):
        return "lounge"
    return "corridor"


def _route(room: Room, a: tuple[float, float], b: tuple[float, float]) -> list[tuple[float, float]]:
    """Intermediate points from a to b through the door / lounge opening (excluding a, b)."""
    ra, rb = _region_of(room, *a), _region_of(room, *b)
    if ra == rb:
        return []
    legs = {
        ("room", "corridor"): [_DOOR_PORTAL[0], _DOOR_PORTAL[1]],
        ("lounge", "corridor"): [_LOUNGE_PORTAL[0], _LOUNGE_PORTAL[1]],
    }
    if (ra, rb) in legs:
        return list(legs[(ra, rb)])
    if (rb, ra) in legs:
        return list(reversed(legs[(rb, ra)]))
    # room <-> lounge through the corridor
    there = legs[("room", "corridor")] + list(reversed(legs[("lounge", "corridor")]))
    return there if ra == "room" else list(reversed(there))


class _Obstacles:
    """Rectangles grown by a margin, tested against many points at once (numpy)."""

    def __init__(self, footprints: Sequence[Footprint], margin: float) -> None:
        self.center = np.array([f.center_xy for f in footprints], dtype=float).reshape(-1, 2)
        self.half = np.array([f.half_xy for f in footprints], dtype=float).reshape(-1, 2) + margin
        yaw = np.array([f.yaw for f in footprints], dtype=float)
        self.cos, self.sin = np.cos(yaw), np.sin(yaw)

    def hit(self, points: np.ndarray) -> bool:
        """Whether any of ``points`` (shape (n, 2)) is inside any grown rectangle."""
        d = points[:, None, :] - self.center[None, :, :]
        lx = self.cos * d[..., 0] + self.sin * d[..., 1]
        ly = -self.sin * d[..., 0] + self.cos * d[..., 1]
        return bool(np.any((np.abs(lx) <= self.half[:, 0]) & (np.abs(ly) <= self.half[:, 1])))


def _walkable(room: Room, points: np.ndarray) -> bool:
    """Whether every point lies in some walkable rectangle."""
    inside = np.zeros(len(points), dtype=bool)
    for r in room.walkable:
        inside |= (
            (points[:, 0] >= r.xmin)
            & (points[:, 0] <= r.xmax)
            & (points[:, 1] >= r.ymin)
            & (points[:, 1] <= r.ymax)
        )
    return bool(inside.all())


def _segment_clear(
    room: Room, obstacles: _Obstacles, a: tuple[float, float], b: tuple[float, float]
) -> bool:
    """Whether a person can walk the straight segment a-b (checked every 5 cm)."""
    n = max(2, int(math.dist(a, b) / 0.05) + 1)
    t = np.linspace(0.0, 1.0, n)[:, None]
    points = np.asarray(a) + t * (np.asarray(b) - np.asarray(a))
    return _walkable(room, points) and not obstacles.hit(points)


def _sample_bystander(
    k: int, room: Room, obstacles: Sequence[Footprint], rng: np.random.Generator
) -> Bystander:
    regions = (room.training_room, room.corridor, room.lounge)
    grown = _Obstacles(obstacles, PERSON_RADIUS_M + 0.05)
    areas = np.array([r.area_m2 for r in regions])
    for _ in range(50):
        n_corners = int(rng.integers(3, 6))
        corners: list[tuple[float, float]] = []
        for _ in range(100):
            r = regions[int(rng.choice(3, p=areas / areas.sum()))]
            m = PERSON_RADIUS_M + 0.1
            p = (
                float(rng.uniform(r.xmin + m, r.xmax - m)),
                float(rng.uniform(r.ymin + m, r.ymax - m)),
            )
            if not any(f.contains(*p, PERSON_RADIUS_M + 0.1) for f in obstacles):
                corners.append(p)
                if len(corners) == n_corners:
                    break
        if len(corners) < 2:
            continue
        loop: list[tuple[float, float]] = []
        for i, a in enumerate(corners):
            b = corners[(i + 1) % len(corners)]
            loop.append(a)
            loop += _route(room, a, b)
        pts = loop + loop[:1]
        if all(_segment_clear(room, grown, pts[i], pts[i + 1]) for i in range(len(loop))):
            speed = float(rng.uniform(0.5, 1.2))
            person = Bystander(f"person_{k}", tuple(loop), speed)
            phase = float(rng.uniform(0.0, person.loop_length_m))
            return Bystander(person.id, person.waypoints, speed, phase)
    raise SamplingError(f"could not find a walking loop for person_{k} after 50 attempts")


# --------------------------------------------------------------------------------------------
# The scene


@cache
def _robot_xml() -> str:
    with open(robot_xml_path(), encoding="utf-8") as f:
        return f.read()


@dataclass(frozen=True)
class Scene:
    """A sampled scene (see the module docstring).

    Attributes:
        seed: The seed it was sampled from.
        room: The venue.
        objects: The true objects, ordered by id.
        robot_start: The robot's start pose (the ``home`` keyframe).
        bystanders: The people.
        prior: The prior map.
        events: Object moves during the episode, by time.
        history_days: Length of the usage histories [days].
    """

    seed: int
    room: Room
    objects: tuple[ObjectInstance, ...]
    robot_start: Pose2D
    bystanders: tuple[Bystander, ...]
    prior: PriorMap
    events: tuple[MoveEvent, ...]
    history_days: int

    @property
    def object_ids(self) -> tuple[str, ...]:
        return tuple(o.id for o in self.objects)

    def object(self, object_id: str) -> ObjectInstance:
        """The object with this id.

        Raises:
            UnknownNameError: no such object; the message lists the ids.
        """
        for o in self.objects:
            if o.id == object_id:
                return o
        raise UnknownNameError("object", object_id, self.object_ids)

    def surfaces(self) -> tuple[SemanticSurface, ...]:
        """Every semantic surface of the true objects, world frame."""
        return tuple(s for o in self.objects for s in o.surfaces())

    def surface(self, surface_id: str) -> SemanticSurface:
        """The surface ``object/part``; raises :class:`UnknownNameError` listing valid ids."""
        surfaces = self.surfaces()
        for s in surfaces:
            if s.id == surface_id:
                return s
        raise UnknownNameError("surface", surface_id, [s.id for s in surfaces])

    def objects_at(self, t_s: float) -> tuple[ObjectInstance, ...]:
        """The true objects with the poses they have at time ``t_s`` [s] after the events."""
        poses = {o.id: o.pose for o in self.objects}
        for e in self.events:
            if e.time_s <= t_s:
                poses[e.object_id] = e.after
        return tuple(o.moved_to(poses[o.id]) for o in self.objects)

    def footprints(
        self, *, objects: Sequence[ObjectInstance] | None = None, include_room: bool = True
    ) -> tuple[Footprint, ...]:
        """Obstacle footprints for navigation.

        Args:
            objects: The objects to include: the true ones by default; pass ``scene.prior.objects``
                for the planner's belief or ``scene.objects_at(t)`` after events.
            include_room: Include walls and the door leaf.

        Returns:
            Walls (``source="wall"``), the door leaf (``"door"``) and one footprint per object
            part (``source`` = object id), each an oriented rectangle or a circle with its height
            band (see :class:`gat_sim.footprints.Footprint`). People are not included (they
            move: see :attr:`bystanders`). The free space is the union of
            ``room.walkable`` minus these.
        """
        objs = self.objects if objects is None else objects
        out: list[Footprint] = list(self.room.footprints()) if include_room else []
        for o in objs:
            out.extend(o.footprints())
        return tuple(out)

    def build_spec(self) -> mujoco.MjSpec:
        """The scene as an ``MjSpec``: robot, room, objects (mocap), people (mocap), lights."""
        spec = mujoco.MjSpec.from_string(_robot_xml())
        spec.modelname = f"gat_scene_seed{self.seed}"
        spec.visual.global_.offwidth = 1920
        spec.visual.global_.offheight = 1080
        spec.visual.headlight.ambient = [0.3, 0.3, 0.3]
        spec.visual.headlight.diffuse = [0.4, 0.4, 0.4]
        spec.stat.center = [*self.room.bounds.center, 1.0]
        spec.stat.extent = 10.0
        self.room.add_to_spec(spec)
        world = spec.worldbody
        for k, (x, y) in enumerate(((2.5, 4.0), (7.5, 4.0), (13.0, 4.0), (8.0, 9.3))):
            world.add_light(
                name=f"ceiling_light_{k}",
                pos=[x, y, 2.7],
                dir=[0.0, 0.0, -1.0],
                diffuse=[0.45, 0.45, 0.45],
                castshadow=False,
            )
        for o in self.objects:
            o.add_to_spec(spec)
        for p in self.bystanders:
            x, y, heading = p.position_at(0.0)
            body = world.add_body(
                name=p.id,
                pos=[x, y, 0.0],
                quat=yaw_to_quat_wxyz(heading),
                mocap=True,
            )
            torso_half = (PERSON_HEIGHT_M - 0.22) / 2
            shapes = (
                (
                    "torso",
                    mujoco.mjtGeom.mjGEOM_CYLINDER,
                    [PERSON_RADIUS_M, torso_half, 0.0],
                    [0.0, 0.0, torso_half],
                ),
                (
                    "head",
                    mujoco.mjtGeom.mjGEOM_SPHERE,
                    [0.1, 0.0, 0.0],
                    [0.0, 0.0, PERSON_HEIGHT_M - 0.1],
                ),
            )
            for part, gtype, size, pos in shapes:
                # A visual geom (group 2) and a group-3 copy so LiDAR rays (which filter by group)
                # see people; no contacts, since a mocap body would push the robot with unbounded
                # force.
                for suffix, group, alpha in (("", 2, 1.0), ("/collision", 3, 0.3)):
                    body.add_geom(
                        name=f"{p.id}/{part}{suffix}",
                        type=gtype,
                        size=size,
                        pos=pos,
                        group=group,
                        contype=0,
                        conaffinity=0,
                        density=0,
                        rgba=[*_PERSON_RGB, alpha],
                    )
        key = spec.key("home")
        s = self.robot_start
        key.qpos = [s.x, s.y, s.yaw, *HOME_ARM.values()]
        key.ctrl = [0.0, 0.0, 0.0, *HOME_ARM.values()]
        return spec

    def mocap_ids(self, model: mujoco.MjModel) -> dict[str, int]:
        """Mocap index (into ``data.mocap_pos``) of every object and person, by id.

        Raises:
            ModelError: the model was not compiled from this scene.
        """
        out = {}
        for name in [o.id for o in self.objects] + [p.id for p in self.bystanders]:
            body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, name)
            if body < 0 or model.body_mocapid[body] < 0:
                raise ModelError(f"model has no mocap body {name!r}: not compiled from this scene")
            out[name] = int(model.body_mocapid[body])
        return out

    def set_dynamic_state(
        self,
        model: mujoco.MjModel,
        data: mujoco.MjData,
        t_s: float,
        mocap_ids: dict[str, int] | None = None,
    ) -> None:
        """Put every object (after the events up to ``t_s``) and every person (on their loop at
        ``t_s``) where they are at time ``t_s`` [s]. Pass ``mocap_ids`` (from :meth:`mocap_ids`)
        in loops to skip the name look-ups. Takes effect at the next step or forward."""
        ids = self.mocap_ids(model) if mocap_ids is None else mocap_ids
        for o in self.objects_at(t_s):
            m = ids[o.id]
            data.mocap_pos[m] = (o.pose.x, o.pose.y, 0.0)
            data.mocap_quat[m] = yaw_to_quat_wxyz(o.pose.yaw)
        for p in self.bystanders:
            x, y, heading = p.position_at(t_s)
            m = ids[p.id]
            data.mocap_pos[m] = (x, y, 0.0)
            data.mocap_quat[m] = yaw_to_quat_wxyz(heading)

    def compile(self) -> mujoco.MjModel:
        """Compile :meth:`build_spec` into an ``MjModel``."""
        return self.build_spec().compile()

    def to_xml(self) -> str:
        """The compiled scene as MJCF text (for review: ``gat-sim scene --xml``)."""
        spec = self.build_spec()
        spec.compile()
        return spec.to_xml()

    def to_json(self) -> dict[str, Any]:
        """The scene description (objects, surfaces, usage, robot, room, people, prior, events)."""
        return {
            "format": "gat_sim.scene/1",
            "seed": self.seed,
            "clearance_m": round(CLEARANCE_M, 6),
            "history_days": self.history_days,
            "room": self.room.to_json(),
            "robot": {
                "start": self.robot_start.to_json(),
                "cameras": [c.to_json() for c in CAMERAS],
                "lidar": LIDAR.to_json(),
                "limits": LIMITS.to_json(),
            },
            "objects": [o.to_json() for o in self.objects],
            "bystanders": [b.to_json() for b in self.bystanders],
            "prior": self.prior.to_json(),
            "events": [e.to_json() for e in self.events],
            "footprints": [f.to_json() for f in self.footprints()],
        }

    def describe(self) -> str:
        """A few lines for humans."""
        lines = [
            f"scene seed {self.seed}: {len(self.objects)} objects, "
            f"{sum(len(o.geometry.surfaces) for o in self.objects)} surfaces, "
            f"{len(self.bystanders)} bystanders, {len(self.events)} move events",
            f"robot start x={self.robot_start.x:.2f} y={self.robot_start.y:.2f} "
            f"yaw={self.robot_start.yaw:.2f}",
        ]
        for o in self.objects:
            lines.append(
                f"  {o.id:<16} {o.variant:<20} x={o.pose.x:5.2f} y={o.pose.y:5.2f} "
                f"yaw={o.pose.yaw:+.2f}  surfaces={len(o.geometry.surfaces)} "
                f"usage={o.usage.mean_per_day:.1f}/day"
            )
        p = self.prior
        lines.append(
            f"prior: {len(p.objects)} objects; moved {list(p.moved)}, added {list(p.added)}, "
            f"removed {list(p.removed)}"
        )
        return "\n".join(lines)


def reset_data(model: mujoco.MjModel, data: mujoco.MjData) -> None:
    """Reset ``data`` to the ``home`` keyframe (robot at its start pose) and run forward."""
    mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
    mujoco.mj_forward(model, data)


def apply_object_pose(
    model: mujoco.MjModel, data: mujoco.MjData, object_id: str, pose: Pose2D
) -> None:
    """Move an object's mocap body to ``pose`` (takes effect at the next step/forward)."""
    body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, object_id)
    if body < 0 or model.body_mocapid[body] < 0:
        raise UnknownNameError("mocap object", object_id, [])
    m = model.body_mocapid[body]
    data.mocap_pos[m] = (pose.x, pose.y, 0.0)
    data.mocap_quat[m] = yaw_to_quat_wxyz(pose.yaw)


def _check_count(name: str, value: int, lo: int, hi: int) -> None:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or not lo <= value <= hi:
        raise InvalidArgumentError(f"{name} must be an integer in [{lo}, {hi}], got {value!r}")


def _sample_prior(
    room: Room,
    seed: int,
    objects: Sequence[ObjectInstance],
    ids: _Ids,
    n_moved: int,
    n_added: int,
    n_removed: int,
    history_days: int,
) -> PriorMap:
    """The prior map: a self-consistent belief (clearance rules hold among its own objects).

    Its outdated poses and removed objects need clearance only from the other prior objects: in
    the real room their places may since have been taken by the added objects.
    """
    rng = stream_rng(seed, Stream.PRIOR)
    order = [o.id for o in objects]
    picked = [int(i) for i in rng.permutation(len(order))]
    added = sorted(order[i] for i in picked[:n_added])
    moved = sorted(order[i] for i in picked[n_added : n_added + n_moved])
    truth = {o.id: o for o in objects}
    cats = list(Category)
    weights = np.array([CATEGORY_WEIGHTS[c] for c in cats])
    ghosts: list[ObjectInstance] = []
    for _ in range(n_removed):
        cat = cats[int(rng.choice(len(cats), p=weights / weights.sum()))]
        geom = make_geometry(cat, VARIANTS[cat][int(rng.integers(len(VARIANTS[cat])))])
        ghost_pose = Pose2D(0.0, 0.0)  # placed below
        ghosts.append(
            ObjectInstance(ids.next(cat), geom, ghost_pose, _usage(cat, rng, history_days))
        )
    to_place = [truth[oid] for oid in moved] + ghosts
    last: SamplingError | None = None
    for attempt in range(MAX_LAYOUTS):
        placer = _Placer(room, stream_rng(seed, Stream.PRIOR, 1, attempt))
        for o in objects:
            if o.id not in added and o.id not in moved:
                placer.add(o.id, o.geometry, o.pose)
        try:
            placed = [o.moved_to(placer.place(o.id, o.geometry)) for o in to_place]
        except SamplingError as err:
            last = err
            continue
        kept = [o for o in objects if o.id not in added and o.id not in moved]
        return PriorMap(
            objects=tuple(sorted(kept + placed, key=lambda o: o.id)),
            moved=tuple(moved),
            added=tuple(added),
            removed=tuple(sorted(o.id for o in ghosts)),
        )
    raise SamplingError(f"no prior map found in {MAX_LAYOUTS} tries; last failure: {last}")


def _sample_events(
    room: Room, seed: int, objects: Sequence[ObjectInstance], n_events: int, episode_s: float
) -> tuple[MoveEvent, ...]:
    """Objects moving at seeded times; each new pose keeps clearance from the state then."""
    rng = stream_rng(seed, Stream.EVENTS)
    order = [o.id for o in objects]
    placer = _Placer(room, rng)
    current = {o.id: o for o in objects}
    for o in objects:
        placer.add(o.id, o.geometry, o.pose)
    events: list[MoveEvent] = []
    for t in sorted(float(v) for v in rng.uniform(0.0, episode_s, size=n_events)):
        # If the drawn object finds no free pose, another one moves instead (capped).
        for _ in range(MAX_EVENT_CANDIDATES):
            oid = order[int(rng.integers(len(order)))]
            o = current[oid]
            try:
                new_pose = placer.place(oid, o.geometry, ignore=oid)
            except SamplingError:
                continue
            events.append(MoveEvent(t, oid, o.pose, new_pose))
            current[oid] = o.moved_to(new_pose)
            break
        else:
            raise SamplingError(
                f"no object could move at t = {t:.1f} s after {MAX_EVENT_CANDIDATES} candidates"
            )
    return tuple(events)


def sample_scene(
    seed: int,
    *,
    n_objects: int | None = None,
    n_bystanders: int = 2,
    prior_moved: int = 0,
    prior_added: int = 0,
    prior_removed: int = 0,
    n_events: int = 0,
    episode_s: float = 1800.0,
    history_days: int = 30,
) -> Scene:
    """Sample a scene, deterministically from ``seed`` and the arguments.

    Args:
        seed: Non-negative integer seed.
        n_objects: Number of true objects (1-20); default uniform in 10-16.
        n_bystanders: People walking around (0-8).
        prior_moved: Objects whose prior pose is wrong (≤ n_objects - prior_added).
        prior_added: True objects missing from the prior (≤ n_objects).
        prior_removed: Prior objects that no longer exist (0-8).
        n_events: Objects moving during the episode (0-20).
        episode_s: Horizon over which event times are drawn [s] (> 0).
        history_days: Length of the usage history [days] (1-365).

    Raises:
        InvalidArgumentError: an argument out of range (the message gives the range).
        SamplingError: placement failed within the capped attempts.
    """
    _check_count("seed", seed, 0, 2**63 - 1)
    if n_objects is not None:
        _check_count("n_objects", n_objects, 1, MAX_OBJECTS)
    _check_count("n_bystanders", n_bystanders, 0, 8)
    _check_count("prior_removed", prior_removed, 0, 8)
    _check_count("n_events", n_events, 0, 20)
    _check_count("history_days", history_days, 1, 365)
    if not (isinstance(episode_s, (int, float)) and math.isfinite(episode_s) and episode_s > 0):
        raise InvalidArgumentError(f"episode_s must be a finite number > 0 s, got {episode_s!r}")
    room = default_room()
    rng = stream_rng(seed, Stream.OBJECTS)
    n = (
        int(rng.integers(DEFAULT_N_OBJECTS[0], DEFAULT_N_OBJECTS[1] + 1))
        if n_objects is None
        else n_objects
    )
    _check_count("prior_added", prior_added, 0, n)
    _check_count("prior_moved", prior_moved, 0, n - prior_added)

    ids = _Ids()
    kinds = []
    for cat in _draw_categories(n, rng):
        geom = make_geometry(cat, VARIANTS[cat][int(rng.integers(len(VARIANTS[cat])))])
        kinds.append((ids.next(cat), geom))
    _, poses = _layout(room, seed, kinds)
    usage_rng = stream_rng(seed, Stream.USAGE)
    objects = [
        ObjectInstance(oid, geom, poses[oid], _usage(geom.category, usage_rng, history_days))
        for oid, geom in kinds
    ]
    objects.sort(key=lambda o: o.id)

    prior = _sample_prior(
        room, seed, objects, ids, prior_moved, prior_added, prior_removed, history_days
    )
    events = _sample_events(room, seed, objects, n_events, episode_s)

    # Bystanders, avoiding the true objects, the door leaf and the lounge furniture.
    by_rng = stream_rng(seed, Stream.BYSTANDERS)
    obstacles = [*room.fixed_obstacles()] + [_obb_footprint(o) for o in objects]
    bystanders = tuple(_sample_bystander(k, room, obstacles, by_rng) for k in range(n_bystanders))

    scene = Scene(
        seed=int(seed),
        room=room,
        objects=tuple(objects),
        robot_start=ROBOT_START,
        bystanders=bystanders,
        prior=prior,
        events=events,
        history_days=history_days,
    )
    log.debug("sampled scene seed %d with %d objects", seed, len(objects))
    return scene
