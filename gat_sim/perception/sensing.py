"""Sensing for perception: depth frames from the lamp head's pmd flexx2 and their noise model.

The robot perceives with its own sensors only (paper, Sec. III-A): the lamp-head RGB camera and
the pmd flexx2 time-of-flight depth camera beside it (224 x 172 px, 56 x 44 deg, 0.1-4 m:
:data:`gat_sim.robot.CAMERAS` and :data:`gat_sim.robot.DEPTH_RANGE_M`, not redefined here), the
top RGB camera, and the VLP-16 scan, which is the executor's one LiDAR
(:attr:`gat_sim.executor.Executor.lidar`). Images are rendered through
:class:`gat_sim.sensors.Cameras` (``MUJOCO_GL=egl`` headless; shadows and reflections off).

A :class:`DepthFrame` is one capture of the depth camera: the *measured* depth (the rendered,
exact depth passed through :class:`DepthNoiseModel`), the segmentation render (geom id per pixel,
which only the detector's error model may read: :mod:`gat_sim.perception.detection`), the
pinhole intrinsics and the camera pose in the world.

Depth noise model (:class:`DepthNoiseModel`), per pixel, independent:

- gaussian range noise along the ray with standard deviation ``relative_std * d`` (default 1 % of
  the distance: the flexx2 datasheet's "depth accuracy <= 1 % of distance (0.5-4 m)" read as one
  standard deviation, an assumption that grows the noise with distance; a ToF camera's noise
  grows with distance because the returned amplitude falls with it);
- dropouts at grazing incidence: no return where the angle between the ray and the surface
  normal exceeds ``max_incidence_deg`` (default 80 deg: the returned amplitude of a ToF pixel
  scales with the cosine of incidence, cos 80 deg = 0.17; an assumption, the datasheet gives no
  figure);
- no return outside the measurement range :data:`gat_sim.robot.DEPTH_RANGE_M`;
- a random dropout fraction ``dropout_prob`` (default 0.5 %, an assumption standing for
  saturated and low-amplitude pixels).

Not modelled: multipath, flying pixels at depth edges, motion blur, intensity-dependent noise.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from gat_sim.errors import InvalidArgumentError
from gat_sim.robot import DEPTH_CAMERA, DEPTH_RANGE_M
from gat_sim.sensors import CameraConfig, Cameras

__all__ = [
    "DEPTH_CAMERA",
    "DepthFrame",
    "DepthNoiseModel",
    "DepthSensor",
    "Intrinsics",
]


@dataclass(frozen=True)
class DepthNoiseModel:
    """Measurement errors of the ToF depth camera (see the module docstring for the sources).

    Attributes:
        relative_std: Standard deviation of the range noise as a fraction of the distance [-].
        max_incidence_deg: Rays hitting a surface more obliquely than this return nothing [deg].
        dropout_prob: Probability that a pixel returns nothing at random [-].
        range_m: (min, max) measurable distance [m].
    """

    relative_std: float = 0.01
    max_incidence_deg: float = 80.0
    dropout_prob: float = 0.005
    range_m: tuple[float, float] = DEPTH_RANGE_M

    def __post_init__(self) -> None:
        if not (math.isfinite(self.relative_std) and 0 <= self.relative_std < 0.5):
            raise InvalidArgumentError(f"relative_std must be in [0, 0.5), got {self.relative_std}")
        if not 0 < self.max_incidence_deg <= 90:
            raise InvalidArgumentError(
                f"max_incidence_deg must be in (0, 90] deg, got {self.max_incidence_deg}"
            )
        if not 0 <= self.dropout_prob < 1:
            raise InvalidArgumentError(f"dropout_prob must be in [0, 1), got {self.dropout_prob}")
        lo, hi = self.range_m
        if not 0 <= lo < hi < math.inf:
            raise InvalidArgumentError(f"range_m must be 0 <= min < max < inf, got {self.range_m}")

    def std_m(self, depth_m: np.ndarray) -> np.ndarray:
        """Range noise standard deviation [m] at distance ``depth_m`` [m]."""
        return self.relative_std * np.asarray(depth_m, dtype=float)

    def apply(
        self,
        depth_m: np.ndarray,
        cos_incidence: np.ndarray,
        rng: np.random.Generator,
    ) -> np.ndarray:
        """The measured depth [m] from the exact one: noise, dropouts (``inf``), range limits."""
        exact = np.asarray(depth_m, dtype=float)
        lo, hi = self.range_m
        ok = np.isfinite(exact) & (exact >= lo) & (exact <= hi)
        ok &= cos_incidence >= math.cos(math.radians(self.max_incidence_deg))
        if self.dropout_prob > 0:
            ok &= rng.random(exact.shape) >= self.dropout_prob
        noisy = np.full(exact.shape, np.inf)
        d = exact[ok]
        noisy[ok] = d + rng.normal(0.0, 1.0, d.shape) * self.std_m(d)
        return noisy


@dataclass(frozen=True)
class Intrinsics:
    """Pinhole intrinsics of a MuJoCo camera (square pixels, principal point at the centre).

    Attributes:
        width, height: Image size [px].
        focal_px: Focal length [px], ``(height / 2) / tan(fovy / 2)``.
    """

    width: int
    height: int
    focal_px: float

    @classmethod
    def from_fovy(cls, width: int, height: int, fovy_deg: float) -> Intrinsics:
        return cls(width, height, 0.5 * height / math.tan(math.radians(fovy_deg) / 2))

    def rays_cam(self) -> np.ndarray:
        """Per pixel the ray through its centre in the camera frame (x right, y up, looking along
        -z), scaled to unit depth (z = -1), shape (height, width, 3)."""
        u = (np.arange(self.width) + 0.5 - self.width / 2) / self.focal_px
        v = (np.arange(self.height) + 0.5 - self.height / 2) / self.focal_px
        uu, vv = np.meshgrid(u, v)
        return np.stack([uu, -vv, -np.ones_like(uu)], axis=-1)


@dataclass(frozen=True, eq=False)
class DepthFrame:
    """One capture of the depth camera.

    Attributes:
        time_s: Simulation time [s].
        depth_m: Measured depth along the optical axis [m], ``inf`` where there is no return,
            shape (height, width).
        std_m: Noise standard deviation of each pixel's depth [m] (:meth:`DepthNoiseModel.std_m`
            of the measured depth; less after :func:`~gat_sim.perception.depth_filter.smooth_depth`),
            ``inf`` where there is no return, shape (height, width).
        segmentation: Geom id per pixel, -1 for background: the simulator's instance truth, read
            only by the detector's error model.
        intrinsics: The camera's pinhole intrinsics.
        position_m: Camera position in the world [m], shape (3,).
        rotation: Camera-to-world rotation (columns: camera x, y, z), shape (3, 3).
    """

    time_s: float
    depth_m: np.ndarray
    std_m: np.ndarray
    segmentation: np.ndarray
    intrinsics: Intrinsics
    position_m: np.ndarray
    rotation: np.ndarray

    def points_world(self, mask: np.ndarray | None = None) -> np.ndarray:
        """Back-projected measured points [m] in the world frame where ``mask`` (default: all)
        has a return, shape (N, 3), row-major pixel order."""
        valid = np.isfinite(self.depth_m)
        if mask is not None:
            valid &= mask
        rays = self.intrinsics.rays_cam()[valid] * self.depth_m[valid][:, None]
        return self.position_m + rays @ self.rotation.T


def _cos_incidence(depth_m: np.ndarray, rays_cam: np.ndarray) -> np.ndarray:
    """|cos| of the angle between each pixel's ray and the surface normal estimated from the
    exact depth's neighbours (1 where the normal cannot be estimated)."""
    pts = rays_cam * np.where(np.isfinite(depth_m), depth_m, np.nan)[..., None]
    du = np.gradient(pts, axis=1)
    dv = np.gradient(pts, axis=0)
    n = np.cross(du, dv)
    norm = np.linalg.norm(n, axis=-1)
    ray = rays_cam / np.linalg.norm(rays_cam, axis=-1, keepdims=True)
    with np.errstate(invalid="ignore", divide="ignore"):
        cos = np.abs(np.sum(n * ray, axis=-1)) / norm
    return np.where(np.isfinite(cos), cos, 1.0)


class DepthSensor:
    """The lamp head's depth camera, rendered and passed through the noise model.

    Args:
        model: The compiled scene.
        rng: Generator of the depth noise (a named stream: :data:`gat_sim.streams.Stream`).
        width, height: Rendered size [px] (default: the flexx2's 224 x 172; smaller in tests).
        noise: The depth noise model.
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        rng: np.random.Generator,
        *,
        width: int = DEPTH_CAMERA.width,
        height: int = DEPTH_CAMERA.height,
        noise: DepthNoiseModel | None = None,
    ) -> None:
        self.model = model
        self.noise = noise if noise is not None else DepthNoiseModel()
        self._rng = rng
        # Depth beyond the far clip is inf; the noise model applies the sensor's range.
        self.cameras = Cameras(model, {DEPTH_CAMERA.name: CameraConfig(width, height)})
        self.camera_id = self.cameras.camera_id(DEPTH_CAMERA.name)
        self.intrinsics = Intrinsics.from_fovy(width, height, float(model.cam_fovy[self.camera_id]))
        self._rays = self.intrinsics.rays_cam()

    def capture(self, data: mujoco.MjData) -> DepthFrame:
        """Render one frame at ``data``'s current state (camera poses must be current:
        ``mj_forward`` or ``mj_kinematics`` + ``mj_camlight``)."""
        exact = self.cameras.depth_m(data, DEPTH_CAMERA.name).astype(float)
        seg = self.cameras.segmentation(data, DEPTH_CAMERA.name)
        cos = _cos_incidence(exact, self._rays)
        measured = self.noise.apply(exact, cos, self._rng)
        returns = np.isfinite(measured)
        std = np.full(measured.shape, np.inf)
        std[returns] = self.noise.std_m(measured[returns])
        return DepthFrame(
            time_s=float(data.time),
            depth_m=measured,
            std_m=std,
            segmentation=seg,
            intrinsics=self.intrinsics,
            position_m=data.cam_xpos[self.camera_id].copy(),
            rotation=data.cam_xmat[self.camera_id].reshape(3, 3).copy(),
        )

    def close(self) -> None:
        self.cameras.close()
