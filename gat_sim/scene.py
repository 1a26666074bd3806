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
  stuck is restarted from a fresh sub-stream (:data:`gat_sim.placement.MAX_LAYOUTS`; placement
  is :mod:`gat_sim.placement`'s). Objects also stay out of the keep-out zone in front of the door,
  where the robot starts. Each object gets ``MAX_ATTEMPTS_PER_OBJECT`` tries, then
  :class:`~gat_sim.errors.SamplingError`.
- **Usage history**: per object a true Poisson rate (category mean × log-normal factor, σ = 0.5)
  and ``history_days`` daily counts drawn from it: the data of the temporal level's Poisson prior
  (paper, Algorithm 3). The paper publishes no usage data; the category means are assumptions
  (chairs are used most, racks least).
- **Bystanders**: mocap people ``person_<k>`` walking closed loops (:mod:`gat_sim.bystanders`).
- **Prior map**: what the planner is told. It differs from the true scene on request: ``added``
  objects exist in the truth but not in the prior, ``removed`` ones exist only in the prior,
  ``moved`` ones have another (older) pose in the prior (paper, Sec. III-B: "unknown number of
  objects, varying poses").
- **Events**: optionally, objects moving during the episode at seeded times (each new pose
  respects the same clearance rule against the state at that time). The env applies an event with
  :func:`apply_object_pose`; it should check the robot is not in the way.

Random streams: objects, usage, bystanders, prior and events each use their own generator
(:mod:`gat_sim.streams`), so asking for more bystanders does not change the furniture.

The MuJoCo model (:meth:`Scene.build_spec`) is the robot (``robot.xml``) plus the room, one mocap
body per object and per person, lights and a ``home`` keyframe putting the robot at its start
pose. **Reset with the keyframe** (:func:`reset_data`): at ``qpos = 0`` the base would sit at the
world origin, a corner of the training room, inside the walls.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cache
from typing import Any

import mujoco
import numpy as np

from gat_sim.bystanders import (
    PERSON_HEIGHT_M,
    PERSON_RADIUS_M,
    Bystander,
    object_footprint,
    sample_bystander,
)
from gat_sim.catalog import (
    VARIANTS,
    Category,
    ObjectInstance,
    make_geometry,
)
from gat_sim.errors import InvalidArgumentError, ModelError, SamplingError, UnknownNameError
from gat_sim.footprints import Footprint, Pose2D
from gat_sim.placement import (
    CATEGORY_WEIGHTS,
    CLEARANCE_M,
    MAX_LAYOUTS,
    ObjectIds,
    Placer,
    draw_categories,
    draw_usage,
    place_layout,
)
from gat_sim.robot import CAMERAS, HOME_ARM, LIDAR, LIMITS, robot_xml_path
from gat_sim.room import Room, default_room
from gat_sim.rotations import yaw_to_quat_wxyz
from gat_sim.streams import MAX_SEED, Stream, stream_rng
from gat_sim.surfaces import SemanticSurface

__all__ = [
    "MAX_BYSTANDERS",
    "MAX_MOVE_EVENTS",
    "MAX_OBJECTS",
    "MAX_PRIOR_REMOVED",
    "ROBOT_START",
    "MoveEvent",
    "PriorMap",
    "Scene",
    "apply_object_pose",
    "reset_data",
    "sample_scene",
]

log = logging.getLogger(__name__)

#: Objects tried per move event before giving up.
MAX_EVENT_CANDIDATES = 8
DEFAULT_N_OBJECTS = (10, 16)
MAX_OBJECTS = 20  # 20 placed for every seed tried (0-19); 24 failed for 1 seed in 4
#: Most people walking in a scene (each a loop of waypoints in the free floor).
MAX_BYSTANDERS = 8
#: Most prior-map objects that no longer exist in the room.
MAX_PRIOR_REMOVED = 8
#: Most objects moving during an episode.
MAX_MOVE_EVENTS = 20
#: Robot start: in front of the training-room door, facing into the room.
ROBOT_START = Pose2D(9.0, 7.2, -math.pi / 2)
_PERSON_RGB = (0.8, 0.55, 0.45)  # skin-like colour of the bystander geoms


# --------------------------------------------------------------------------------------------
# Data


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
    """An object moving during the episode (teleported at ``time_s``).

    Attributes:
        time_s: Episode time of the move [s], finite and >= 0.
        object_id: The object that moves.
        before: Its pose before the move.
        after: Its pose after the move (the executor checks it lies on the room's floor, where
            it applies the events: :class:`gat_sim.executor.Executor`).

    Raises:
        InvalidArgumentError: ``time_s`` is not a finite number >= 0, ``object_id`` is not a
            non-empty string, or a pose is not a :class:`~gat_sim.footprints.Pose2D` (whose own
            check makes it finite).
    """

    time_s: float
    object_id: str
    before: Pose2D
    after: Pose2D

    def __post_init__(self) -> None:
        t = self.time_s
        if isinstance(t, bool) or not isinstance(t, (int, float)) or not 0.0 <= t < math.inf:
            raise InvalidArgumentError(
                f"MoveEvent time_s must be a finite number of seconds >= 0, got {t!r}"
            )
        if not isinstance(self.object_id, str) or not self.object_id:
            raise InvalidArgumentError(
                f"MoveEvent object_id must be a non-empty object id, got {self.object_id!r}"
            )
        for name in ("before", "after"):
            pose = getattr(self, name)
            if not isinstance(pose, Pose2D):
                raise InvalidArgumentError(f"MoveEvent {name} must be a Pose2D, got {pose!r}")

    def to_json(self) -> dict[str, object]:
        return {
            "time_s": round(self.time_s, 6),
            "object_id": self.object_id,
            "before": self.before.to_json(),
            "after": self.after.to_json(),
        }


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
                # A visual geom (group 2: cameras and LiDAR see it) and a group-3 copy (the
                # collision view draws it); no contacts, since a mocap body would push the robot
                # with unbounded force.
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
        mocap = [model.body(b).name for b in range(model.nbody) if model.body_mocapid[b] >= 0]
        raise UnknownNameError("mocap object", object_id, mocap)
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
    ids: ObjectIds,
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
            ObjectInstance(ids.next(cat), geom, ghost_pose, draw_usage(cat, rng, history_days))
        )
    to_place = [truth[oid] for oid in moved] + ghosts
    last: SamplingError | None = None
    for attempt in range(MAX_LAYOUTS):
        placer = Placer(room, stream_rng(seed, Stream.PRIOR, 1, attempt))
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
    placer = Placer(room, rng)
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
        n_bystanders: People walking around (0 to :data:`MAX_BYSTANDERS`).
        prior_moved: Objects whose prior pose is wrong (≤ n_objects - prior_added).
        prior_added: True objects missing from the prior (≤ n_objects).
        prior_removed: Prior objects that no longer exist (0 to :data:`MAX_PRIOR_REMOVED`).
        n_events: Objects moving during the episode (0 to :data:`MAX_MOVE_EVENTS`).
        episode_s: Horizon over which event times are drawn [s] (> 0).
        history_days: Length of the usage history [days] (1-365).

    Raises:
        InvalidArgumentError: an argument out of range (the message gives the range).
        SamplingError: placement failed within the capped attempts.
    """
    _check_count("seed", seed, 0, MAX_SEED)
    if n_objects is not None:
        _check_count("n_objects", n_objects, 1, MAX_OBJECTS)
    _check_count("n_bystanders", n_bystanders, 0, MAX_BYSTANDERS)
    _check_count("prior_removed", prior_removed, 0, MAX_PRIOR_REMOVED)
    _check_count("n_events", n_events, 0, MAX_MOVE_EVENTS)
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

    ids = ObjectIds()
    kinds = []
    for cat in draw_categories(n, rng):
        geom = make_geometry(cat, VARIANTS[cat][int(rng.integers(len(VARIANTS[cat])))])
        kinds.append((ids.next(cat), geom))
    _, poses = place_layout(room, seed, kinds)
    usage_rng = stream_rng(seed, Stream.USAGE)
    objects = [
        ObjectInstance(
            oid, geom, poses[oid], draw_usage(Category(geom.category), usage_rng, history_days)
        )
        for oid, geom in kinds
    ]
    objects.sort(key=lambda o: o.id)

    prior = _sample_prior(
        room, seed, objects, ids, prior_moved, prior_added, prior_removed, history_days
    )
    events = _sample_events(room, seed, objects, n_events, episode_s)

    # Bystanders, avoiding the true objects, the door leaf and the lounge furniture.
    by_rng = stream_rng(seed, Stream.BYSTANDERS)
    obstacles = [*room.fixed_obstacles()] + [object_footprint(o) for o in objects]
    bystanders = tuple(sample_bystander(k, room, obstacles, by_rng) for k in range(n_bystanders))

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
