"""The perception pipeline: explore with the LiDAR, perceive each candidate, fit and name planes.

The stages of the paper's Fig. 3 up to the targets' surfaces:

1. **Perceive the scene** (:meth:`Perceiver.explore`): the robot knows the room (walls, door,
   fixed furniture) and nothing else. From ``exploration`` poses on a grid over the training room
   it takes LiDAR scans (the executor's VLP-16); returns that the known room does not explain
   (more than ``wall_margin_m`` from every room footprint, above the floor) are obstacle points,
   rasterised at ``cluster_cell_m`` and split into connected clusters: the candidate
   :class:`~gat_sim.perception.viewpoints.Region` s.
2. **Perceive the surfaces** (:meth:`Perceiver.perceive_region`): next-best views around a
   region; each view is rendered by the depth camera, smoothed with an edge-preserving filter
   (:mod:`~gat_sim.perception.depth_filter`), detected and segmented through the error
   model, back-projected and fused into tracks (points the known room explains, floor and walls,
   are dropped, and a detection made mostly of them is dropped as clutter); the region is re-estimated from the track it
   overlaps after each view.
3. **Fit** (:meth:`Perceiver.results`): every confirmed track's fused cloud gives RANSAC planes,
   named for known categories and ``plane_k`` otherwise; a track with no plane keeps its
   rejections as the reason. A fit draws from a generator made for it (:meth:`Perceiver._fit`),
   so it is a function of its cloud alone: the results of a region are the fit its views'
   last look-ahead made of the same cloud, taken from :func:`~gat_sim.perception.planes.fit_planes`'
   memory, and no object's planes depend on how many fits came before it.

Captures move the robot *kinematically* on the data given (the pose is written, nothing is
simulated): the caller accounts for the motion and capture time (the executor's PERCEIVE).
"""

from __future__ import annotations

import math
import weakref
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

import cv2
import mujoco
import numpy as np

from gat_sim.perception.clouds import (
    FusedCloud,
    FusionConfig,
    ObjectTracks,
    Track,
    ViewCloud,
    point_normals,
    view_cloud,
)
from gat_sim.perception.depth_filter import DepthFilterConfig, smooth_depth
from gat_sim.perception.detection import Detector, DetectorConfig
from gat_sim.perception.naming import known_categories, missing_part_spots, name_planes
from gat_sim.perception.planes import MeasuredPlane, PlaneFitConfig, PlaneRejection, fit_planes
from gat_sim.perception.sensing import DEPTH_CAMERA, DepthNoiseModel, DepthSensor
from gat_sim.perception.viewpoints import NBVConfig, NextBestView, Region, ViewPose
from gat_sim.robot import BASE, RobotIndex
from gat_sim.room import Room
from gat_sim.sensors import Lidar
from gat_sim.streams import Stream, stream_rng
from gat_sim.surfaces import SemanticSurface

__all__ = ["MoveTo", "PerceivedObject", "Perceiver", "PerceiverConfig"]

#: Takes the robot to a pose (x, y, yaw) or a joint vector (x, y, yaw, lift, shoulder, wrist);
#: False when it cannot get there.
MoveTo = Callable[[tuple[float, ...]], bool]


@dataclass(frozen=True)
class PerceiverConfig:
    """Settings of the pipeline; the stages' own configs are nested.

    Attributes:
        width, height: Rendered depth image size [px] (the flexx2's by default).
        exploration_step_m: Spacing of the exploration poses [m].
        wall_margin_m: LiDAR returns nearer the known room than this are the room [m].
        cluster_cell_m: Raster cell of the LiDAR clustering [m].
        min_cluster_points: Fewest LiDAR returns of a candidate.
        region_grow_m: Margin around a LiDAR region within which a track's points count as the
            region's object [m].
        room_reject_margin_m: A point within this of the known floor or walls is the room's,
            for the clutter test [m]. Depth noise is 1 % of the distance, so more than half the
            points of a detection on a wall or the floor lie within 3 cm of it up to 4.4 m
            (0.674 sigma), beyond the depth camera's range
            (:data:`gat_sim.robot.DEPTH_RANGE_M`); an object against a wall stands 2 cm off
            it (:data:`gat_sim.placement.WALL_GAP_M`) and a chair's back faces the room 5 cm
            from it, where half its points fell within the old 5 cm. ``benchmarks/
            bench_perception.py --seeds 0 1 2``: 15 detections dropped as clutter at 5 cm, 6 at
            3 cm, precision 1.000 at both (none of the 9 made a false object; seed 2's
            chair_01, its back against a wall: IoU 0.77 -> 0.92).
        room_strip_margin_m: The tighter margin for stripping room points from a kept
            detection [m] (objects stand on the floor and against walls).
        max_room_frac: A detection whose points the known room explains more than this
            fraction of is dropped as clutter [-].
        noise, depth_filter, detector, fusion, planes, nbv: The stages' settings.
    """

    width: int = DEPTH_CAMERA.width
    height: int = DEPTH_CAMERA.height
    exploration_step_m: float = 2.5
    wall_margin_m: float = 0.12
    cluster_cell_m: float = 0.1
    min_cluster_points: int = 5
    region_grow_m: float = 0.2
    room_reject_margin_m: float = 0.03
    room_strip_margin_m: float = 0.015
    max_room_frac: float = 0.5
    noise: DepthNoiseModel = field(default_factory=DepthNoiseModel)
    depth_filter: DepthFilterConfig = field(default_factory=DepthFilterConfig)
    detector: DetectorConfig = field(default_factory=DetectorConfig)
    fusion: FusionConfig = field(default_factory=FusionConfig)
    planes: PlaneFitConfig = field(default_factory=PlaneFitConfig)
    nbv: NBVConfig = field(default_factory=NBVConfig)


@dataclass(frozen=True, eq=False)
class PerceivedObject:
    """One confirmed track and its measured surfaces.

    Attributes:
        track: Track index (the perceived object's id is ``<label>_p<track>``).
        label: Category name the detector voted.
        planes: Measured planes, largest first.
        names: Part name per plane.
        rejections: Candidates that gave no plane, with the reason.
        views: Frames that detected it.
        n_points: Points of its fused cloud.
        truth_id: Ground truth (evaluation only).
    """

    track: int
    label: str
    planes: tuple[MeasuredPlane, ...]
    names: tuple[str, ...]
    rejections: tuple[PlaneRejection, ...]
    views: int
    n_points: int
    truth_id: str | None = None

    @property
    def id(self) -> str:
        return f"{self.label}_p{self.track:02d}"

    def surfaces(self) -> tuple[SemanticSurface, ...]:
        """The measured planes as the planner's surfaces, ids ``<id>/<part name>``: the geometry
        a planner plans dwell and lamp poses on (the dose is still judged on the true ones)."""
        return tuple(
            SemanticSurface(
                id=f"{self.id}/{name}",
                part=name,
                center=p.center,
                normal=p.normal,
                u_axis=p.u_axis,
                half_u=p.half_u,
                half_v=p.half_v,
                shape=p.shape,
            )
            for name, p in zip(self.names, self.planes, strict=True)
        )


class Perceiver:
    """The vision system of one episode (see the module docstring).

    Args:
        model: The compiled scene.
        room: The known room.
        labels: True category name per object id (the detector's simulated truth).
        seed: Scene seed (the depth noise, detector and plane-fit streams of
            :mod:`gat_sim.streams`).
        config: Settings.
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        room: Room,
        labels: Mapping[str, str],
        seed: int,
        config: PerceiverConfig | None = None,
    ) -> None:
        self.config = cfg = config if config is not None else PerceiverConfig()
        self.model = model
        self.room = room
        self.index = RobotIndex.from_model(model)
        self.sensor = DepthSensor(
            model,
            stream_rng(seed, Stream.DEPTH),
            width=cfg.width,
            height=cfg.height,
            noise=cfg.noise,
        )
        self.detector = Detector(model, labels, stream_rng(seed, Stream.DETECTOR), cfg.detector)
        self.tracks = ObjectTracks(cfg.fusion)
        self.nbv = NextBestView(model, room, self.sensor.intrinsics, cfg.noise.range_m, cfg.nbv)
        self._seed = seed
        self.obstacles_m = np.zeros((0, 3))
        self.frames = 0
        #: Detections dropped because the known room explains their points (clutter).
        self.rejected_detections = 0
        #: Regions whose views stopped at a glance: an object no target can be
        #: (:meth:`perceive_region`'s ``wanted``).
        self.glanced = 0
        self._room_fp = room.footprints()
        self._room_aabb = [f.aabb() for f in self._room_fp]
        self._fits: dict[tuple[int, int, int, int], PerceivedObject] = {}
        self._view_frontiers: weakref.WeakKeyDictionary[
            ViewCloud, tuple[np.ndarray, np.ndarray]
        ] = weakref.WeakKeyDictionary()

    # ---------------------------------------------------------------- stage 1: the scene
    def exploration_poses(self) -> list[tuple[float, float]]:
        """The exploration grid's (x, y) [m] over the training room, row by row."""
        cfg = self.config
        tr = self.room.training_room
        xs = np.arange(tr.xmin + cfg.exploration_step_m / 2, tr.xmax, cfg.exploration_step_m)
        ys = np.arange(tr.ymin + cfg.exploration_step_m / 2, tr.ymax, cfg.exploration_step_m)
        # Serpentine: every other column runs back, so no drive crosses the room twice.
        return [
            (float(x), float(y)) for i, x in enumerate(xs) for y in (ys if i % 2 == 0 else ys[::-1])
        ]

    def explore(
        self,
        data: mujoco.MjData,
        lidar: Lidar,
        move: MoveTo | None = None,
        ignore_geoms: np.ndarray | None = None,
    ) -> list[Region]:
        """LiDAR scans from a grid of poses; the candidate regions (see the module docstring).

        ``move``: called with each scan pose (x, y, yaw) before its scan; it takes the robot
        there (the executor drives) and returns False when it cannot (the pose is skipped).
        None: the pose is written into ``data`` (kinematic, no cost: benchmarks).
        ``ignore_geoms``: a mask over the model's geoms whose returns are dropped (the
        executor's people: they walk, so they are the people tracker's, not obstacles).
        """
        cfg = self.config
        q = data.qpos[self.index.qpos_adr].copy()
        room_fp = self.room.footprints()
        for x, y in self.exploration_poses():
            xy = np.array([x, y])
            if (
                len(self.obstacles_m)
                and np.min(np.linalg.norm(self.obstacles_m[:, :2] - xy, axis=1)) < 0.5
            ):
                continue
            if move is not None:
                if not move((float(x), float(y), 0.0)):
                    continue
                mujoco.mj_kinematics(self.model, data)
            else:
                q[BASE] = (x, y, 0.0)
                self._place(data, q)
            scan = lidar.scan(data)
            pts = scan.points_m
            if ignore_geoms is not None:
                pts = pts[~ignore_geoms[scan.geom_ids[scan.valid]]]
            pts = lidar.to_world(data, pts)
            pts = pts[(pts[:, 2] > 0.03) & (pts[:, 2] < 2.2)]
            d = np.min([f.signed_distance(pts[:, :2]) for f in room_fp], axis=0)
            self.obstacles_m = np.concatenate([self.obstacles_m, pts[d > cfg.wall_margin_m]])
        return self._clusters()

    def _clusters(self) -> list[Region]:
        cfg = self.config
        pts = self.obstacles_m
        if len(pts) == 0:
            return []
        lo = pts[:, :2].min(axis=0)
        cells = np.floor((pts[:, :2] - lo) / cfg.cluster_cell_m).astype(np.int64) + 1
        grid = np.zeros((int(cells[:, 1].max()) + 2, int(cells[:, 0].max()) + 2), np.uint8)
        grid[cells[:, 1], cells[:, 0]] = 1
        grown = cv2.dilate(grid, np.ones((3, 3), np.uint8))
        n, labels = cv2.connectedComponents(grown, connectivity=8)
        lab = labels[cells[:, 1], cells[:, 0]]
        out = []
        for k in range(1, n):
            sel = pts[lab == k]
            if len(sel) >= cfg.min_cluster_points:
                out.append(Region.from_points(sel, min_top_m=float(sel[:, 2].max()) + 0.3))
        return out

    # ---------------------------------------------------------------- stage 2: the surfaces
    def _place(self, data: mujoco.MjData, q: np.ndarray) -> None:
        data.qpos[self.index.qpos_adr] = q
        mujoco.mj_kinematics(self.model, data)
        mujoco.mj_camlight(self.model, data)

    def capture(self, data: mujoco.MjData, view: ViewPose, *, place: bool = True) -> list[Track]:
        """Move to ``view`` (kinematically; ``place=False``: the robot is there already, as
        the executor drove it), capture, detect and fuse; the tracks touched."""
        if place:
            self._place(data, view.q)
        else:
            mujoco.mj_kinematics(self.model, data)
            mujoco.mj_camlight(self.model, data)
        cfg = self.config
        frame = smooth_depth(self.sensor.capture(data), cfg.depth_filter)
        self.frames += 1
        touched = []
        for det in self.detector.detect(frame):
            cloud = view_cloud(frame, det)
            clearance = self._room_clearance(cloud.points_m, cfg.room_reject_margin_m)
            if self._room_explains(clearance):
                self.rejected_detections += 1
                continue
            track = self.tracks.add(cloud.subset(clearance > cfg.room_strip_margin_m))
            if track is not None:
                touched.append(track)
        return touched

    def room_explains(self, points_m: np.ndarray) -> bool:
        """Whether the known room explains a detection's points (world frame [m], (n, 3)): more
        than ``max_room_frac`` of them within ``room_reject_margin_m`` of the floor, the walls,
        the door or the fixed furniture (the clutter test of :meth:`capture`)."""
        cfg = self.config
        return self._room_explains(self._room_clearance(points_m, cfg.room_reject_margin_m))

    def _room_explains(self, clearance_m: np.ndarray) -> bool:
        cfg = self.config
        return bool(np.mean(clearance_m <= cfg.room_reject_margin_m) > cfg.max_room_frac)

    def _room_clearance(self, points_m: np.ndarray, horizon_m: float) -> np.ndarray:
        """Per point its distance [m] to the known room: the floor, the walls, the door and the
        fixed furniture (footprints farther than ``horizon_m`` from every point are skipped)."""
        out = points_m[:, 2].copy() if len(points_m) else np.zeros(0)
        if len(points_m) == 0:
            return out
        lo = points_m[:, :2].min(axis=0) - horizon_m
        hi = points_m[:, :2].max(axis=0) + horizon_m
        for f, (x0, y0, x1, y1) in zip(self._room_fp, self._room_aabb, strict=True):
            if x0 <= hi[0] and x1 >= lo[0] and y0 <= hi[1] and y1 >= lo[1]:
                out = np.minimum(out, f.signed_distance(points_m[:, :2]))
        return out

    def perceive_region(
        self,
        data: mujoco.MjData,
        region: Region,
        move: MoveTo | None = None,
        wanted: Callable[[str], bool] | None = None,
    ) -> list[ViewPose]:
        """Next-best views around ``region`` until the gain runs out; the views taken.

        ``move``: called with each view's joint vector before its capture; it takes the robot
        there (the executor drives and raises the arm) and returns False when it cannot (the
        view is not captured). None: the pose is written into ``data`` (benchmarks).

        ``wanted``: whether the agent needs the surfaces of an object of a category label. Once
        the region's track is confirmed and none of its detections has a label it wants, the
        views stop: a glance (``min_views`` frames) named it, and its surfaces are not measured
        further (the paper's Fig. 3: select the targets, then perceive their surfaces). A
        single detection with a wanted label (the detector confuses similar categories) keeps
        the views going. Counted in :attr:`glanced`.
        None: every region is perceived in full.

        After each view the region is re-estimated from the track that lies mostly inside the
        first estimate (grown by ``region_grow_m``) together with the LiDAR returns there; a
        view that saw no such track leaves the region as it was. While that track is not
        confirmed, or its detections' labels are tied (no-prior seed 4: a chair seen twice,
        once called a leg trainer, was named and planned as a leg trainer), views continue
        whatever their gain (up to the NBV's ``max_views``). Once it is confirmed, the spots
        where its template puts upward parts no plane is named after yet are looked for too
        (:meth:`~gat_sim.perception.viewpoints.NextBestView.next_view`'s ``parts``).
        """
        self.nbv.reset()
        obstacles = self.obstacles_m[:, :2]
        first = region
        lidar_pts = self.obstacles_m[_inside(self.obstacles_m[:, :2], first, 0.0)]
        confirmed = False
        captured: list[ViewPose] = []
        frontier: tuple[np.ndarray, np.ndarray] | None = None
        parts: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
        while True:
            # Until a track of the region is confirmed, take the best view whatever its gain.
            view, _ = self.nbv.next_view(
                region, obstacles, force=not confirmed, frontier=frontier, parts=parts
            )
            if view is None:
                break
            if move is not None:
                if not move(tuple(float(v) for v in view.q)):
                    continue
                touched = self.capture(data, view, place=False)
            else:
                touched = self.capture(data, view)
            captured.append(view)
            best, best_n, labels, track = None, 0, set[str](), None
            for t in touched:
                pts = np.concatenate([c.points_m for c in t.clouds])
                inside = _inside(pts[:, :2], first, self.config.region_grow_m)
                n_in = int(inside.sum())
                if n_in >= 0.5 * len(pts) and n_in > best_n:
                    best, best_n, labels, track = pts[inside], n_in, {c.label for c in t.clouds}, t
            if track is not None:
                # A tied label vote is no confirmation: the next view breaks the tie.
                confirmed = track.views >= self.tracks.config.min_views and not track.label_tied
                frontier = self._frontier(track, first)
                parts = self._missing_parts(track) if confirmed else None
            if best is not None:
                region = Region.from_points(np.concatenate([best, lidar_pts]))
                if confirmed and wanted is not None and not any(map(wanted, labels)):
                    self.glanced += 1
                    break
        return captured

    def _frontier(self, track: Track, region: Region) -> tuple[np.ndarray, np.ndarray]:
        """The track's frontier inside ``region`` (grown by ``region_grow_m``): its points at
        the image's edge, high enough to matter, and their surface normals
        (:meth:`_view_frontier`; :class:`~gat_sim.perception.viewpoints.NextBestView`)."""
        cuts = [self._view_frontier(c) for c in track.clouds]
        p, n = np.concatenate([c[0] for c in cuts]), np.concatenate([c[1] for c in cuts])
        inside = _inside(p[:, :2], region, self.config.region_grow_m)
        return p[inside], n[inside]

    def _view_frontier(self, cloud: ViewCloud) -> tuple[np.ndarray, np.ndarray]:
        """One view's frontier points and their normals, each from the ``k_normal`` nearest
        points of that view (turned towards its camera); none for points not from an image.
        Computed once per view cloud: a track's clouds never change, and its frontier is asked
        for after every view."""
        if cloud not in self._view_frontiers:
            nbv, none = self.config.nbv, np.zeros((0, 3))
            cut = (
                np.flatnonzero(
                    (cloud.border_px <= nbv.frontier_border_px)
                    & (cloud.points_m[:, 2] >= nbv.frontier_min_z_m)
                )
                if cloud.border_px is not None
                else np.zeros(0, dtype=np.intp)
            )
            k = self.config.planes.k_normal
            self._view_frontiers[cloud] = (
                cloud.points_m[cut],
                point_normals(cloud.points_m, cloud.to_camera, k, cut) if len(cut) else none,
            )
        return self._view_frontiers[cloud]

    def _missing_parts(self, track: Track) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        """Points every ``hull_step_m`` on the spots where a known category's template puts
        upward parts no plane of the track's cloud is named after
        (:func:`~gat_sim.perception.naming.missing_part_spots`), their normals (+z) and spot
        centres: where the next views look."""
        if track.label not in known_categories():
            return None
        cloud, planes, _ = self._fit(track)
        spots = missing_part_spots(
            track.label,
            planes,
            _camera_dir(cloud),
            bar_max_radius_m=self.config.planes.bar_max_radius_m,
        )
        step = self.config.nbv.hull_step_m
        pts, centres = [], []
        for slot, at in spots:
            r = np.arange(-slot.half_width_m, slot.half_width_m + 1e-9, step)
            dx, dy = np.meshgrid(r, r)
            pts.append(at + np.stack([dx.ravel(), dy.ravel(), np.zeros(dx.size)], axis=1))
            centres.append(np.tile(at, (dx.size, 1)))
        if not pts:
            return None
        p = np.concatenate(pts)
        return p, np.tile([0.0, 0.0, 1.0], (len(p), 1)), np.concatenate(centres)

    # ---------------------------------------------------------------- stage 3: planes
    def _fit(self, track: Track) -> tuple[FusedCloud, list[MeasuredPlane], list[PlaneRejection]]:
        """A track's fused cloud and its planes, from a generator of the scene's plane stream
        made for this fit (module docstring: a function of the cloud alone).

        Measured against a stream that every fit draws on in turn (and the look-ahead on one of
        its own): ``benchmarks/bench_scenarios.py`` over seeds 0-11, 591 of 699 requested
        surfaces at Φ_target against 593 (per run -7 to +5, RANSAC's other draws), and one fit
        per view instead of one more per object."""
        cloud = track.fused(self.config.fusion)
        planes, rejected = fit_planes(
            cloud, stream_rng(self._seed, Stream.DETECTOR, 2), self.config.planes
        )
        return cloud, planes, rejected

    def results(self) -> list[PerceivedObject]:
        """Planes and names of every confirmed track (a track unchanged since the last call
        keeps its fit: the executor's PERCEIVE asks after every region)."""
        out = []
        self.tracks.merge_adjacent()
        for t in self.tracks.confirmed():
            key = (t.index, len(t.clouds), t.views, t.n_points())
            if key in self._fits:
                out.append(self._fits[key])
                continue
            cloud, planes, rejected = self._fit(t)
            names = name_planes(
                t.label,
                planes,
                _camera_dir(cloud),
                bar_max_radius_m=self.config.planes.bar_max_radius_m,
            )
            out.append(
                PerceivedObject(
                    t.index,
                    t.label,
                    tuple(planes),
                    tuple(names),
                    tuple(rejected),
                    t.views,
                    len(cloud),
                    t.truth_id,
                )
            )
            self._fits[key] = out[-1]
        return out

    def close(self) -> None:
        self.sensor.close()


def _camera_dir(cloud: FusedCloud) -> np.ndarray | None:
    """The mean horizontal direction from a cloud's points to the cameras that saw them (the
    part naming's front guess); None for an empty cloud."""
    return np.mean(cloud.to_camera[:, :2], axis=0) if len(cloud) else None


def _inside(xy: np.ndarray, region: Region, grow_m: float) -> np.ndarray:
    """Mask of points ``xy`` [m] inside the region's footprint grown by ``grow_m`` [m]."""
    c, s = math.cos(region.yaw), math.sin(region.yaw)
    local = np.abs((xy - np.array(region.center_xy)) @ np.array([[c, -s], [s, c]]))
    return np.all(local <= np.array(region.half_xy) + grow_m, axis=1)
