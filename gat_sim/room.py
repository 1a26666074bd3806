"""The venue: an elderly-care training room with an adjoining corridor and lounge.

Plan view (interior dimensions, metres; walls 0.15 m thick outside these rectangles)::

    y
    10.55 +----------------------------------------------------------+
          |                 corridor  16.15 x 2.4                     |
     8.15 +--------------------[door]---+-------[ open 3 m ]---------+
     8.0  |                             |                             |
          |   training room  10 x 8     |    lounge  6 x 8            |
          |                             |                             |
     0.0  +---[win]---[win]---[win]-----+-----[win]-------[win]-------+
          0                            10 10.15                     16.15   x

- Training room 10 m × 8 m (the venue of the paper's E2, "a training room in an elderly care
  center"; the paper gives no size, the brief's 10 × 8 m is used). Objects are placed here.
- Corridor 2.4 m wide: the minimum clear width of corridors in health-care occupancies is 8 ft
  (2.44 m), NFPA 101 Life Safety Code §18.2.3.4; 2.4 m is used.
- Lounge 6 m × 8 m, open to the corridor over 3 m. Corridor and lounge are the public area of the
  paper's patrol experiment E1.
- Door of the training room 1.2 m wide, 2.1 m high (clear width of doors on accessible routes
  ≥ 0.815 m, ADA 2010 §404.2.3; 1.2 m suits beds and wheelchairs); its leaf is drawn standing
  open against the room side of the wall. Windows 1.5 m wide, sill 0.9 m, head 2.1 m.
- The lounge has fixed furniture (two sofas, an armchair, a coffee table): obstacles for the
  patrol task, not disinfection targets.
- Walls 2.8 m high, 0.15 m thick. No ceiling is modelled (so cameras can look from above): the
  LiDAR's upward beams (+15°) from 0.40 m would meet a 2.8 m ceiling only beyond 9 m anyway.

The room is added to a spec by :meth:`Room.add_to_spec`: floor ``floor``, wall boxes
``wall_<side>_<k>``, glass panes ``window_<k>/glass`` (visual only), the door leaf ``door_leaf``,
the lounge furniture ``lounge_<piece>_<k>`` (each box also has a ``<name>/visual`` twin).
Walls and the door leaf use the object collision bits (``contype=2, conaffinity=1``: they collide
with the robot only).
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from gat_sim.catalog import COLLISION_GROUP, OBJECT_CONAFFINITY, OBJECT_CONTYPE, VISUAL_GROUP
from gat_sim.footprints import Footprint, FootprintKind, Rect

__all__ = ["Opening", "Room", "WallBox", "default_room"]

WALL_T = 0.15  # wall thickness [m]
WALL_H = 2.8  # wall height [m]
DOOR_H = 2.1  # door head height [m]
SILL_H = 0.9  # window sill height [m]
HEAD_H = 2.1  # window head height [m]


@dataclass(frozen=True)
class WallBox:
    """An axis-aligned box of a wall: center (x, y, z) and half sizes [m]."""

    name: str
    center: tuple[float, float, float]
    half: tuple[float, float, float]

    def footprint(self, source: str = "wall") -> Footprint:
        return Footprint(
            name=self.name,
            kind=FootprintKind.RECT,
            center_xy=(self.center[0], self.center[1]),
            half_xy=(self.half[0], self.half[1]),
            yaw=0.0,
            z_min=self.center[2] - self.half[2],
            z_max=self.center[2] + self.half[2],
            source=source,
        )


@dataclass(frozen=True)
class Opening:
    """A door or window in a wall, as the gap it leaves: ``rect`` spans the wall thickness."""

    name: str
    kind: str  # "door", "opening" or "window"
    rect: Rect
    z_min: float
    z_max: float


@dataclass(frozen=True)
class Room:
    """The venue geometry (see the module docstring for the plan).

    Attributes:
        training_room: Interior of the training room [m]; objects are placed here.
        corridor: Interior of the corridor [m].
        lounge: Interior of the lounge [m].
        walls: Wall boxes (windows and doors are gaps between them).
        openings: Doors, the lounge opening and windows.
        door_leaf: The open door leaf, an obstacle along the wall.
        furniture: Fixed lounge furniture (sofas, armchair, coffee table) as boxes: obstacles of
            the patrol area, not disinfection targets.
        door_keepout: Region in front of the door kept free of objects [m].
    """

    training_room: Rect
    corridor: Rect
    lounge: Rect
    walls: tuple[WallBox, ...]
    openings: tuple[Opening, ...]
    door_leaf: WallBox
    door_keepout: Rect
    furniture: tuple[WallBox, ...] = ()

    @property
    def bounds(self) -> Rect:
        """Outer bounds of the whole venue including walls [m]."""
        return Rect(
            self.training_room.xmin - WALL_T,
            self.training_room.ymin - WALL_T,
            self.lounge.xmax + WALL_T,
            self.corridor.ymax + WALL_T,
        )

    @property
    def walkable(self) -> tuple[Rect, ...]:
        """Floor regions a person or the robot may stand on: the three interiors and the gaps
        of the doors and the lounge opening (before subtracting objects and the door leaf)."""
        gaps = tuple(o.rect for o in self.openings if o.kind != "window")
        return (self.training_room, self.corridor, self.lounge, *gaps)

    @property
    def patrol_area(self) -> tuple[Rect, ...]:
        """The public area of the patrol task E1: corridor and lounge."""
        return (self.corridor, self.lounge)

    def is_walkable(self, x: float, y: float, margin: float = 0.0) -> bool:
        """Whether ``(x, y)`` is inside a walkable region, ``margin`` [m] from its inner edges.

        The margin is applied per region, so near a door gap it is conservative.
        """
        return any(r.contains(x, y, margin) for r in self.walkable)

    def wall_between(
        self,
        a_xy: tuple[float, float],
        b_xy: tuple[float, float],
        height_m: float = 1.0,
        step_m: float = 0.05,
    ) -> bool:
        """Whether a wall box stands across the floor segment from ``a_xy`` to ``b_xy`` [m] at
        ``height_m`` above the floor (sampled every ``step_m``, less than the walls' 0.15 m
        thickness): what stands on one side is not seen from the other at that height, but
        through a door, the lounge opening or a window, where the only wall boxes are above or
        below it. The default 1 m lies between the depth camera's heights (0.5-1.6 m) and the
        catalog's surfaces (0.3-1.05 m)."""
        a, b = np.asarray(a_xy, dtype=float), np.asarray(b_xy, dtype=float)
        n = max(2, int(np.ceil(np.linalg.norm(b - a) / step_m)) + 1)
        pts = a + np.linspace(0.0, 1.0, n)[:, None] * (b - a)
        walls = [w for w in self.walls if abs(height_m - w.center[2]) <= w.half[2]]
        centre = np.array([w.center[:2] for w in walls])
        half = np.array([w.half[:2] for w in walls])
        inside = np.all(np.abs(pts[:, None, :] - centre[None]) <= half[None], axis=2)
        return bool(inside.any())

    def footprints(self) -> tuple[Footprint, ...]:
        """Walls and the door leaf as footprints (see :class:`gat_sim.footprints.Footprint`)."""
        return (
            *(w.footprint() for w in self.walls),
            self.door_leaf.footprint("door"),
            *(f.footprint("furniture") for f in self.furniture),
        )

    def fixed_obstacles(self) -> tuple[Footprint, ...]:
        """The door leaf and the lounge furniture (the footprints that are not walls)."""
        return tuple(f for f in self.footprints() if f.source != "wall")

    def add_to_spec(self, spec: mujoco.MjSpec) -> None:
        """Add floor, walls, window glass and door leaf to the spec's world body."""
        b = self.bounds
        cx, cy = b.center
        spec.add_material(name="floor_vinyl", rgba=[0.78, 0.76, 0.7, 1.0])
        spec.add_material(name="wall_paint", rgba=[0.93, 0.92, 0.88, 1.0])
        spec.add_material(name="window_glass", rgba=[0.6, 0.8, 0.95, 0.25])
        spec.add_material(name="door_wood", rgba=[0.55, 0.4, 0.28, 1.0])
        world = spec.worldbody
        world.add_geom(
            name="floor",
            type=mujoco.mjtGeom.mjGEOM_PLANE,
            size=[b.width / 2 + 1.0, b.depth / 2 + 1.0, 0.05],
            pos=[cx, cy, 0.0],
            material="floor_vinyl",
            contype=OBJECT_CONTYPE,
            conaffinity=OBJECT_CONAFFINITY,
            group=0,  # visual and collision at once (menagerie floors use group 0)
        )
        spec.add_material(name="upholstery", rgba=[0.45, 0.3, 0.35, 1.0])
        for w in (*self.walls, self.door_leaf, *self.furniture):
            if w is self.door_leaf:
                material = "door_wood"
            elif w in self.furniture:
                material = "door_wood" if "table" in w.name else "upholstery"
            else:
                material = "wall_paint"
            world.add_geom(
                name=w.name,
                type=mujoco.mjtGeom.mjGEOM_BOX,
                size=list(w.half),
                pos=list(w.center),
                material=material,
                contype=OBJECT_CONTYPE,
                conaffinity=OBJECT_CONAFFINITY,
                group=COLLISION_GROUP,
            )
            world.add_geom(
                name=f"{w.name}/visual",
                type=mujoco.mjtGeom.mjGEOM_BOX,
                size=list(w.half),
                pos=list(w.center),
                material=material,
                contype=0,
                conaffinity=0,
                group=VISUAL_GROUP,
            )
        for o in self.openings:
            if o.kind != "window":
                continue
            r = o.rect
            world.add_geom(
                name=f"{o.name}/glass",
                type=mujoco.mjtGeom.mjGEOM_BOX,
                size=[r.width / 2, r.depth / 2 * 0.1, (o.z_max - o.z_min) / 2],
                pos=[r.center[0], r.center[1], (o.z_max + o.z_min) / 2],
                material="window_glass",
                contype=0,
                conaffinity=0,
                group=VISUAL_GROUP,
            )

    def to_json(self) -> dict[str, object]:
        return {
            "bounds": self.bounds.to_json(),
            "training_room": self.training_room.to_json(),
            "corridor": self.corridor.to_json(),
            "lounge": self.lounge.to_json(),
            "walkable": [r.to_json() for r in self.walkable],
            "patrol_area": [r.to_json() for r in self.patrol_area],
            "door_keepout": self.door_keepout.to_json(),
            "openings": [
                {"name": o.name, "kind": o.kind, "rect": o.rect.to_json(), "z": [o.z_min, o.z_max]}
                for o in self.openings
            ],
            "wall_height_m": WALL_H,
        }


def _wall_x(
    name: str, y: float, x0: float, x1: float, gaps: list[tuple[float, float, float, float]]
) -> list[WallBox]:
    """Boxes of a wall along x at ``y`` from ``x0`` to ``x1``; gaps are (xa, xb, z_lo, z_hi)."""
    boxes: list[WallBox] = []
    t2 = WALL_T / 2

    def box(xa: float, xb: float, za: float, zb: float) -> None:
        if xb - xa > 1e-9 and zb - za > 1e-9:
            boxes.append(
                WallBox(
                    f"{name}_{len(boxes)}",
                    ((xa + xb) / 2, y, (za + zb) / 2),
                    ((xb - xa) / 2, t2, (zb - za) / 2),
                )
            )

    cursor = x0
    for xa, xb, z_lo, z_hi in sorted(gaps):
        box(cursor, xa, 0.0, WALL_H)
        box(xa, xb, 0.0, z_lo)  # below the gap (window sill)
        box(xa, xb, z_hi, WALL_H)  # above the gap (lintel)
        cursor = xb
    box(cursor, x1, 0.0, WALL_H)
    return boxes


def _wall_y(name: str, x: float, y0: float, y1: float) -> list[WallBox]:
    t2 = WALL_T / 2
    return [WallBox(f"{name}_0", (x, (y0 + y1) / 2, WALL_H / 2), (t2, (y1 - y0) / 2, WALL_H / 2))]


def default_room() -> Room:
    """The venue of every scene (see the module docstring)."""
    t = WALL_T
    room = Rect(0.0, 0.0, 10.0, 8.0)
    lounge = Rect(10.0 + t, 0.0, 16.0 + t, 8.0)
    corridor = Rect(0.0, 8.0 + t, 16.0 + t, 8.0 + t + 2.4)
    x_in, x_out = room.xmin - t, lounge.xmax + t
    door = (8.6, 9.8)
    lounge_open = (11.5, 14.5)
    windows = [(1.25, 2.75), (4.25, 5.75), (7.25, 8.75), (11.25, 12.75), (14.25, 15.75)]
    walls: list[WallBox] = []
    walls += _wall_x(
        "wall_south", -t / 2, x_in, x_out, [(a, b, SILL_H, HEAD_H) for a, b in windows]
    )
    walls += _wall_x(
        "wall_middle",
        8.0 + t / 2,
        x_in,
        x_out,
        [(door[0], door[1], 0.0, DOOR_H), (lounge_open[0], lounge_open[1], 0.0, WALL_H)],
    )
    walls += _wall_x("wall_north", corridor.ymax + t / 2, x_in, x_out, [])
    walls += _wall_y("wall_west", -t / 2, 0.0, corridor.ymax)
    walls += _wall_y("wall_east", x_out - t / 2, 0.0, corridor.ymax)
    walls += _wall_y("wall_room_lounge", 10.0 + t / 2, 0.0, 8.0)
    openings = [
        Opening("door_0", "door", Rect(door[0], 8.0, door[1], 8.0 + t), 0.0, DOOR_H),
        Opening(
            "lounge_opening",
            "opening",
            Rect(lounge_open[0], 8.0, lounge_open[1], 8.0 + t),
            0.0,
            WALL_H,
        ),
    ]
    for k, (a, b) in enumerate(windows):
        openings.append(Opening(f"window_{k}", "window", Rect(a, -t, b, 0.0), SILL_H, HEAD_H))
    leaf_w = door[1] - door[0]
    # Leaf hinged at the door's east jamb, opened 90° into the room against ... the free wall
    # stretch between the jamb and the east wall (0.2 m), 0.04 m thick.
    door_leaf = WallBox(
        "door_leaf", (door[1] + 0.02, 8.0 - leaf_w / 2, DOOR_H / 2), (0.02, leaf_w / 2, DOOR_H / 2)
    )
    keepout = Rect(door[0] - 0.4, 8.0 - 1.8, room.xmax, 8.0)
    # Lounge furniture, simplified to boxes: a 3-seat sofa (2.0 × 0.9 × 0.85 m) on the south wall
    # with a coffee table (1.1 × 0.6 × 0.45 m) in front, a second sofa on the east wall and an
    # armchair (0.8 × 0.8 × 0.9 m); typical upholstered-furniture sizes.
    x0 = lounge.xmin
    furniture = (
        WallBox("lounge_sofa_0", (x0 + 3.0, 0.47, 0.425), (1.0, 0.45, 0.425)),
        WallBox("lounge_coffee_table_0", (x0 + 3.0, 1.75, 0.225), (0.55, 0.3, 0.225)),
        WallBox("lounge_sofa_1", (lounge.xmax - 0.47, 4.5, 0.425), (0.45, 1.0, 0.425)),
        WallBox("lounge_armchair_0", (x0 + 1.0, 2.0, 0.45), (0.4, 0.4, 0.45)),
    )
    return Room(
        room, corridor, lounge, tuple(walls), tuple(openings), door_leaf, keepout, furniture
    )
