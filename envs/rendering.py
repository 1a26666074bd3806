"""``render_mode="rgb_array"`` for the environments: one camera, shadows off, small by default.

Cameras (:data:`RenderCamera`):

- ``"overview"``: a free camera looking down at the whole venue from above the south wall
  (not part of the MJCF; placed here: look-at the venue center, elevation -75°, azimuth 90°,
  distance chosen so the 16 m venue fills a 4:3 frame at MuJoCo's default 45° field of view);
- ``"top"``: the robot's ``top_camera``;
- ``"lamp"``: the robot's ``lamp_rgb_camera``.

The renderer is created on the first :meth:`SceneRenderer.render` call (EGL off-screen works
headless; set ``MUJOCO_GL=egl`` before importing mujoco). Shadows and reflections are switched off
for speed. Optional markers (waypoints, surfaces coloured by dose) are added to the scene as
extra visual geoms after ``update_scene``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Literal, get_args

import mujoco
import numpy as np

from gat_sim.errors import InvalidArgumentError
from gat_sim.recording_layout import dose_colors

if TYPE_CHECKING:
    from envs.episode import Episode

__all__ = [
    "RENDER_CAMERAS",
    "Marker",
    "RenderCamera",
    "SceneRenderer",
    "dose_markers",
    "update_poses",
]

RenderCamera = Literal["overview", "top", "lamp"]
RENDER_CAMERAS: tuple[str, ...] = get_args(RenderCamera)
_ROBOT_CAMERA = {"top": "top_camera", "lamp": "lamp_rgb_camera"}
#: Default image size [px]: small, for speed (the robot's real cameras are 1920×1080).
DEFAULT_RENDER_SIZE = (320, 240)
# The overview camera looks down at the venue from the south, 15° off vertical [deg], and leaves
# a 10 % margin around the venue's extent.
_OVERVIEW_ELEVATION_DEG = -75.0
_OVERVIEW_AZIMUTH_DEG = 90.0
_OVERVIEW_MARGIN = 1.1


@dataclass(frozen=True)
class Marker:
    """An extra visual geom: a sphere (``size`` = radius) or a thin box (``size`` = 3 half
    extents, ``rot`` its 3×3 rotation), drawn with ``rgba``."""

    pos: tuple[float, float, float]
    size: tuple[float, float, float]
    rgba: tuple[float, float, float, float]
    box: bool = False
    rot: tuple[float, ...] = (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)


def update_poses(model: mujoco.MjModel, data: mujoco.MjData) -> None:
    """Body, site and camera poses from ``qpos`` and the mocap state, without dynamics
    (kinematic execution sets ``qpos`` only; robot cameras need ``mj_camlight`` on top of
    ``mj_kinematics``)."""
    mujoco.mj_kinematics(model, data)
    mujoco.mj_comPos(model, data)
    mujoco.mj_camlight(model, data)


def check_render_args(
    render_mode: str | None,
    camera: str,
    size: Sequence[int],
    modes: Sequence[str],
    *,
    size_name: str = "render_size",
) -> tuple[int, int]:
    """Validate the render arguments of an env; returns (width, height). ``size_name``: the
    argument the size came in (named in the error)."""
    if render_mode is not None and render_mode not in modes:
        raise InvalidArgumentError(
            f"render_mode must be None or one of {list(modes)}, got {render_mode!r}"
        )
    if camera not in RENDER_CAMERAS:
        raise InvalidArgumentError(
            f"render_camera must be one of {list(RENDER_CAMERAS)}, got {camera!r}"
        )
    if (
        not isinstance(size, (tuple, list, np.ndarray))
        or len(size) != 2
        or not all(
            isinstance(v, (int, np.integer)) and not isinstance(v, bool) and v >= 1 for v in size
        )
    ):
        raise InvalidArgumentError(f"{size_name} must be (width, height) >= 1 px, got {size!r}")
    return int(size[0]), int(size[1])


class SceneRenderer:
    """Renders RGB frames of a model from one of :data:`RENDER_CAMERAS`.

    Args:
        model: The compiled scene.
        camera: ``"overview"``, ``"top"`` or ``"lamp"``.
        width, height: Image size [px]; at most the model's offscreen buffer.
    """

    def __init__(self, model: mujoco.MjModel, camera: str, width: int, height: int) -> None:
        check_render_args(None, camera, (width, height), ())
        limit = (model.vis.global_.offwidth, model.vis.global_.offheight)
        if width > limit[0] or height > limit[1]:
            raise InvalidArgumentError(
                f"render size {width}x{height} exceeds the model's offscreen buffer "
                f"{limit[0]}x{limit[1]}"
            )
        self.model = model
        self.camera = camera
        self.width = width
        self.height = height
        self._renderer: mujoco.Renderer | None = None
        if camera == "overview":
            cam = mujoco.MjvCamera()
            cam.type = mujoco.mjtCamera.mjCAMERA_FREE
            center = model.stat.center
            cam.lookat[:] = (center[0], center[1], 0.0)
            cam.elevation = _OVERVIEW_ELEVATION_DEG
            cam.azimuth = _OVERVIEW_AZIMUTH_DEG
            # Fit the venue's extent (stat.extent ~ its size) in the free camera's vertical field
            # of view (the model's visual/global fovy, MuJoCo's default 45°).
            half_fovy = math.radians(float(model.vis.global_.fovy) / 2)
            cam.distance = _OVERVIEW_MARGIN * float(model.stat.extent) / math.tan(half_fovy)
            self._camera: mujoco.MjvCamera | int = cam
        else:
            name = _ROBOT_CAMERA[camera]
            cid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, name)
            if cid < 0:
                valid = [model.camera(i).name for i in range(model.ncam)]
                raise InvalidArgumentError(f"the model has no camera {name!r}; cameras: {valid}")
            self._camera = int(cid)

    def render(self, data: mujoco.MjData, markers: Sequence[Marker] = ()) -> np.ndarray:
        """An RGB frame, uint8, shape (height, width, 3) (a new array)."""
        if self._renderer is None:
            self._renderer = mujoco.Renderer(self.model, height=self.height, width=self.width)
        r = self._renderer
        r.update_scene(data, camera=self._camera)
        flags = r.scene.flags
        flags[mujoco.mjtRndFlag.mjRND_SHADOW] = 0
        flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = 0
        scn = r.scene
        for mk in markers:
            if scn.ngeom >= scn.maxgeom:
                break
            g = scn.geoms[scn.ngeom]
            gtype = mujoco.mjtGeom.mjGEOM_BOX if mk.box else mujoco.mjtGeom.mjGEOM_SPHERE
            mujoco.mjv_initGeom(
                g,
                gtype,
                np.asarray(mk.size, dtype=float),
                np.asarray(mk.pos, dtype=float),
                np.asarray(mk.rot, dtype=float),
                np.asarray(mk.rgba, dtype=np.float32),
            )
            scn.ngeom += 1
        return np.array(r.render(), copy=True)

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None


# Dose markers drawn over requested surfaces: half thickness [m] of the box, and the gap [m]
# between its underside and the surface, so the part does not show through it.
_SURFACE_MARKER_THICKNESS_M = 0.004
_SURFACE_MARKER_LIFT_M = 0.002


def dose_markers(ep: Episode) -> list[Marker]:
    """A thin box on each requested surface present now, coloured by the fraction of its area
    at the target dose (:func:`gat_sim.recording_layout.dose_colors`)."""
    ex = ep.executor
    surfaces = {s.id: s for o in ep.scene.objects_at(ex.time_s) for s in o.surfaces()}
    ids = [s for s in ep.requested if s in surfaces]
    colors = dose_colors(np.array([ep.ledger.fraction.get(s, 0.0) for s in ids])) / 255.0
    markers = []
    for sid, rgba in zip(ids, colors, strict=True):
        s = surfaces[sid]
        rot = np.column_stack([s.u_axis, s.v_axis, s.normal])
        pos = s.center + s.normal * (_SURFACE_MARKER_THICKNESS_M + _SURFACE_MARKER_LIFT_M)
        markers.append(
            Marker(
                tuple(float(v) for v in pos),  # type: ignore[arg-type]
                (s.half_u, s.half_v, _SURFACE_MARKER_THICKNESS_M),
                tuple(float(v) for v in rgba),  # type: ignore[arg-type]
                box=True,
                rot=tuple(float(v) for v in rot.ravel()),
            )
        )
    return markers
