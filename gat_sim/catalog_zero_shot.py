"""Zero-shot objects: categories the planner has no templates for, and how scenes get them.

The zero-shot scenario (paper, Sec. III-B) asks the robot to disinfect objects of categories it
has never seen. Their geometry lives here, apart from the catalog's five categories
(:data:`gat_sim.catalog.Category`), so that nothing that reads the catalog's vocabulary (the
instruction grounding, the part naming of :mod:`gat_sim.perception.naming`) can learn it; the
true semantic surfaces exist only to judge the dose. Same object frame as the catalog: origin
on the floor at the footprint's centre, z up, +x the front.

- **Walker** (four-wheel rollator, variant ``rollator``): 0.62 m wide, 0.66 m long, handle grips
  at 0.90 m, a seat board at 0.56 m between the side frames. Typical of rollators tested to
  ISO 11199-2 (handle heights adjustable about 0.78-0.95 m, seat heights 0.5-0.6 m). Surfaces:
  the seat, and the two grips (cylinders along x; their surface is the top half's projection, as
  for the catalog's handles).
- **Bedside cabinet** (variant ``drawer_door``): a 0.48 x 0.45 m body, 0.78 m high, with a top
  board, a drawer front and a handle bar; hospital bedside cabinets are about 0.45-0.5 m wide and
  deep and 0.75-0.8 m high (typical catalogue sizes). Surfaces: the top and the drawer front.

:func:`with_zero_shot_objects` puts them into a sampled scene by *replacing* objects whose
footprint rectangle contains the new object's (so the scene's clearance rules still hold, the
new one being smaller), keeping the pose and the usage history.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from gat_sim.catalog import (
    Category,
    ObjectGeometry,
    ObjectInstance,
    Part,
    SurfaceDecl,
    ZeroShotCategory,
)
from gat_sim.errors import InvalidArgumentError, UnknownNameError
from gat_sim.footprints import Pose2D
from gat_sim.scene import Scene

__all__ = ["ZERO_SHOT_VARIANTS", "make_zero_shot_geometry", "with_zero_shot_objects"]

#: Variants per zero-shot category.
ZERO_SHOT_VARIANTS: dict[ZeroShotCategory, tuple[str, ...]] = {
    ZeroShotCategory.WALKER: ("rollator",),
    ZeroShotCategory.BEDSIDE_CABINET: ("drawer_door",),
}

_UP = (0.0, 0.0, 1.0)
_X = (1.0, 0.0, 0.0)
_FRONT = _X
_Y = (0.0, 1.0, 0.0)
_FRAME = (0.35, 0.36, 0.4, 1.0)
_GRIP = (0.1, 0.1, 0.1, 1.0)
_SEAT = (0.2, 0.3, 0.55, 1.0)
_CABINET = (0.85, 0.83, 0.78, 1.0)
_DRAWER = (0.7, 0.75, 0.8, 1.0)


def _walker() -> tuple[list[Part], list[SurfaceDecl]]:
    hx, hy, tube, grip_z, seat_z = 0.33, 0.31, 0.0125, 0.90, 0.56
    parts = []
    for side, sy in (("left", 1.0), ("right", -1.0)):
        y = sy * (hy - tube)
        parts += [
            Part(
                f"post_front_{side}",
                "box",
                (hx - 0.05, y, grip_z / 2),
                (tube, tube, grip_z / 2),
                rgba=_FRAME,
            ),
            Part(
                f"post_rear_{side}",
                "box",
                (-hx + 0.1, y, grip_z / 2),
                (tube, tube, grip_z / 2),
                rgba=_FRAME,
            ),
            Part(f"rail_{side}", "box", (0.0, y, 0.25), (hx - 0.05, tube, tube), rgba=_FRAME),
            Part(
                f"handle_{side}",
                "cylinder",
                (-hx + 0.1, y, grip_z + 0.016),
                (0.016, 0.07, 0.0),
                "x",
                _GRIP,
            ),
        ]
    parts.append(
        Part("seat", "box", (0.02, 0.0, seat_z - 0.015), (0.2, hy - 2 * tube, 0.015), rgba=_SEAT)
    )
    surfaces = [
        SurfaceDecl("seat", (0.02, 0.0, seat_z), _UP, _X, 0.2, hy - 2 * tube),
        SurfaceDecl("handle_left", (-hx + 0.1, hy - tube, grip_z + 0.032), _UP, _X, 0.07, 0.016),
        SurfaceDecl("handle_right", (-hx + 0.1, -hy + tube, grip_z + 0.032), _UP, _X, 0.07, 0.016),
    ]
    return parts, surfaces


def _bedside_cabinet() -> tuple[list[Part], list[SurfaceDecl]]:
    hx, hy, height, top_t = 0.225, 0.24, 0.78, 0.02
    body_h = height - top_t
    parts = [
        Part(
            "body", "box", (0.0, 0.0, body_h / 2), (hx - 0.01, hy - 0.01, body_h / 2), rgba=_CABINET
        ),
        Part("top", "box", (0.0, 0.0, height - top_t / 2), (hx, hy, top_t / 2), rgba=_CABINET),
        Part("drawer", "box", (hx - 0.005, 0.0, 0.62), (0.005, hy - 0.03, 0.09), rgba=_DRAWER),
        Part("drawer_handle", "box", (hx + 0.015, 0.0, 0.66), (0.01, 0.08, 0.008), rgba=_FRAME),
    ]
    surfaces = [
        SurfaceDecl("top", (0.0, 0.0, height), _UP, _X, hx, hy),
        SurfaceDecl("drawer", (hx, 0.0, 0.62), _FRONT, _Y, hy - 0.03, 0.09),
    ]
    return parts, surfaces


_BUILDERS = {ZeroShotCategory.WALKER: _walker, ZeroShotCategory.BEDSIDE_CABINET: _bedside_cabinet}
_CACHE: dict[tuple[ZeroShotCategory, str], ObjectGeometry] = {}


def make_zero_shot_geometry(category: ZeroShotCategory | str, variant: str) -> ObjectGeometry:
    """The geometry of a zero-shot variant (cached).

    Raises:
        UnknownNameError: unknown category or variant; the message lists the valid ones.
    """
    try:
        cat = ZeroShotCategory(category)
    except ValueError:
        raise UnknownNameError(
            "zero-shot category", category, [c.value for c in ZeroShotCategory]
        ) from None
    if variant not in ZERO_SHOT_VARIANTS[cat]:
        raise UnknownNameError(f"{cat.value} variant", variant, ZERO_SHOT_VARIANTS[cat])
    key = (cat, variant)
    if key not in _CACHE:
        parts, surfaces = _BUILDERS[cat]()
        _CACHE[key] = ObjectGeometry(cat, variant, tuple(parts), tuple(surfaces))
    return _CACHE[key]


def _fits_inside(small: ObjectGeometry, big: ObjectGeometry) -> bool:
    return all(s <= b for s, b in zip(small.bbox_half, big.bbox_half, strict=True))


def with_zero_shot_objects(
    scene: Scene, categories: tuple[ZeroShotCategory, ...] = tuple(ZeroShotCategory)
) -> Scene:
    """The scene with one object per zero-shot category replacing a larger one (the first, by
    id, whose footprint contains the new one's), at the same footprint centre and heading.

    The prior map, events and bystanders are left as they are: use it with a scene sampled with
    no prior differences and no events (the no-prior and zero-shot scenarios have no prior).

    Raises:
        InvalidArgumentError: no object of the scene is large enough for a category.
    """
    objects = list(scene.objects)
    taken: set[str] = set()
    counts: dict[ZeroShotCategory, int] = {}
    for cat in categories:
        geom = make_zero_shot_geometry(cat, ZERO_SHOT_VARIANTS[cat][0])
        host = next(
            (
                o
                for o in objects
                if o.id not in taken
                and isinstance(o.category, Category)
                and _fits_inside(geom, o.geometry)
            ),
            None,
        )
        if host is None:
            raise InvalidArgumentError(
                f"scene seed {scene.seed}: no object is large enough to make room for a "
                f"{cat.value} (half footprint {geom.bbox_half} m)"
            )
        # Same world footprint centre: shift the object frame by the bounding boxes' offsets.
        (cx, cy), _, yaw = host.obb()
        c, s = np.cos(yaw), np.sin(yaw)
        off = np.array(geom.bbox_center)
        pose = Pose2D(cx - (c * off[0] - s * off[1]), cy - (s * off[0] + c * off[1]), yaw)
        k = counts.get(cat, 0)
        counts[cat] = k + 1
        new = ObjectInstance(f"{cat.value}_{k:02d}", geom, pose, host.usage)
        objects[objects.index(host)] = new
        taken.add(new.id)
    objects.sort(key=lambda o: o.id)
    return dataclasses.replace(scene, objects=tuple(objects))
