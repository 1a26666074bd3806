"""Plain-data 2D geometry of the world: planar poses and obstacle footprints.

A :class:`Footprint` is the vertical projection of one obstacle (a wall piece, a door leaf, one
part of an object) onto the floor, as an oriented rectangle or a circle, together with the height
band ``[z_min, z_max]`` it occupies. The occupancy grid of the navigation stack is built from these
(``Scene.footprints()``); nothing here depends on MuJoCo.

Conventions: metres, radians, world frame, z up; ``yaw`` is the rotation of the rectangle's local
x axis from the world x axis, counter-clockwise seen from above.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum

import numpy as np

from gat_sim.errors import InvalidArgumentError

__all__ = [
    "FULL_HEIGHT_M",
    "Footprint",
    "FootprintKind",
    "Pose2D",
    "Rect",
    "obb_gap_ok",
    "obb_overlap",
    "wrap_angle",
]


#: Top [m] of an obstacle given without a height (:meth:`Footprint.rect`, :meth:`Footprint.circle`):
#: unbounded, i.e. it blocks the robot at every height.
FULL_HEIGHT_M = math.inf


def wrap_angle(angle: float) -> float:
    """Angle wrapped to [-π, π) [rad]."""
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


@dataclass(frozen=True)
class Pose2D:
    """A planar pose: position ``(x, y)`` in [m] and heading ``yaw`` in [rad]."""

    x: float
    y: float
    yaw: float = 0.0

    def __post_init__(self) -> None:
        if not all(math.isfinite(v) for v in (self.x, self.y, self.yaw)):
            raise InvalidArgumentError(f"Pose2D needs finite numbers, got {self}")

    def transform(self, local_xy: np.ndarray) -> np.ndarray:
        """World coordinates of points given in this pose's frame; ``local_xy`` shape (..., 2)."""
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        local_xy = np.asarray(local_xy, dtype=float)
        x = c * local_xy[..., 0] - s * local_xy[..., 1] + self.x
        y = s * local_xy[..., 0] + c * local_xy[..., 1] + self.y
        return np.stack([x, y], axis=-1)

    def to_json(self) -> dict[str, float]:
        return {"x": round(self.x, 6), "y": round(self.y, 6), "yaw": round(self.yaw, 6)}


@dataclass(frozen=True)
class Rect:
    """An axis-aligned rectangle ``[xmin, xmax] × [ymin, ymax]`` in [m]."""

    xmin: float
    ymin: float
    xmax: float
    ymax: float

    def __post_init__(self) -> None:
        if not (self.xmax > self.xmin and self.ymax > self.ymin):
            raise InvalidArgumentError(f"Rect needs xmax > xmin and ymax > ymin, got {self}")

    @property
    def center(self) -> tuple[float, float]:
        return (0.5 * (self.xmin + self.xmax), 0.5 * (self.ymin + self.ymax))

    @property
    def width(self) -> float:
        return self.xmax - self.xmin

    @property
    def depth(self) -> float:
        return self.ymax - self.ymin

    @property
    def area_m2(self) -> float:
        return self.width * self.depth

    def contains(self, x: float, y: float, margin: float = 0.0) -> bool:
        """Whether ``(x, y)`` lies inside the rectangle shrunk by ``margin`` [m]."""
        return (
            self.xmin + margin <= x <= self.xmax - margin
            and self.ymin + margin <= y <= self.ymax - margin
        )

    def shrunk(self, margin: float) -> Rect:
        return Rect(self.xmin + margin, self.ymin + margin, self.xmax - margin, self.ymax - margin)

    def to_json(self) -> list[float]:
        return [round(v, 6) for v in (self.xmin, self.ymin, self.xmax, self.ymax)]


class FootprintKind(str, Enum):
    RECT = "rect"
    CIRCLE = "circle"


@dataclass(frozen=True)
class Footprint:
    """The floor projection of one obstacle.

    Attributes:
        name: The MuJoCo geom it comes from (``"wall_south_0"``, ``"chair_03/leg_1"``).
        kind: ``rect`` (oriented rectangle) or ``circle``.
        center_xy: Center in [m], world frame.
        half_xy: Half sizes along the rectangle's local x and y in [m]; for a circle both are the
            radius.
        yaw: Rotation of the rectangle's local x axis from world x [rad] (0 for circles).
        z_min: Lowest point of the obstacle above the floor [m].
        z_max: Highest point [m]. A grid builder for the robot keeps every footprint with
            ``z_min`` below the robot's height (1.8 m, the mast): that is all of them, since
            the mast cannot pass under a table top or an armrest.
        source: ``"wall"``, ``"door"`` or the object id the part belongs to.
    """

    name: str
    kind: FootprintKind
    center_xy: tuple[float, float]
    half_xy: tuple[float, float]
    yaw: float
    z_min: float
    z_max: float
    source: str

    def __post_init__(self) -> None:
        for name, v in (("center_xy", self.center_xy), ("half_xy", self.half_xy)):
            if len(v) != 2 or not all(math.isfinite(float(c)) for c in v):
                raise InvalidArgumentError(f"{name} must be two finite numbers [m], got {v}")
        if min(self.half_xy) <= 0:
            raise InvalidArgumentError(f"half_xy must be > 0 m, got {self.half_xy}")
        if not math.isfinite(self.yaw):
            raise InvalidArgumentError(f"yaw must be finite, got {self.yaw}")

    @classmethod
    def rect(
        cls,
        center_xy: tuple[float, float],
        half_xy: tuple[float, float],
        yaw: float = 0.0,
        name: str = "",
        *,
        z_range_m: tuple[float, float] = (0.0, FULL_HEIGHT_M),
    ) -> Footprint:
        """An oriented rectangle obstacle (``z_range_m`` default: floor to ceiling)."""
        return cls(
            name,
            FootprintKind.RECT,
            (float(center_xy[0]), float(center_xy[1])),
            (float(half_xy[0]), float(half_xy[1])),
            float(yaw),
            float(z_range_m[0]),
            float(z_range_m[1]),
            name,
        )

    @classmethod
    def circle(
        cls,
        center_xy: tuple[float, float],
        radius_m: float,
        name: str = "",
        *,
        z_range_m: tuple[float, float] = (0.0, FULL_HEIGHT_M),
    ) -> Footprint:
        """A disk obstacle (a person, a round table, a pole)."""
        r = float(radius_m)
        return cls(
            name,
            FootprintKind.CIRCLE,
            (float(center_xy[0]), float(center_xy[1])),
            (r, r),
            0.0,
            float(z_range_m[0]),
            float(z_range_m[1]),
            name,
        )

    @property
    def bounding_radius_m(self) -> float:
        """Radius of the smallest disk about the center that holds the footprint [m]."""
        if self.kind is FootprintKind.CIRCLE:
            return self.half_xy[0]
        return math.hypot(*self.half_xy)

    def signed_distance(self, xy: np.ndarray) -> np.ndarray:
        """Exact signed distance [m] from points ``xy`` (..., 2) to the footprint (< 0 inside)."""
        d = np.asarray(xy, dtype=float) - np.asarray(self.center_xy)
        if self.kind is FootprintKind.CIRCLE:
            return np.linalg.norm(d, axis=-1) - self.half_xy[0]
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        local = np.stack([c * d[..., 0] + s * d[..., 1], -s * d[..., 0] + c * d[..., 1]], axis=-1)
        q = np.abs(local) - np.asarray(self.half_xy)
        outside = np.linalg.norm(np.maximum(q, 0.0), axis=-1)
        inside = np.minimum(np.max(q, axis=-1), 0.0)
        return outside + inside

    def corners(self) -> np.ndarray:
        """Corners of the rectangle (or of the circle's bounding square), shape (4, 2) [m]."""
        hx, hy = self.half_xy
        local = np.array([[hx, hy], [-hx, hy], [-hx, -hy], [hx, -hy]])
        return Pose2D(self.center_xy[0], self.center_xy[1], self.yaw).transform(local)

    def aabb(self) -> tuple[float, float, float, float]:
        """``(xmin, ymin, xmax, ymax)`` [m]."""
        if self.kind is FootprintKind.CIRCLE:
            r = self.half_xy[0]
            cx, cy = self.center_xy
            return (cx - r, cy - r, cx + r, cy + r)
        c = self.corners()
        return (
            float(c[:, 0].min()),
            float(c[:, 1].min()),
            float(c[:, 0].max()),
            float(c[:, 1].max()),
        )

    def contains(self, x: float, y: float, margin: float = 0.0) -> bool:
        """Whether the point is inside the footprint grown by ``margin`` [m] (rect: square grow)."""
        dx, dy = x - self.center_xy[0], y - self.center_xy[1]
        if self.kind is FootprintKind.CIRCLE:
            return dx * dx + dy * dy <= (self.half_xy[0] + margin) ** 2
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        lx, ly = c * dx + s * dy, -s * dx + c * dy
        return abs(lx) <= self.half_xy[0] + margin and abs(ly) <= self.half_xy[1] + margin

    def to_json(self) -> dict[str, object]:
        return {
            "name": self.name,
            "kind": self.kind.value,
            "center_xy": [round(v, 6) for v in self.center_xy],
            "half_xy": [round(v, 6) for v in self.half_xy],
            "yaw": round(self.yaw, 6),
            "z_min": round(self.z_min, 6),
            "z_max": round(self.z_max, 6),
            "source": self.source,
        }


def _axes(yaw: float) -> tuple[tuple[float, float], tuple[float, float]]:
    c, s = math.cos(yaw), math.sin(yaw)
    return (c, s), (-s, c)


def _projected_radius(
    half: tuple[float, float],
    axes: tuple[tuple[float, float], tuple[float, float]],
    axis: tuple[float, float],
) -> float:
    """Half the length of a rectangle's projection on ``axis`` [m]."""
    return half[0] * abs(axis[0] * axes[0][0] + axis[1] * axes[0][1]) + half[1] * abs(
        axis[0] * axes[1][0] + axis[1] * axes[1][1]
    )


def obb_overlap(
    c1: tuple[float, float],
    h1: tuple[float, float],
    yaw1: float,
    c2: tuple[float, float],
    h2: tuple[float, float],
    yaw2: float,
) -> bool:
    """Whether two oriented rectangles overlap (separating-axis test).

    Args:
        c1, c2: Centers [m].
        h1, h2: Half sizes along each rectangle's local axes [m].
        yaw1, yaw2: Orientations [rad].
    """
    a1 = _axes(yaw1)
    a2 = _axes(yaw2)
    d = (c2[0] - c1[0], c2[1] - c1[1])
    for axis in (*a1, *a2):
        r1 = _projected_radius(h1, a1, axis)
        r2 = _projected_radius(h2, a2, axis)
        if abs(d[0] * axis[0] + d[1] * axis[1]) > r1 + r2:
            return False
    return True


def obb_gap_ok(
    c1: tuple[float, float],
    h1: tuple[float, float],
    yaw1: float,
    c2: tuple[float, float],
    h2: tuple[float, float],
    yaw2: float,
    gap: float,
) -> bool:
    """Whether two oriented rectangles are separated by at least ``gap`` [m].

    Conservative: each rectangle is grown by ``gap / 2`` on every side (a square grow, not a
    rounded one), so near corners the true gap can be up to √2 larger than required.
    """
    g = 0.5 * gap
    return not obb_overlap(c1, (h1[0] + g, h1[1] + g), yaw1, c2, (h2[0] + g, h2[1] + g), yaw2)
