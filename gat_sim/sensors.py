"""The robot's sensors: the 16-line LiDAR (ray casting) and the cameras (rendering).

LiDAR: Velodyne VLP-16 geometry (Velodyne VLP-16 datasheet): 16 channels
from -15° to +15° in 2° steps, 360° horizontal field of view, range up to 100 m, range accuracy
"up to ±3 cm (typical)", 5-20 Hz rotation (0.1°-0.4° horizontal resolution). Simulated as one
batched ``mujoco.mj_multiRay`` per scan from ``lidar_site`` (channels × azimuths rays), with:

- horizontal resolution configurable (default :data:`DEFAULT_AZIMUTH_STEP_DEG` = 2°, i.e.
  16 × 180 rays, coarser than the real sensor's 0.2° at 10 Hz, to keep a scan cheap: 2° still
  puts a beam every 10 cm at 3 m, finer than a person's 0.36 m width or the 5 cm map cells at
  the ranges the robot maps at; set 0.2 for the real density);
- returns outside [min_range_m, max_range_m] reported as no return (``inf``); the minimum range
  default 0.1 m is the value the project brief gives for the VLP-16 (the datasheet states only the
  100 m maximum);
- gaussian range noise with standard deviation ``noise_std_m`` (default 0.03 m, the datasheet's
  ±3 cm typical accuracy read as one standard deviation: an assumption), drawn from a seeded
  ``np.random.Generator``; no beam divergence, intensity or multi-return;
- the body the site is attached to excluded from the rays, and hits on any other body of the
  robot (the kinematic tree the site belongs to) dropped as no return when ``self_filter`` is on,
  like the self-filter of a real driver stack (the arm still blocks what is behind it);
- its own rate: :meth:`Lidar.maybe_scan` returns a new scan only when ``1 / rate_hz`` has passed;
- the beams hit what the cameras see, :data:`gat_sim.catalog.SEEN_GROUPS` (geom groups 0-2),
  not the group-3 collision geoms, which are twins of the visual ones: casting both tested each
  surface twice for the same first hit (the ranges are identical, ``tests/test_sensors.py``; a
  scan costs about a quarter less). A model whose geoms are only in group 3 is invisible to the
  default LiDAR: pass ``geom_groups`` to see them.

Points are returned in the LiDAR site frame (x forward, z up): the robot frame of the sensor.

Cameras: RGB (uint8), depth (float32, metres along the optical axis, linearised from the depth
buffer by ``mujoco.Renderer``; ``inf`` where nothing is within the far clip plane or beyond
``max_depth_m``) and segmentation (geom id per pixel, -1 for background) through
``mujoco.Renderer``, created lazily on the first request and only then (rendering is the expensive
part of a step). Images show geom groups 0-2 (MuJoCo's default visibility: visual geoms, not the
group 3 collision geoms). Shadows and reflections are switched off for speed. The image size is limited by
the model's offscreen buffer (``<visual><global offwidth offheight/>``).
"""

from __future__ import annotations

import logging
import math
from collections.abc import Mapping
from dataclasses import dataclass
from types import TracebackType
from typing import Literal

import mujoco
import numpy as np

from gat_sim.catalog import SEEN_GROUPS
from gat_sim.errors import InvalidArgumentError, UnknownNameError
from gat_sim.raycast import RayCaster
from gat_sim.robot import CAMERAS, LIDAR

__all__ = [
    "DEFAULT_AZIMUTH_STEP_DEG",
    "NATIVE_CAMERA_CONFIGS",
    "VLP16_ELEVATIONS_DEG",
    "CameraConfig",
    "Cameras",
    "Lidar",
    "LidarConfig",
    "LidarScan",
]

logger = logging.getLogger(__name__)

VLP16_ELEVATIONS_DEG: tuple[float, ...] = LIDAR.elevation_deg
"""The VLP-16's 16 channel elevations [deg], -15 to +15 in 2° steps (:data:`gat_sim.robot.LIDAR`)."""
#: Simulated azimuth step [deg] (the datasheet's 0.2° is :data:`gat_sim.robot.LIDAR`'s; see the
#: module docstring for why the simulator defaults to a coarser one).
DEFAULT_AZIMUTH_STEP_DEG = 2.0

_N_GEOM_GROUPS = 6


def _resolve(model: mujoco.MjModel, kind: mujoco.mjtObj, name: str, label: str, count: int) -> int:
    idx = mujoco.mj_name2id(model, kind, name)
    if idx < 0:
        names = [mujoco.mj_id2name(model, kind, i) or f"<unnamed {i}>" for i in range(count)]
        raise UnknownNameError(label, name, names)
    return idx


@dataclass(frozen=True)
class LidarConfig:
    """LiDAR settings (defaults: the robot's VLP-16, :data:`gat_sim.robot.LIDAR`, at the simulated
    azimuth step :data:`DEFAULT_AZIMUTH_STEP_DEG`).

    Attributes:
        elevations_deg: Channel elevations [deg] above the site's xy plane.
        horizontal_resolution_deg: Azimuth step [deg]; 360 must be a whole multiple of it.
        min_range_m: Closest return [m].
        max_range_m: Farthest return [m].
        noise_std_m: Standard deviation of the gaussian range noise [m] (0: exact).
        rate_hz: Scan rate [Hz] for :meth:`Lidar.maybe_scan`.
        geom_groups: Geom groups (0-5) the beams hit.
        self_filter: Drop returns from the robot's own bodies (see the module docstring).
    """

    elevations_deg: tuple[float, ...] = VLP16_ELEVATIONS_DEG
    horizontal_resolution_deg: float = DEFAULT_AZIMUTH_STEP_DEG
    min_range_m: float = LIDAR.range_m[0]
    max_range_m: float = LIDAR.range_m[1]
    noise_std_m: float = 0.03
    rate_hz: float = LIDAR.rate_hz
    geom_groups: tuple[int, ...] = SEEN_GROUPS
    self_filter: bool = True

    def __post_init__(self) -> None:
        if len(self.elevations_deg) == 0 or any(abs(e) >= 90 for e in self.elevations_deg):
            raise InvalidArgumentError(
                f"elevations_deg must be non-empty, each in (-90, 90), got {self.elevations_deg}"
            )
        res = self.horizontal_resolution_deg
        n = 360.0 / res if res > 0 else float("nan")
        if not (math.isfinite(n) and abs(n - round(n)) < 1e-6):
            raise InvalidArgumentError(
                f"horizontal_resolution_deg must divide 360, got {self.horizontal_resolution_deg}"
            )
        if not (0 <= self.min_range_m < self.max_range_m and math.isfinite(self.max_range_m)):
            raise InvalidArgumentError(
                f"need 0 <= min_range_m < max_range_m < inf, got {self.min_range_m}, "
                f"{self.max_range_m}"
            )
        if not (math.isfinite(self.noise_std_m) and self.noise_std_m >= 0):
            raise InvalidArgumentError(f"noise_std_m must be >= 0, got {self.noise_std_m}")
        if not (math.isfinite(self.rate_hz) and self.rate_hz > 0):
            raise InvalidArgumentError(f"rate_hz must be > 0, got {self.rate_hz}")
        bad = [g for g in self.geom_groups if g not in range(_N_GEOM_GROUPS)]
        if bad:
            raise InvalidArgumentError(f"geom_groups must be in 0..5, got {bad}")

    @property
    def azimuth_count(self) -> int:
        return round(360.0 / self.horizontal_resolution_deg)


@dataclass(frozen=True, eq=False)
class LidarScan:
    """One LiDAR revolution.

    Attributes:
        time_s: Simulation time of the scan [s].
        ranges_m: Range per beam [m], shape (channels, azimuths); ``inf`` for no return.
        points_m: Returns as points [m] in the LiDAR site frame, shape (N, 3), N = valid beams,
            in row-major (channel, azimuth) order.
        valid: Mask of beams with a return, shape (channels, azimuths).
        geom_ids: Geom hit per beam, -1 for none (also for filtered returns).
        elevations_rad: Channel elevations [rad], shape (channels,).
        azimuths_rad: Beam azimuths [rad] from the site's +x towards +y, shape (azimuths,).
    """

    time_s: float
    ranges_m: np.ndarray
    points_m: np.ndarray
    valid: np.ndarray
    geom_ids: np.ndarray
    elevations_rad: np.ndarray
    azimuths_rad: np.ndarray


class Lidar:
    """A spinning multi-channel LiDAR at a site, by ray casting.

    Args:
        model: The compiled model.
        site_id: Id of the LiDAR site (its frame is the sensor frame, z up).
        config: Sensor settings.
        rng: Generator for the range noise, or a seed (required when ``noise_std_m > 0`` so that
            scans are reproducible).
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        site_id: int,
        config: LidarConfig | None = None,
        rng: np.random.Generator | int | None = None,
    ) -> None:
        if not 0 <= site_id < model.nsite:
            raise InvalidArgumentError(f"site_id {site_id} not in [0, {model.nsite})")
        self.model = model
        self.site_id = int(site_id)
        self.config = config if config is not None else LidarConfig()
        if self.config.noise_std_m > 0 and rng is None:
            raise InvalidArgumentError("noise_std_m > 0 needs an rng (np.random.Generator or seed)")
        self._rng = rng if isinstance(rng, np.random.Generator) else np.random.default_rng(rng)
        cfg = self.config
        self.elevations_rad = np.deg2rad(np.asarray(cfg.elevations_deg, dtype=float))
        self.azimuths_rad = np.deg2rad(np.arange(cfg.azimuth_count) * cfg.horizontal_resolution_deg)
        el, az = np.meshgrid(self.elevations_rad, self.azimuths_rad, indexing="ij")
        self._dirs_local = np.stack(
            [np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)], axis=-1
        ).reshape(-1, 3)
        self._shape = el.shape
        self._geomgroup = np.zeros(_N_GEOM_GROUPS, dtype=np.uint8)
        self._geomgroup[list(cfg.geom_groups)] = 1
        self.body_id = int(model.site_bodyid[self.site_id])
        root = model.body_rootid[self.body_id]
        # Bodies of the robot: the kinematic tree the sensor is mounted on (none if on the world).
        robot_bodies = (model.body_rootid == root) if root != 0 else np.zeros(model.nbody, bool)
        self._robot_geom = robot_bodies[model.geom_bodyid]
        n = len(self._dirs_local)
        self._geomid = np.empty(n, dtype=np.int32)
        self._dist = np.empty(n, dtype=np.float64)
        self._vec = np.empty(3 * n, dtype=np.float64)
        self._rays = RayCaster(model)
        # Geoms a beam can hit (its groups, not the sensor's own body): only their poses matter.
        self._castable = np.flatnonzero(
            self._geomgroup[model.geom_group].astype(bool) & (model.geom_bodyid != self.body_id)
        )
        # The poses the last cast saw (site, castable geoms), for the incremental cast.
        self._seen: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None = None
        #: Rays cast by the last scan (all of them, or those a moved geom may cross).
        self.last_cast_rays = 0
        self.last_scan_time_s: float | None = None

    @classmethod
    def from_names(
        cls,
        model: mujoco.MjModel,
        site: str = "lidar_site",
        config: LidarConfig | None = None,
        rng: np.random.Generator | int | None = None,
    ) -> Lidar:
        """Resolve the site by name (the robot's ``lidar_site`` by default)."""
        site_id = _resolve(model, mujoco.mjtObj.mjOBJ_SITE, site, "site", model.nsite)
        return cls(model, site_id, config, rng)

    @property
    def ray_count(self) -> int:
        return len(self._dirs_local)

    def scan(self, data: mujoco.MjData) -> LidarScan:
        """Cast one full revolution now (site and geom poses must be current)."""
        cfg = self.config
        self._cast(data)
        geom = self._geomid.copy()
        dist = self._dist.copy()
        hit = geom >= 0
        if cfg.self_filter:
            hit &= ~self._robot_geom[np.maximum(geom, 0)]
        if cfg.noise_std_m > 0:
            returns = np.flatnonzero(hit)  # row numbers, not a boolean index: the same draws
            dist[returns] += self._rng.normal(0.0, cfg.noise_std_m, len(returns))
        valid = hit & (dist >= cfg.min_range_m) & (dist <= cfg.max_range_m)
        ranges = np.where(valid, dist, np.inf)
        geom[~valid] = -1
        beams = np.flatnonzero(valid)
        # take, not a boolean index of the (n, 3) directions: the same rows, a fifth the time.
        points = self._dirs_local.take(beams, axis=0)
        points *= ranges[beams][:, None]
        self.last_scan_time_s = float(data.time)
        return LidarScan(
            time_s=float(data.time),
            ranges_m=ranges.reshape(self._shape),
            points_m=points,
            valid=valid.reshape(self._shape),
            geom_ids=geom.reshape(self._shape),
            elevations_rad=self.elevations_rad,
            azimuths_rad=self.azimuths_rad,
        )

    def _cast(self, data: mujoco.MjData) -> None:
        """Fill ``_geomid`` and ``_dist`` with every beam's first hit now.

        While the site has not moved since the last cast, only the beams that may cross a geom
        whose pose changed are cast again (its bounding sphere, where it was and where it is):
        every other beam crosses the same geoms at the same poses, so its first hit is the one
        cast before, bit for bit (``tests/test_sensors.py``). A standing robot's scans then cost
        the beams near the people and the moving arm.
        """
        site_pos = data.site_xpos[self.site_id]
        site_mat = data.site_xmat[self.site_id]
        castable = self._castable
        xpos, xmat = data.geom_xpos[castable], data.geom_xmat[castable]
        seen = self._seen
        rays: np.ndarray | None = None  # None: cast every beam
        if (
            seen is not None
            and np.array_equal(seen[0], site_pos)
            and np.array_equal(seen[1], site_mat)
        ):
            moved = np.flatnonzero(
                np.any(xpos != seen[2], axis=1) | np.any(xmat != seen[3], axis=1)
            )
            radius = self.model.geom_rbound[castable[moved]]
            if not len(moved):
                rays = np.zeros(0, dtype=np.intp)
            elif np.all(radius > 0):  # a plane (radius 0) is unbounded: cast everything
                centres = np.concatenate([seen[2][moved], xpos[moved]]) - site_pos
                r = np.concatenate([radius, radius]) * (1 + 1e-9) + 1e-9
                # A unit beam d from the site meets the sphere (c, r) ahead of it only if
                # d . c >= sqrt(|c|^2 - r^2); a sphere around the site meets every beam. The
                # threshold is lowered by a hair, so the beams kept include every one that can.
                gap2 = np.einsum("ij,ij->i", centres, centres) - r * r
                near = np.sqrt(np.maximum(gap2, 0.0)) * (1 - 1e-9) - 1e-9
                near[gap2 <= 0] = -np.inf
                # (spheres, rays): a beam is kept when any row reaches it; reducing over the
                # rows of this layout is several times faster than over the columns of its
                # transpose, the same beams.
                along = centres @ self._vec.reshape(-1, 3).T
                rays = np.flatnonzero(np.logical_or.reduce(along >= near[:, None], axis=0))
        if rays is None:
            rot = site_mat.reshape(3, 3)
            self._vec[:] = (self._dirs_local @ rot.T).ravel()
            self._multi_ray(data, self._vec, self._geomid, self._dist)
            self.last_cast_rays = self.ray_count
        else:
            if len(rays):
                vec = self._vec.reshape(-1, 3).take(rays, axis=0).ravel()
                geomid = np.empty(len(rays), dtype=np.int32)
                dist = np.empty(len(rays), dtype=np.float64)
                self._multi_ray(data, vec, geomid, dist)
                self._geomid[rays] = geomid
                self._dist[rays] = dist
            self.last_cast_rays = len(rays)
        self._seen = (site_pos.copy(), site_mat.copy(), xpos, xmat)

    def _multi_ray(
        self, data: mujoco.MjData, vec: np.ndarray, geomid: np.ndarray, dist: np.ndarray
    ) -> None:
        """One ``mj_multiRay`` of the beams ``vec`` (flat world directions) from the site (a
        full scan's split over the cores, :mod:`gat_sim.raycast`)."""
        self._rays.cast(
            data,
            data.site_xpos[self.site_id].copy(),
            vec,
            self._geomgroup,
            True,
            self.body_id,
            geomid,
            dist,
            self.config.max_range_m,
        )

    def to_world(self, data: mujoco.MjData, points_m: np.ndarray) -> np.ndarray:
        """Points [m] in the LiDAR site frame (e.g. :attr:`LidarScan.points_m`) in the world frame,
        at the site's pose in ``data`` (which must be current), shape (N, 3)."""
        rot = data.site_xmat[self.site_id].reshape(3, 3)
        return data.site_xpos[self.site_id] + np.asarray(points_m, dtype=float) @ rot.T

    def maybe_scan(self, data: mujoco.MjData) -> LidarScan | None:
        """A new scan when one period (1 / rate_hz) has passed since the last, else ``None``."""
        last = self.last_scan_time_s
        if last is not None and float(data.time) - last < (1.0 / self.config.rate_hz) * (1 - 1e-9):
            return None
        return self.scan(data)


@dataclass(frozen=True)
class CameraConfig:
    """Rendering settings of one camera.

    Attributes:
        width: Image width [px].
        height: Image height [px].
        max_depth_m: Depth beyond this [m] is reported as ``inf`` (the pmd flexx2 works to about
            4 m); ``None``: up to the far clip plane.
    """

    width: int = 320
    height: int = 240
    max_depth_m: float | None = None

    def __post_init__(self) -> None:
        if self.width < 1 or self.height < 1:
            raise InvalidArgumentError(
                f"image size must be >= 1 px, got {self.width}x{self.height}"
            )
        if self.max_depth_m is not None and not self.max_depth_m > 0:
            raise InvalidArgumentError(f"max_depth_m must be > 0, got {self.max_depth_m}")


NATIVE_CAMERA_CONFIGS: dict[str, CameraConfig] = {
    c.name: CameraConfig(c.width, c.height, max_depth_m=c.range_m[1] if c.range_m else None)
    for c in CAMERAS
}
"""The robot cameras at their real resolutions (for figures; tests and training use smaller)."""


class Cameras:
    """RGB, depth and segmentation images of named cameras, rendered on request only.

    Args:
        model: The compiled model.
        configs: Per camera name, its settings; cameras not listed use ``default``.
        default: Settings for the other cameras.

    Use as a context manager (or call :meth:`close`) to free the GL contexts.
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        configs: Mapping[str, CameraConfig] | None = None,
        default: CameraConfig | None = None,
    ) -> None:
        self.model = model
        self.default = default if default is not None else CameraConfig()
        self.configs = dict(configs or {})
        for name, cfg in self.configs.items():
            self.camera_id(name)
            self._check_size(name, cfg)
        self._renderers: dict[tuple[int, int], mujoco.Renderer] = {}
        self._option = mujoco.MjvOption()

    def camera_id(self, name: str) -> int:
        """Id of camera ``name``; :class:`UnknownNameError` lists the cameras otherwise."""
        return _resolve(self.model, mujoco.mjtObj.mjOBJ_CAMERA, name, "camera", self.model.ncam)

    def config(self, name: str) -> CameraConfig:
        return self.configs.get(name, self.default)

    def _check_size(self, name: str, cfg: CameraConfig) -> None:
        limit = (self.model.vis.global_.offwidth, self.model.vis.global_.offheight)
        if cfg.width > limit[0] or cfg.height > limit[1]:
            raise InvalidArgumentError(
                f"camera {name}: {cfg.width}x{cfg.height} exceeds the model's offscreen buffer "
                f"{limit[0]}x{limit[1]}; raise <visual><global offwidth offheight/>"
            )

    def _render(
        self, data: mujoco.MjData, name: str, mode: Literal["rgb", "depth", "segmentation"]
    ) -> np.ndarray:
        cam = self.camera_id(name)
        cfg = self.config(name)
        key = (cfg.width, cfg.height)
        renderer = self._renderers.get(key)
        if renderer is None:
            self._check_size(name, cfg)
            renderer = mujoco.Renderer(self.model, height=cfg.height, width=cfg.width)
            self._renderers[key] = renderer
        if mode == "depth":
            renderer.enable_depth_rendering()
        elif mode == "segmentation":
            renderer.enable_segmentation_rendering()
        try:
            renderer.update_scene(data, camera=cam, scene_option=self._option)
            flags = renderer.scene.flags
            flags[mujoco.mjtRndFlag.mjRND_SHADOW] = 0
            flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = 0
            return renderer.render()
        finally:
            renderer.disable_depth_rendering()
            renderer.disable_segmentation_rendering()

    def rgb(self, data: mujoco.MjData, name: str) -> np.ndarray:
        """RGB image, uint8, shape (height, width, 3)."""
        return self._render(data, name, "rgb")

    def depth_m(self, data: mujoco.MjData, name: str) -> np.ndarray:
        """Depth along the optical axis [m], float32, shape (height, width); ``inf`` where
        nothing is in range."""
        depth = self._render(data, name, "depth").astype(np.float32)
        far = self.model.vis.map.zfar * self.model.stat.extent
        limit = far * (1 - 1e-4)
        max_depth = self.config(name).max_depth_m
        if max_depth is not None:
            limit = min(limit, max_depth)
        depth[depth > limit] = np.inf
        return depth

    def segmentation(self, data: mujoco.MjData, name: str) -> np.ndarray:
        """Geom id per pixel, int32, shape (height, width); -1 for background."""
        seg = self._render(data, name, "segmentation")
        ids = seg[..., 0].astype(np.int32)
        ids[seg[..., 1] != int(mujoco.mjtObj.mjOBJ_GEOM)] = -1
        return ids

    def close(self) -> None:
        for renderer in self._renderers.values():
            renderer.close()
        self._renderers.clear()

    def __enter__(self) -> Cameras:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()
