"""Next-best-view: camera poses around an object, chosen greedily by newly seen surface area.

The object is not known, so its unseen surface is modelled by what *has* been measured: a
:class:`Region` (an oriented footprint rectangle and a top height, from the LiDAR cluster at
first, from the fused cloud after each view). Its hull (the top face and the four sides; the
bottom is never visible) is sampled every ``hull_step_m`` into points with outward normals.

Candidates (:func:`candidate_views`): the base on rings around the region (``azimuths`` headings,
``ring_gaps_m`` between the footprint and the base's edge), facing the region's centre, with the
arm at each of ``lifts_m`` and the lamp pitched so that the depth camera's axis passes through
the region's vertical axis at each of ``aim_fracs`` of its top. A candidate is kept if the base's footprint (radius
:data:`gat_sim.robot.LIMITS` ``.footprint_radius_m`` plus ``margin_m``) stays clear of every
obstacle point measured so far and inside the room's walkable area, with no wall of the known
room between it and the region's centre (:meth:`gat_sim.room.Room.wall_between`): the walkable
area is the whole venue, and zero-shot seed 1 took three of a chair's six views from the lounge
behind the training room's east wall, which it stands against: the detector found nothing of
the chair in them, and the top 8 cm of its back were never measured. Over
``benchmarks/bench_scenarios.py --seeds 0..11`` the views the robot could not reach
(``skipped_views``) went from 179 to 9 with this test.

Greedy selection (:class:`NextBestView`): a hull point is *seen* from a camera when it is in the
field of view, within the depth camera's range, and faces the camera within ``max_view_deg``;
the next view is the candidate that sees the largest hull area not seen before; views stop when
the best gain falls below ``min_gain_frac`` of the hull's area or after ``max_views``. Occlusion
by other objects is not predicted (a view that turns out occluded adds less than scored; the
next choice corrects for it because the region and the seen set are updated).

Frontier: the hull is a box, so it cannot tell that a surface inside it was cut off by a view's
field of view (a chair's back seen from the front, its top strip above the image: seed 0's
no-prior demo took two views of ``chair_03``, the back reached the top row of both, and the top
10 cm were never measured, so never dosed). The object's measured points whose pixels lie within
``frontier_border_px`` of the image's edge, at least ``frontier_min_z_m`` above the floor, are
its frontier (binned at ``hull_step_m``): the object goes on beyond them. A frontier cell is
resolved by a view that sees it as a hull point is seen, with the surface normal its view's
points give it, at least ``frontier_margin_px`` inside every edge. (The direction towards the
camera that measured the point stood in for the normal before, and a cell counted as resolved
when a view was on that camera's side: on no-prior seed 2 a view from 1.6 m up, level with the
plane of a chair's back, "resolved" the top strip of its front face that it could not image,
and the back's top 15 cm were never measured.) A view's gain adds a hull cell's area per
frontier cell it resolves, and a view that resolves at least ``frontier_min_cells`` cells is
taken even when its hull gain is below ``min_gain_frac``.

Missing parts: the hull does not model what lies inside the box either (a pedal trainer's pedals
under its console, a bike's pedal behind its crank housing), and no-prior seed 0 took two views
of a recumbent bike that never measured its left pedal and handle. Once a track of a known
category is confirmed, its template registered to the planes named so far says where an upward
part no plane is named after should be
(:func:`gat_sim.perception.naming.missing_part_spots`): points on that spot are a view's gain
when it images them ``frontier_margin_px`` inside, from within ``part_range_m`` and
``part_max_view_deg`` of the part's normal (occlusion not predicted), the candidates include
views aimed at each such spot, and a view that sees a spot no view taken saw is worth taking.
The part's geometry still comes from the points that view measures, never from the template.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import mujoco
import numpy as np

from gat_sim.errors import InvalidArgumentError
from gat_sim.perception.sensing import DEPTH_CAMERA, Intrinsics
from gat_sim.robot import ARM, BASE, LIMITS, RobotIndex
from gat_sim.room import Room

__all__ = [
    "NBVConfig",
    "NextBestView",
    "Region",
    "ViewPose",
    "candidate_views",
    "frontier_cells",
    "visible",
]


@dataclass(frozen=True)
class ViewPose:
    """A robot configuration for one capture.

    Attributes:
        q: Joint vector (x [m], y [m], yaw [rad], lift [m], shoulder [rad], wrist [rad]).
        camera_pos_m: Depth camera position [m], shape (3,).
        camera_rot: Depth camera rotation (camera to world), shape (3, 3).
    """

    q: np.ndarray
    camera_pos_m: np.ndarray
    camera_rot: np.ndarray


@dataclass(frozen=True)
class Region:
    """What is known of an object's extent: footprint rectangle and top.

    Attributes:
        center_xy: Footprint centre [m].
        half_xy: Footprint half sizes [m] along the rectangle's axes.
        yaw: Rectangle orientation [rad].
        top_m: Height of the top [m].
    """

    center_xy: tuple[float, float]
    half_xy: tuple[float, float]
    yaw: float
    top_m: float

    @classmethod
    def from_points(cls, points_m: np.ndarray, *, min_top_m: float = 0.0) -> Region:
        """The region of measured points [m] (shape (N, 3)): the minimum-area rectangle of their
        xy and their highest z (at least ``min_top_m``)."""
        if len(points_m) < 3:
            raise InvalidArgumentError(f"a region needs >= 3 points, got {len(points_m)}")
        (cx, cy), (w, h), ang = cv2.minAreaRect(points_m[:, :2].astype(np.float32))
        top = max(float(np.max(points_m[:, 2])), min_top_m)
        return cls(
            (float(cx), float(cy)), (max(w / 2, 0.05), max(h / 2, 0.05)), math.radians(ang), top
        )

    def hull(self, step_m: float) -> tuple[np.ndarray, np.ndarray, float]:
        """Sample points [m], their outward normals, and the area per point [m^2]."""
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        ax = np.array([c, s, 0.0])
        ay = np.array([-s, c, 0.0])
        center = np.array([*self.center_xy, 0.0])
        hx, hy = self.half_xy
        gx = np.arange(-hx + step_m / 2, hx, step_m)
        gy = np.arange(-hy + step_m / 2, hy, step_m)
        gz = np.arange(step_m / 2, self.top_m, step_m)
        heights = np.zeros((len(gz), 3))
        heights[:, 2] = gz
        # The top row by row (x outer, y inner), then each side (along it outer, up inner).
        up = np.array([0.0, 0.0, self.top_m])
        top = center + gx[:, None, None] * ax + gy[None, :, None] * ay + up
        pts = [top.reshape(-1, 3)]
        nrm = [np.tile([0.0, 0.0, 1.0], (top.shape[0] * top.shape[1], 1))]
        for sign, axis, half, other, grid in (
            (1, ax, hx, ay, gy),
            (-1, ax, hx, ay, gy),
            (1, ay, hy, ax, gx),
            (-1, ay, hy, ax, gx),
        ):
            side = center + sign * half * axis + grid[:, None, None] * other + heights[None]
            pts.append(side.reshape(-1, 3))
            nrm.append(np.tile(sign * axis, (len(grid) * len(gz), 1)))
        return np.concatenate(pts), np.concatenate(nrm), step_m**2


@dataclass(frozen=True)
class NBVConfig:
    """Settings of the view selection (see the module docstring).

    Attributes:
        azimuths: Headings around the region.
        ring_gaps_m: Gaps between the footprint and the base's edge [m].
        lifts_m: Lift joint positions tried [m].
        aim_fracs: Heights the camera axis is aimed at, as fractions of the region's top [-].
        margin_m: Extra clearance of the base from obstacle points [m].
        max_view_deg: Largest angle between a hull normal and the direction to the camera [deg].
        hull_step_m: Sampling step of the hull [m].
        min_gain_frac: Stop when the best view adds less than this fraction of the hull [-].
        max_views: Views per object at most.
        frontier_border_px: Pixels this close to the image's edge are the frontier [px].
        frontier_margin_px: A view resolves a frontier cell it images this far inside [px].
        frontier_min_z_m: Frontier points lower than this are ignored [m] (legs and stands cut
            by the image's bottom edge; no disinfectable surface of the catalog is this low,
            the lowest are the pedals at 0.315 m).
        frontier_min_cells: Frontier cells that justify a view on their own [-].
        part_range_m: A view sees a missing part's spot (:meth:`NextBestView.next_view`'s
            ``parts``) from at most this far [m] (assumption: the flexx2's 210 px focal length
            images a 12 cm pedal across 21 px from 1.2 m).
        part_max_view_deg: ... and within this of the part's normal [deg].
    """

    azimuths: int = 12
    ring_gaps_m: tuple[float, ...] = (0.35, 0.8)
    lifts_m: tuple[float, ...] = (0.5, 1.1, 1.3)
    aim_fracs: tuple[float, ...] = (0.5,)
    margin_m: float = 0.05
    max_view_deg: float = 75.0
    hull_step_m: float = 0.05
    min_gain_frac: float = 0.05
    max_views: int = 6
    frontier_border_px: int = 2
    frontier_margin_px: int = 20
    frontier_min_z_m: float = 0.25
    frontier_min_cells: int = 3
    part_range_m: float = 1.2
    part_max_view_deg: float = 60.0

    def __post_init__(self) -> None:
        if self.azimuths < 1 or self.max_views < 1 or not self.ring_gaps_m or not self.lifts_m:
            raise InvalidArgumentError(
                "need azimuths >= 1, max_views >= 1 and at least one ring gap and lift"
            )
        if not 0 < self.max_view_deg < 90 or not 0 < self.part_max_view_deg < 90:
            raise InvalidArgumentError(
                "max_view_deg and part_max_view_deg must be in (0, 90), got "
                f"{self.max_view_deg}, {self.part_max_view_deg}"
            )
        if not self.part_range_m > 0:
            raise InvalidArgumentError(f"part_range_m must be > 0, got {self.part_range_m}")
        if (
            self.frontier_border_px < 0
            or self.frontier_margin_px < 0
            or self.frontier_min_cells < 1
        ):
            raise InvalidArgumentError(
                "need frontier_border_px >= 0, frontier_margin_px >= 0 and frontier_min_cells "
                f">= 1, got {self.frontier_border_px}, {self.frontier_margin_px}, "
                f"{self.frontier_min_cells}"
            )
        if not (self.hull_step_m > 0 and 0 <= self.min_gain_frac < 1):
            raise InvalidArgumentError(
                f"need hull_step_m > 0 and min_gain_frac in [0, 1), got {self.hull_step_m}, "
                f"{self.min_gain_frac}"
            )


class _Kinematics:
    """Forward kinematics of the robot on a scratch copy of the data (never the episode's)."""

    def __init__(self, model: mujoco.MjModel) -> None:
        self.model = model
        self.data = mujoco.MjData(model)
        self.index = RobotIndex.from_model(model)
        self.cam = self.index.camera[DEPTH_CAMERA.name]

    def camera_pose(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        self.data.qpos[self.index.qpos_adr] = q
        mujoco.mj_kinematics(self.model, self.data)
        mujoco.mj_camlight(self.model, self.data)
        return (
            self.data.cam_xpos[self.cam].copy(),
            self.data.cam_xmat[self.cam].reshape(3, 3).copy(),
        )

    def aim(self, base: np.ndarray, lift_m: float, target: np.ndarray) -> ViewPose:
        """Pitch the lamp (wrist, shoulder at 0) so the camera axis passes through ``target``."""
        q = np.zeros(6)
        q[BASE] = base
        pitch = 0.0
        for _ in range(3):
            q[ARM] = (lift_m, 0.0, pitch)
            pos, _ = self.camera_pose(q)
            d = target - pos
            pitch = math.atan2(d[2], math.hypot(d[0], d[1]))
        lo, hi = self.index.joint_range[ARM][2]
        q[ARM] = (lift_m, 0.0, float(np.clip(pitch, lo, hi)))
        pos, rot = self.camera_pose(q)
        return ViewPose(q, pos, rot)


def candidate_views(
    model: mujoco.MjModel,
    region: Region,
    obstacles_xy: np.ndarray,
    room: Room,
    config: NBVConfig,
    kinematics: _Kinematics | None = None,
    target: np.ndarray | None = None,
) -> list[ViewPose]:
    """Collision-free candidate views around ``region`` (see the module docstring); with a
    ``target`` [m], the same base positions facing it and the camera aimed at it (a missing
    part's spot: :meth:`NextBestView.next_view`)."""
    kin = kinematics if kinematics is not None else _Kinematics(model)
    clear = LIMITS.footprint_radius_m + config.margin_m
    radius_fp = math.hypot(*region.half_xy)
    out: list[ViewPose] = []
    for gap in config.ring_gaps_m:
        r = radius_fp + gap + LIMITS.footprint_radius_m
        # Every base on the ring faces the region's axis from the same distance, so the arm and
        # the camera's pose in the base frame are the same for all headings: aim once per lift
        # and height with the base at the origin facing +x, then rotate about the region.
        relative = [
            kin.aim(np.zeros(3), lift, np.array([r, 0.0, frac * region.top_m]))
            for lift in config.lifts_m
            for frac in config.aim_fracs
        ]
        for k in range(config.azimuths):
            a = 2 * math.pi * k / config.azimuths
            xy = np.array(region.center_xy) + r * np.array([math.cos(a), math.sin(a)])
            if not room.is_walkable(float(xy[0]), float(xy[1]), margin=clear):
                continue
            if room.wall_between((float(xy[0]), float(xy[1])), region.center_xy):
                continue
            if len(obstacles_xy) and np.min(np.linalg.norm(obstacles_xy - xy, axis=1)) < clear:
                continue
            if target is not None:
                to = np.asarray(target, dtype=float)[:2] - xy
                base = np.array([xy[0], xy[1], math.atan2(to[1], to[0])])
                out.extend(
                    kin.aim(base, lift, np.asarray(target, float)) for lift in config.lifts_m
                )
                continue
            yaw = a + math.pi
            c, s_ = math.cos(yaw), math.sin(yaw)
            rot = np.array([[c, -s_, 0.0], [s_, c, 0.0], [0.0, 0.0, 1.0]])
            offset = np.array([xy[0], xy[1], 0.0])
            for rel in relative:
                q = rel.q.copy()
                q[BASE] = (xy[0], xy[1], yaw)
                out.append(ViewPose(q, offset + rot @ rel.camera_pos_m, rot @ rel.camera_rot))
    return out


@dataclass(frozen=True)
class _Cameras:
    """The camera poses of ``K`` views, evaluated together: positions [m] (K, 3) and rotations
    (K, 3, 3) (columns: the camera's axes in the world). A stacked ``np.matmul`` multiplies
    each view's matrix as the one view's ``@`` does, so a view's row of a mask is bit for bit
    its mask alone."""

    pos: np.ndarray
    rot: np.ndarray

    @classmethod
    def of(cls, views: list[ViewPose]) -> _Cameras:
        return cls(
            np.array([v.camera_pos_m for v in views], dtype=float).reshape(-1, 3),
            np.array([v.camera_rot for v in views], dtype=float).reshape(-1, 3, 3),
        )


def visible(
    points: np.ndarray,
    normals: np.ndarray,
    view: ViewPose,
    intrinsics: Intrinsics,
    range_m: tuple[float, float],
    max_view_deg: float,
    margin_px: float = 0.0,
) -> np.ndarray:
    """Mask of hull points a view sees (field of view, ``margin_px`` inside its edges, range,
    facing; no occlusion)."""
    return _visible(
        points, normals, _Cameras.of([view]), intrinsics, range_m, max_view_deg, margin_px
    )[0]


def _visible(
    points: np.ndarray,
    normals: np.ndarray,
    cams: _Cameras,
    intrinsics: Intrinsics,
    range_m: tuple[float, float],
    max_view_deg: float,
    margin_px: float,
) -> np.ndarray:
    """:func:`visible` for each of the views ``cams``: a (K, N) mask."""
    in_image, dist = _in_image(points, cams, intrinsics, range_m, margin_px)
    to_cam = (cams.pos[:, None, :] - points[None]) / np.maximum(dist, 1e-9)[..., None]
    facing = np.sum(normals[None] * to_cam, axis=-1) >= math.cos(math.radians(max_view_deg))
    return in_image & facing


def _in_image(
    points: np.ndarray,
    cams: _Cameras,
    intrinsics: Intrinsics,
    range_m: tuple[float, float],
    margin_px: float,
) -> tuple[np.ndarray, np.ndarray]:
    """Masks (K, N) of points [m] each view images at least ``margin_px`` inside every edge
    and within range, and their distances to the camera [m] (K, N)."""
    offset = points[None] - cams.pos[:, None, :]
    rel = np.matmul(offset, cams.rot)
    depth = -rel[..., 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        u = rel[..., 0] / depth * intrinsics.focal_px
        v = rel[..., 1] / depth * intrinsics.focal_px
    inside = (np.abs(u) <= intrinsics.width / 2 - margin_px) & (
        np.abs(v) <= intrinsics.height / 2 - margin_px
    )
    dist = np.linalg.norm(offset, axis=-1)
    return inside & (depth > range_m[0]) & (dist <= range_m[1]), dist


def frontier_cells(
    points: np.ndarray, normals: np.ndarray, cell_m: float
) -> tuple[np.ndarray, np.ndarray]:
    """Frontier points [m] binned at ``cell_m``: per occupied cell the mean point and the mean
    of its points' normals (unit)."""
    if len(points) == 0:
        return np.zeros((0, 3)), np.zeros((0, 3))
    _, inv = np.unique(np.floor(points / cell_m).astype(np.int64), axis=0, return_inverse=True)
    inv = inv.ravel()
    n = int(inv.max()) + 1
    counts = np.bincount(inv, minlength=n)[:, None]
    mean = np.stack([np.bincount(inv, points[:, i], n) for i in range(3)], axis=1) / counts
    nrm = np.stack([np.bincount(inv, normals[:, i], n) for i in range(3)], axis=1)
    return mean, nrm / np.maximum(np.linalg.norm(nrm, axis=1, keepdims=True), 1e-9)


class NextBestView:
    """Greedy view selection for one region (see the module docstring).

    Args:
        model: The compiled scene (for the robot's forward kinematics).
        room: The known room (walkable area).
        intrinsics: The depth camera's intrinsics.
        range_m: The depth camera's range [m].
        config: Settings.
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        room: Room,
        intrinsics: Intrinsics,
        range_m: tuple[float, float],
        config: NBVConfig | None = None,
    ) -> None:
        self.model = model
        self.room = room
        self.intrinsics = intrinsics
        self.range_m = range_m
        self.config = config if config is not None else NBVConfig()
        self._kin = _Kinematics(model)
        self._taken: list[ViewPose] = []

    def reset(self) -> None:
        self._taken = []

    def next_view(
        self,
        region: Region,
        obstacles_xy: np.ndarray,
        *,
        force: bool = False,
        frontier: tuple[np.ndarray, np.ndarray] | None = None,
        parts: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None,
    ) -> tuple[ViewPose | None, float]:
        """The next view and its gain [m^2]: the hull area it newly sees plus a hull cell's area
        per frontier cell it resolves and per missing part's point it sees (``None``: stop).

        ``force``: ignore ``min_gain_frac`` (any candidate not taken yet is better than none).
        ``frontier``: the object's frontier points [m] and their unit surface normals (turned
        towards the cameras that saw them), shapes (N, 3) (module docstring); binned here.
        ``parts``: points [m] on the spots where the object's template puts parts no plane was
        fitted to, those parts' normals and each point's spot centre, shapes (N, 3)
        (:func:`gat_sim.perception.naming.missing_part_spots`). A view sees one when it images
        it ``frontier_margin_px`` inside, from within ``part_range_m`` and
        ``part_max_view_deg`` of its normal (occlusion not predicted); a view that sees one
        not seen from a view taken is worth taking on its own. The candidates then include
        views aimed at each spot not seen yet.
        """
        cfg = self.config
        if len(self._taken) >= cfg.max_views:
            return None, 0.0
        pts, nrm, cell = region.hull(cfg.hull_step_m)
        front, front_nrm = (
            frontier_cells(*frontier, cfg.hull_step_m) if frontier is not None else (pts[:0],) * 2
        )
        part_pts, part_nrm = (parts[0], parts[1]) if parts is not None else (pts[:0], pts[:0])
        taken_cams = _Cameras.of(self._taken)
        seen = self._sees_hull(pts, nrm, taken_cams).any(axis=0)
        resolved = self._resolves(front, front_nrm, taken_cams).any(axis=0)
        part_seen = self._sees_part(part_pts, part_nrm, taken_cams).any(axis=0)
        front, front_nrm = front[~resolved], front_nrm[~resolved]
        part_pts, part_nrm = part_pts[~part_seen], part_nrm[~part_seen]
        cands = candidate_views(self.model, region, obstacles_xy, self.room, cfg, self._kin)
        if parts is not None and len(part_pts):  # and views aimed at each missing part's spot
            spots = {tuple(np.round(c, 3)) for c in parts[2][~part_seen]}
            for spot in sorted(spots):
                cands += candidate_views(
                    self.model, region, obstacles_xy, self.room, cfg, self._kin, np.array(spot)
                )
        best, best_gain, best_hull, best_front = None, -1.0, 0.0, 0
        for_parts, most_parts = None, 0  # the candidate that sees the most part points
        if self._taken:  # not taken yet: np.allclose to no view taken
            taken = np.array([v.q for v in self._taken])
            cands = [v for v in cands if not np.isclose(v.q, taken).all(axis=1).any()]
        cams = _Cameras.of(cands)
        n_new = np.count_nonzero(self._sees_hull(pts, nrm, cams) & ~seen, axis=1)
        n_fronts = np.count_nonzero(self._resolves(front, front_nrm, cams), axis=1)
        n_parts_all = np.count_nonzero(self._sees_part(part_pts, part_nrm, cams), axis=1)
        for v, new, n_front, n_parts in zip(
            cands, n_new.tolist(), n_fronts.tolist(), n_parts_all.tolist(), strict=True
        ):
            hull_gain = float(new) * cell
            gain = hull_gain + (n_front + n_parts) * cell
            if gain > best_gain:
                best, best_gain, best_hull, best_front = v, gain, hull_gain, n_front
            if n_parts > most_parts:
                for_parts, most_parts = v, n_parts
        min_gain = 0.0 if force else cfg.min_gain_frac * len(pts) * cell
        worth = force or best_hull >= min_gain or best_front >= cfg.frontier_min_cells
        if (best is None or not worth) and for_parts is not None:
            best, best_gain, worth = for_parts, most_parts * cell, True  # a missing part's view
        if best is None or not worth or (not force and best_gain <= 0):
            return None, max(best_gain, 0.0)
        self._taken.append(best)
        return best, best_gain

    def _sees_hull(
        self, points: np.ndarray, normals: np.ndarray, cams: _Cameras, margin_px: float = 0.0
    ) -> np.ndarray:
        """(K, N) mask of hull points each view sees (:func:`visible`), ``margin_px`` inside."""
        cfg = self.config
        return _visible(
            points, normals, cams, self.intrinsics, self.range_m, cfg.max_view_deg, margin_px
        )

    def _sees_part(self, points: np.ndarray, normals: np.ndarray, cams: _Cameras) -> np.ndarray:
        """(K, N) mask of missing parts' points each view sees (:meth:`next_view`)."""
        cfg = self.config
        near, far = self.range_m[0], min(self.range_m[1], cfg.part_range_m)
        return _visible(
            points,
            normals,
            cams,
            self.intrinsics,
            (near, far),
            cfg.part_max_view_deg,
            cfg.frontier_margin_px,
        )

    def _resolves(self, points: np.ndarray, normals: np.ndarray, cams: _Cameras) -> np.ndarray:
        """(K, N) mask of frontier cells each view resolves: sees them as hull points
        ``frontier_margin_px`` inside every edge."""
        return self._sees_hull(points, normals, cams, self.config.frontier_margin_px)
