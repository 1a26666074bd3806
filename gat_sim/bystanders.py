"""People walking about the venue: :class:`Bystander` and the sampler of their loops.

A bystander walks a closed loop of waypoints at constant speed (0.5-1.2 m/s: older adults'
comfortable gait speed is about 1.1-1.3 m/s in community samples, Bohannon 1997, *Age Ageing*
26:15-19; care-home residents walk slower), routed through the door and the lounge opening,
avoiding objects (:func:`sample_bystander`). The scene gives each one a mocap body
``person_<k>`` (:meth:`gat_sim.scene.Scene.build_spec`).
"""

from __future__ import annotations

import bisect
import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from gat_sim.catalog import ObjectInstance
from gat_sim.errors import SamplingError
from gat_sim.footprints import Footprint, FootprintKind
from gat_sim.room import Room

__all__ = [
    "PERSON_HEIGHT_M",
    "PERSON_RADIUS_M",
    "Bystander",
    "object_footprint",
    "sample_bystander",
]

#: A person's body as the simulator models it: a capsule of this radius [m] (shoulder half-width
#: of an adult, about 0.18 m) and height [m] (1.68 m, an adult's stature).
PERSON_RADIUS_M = 0.18
PERSON_HEIGHT_M = 1.68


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
    # Cumulative loop length at each corner [m] and the closed loop's corners, as plain floats:
    # position_at runs every control step for every person, where numpy's per-call cost is most
    # of the time (same arithmetic, same results).
    _cum: tuple[float, ...] = field(init=False, repr=False, compare=False)
    _loop: tuple[tuple[float, float], ...] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        pts = np.array(self.waypoints + self.waypoints[:1], dtype=float)
        seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
        cum = np.concatenate([[0.0], np.cumsum(seg)])
        object.__setattr__(self, "_cum", tuple(float(c) for c in cum))
        loop = tuple((float(x), float(y)) for x, y in self.waypoints + self.waypoints[:1])
        object.__setattr__(self, "_loop", loop)

    @property
    def loop_length_m(self) -> float:
        return self._cum[-1]

    def position_at(self, t_s: float) -> tuple[float, float, float]:
        """(x [m], y [m], heading [rad]) at time ``t_s`` [s]."""
        cum = self._cum
        s = (self.phase_m + self.speed_mps * t_s) % cum[-1]
        k = min(bisect.bisect_right(cum, s) - 1, len(self.waypoints) - 1)
        (ax, ay), (bx, by) = self._loop[k], self._loop[k + 1]
        seg = cum[k + 1] - cum[k]
        frac = (s - cum[k]) / seg if seg > 0 else 0.0
        return ax + (bx - ax) * frac, ay + (by - ay) * frac, math.atan2(by - ay, bx - ax)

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


def object_footprint(o: ObjectInstance) -> Footprint:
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


def sample_bystander(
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
