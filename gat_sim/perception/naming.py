"""Part names for measured planes: template part names for known categories, ``plane_k`` else.

The geometry a planner uses is always the measured plane; only the *name* comes from the catalog,
and only for a category the planner has templates for (:data:`gat_sim.catalog.Category`). A known
category's vocabulary is the union over its variants of its semantic surfaces' part names, each
with its orientation (``up`` or ``side``; a measured plane is ``up`` when its normal is within
45 deg of vertical, :data:`NAMING_UP_MIN_COS`) and its height above the floor (objects stand
upright, so height does not depend on the unknown pose).

:func:`name_planes` assigns planes to the parts of the variant that explains them best (a linear
assignment on the height difference plus ``area_weight_m`` times the log area ratio plus
``tilt_weight_m`` times the plane's angle from its part's orientation, planes of
the wrong orientation or more than ``max_dz_up_m`` (upward) or ``max_dz_m`` (side) off
excluded, and a measured bar only for a part no wider than a bar: seed 0's pedals were named
after bars 21-22 cm away), most parts matched first, then the smallest total cost.

**The layout.** Height, orientation and area do not say where a part sits in the object: on
zero-shot seed 0 a chair's left armrest was named after a strip 0.5 m away, and a recumbent
bike's handle after a plane 0.9 m from it. So the variant's template is registered to the first
assignment (:func:`_layout_pose`: the area-weighted 2-D rigid fit of the parts' template centres
to their planes' centres; the parts with no side fix the yaw where they can, a seat and a back,
else the left/right pairs join, each tried both ways; pairs beyond their part's reach are left
out of a refit), and the assignment is made again with the distance of each plane to where the
registered template puts the part added to the cost, a plane beyond the part's reach excluded.
Where the first assignment's parts with no side are a single part (an arm-crank trainer's head,
a pedal trainer's console), its errors decide the yaw, so the layout is also tried in the pose
that part fixes with each plane a sided part may be named after (:func:`_pose_hypotheses`), and
the pose that names the most parts at the least cost is kept.
A part's reach is its larger half extent (a piece of a large plane seen alone has its centre
off the part's) plus ``max_layout_m`` (the registration's error). ``benchmarks/
bench_scenarios.py --seeds 0 1 2 3 4 5``: 150 -> 151 of 178 requested surfaces at Φ_target in
no_prior, 147 -> 153 of 192 in zero_shot (under-dosed 23 -> 10), with the reach; the pedal
named after a duplicate plane of the other pedal, 27 cm off, is unnamed since.

Parts that differ only by side (``armrest_left`` / ``armrest_right``) and were both matched with
the layout are named by it. Otherwise they are told apart by the side of the object they are on,
relative to the front: the normal of a matched ``side`` plane (a chair's back faces front) or,
without one, the direction from the object's centroid to the cameras (one part of a pair alone
fits the template's mirror image as well as the template). A plane
no part explains, and every plane of an unknown category, is named ``plane_k`` (k counting the
unnamed planes by decreasing area).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cache

import numpy as np
from scipy.optimize import linear_sum_assignment

from gat_sim.catalog import VARIANTS, Category, make_geometry
from gat_sim.perception.planes import UP_MIN_COS, MeasuredPlane, PlaneFitConfig

__all__ = [
    "UNNAMED_PREFIX",
    "PartSlot",
    "known_categories",
    "missing_part_spots",
    "name_planes",
    "part_orientations",
    "part_slots",
]

#: :func:`name_planes`' defaults (its docstring says what each is).
MAX_DZ_M = 0.12
#: An upward plane's height is its part's to a centimetre or two, however much of it was seen
#: (zero-shot seed 0's demo: every upward plane named after its true part within 1.5 cm), while a
#: side plane's centre moves with the part of it seen. 5 cm keeps a pedal trainer's crank
#: housing top, 10.5 cm above the pedals, from taking both pedals' names (that demo's sweeps
#: of it left the true pedals at 0.1-0.4 mJ/cm² and no view looked for them).
MAX_DZ_UP_M = 0.05
AREA_WEIGHT_M = 0.05
#: Per radian of a plane's tilt from its part's orientation (level or upright): of two planes
#: RANSAC cut from one pedal (seed 1: 2.6° and 26° off level, 1 cm apart in height), the level
#: one is the pedal's top, the other its edge's mix of top and side.
TILT_WEIGHT_M = 0.05
REAR_PENALTY_M = 0.1
MAX_LAYOUT_M = 0.08

#: A plane is named after an upward part when its normal is nearer vertical than horizontal
#: (within 45°): the catalog's surfaces are level or upright, and the plane fit's tilt of a small
#: plane is its error (a pedal's measured 17-28°, beyond :data:`UP_MIN_COS`' 25°).
NAMING_UP_MIN_COS = math.cos(math.radians(45.0))

#: Name prefix of a plane no template part explains (``plane_0``, ``plane_1``...).
UNNAMED_PREFIX = "plane_"
_SIDES = (("_left", 1.0), ("_right", -1.0))


@dataclass(frozen=True)
class PartSlot:
    """A semantic part a known category's variant has.

    Attributes:
        part: Part name.
        up: Whether its normal points up.
        z_m: Height of its centre above the floor [m].
        side: +1 for a ``*_left`` part, -1 for ``*_right``, 0 otherwise.
        area_m2: Its area [m^2] (a tie-breaker between planes at the same height).
        half_width_m: Its smaller half extent [m] (the radius of a disk): a measured bar is
            named only after a part no wider than a bar.
        xy_m: Its centre in the object frame [m] (+x the front): where it sits in the layout.
        half_length_m: Its larger half extent [m]: how far a piece of it seen alone (a
            partial plane) may have its centre from the part's.
    """

    part: str
    up: bool
    z_m: float
    side: float
    area_m2: float
    half_width_m: float
    xy_m: tuple[float, float]
    half_length_m: float

    @property
    def pair(self) -> str | None:
        """The name a left/right pair shares (``armrest`` for ``armrest_left``); None for a
        part with no side."""
        return self.part.rsplit("_", 1)[0] if self.side else None


def known_categories() -> tuple[str, ...]:
    """Category names the planner has templates for."""
    return tuple(c.value for c in Category)


@cache
def part_slots(category: str) -> dict[str, tuple[PartSlot, ...]]:
    """Per variant of a known category, its parts (empty for an unknown category)."""
    if category not in known_categories():
        return {}
    cat = Category(category)
    out = {}
    for variant in VARIANTS[cat]:
        slots = []
        for s in make_geometry(cat, variant).surfaces:
            side = next((sign for suffix, sign in _SIDES if s.part.endswith(suffix)), 0.0)
            area = math.pi * s.half_u**2 if s.shape == "disk" else 4 * s.half_u * s.half_v
            up = s.normal[2] >= UP_MIN_COS
            slots.append(
                PartSlot(
                    s.part,
                    up,
                    s.center[2],
                    side,
                    area,
                    min(s.half_u, s.half_v),
                    (float(s.center[0]), float(s.center[1])),
                    max(s.half_u, s.half_v),
                )
            )
        out[variant] = tuple(slots)
    return out


@cache
def part_orientations(category: str) -> dict[str, bool]:
    """Per part name of a known category, whether its surface faces up (True) or is upright
    (False), where every variant agrees (empty for an unknown category). The catalog's upward
    surfaces are level (normal +z) and its others upright (normal horizontal)."""
    seen: dict[str, set[bool]] = {}
    for slots in part_slots(category).values():
        for s in slots:
            seen.setdefault(s.part, set()).add(s.up)
    return {part: ups.pop() for part, ups in seen.items() if len(ups) == 1}


def name_planes(
    category: str,
    planes: Sequence[MeasuredPlane],
    camera_dir_xy: np.ndarray | None = None,
    *,
    max_dz_m: float = MAX_DZ_M,
    max_dz_up_m: float = MAX_DZ_UP_M,
    area_weight_m: float = AREA_WEIGHT_M,
    tilt_weight_m: float = TILT_WEIGHT_M,
    rear_penalty_m: float = REAR_PENALTY_M,
    bar_max_radius_m: float = PlaneFitConfig.bar_max_radius_m,
    max_layout_m: float = MAX_LAYOUT_M,
) -> list[str]:
    """A name per plane, in the order given (see the module docstring).

    Args:
        category: The detector's label.
        planes: The object's measured planes.
        camera_dir_xy: Mean horizontal direction from the object to the cameras that saw it
            (the front guess when no side plane is matched).
        max_dz_m: Largest height difference of a side plane and its part [m].
        max_dz_up_m: Largest height difference of an upward plane and its part [m].
        area_weight_m: Cost [m] per unit of |log(area ratio)| of a plane and its part.
        tilt_weight_m: Cost [m] per radian of a plane's angle from its part's orientation.
        rear_penalty_m: Cost [m] added to a side plane facing away from every upward plane of
            the object (the rear face of a back: the catalog's side parts face the seat).
        bar_max_radius_m: The plane fit's widest bar [m]: a measured bar
            (:attr:`MeasuredPlane.bar`) is named only after a part no wider (a handle, a grip
            bar, an armrest), never after a pedal or a seat.
        max_layout_m: Farthest a plane may lie from where the registered template puts its part,
            beyond the part's larger half extent [m] (module docstring: the layout).
    """
    rules = _Rules(
        max_dz_m,
        max_dz_up_m,
        area_weight_m,
        tilt_weight_m,
        rear_penalty_m,
        bar_max_radius_m,
        max_layout_m,
    )
    return _names(planes, _best_assignment(category, planes, rules), camera_dir_xy)


def _names(
    planes: Sequence[MeasuredPlane], best: _Assignment | None, camera_dir_xy: np.ndarray | None
) -> list[str]:
    """:func:`name_planes`' names of the assignment ``best``."""
    names: list[str | None] = [None] * len(planes)
    if best is not None and best.match:
        match, placed = best.match, best.pose is not None
        front = _front(planes, match, camera_dir_xy)
        centroid = np.mean([p.center for p in planes], axis=0)
        for i, slot in match.items():
            names[i] = slot.part
        # Re-assign left/right pairs by the side they are on; the layout placed a pair matched
        # whole already (one of a pair alone fits its mirror image as well).
        for base in {s.pair for s in match.values() if s.pair is not None}:
            pair = [i for i, s in match.items() if s.pair == base]
            if front is None or (placed and len(pair) == 2):
                continue
            left_dir = np.array([-front[1], front[0]])
            lateral = {i: float((planes[i].center[:2] - centroid[:2]) @ left_dir) for i in pair}
            order = sorted(pair, key=lambda i: -lateral[i])
            if len(order) == 2:
                names[order[0]], names[order[1]] = f"{base}_left", f"{base}_right"
            elif len(order) == 1:
                suffix = "_left" if lateral[order[0]] >= 0 else "_right"
                names[order[0]] = base + suffix
    k = 0
    for i in sorted(range(len(planes)), key=lambda i: -planes[i].area_m2):
        if names[i] is None:
            names[i] = f"{UNNAMED_PREFIX}{k}"
            k += 1
    return [n for n in names if n is not None]


def missing_part_spots(
    category: str,
    planes: Sequence[MeasuredPlane],
    camera_dir_xy: np.ndarray | None = None,
    *,
    bar_max_radius_m: float = PlaneFitConfig.bar_max_radius_m,
) -> list[tuple[PartSlot, np.ndarray]]:
    """Where the registered template puts the upward parts of a known category that no plane
    is named after (the planes named as :func:`name_planes` names them, with the same
    arguments and its other defaults): (part, world centre [m]) for each, a sided part at its
    spot and at its mirror image (the layout may have swapped a pair), and, when two named
    parts fix the pose, at their reflections across the line through them too; a spot within
    its part's reach of a named plane is left out (the part seen there is its pair partner).
    Empty when the named planes fix no pose (module docstring: the layout) or the category is
    unknown. Where to look next, never geometry: a part is measured only from the points a
    view then takes.
    """
    rules = _Rules(bar_max_radius_m=bar_max_radius_m)
    best = _best_assignment(category, planes, rules)
    if best is None or best.pose is None:
        return []
    names = _names(planes, best, camera_dir_xy)
    rot, shift = best.pose
    named = set(names)
    seen = [
        p.center for p, n in zip(planes, names, strict=True) if not n.startswith(UNNAMED_PREFIX)
    ]
    # Two parts fix a pose only up to its reflection across the line through them (a console
    # and one pedal: the other pedal is on either side of that line): both are looked at.
    flip = None
    if len(best.match) == 2:
        a, b = (planes[i].center[:2] for i in best.match)
        if np.linalg.norm(b - a) > 1e-6:
            flip = (a, (b - a) / np.linalg.norm(b - a))
    out: list[tuple[PartSlot, np.ndarray]] = []
    for slot in best.slots:
        if not slot.up or slot.part in named:
            continue
        x, y = slot.xy_m
        spots = [rot @ np.array(q) + shift for q in ([(x, y), (x, -y)] if slot.side else [(x, y)])]
        if flip is not None:
            origin, along = flip
            spots += [origin + 2 * ((q - origin) @ along) * along - (q - origin) for q in spots]
        reach = slot.half_length_m + rules.max_layout_m
        for xy in spots:
            at = np.array([xy[0], xy[1], slot.z_m])
            if all(np.linalg.norm(at - c) > reach for c in seen) and all(
                np.linalg.norm(at - o) > 1e-3 for _, o in out
            ):
                out.append((slot, at))
    return out


@dataclass(frozen=True)
class _Assignment:
    """The variant that names the most planes at the least cost: its parts, the plane index of
    each part it names, and the registered template's pose (None: the parts fix none)."""

    slots: tuple[PartSlot, ...]
    match: dict[int, PartSlot]
    total: float
    pose: tuple[np.ndarray, np.ndarray] | None


@dataclass(frozen=True)
class _Rules:
    """:func:`name_planes`' keyword arguments (its docstring says what each is), with its
    defaults, as :func:`missing_part_spots` names the planes too."""

    max_dz_m: float = MAX_DZ_M
    max_dz_up_m: float = MAX_DZ_UP_M
    area_weight_m: float = AREA_WEIGHT_M
    tilt_weight_m: float = TILT_WEIGHT_M
    rear_penalty_m: float = REAR_PENALTY_M
    bar_max_radius_m: float = PlaneFitConfig.bar_max_radius_m
    max_layout_m: float = MAX_LAYOUT_M


def _best_assignment(
    category: str, planes: Sequence[MeasuredPlane], rules: _Rules
) -> _Assignment | None:
    """:func:`name_planes`' assignment (its arguments), before the left/right pairs are told
    apart; None for an unknown category."""
    best: _Assignment | None = None
    # The catalog's side parts (a back, a backrest) face the object's upward parts (the seat):
    # a side plane whose normal points away from every up plane is a rear face.
    upward = [bool(p.normal[2] >= NAMING_UP_MIN_COS) for p in planes]
    ups = [p.center[:2] for p, up in zip(planes, upward, strict=True) if up]
    facing_away = [
        bool(ups) and all(float((c - p.center[:2]) @ p.normal[:2]) < 0 for c in ups) for p in planes
    ]
    # Each plane's angle from the orientation it is matched in: from vertical if upward, else
    # from horizontal.
    tilts = []
    for p, up in zip(planes, upward, strict=True):
        level = math.acos(min(1.0, abs(float(p.normal[2]))))  # from vertical
        tilts.append(level if up else 0.5 * math.pi - level)
    centres = np.array([p.center[:2] for p in planes]).reshape(-1, 2)
    for slots in part_slots(category).values():
        if not slots:
            continue
        cost = np.full((len(planes), len(slots)), 1e6)
        for i, p in enumerate(planes):
            up = upward[i]
            for j, s in enumerate(slots):
                dz = abs(p.center[2] - s.z_m)
                fits = not p.bar or s.half_width_m <= rules.bar_max_radius_m
                if up == s.up and dz <= (rules.max_dz_up_m if up else rules.max_dz_m) and fits:
                    cost[i, j] = (
                        dz
                        + rules.area_weight_m * abs(math.log(p.area_m2 / s.area_m2))
                        + rules.tilt_weight_m * tilts[i]
                    )
                    if not up and facing_away[i]:
                        cost[i, j] += rules.rear_penalty_m
        match, total = _assign(cost, slots)
        # Without a pose the first assignment stands; the first pose's layout replaces it
        # whatever it names (the layout rejects names), the other poses only if they do better.
        found = _Assignment(slots, match, total, None)
        reach = rules.max_layout_m + np.array([s.half_length_m for s in slots])
        for pose in _pose_hypotheses(planes, match, cost, slots, rules.max_layout_m):
            # Where the registered template puts each part: a plane far from it is another part.
            rot, shift = pose
            at = np.array([s.xy_m for s in slots]) @ rot.T + shift
            off = np.linalg.norm(centres[:, None, :] - at[None, :, :], axis=2)
            laid = np.where((cost < 1e6) & (off <= reach[None, :]), cost + off, 1e6)
            m, t = _assign(laid, slots)
            if found.pose is None or (len(m), -t) > (len(found.match), -found.total):
                found = _Assignment(slots, m, t, pose)
        if best is None or (len(found.match), -found.total) > (len(best.match), -best.total):
            best = found
    return best


def _pose_hypotheses(
    planes: Sequence[MeasuredPlane],
    match: dict[int, PartSlot],
    cost: np.ndarray,
    slots: Sequence[PartSlot],
    max_layout_m: float,
) -> list[tuple[np.ndarray, np.ndarray]]:
    """The template poses the layout is tried in: the one registered to the first assignment
    (:func:`_layout_pose`) and, when that assignment's parts with no side fix a position but no
    yaw (one such part: an arm-crank trainer's head, a pedal trainer's console), the pose that
    part fixes with each plane a sided part may be named after (cost below the exclusion), in
    that part's place. No-prior seed 1: the first assignment gave both handle names to two bars
    on one side of an arm-crank trainer's head (one of them a crank arm, a bar at the handles'
    height), the pose fitted to the three put the handles' spots 20 cm from both, and the head
    alone was named; with the head and the true right handle the left one is named too."""
    first = _layout_pose(planes, match, max_layout_m)
    poses = [] if first is None else [first]
    core = [(i, s) for i, s in sorted(match.items()) if not s.side]
    if len(core) != 1:
        return poses
    for j, slot in enumerate(slots):
        if not slot.side:
            continue
        for i in np.flatnonzero(cost[:, j] < 1e6).tolist():
            if i != core[0][0]:
                pose = _fit_pose(planes, [*core, (i, slot)], flip=False)
                if pose is not None:
                    poses.append(pose)
    return poses


def _assign(cost: np.ndarray, slots: Sequence[PartSlot]) -> tuple[dict[int, PartSlot], float]:
    """The linear assignment of planes (rows) to parts (columns): the pairs below the
    exclusion cost, and their total cost."""
    rows, cols = linear_sum_assignment(cost)
    pairs = [(int(r), int(c)) for r, c in zip(rows, cols, strict=True) if cost[r, c] < 1e6]
    return {r: slots[c] for r, c in pairs}, float(sum(cost[r, c] for r, c in pairs))


def _layout_pose(
    planes: Sequence[MeasuredPlane], match: dict[int, PartSlot], max_layout_m: float
) -> tuple[np.ndarray, np.ndarray] | None:
    """The object's pose in the floor plane (``rot``, ``shift``: world xy = ``rot`` @ template
    xy + ``shift``) that best maps the matched parts' template centres onto their planes'
    centres, weighted by area (a seat counts more than a pedal), or None when the parts do not
    fix a yaw (fewer than two template centres 5 cm apart).

    The parts with no side (a seat, a back, a console) fix it where they can; otherwise the
    sided ones join, each left/right pair the first assignment may have swapped tried both
    ways (the smaller residual kept). Pairs beyond their part's reach (its larger half extent
    plus ``max_layout_m``) from the first fit, from their part and from its pair partner alike
    (a plane of another part), are left out of a second one.
    """
    items = sorted(match.items())
    core = [(i, s) for i, s in items if not s.side]
    pose = _fit_pose(planes, core, flip=False) or _fit_pose(planes, items, flip=True)
    if pose is None:
        return None
    rot, shift = pose

    def off(i: int, s: PartSlot) -> float:
        """How far plane i is from its part, or from the part's pair partner (mirrored)."""
        x, y = s.xy_m
        spots = [(x, y), (x, -y)] if s.side else [(x, y)]
        return min(
            float(np.linalg.norm(rot @ np.array(q) + shift - planes[i].center[:2])) for q in spots
        )

    kept = [(i, s) for i, s in items if off(i, s) <= max_layout_m + s.half_length_m]
    core = [(i, s) for i, s in kept if not s.side]
    return _fit_pose(planes, core, flip=False) or _fit_pose(planes, kept, flip=True) or pose


def _fit_pose(
    planes: Sequence[MeasuredPlane], items: Sequence[tuple[int, PartSlot]], *, flip: bool
) -> tuple[np.ndarray, np.ndarray] | None:
    """The weighted 2-D rigid fit of :func:`_layout_pose` on ``items`` (plane index, part);
    ``flip``: try each left/right pair mirrored too."""
    src = np.array([s.xy_m for _, s in items], dtype=float).reshape(-1, 2)
    if len(items) < 2 or np.max(np.linalg.norm(src - src[0], axis=1)) < 0.05:
        return None
    dst = np.array([planes[i].center[:2] for i, _ in items])
    w = np.array([max(planes[i].area_m2, 1e-4) for i, _ in items])
    bases = sorted({s.pair for _, s in items if s.pair is not None}) if flip else []
    best: tuple[float, np.ndarray, np.ndarray] | None = None
    for flips in range(2 ** len(bases)):
        flipped = {b for k, b in enumerate(bases) if flips >> k & 1}
        mirror = [-1.0 if s.pair in flipped else 1.0 for _, s in items]
        order = src * np.stack([np.ones(len(items)), mirror], axis=1)  # the pair's other side
        cs, cd = np.average(order, axis=0, weights=w), np.average(dst, axis=0, weights=w)
        h = ((order - cs) * w[:, None]).T @ (dst - cd)
        yaw = math.atan2(h[0, 1] - h[1, 0], h[0, 0] + h[1, 1])
        rot = np.array([[math.cos(yaw), -math.sin(yaw)], [math.sin(yaw), math.cos(yaw)]])
        shift = cd - rot @ cs
        residual = float(np.sum(w * np.sum((order @ rot.T + shift - dst) ** 2, axis=1)))
        if best is None or residual < best[0] - 1e-12:
            best = (residual, rot, shift)
    assert best is not None
    return best[1], best[2]


def _front(
    planes: Sequence[MeasuredPlane], match: dict[int, PartSlot], camera_dir_xy: np.ndarray | None
) -> np.ndarray | None:
    for i, s in match.items():
        if not s.up:
            n = planes[i].normal[:2]
            if np.linalg.norm(n) > 1e-6:
                return n / np.linalg.norm(n)
    if camera_dir_xy is not None and np.linalg.norm(camera_dir_xy) > 1e-6:
        return np.asarray(camera_dir_xy) / np.linalg.norm(camera_dir_xy)
    return None
