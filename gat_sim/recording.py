"""Recording of rollouts to Rerun (``.rrd``), headless.

One :class:`RolloutRecorder` owns an explicit ``rerun.RecordingStream`` that writes to a file, so
tests and parallel runs never share global state. What it logs:

- ``world/bodies/<body>/<geom>``: every visible geom of the model, once, as static geometry in its
  body's frame; bodies that can move (joints or mocap) get a transform per :meth:`log_state` on the
  ``sim_time`` timeline (seconds of simulated time), fixed bodies one static transform.
- ``world/lidar``: LiDAR points in the world frame.
- ``world/surfaces``: each semantic surface as a thin box coloured by its dose fraction
  (red = no dose, green = Φ_target reached).
- ``cameras/<name>``: camera images at a low, configurable rate.
- ``robot/lamp_on``, ``robot/fsm_state``, ``robot/subtask``: scalar and text state.
- ``log/events``, ``log/violations``: text logs.
- ``gat/*``: the GAT convergence curves as scalars on the ``gat_iteration`` timeline.
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import mujoco
import numpy as np
import rerun as rr

from gat_sim.errors import InvalidArgumentError
from gat_sim.rotations import quat_wxyz_to_xyzw
from gat_sim.surfaces import SemanticSurface

if TYPE_CHECKING:
    from gat_sim.executor import Executor
    from gat_sim.sensors import Cameras, Lidar

__all__ = ["RolloutRecorder", "dose_colors"]

SIM_TIMELINE = "sim_time"
GAT_TIMELINE = "gat_iteration"
_COLLISION_GROUP = 3
_SURFACE_THICKNESS_M = 0.004  # drawn 4 mm thick, lifted 3 mm off the part so it is not z-fighting
_SURFACE_LIFT_M = 0.003
_PLANE_HALF_EXTENT_M = 10.0  # an infinite MuJoCo plane (size 0) is drawn 20 m x 20 m
_POSE_EPS = 1e-6  # [m] and quaternion units: a body that moved less is not logged again
_JPEG_QUALITY = 80  # camera frames are stored JPEG-compressed (about 10x smaller than raw RGB)
_ENTITY_CHARS = re.compile(r"[^A-Za-z0-9_\-.]")


def _entity(name: str) -> str:
    return _ENTITY_CHARS.sub("_", name)


def dose_colors(fraction: np.ndarray) -> np.ndarray:
    """RGBA uint8 colours from red (dose fraction 0) through yellow to green (1 and above)."""
    f = np.clip(np.asarray(fraction, dtype=float), 0.0, 1.0)
    red = np.where(f < 0.5, 1.0, 2.0 * (1.0 - f))
    green = np.where(f < 0.5, 2.0 * f, 1.0)
    rgba = np.stack([red, green, np.zeros_like(f), np.ones_like(f)], axis=-1)
    return (255 * rgba).astype(np.uint8)


class RolloutRecorder:
    """Logs one rollout of a MuJoCo model to an ``.rrd`` file.

    Args:
        model: The compiled scene.
        path: Output ``.rrd`` file; its folder is created.
        image_period_s: Minimum simulated time between two logged frames of one camera in [s].
        state_period_s: Minimum simulated time between two logged body poses in [s].
        application_id: Rerun application id shown in the viewer.
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        path: str | Path,
        *,
        image_period_s: float = 2.0,
        state_period_s: float = 1.0 / 15.0,
        application_id: str = "gat_sim",
    ) -> None:
        if image_period_s <= 0 or state_period_s <= 0:
            raise InvalidArgumentError(
                f"periods must be > 0 s, got image {image_period_s}, state {state_period_s}"
            )
        self.model = model
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.image_period_s = float(image_period_s)
        self.state_period_s = float(state_period_s)
        self.rec = rr.RecordingStream(application_id)
        self.rec.save(self.path)
        self._last_image_s: dict[str, float] = {}
        self._last_state_s = -np.inf
        self._body_paths = [
            f"world/bodies/{_entity(model.body(i).name or f'body_{i}')}" for i in range(model.nbody)
        ]
        self._moving_bodies = np.array(
            [
                i
                for i in range(1, model.nbody)
                if model.body_jntnum[i] > 0
                or model.body_mocapid[i] >= 0
                or self._has_moving_ancestor(i)
            ],
            dtype=int,
        )
        # Poses last logged (NaN: never), so that bodies at rest are not logged again.
        self._last_pose = np.full((len(self._moving_bodies), 7), np.nan)
        self._surfaces: list[SemanticSurface] = []
        self._log_static_geometry()

    def _has_moving_ancestor(self, body: int) -> bool:
        parent = int(self.model.body_parentid[body])
        while parent > 0:
            if self.model.body_jntnum[parent] > 0 or self.model.body_mocapid[parent] >= 0:
                return True
            parent = int(self.model.body_parentid[parent])
        return False

    # ------------------------------------------------------------------ static geometry
    def _visible_geoms(self) -> list[int]:
        m = self.model
        shown: list[int] = []
        drawn = (m.geom_rgba[:, 3] > 0) | (m.geom_matid >= 0)
        for body in range(m.nbody):
            geoms = np.flatnonzero((m.geom_bodyid == body) & drawn).tolist()
            visual = [g for g in geoms if m.geom_group[g] != _COLLISION_GROUP]
            shown.extend(visual if visual else geoms)
        return shown

    def _log_static_geometry(self) -> None:
        m = self.model
        self.rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        data = mujoco.MjData(m)
        mujoco.mj_forward(m, data)
        fixed = set(range(1, m.nbody)) - set(self._moving_bodies.tolist())
        for body in sorted(fixed):
            self._log_body_pose(body, data, static=True)
        for g in self._visible_geoms():
            path = f"{self._body_paths[m.geom_bodyid[g]]}/{_entity(m.geom(g).name or f'geom_{g}')}"
            self.rec.log(
                path,
                rr.Transform3D(
                    translation=m.geom_pos[g],
                    quaternion=rr.Quaternion(xyzw=quat_wxyz_to_xyzw(m.geom_quat[g])),
                ),
                static=True,
            )
            archetype = self._geom_archetype(g)
            if archetype is not None:
                self.rec.log(path, archetype, static=True)

    def _geom_color(self, g: int) -> np.ndarray:
        m = self.model
        rgba = m.mat_rgba[m.geom_matid[g]] if m.geom_matid[g] >= 0 else m.geom_rgba[g]
        return (255 * np.clip(rgba, 0, 1)).astype(np.uint8)

    def _geom_archetype(self, g: int) -> Any:
        m = self.model
        size = m.geom_size[g]
        color = [self._geom_color(g)]
        kind = m.geom_type[g]
        solid = rr.components.FillMode.Solid
        if kind == mujoco.mjtGeom.mjGEOM_BOX:
            return rr.Boxes3D(half_sizes=[size], colors=color, fill_mode=solid)
        if kind == mujoco.mjtGeom.mjGEOM_PLANE:
            hx = size[0] if size[0] > 0 else _PLANE_HALF_EXTENT_M
            hy = size[1] if size[1] > 0 else _PLANE_HALF_EXTENT_M
            return rr.Boxes3D(
                half_sizes=[[hx, hy, 0.0005]],
                centers=[[0, 0, -0.0005]],
                colors=color,
                fill_mode=solid,
            )
        if kind == mujoco.mjtGeom.mjGEOM_SPHERE:
            return rr.Ellipsoids3D(half_sizes=[[size[0]] * 3], colors=color, fill_mode=solid)
        if kind == mujoco.mjtGeom.mjGEOM_ELLIPSOID:
            return rr.Ellipsoids3D(half_sizes=[size], colors=color, fill_mode=solid)
        if kind == mujoco.mjtGeom.mjGEOM_CAPSULE:
            # rerun's capsule starts at its translation and extends along +z.
            return rr.Capsules3D(
                lengths=[2 * size[1]],
                radii=[size[0]],
                translations=[[0, 0, -size[1]]],
                colors=color,
            )
        if kind == mujoco.mjtGeom.mjGEOM_CYLINDER:
            return rr.Cylinders3D(
                lengths=[2 * size[1]],
                radii=[size[0]],
                centers=[[0, 0, 0]],
                colors=color,
                fill_mode=solid,
            )
        if kind == mujoco.mjtGeom.mjGEOM_MESH:
            mesh = m.geom_dataid[g]
            v0, nv = m.mesh_vertadr[mesh], m.mesh_vertnum[mesh]
            f0, nf = m.mesh_faceadr[mesh], m.mesh_facenum[mesh]
            return rr.Mesh3D(
                vertex_positions=m.mesh_vert[v0 : v0 + nv],
                triangle_indices=m.mesh_face[f0 : f0 + nf],
                albedo_factor=color[0],
            )
        return None  # heightfields and SDFs are not drawn

    # ------------------------------------------------------------------ time-varying state
    def _set_time(self, t_s: float) -> None:
        self.rec.set_time(SIM_TIMELINE, duration=float(t_s))

    def _log_body_pose(self, body: int, data: mujoco.MjData, *, static: bool = False) -> None:
        self.rec.log(
            self._body_paths[body],
            rr.Transform3D(
                translation=data.xpos[body],
                quaternion=rr.Quaternion(xyzw=quat_wxyz_to_xyzw(data.xquat[body])),
            ),
            static=static,
        )

    def log_state(self, data: mujoco.MjData, *, force: bool = False) -> bool:
        """Log the poses of all moving bodies at ``data.time``, at most once per state period.

        Returns:
            True if the state was logged.
        """
        t = float(data.time)
        if not force and t - self._last_state_s < self.state_period_s:
            return False
        self._last_state_s = t
        self._set_time(t)
        pose = np.concatenate([data.xpos[self._moving_bodies], data.xquat[self._moving_bodies]], 1)
        changed = np.any(np.abs(pose - self._last_pose) > _POSE_EPS, axis=1)
        for body in self._moving_bodies[changed]:
            self._log_body_pose(int(body), data)
        self._last_pose[changed] = pose[changed]
        return True

    def log_lidar(self, t_s: float, points_world: np.ndarray) -> None:
        """LiDAR returns in the world frame, shape (n, 3) in [m]."""
        self._set_time(t_s)
        pts = np.asarray(points_world, dtype=np.float32).reshape(-1, 3)
        self.rec.log("world/lidar", rr.Points3D(pts, radii=0.01, colors=[[80, 160, 255]]))

    def log_image(self, t_s: float, camera: str, image: np.ndarray, *, depth: bool = False) -> bool:
        """A camera frame (RGB uint8 HxWx3, or depth in [m] HxW), at most once per image period."""
        last = self._last_image_s.get(camera, -np.inf)
        if t_s - last < self.image_period_s:
            return False
        self._last_image_s[camera] = t_s
        self._set_time(t_s)
        path = f"cameras/{_entity(camera)}"
        if depth:
            self.rec.log(path, rr.DepthImage(np.asarray(image, dtype=np.float32), meter=1.0))
        else:
            frame = rr.Image(np.asarray(image, dtype=np.uint8)).compress(jpeg_quality=_JPEG_QUALITY)
            self.rec.log(path, frame)
        return True

    def set_surfaces(self, surfaces: Sequence[SemanticSurface]) -> None:
        """Declare the semantic surfaces whose dose fraction :meth:`log_dose` colours."""
        self._surfaces = list(surfaces)

    def log_dose(self, t_s: float, fraction: np.ndarray) -> None:
        """Colour every declared surface by its dose fraction (dose / Φ_target, per surface)."""
        fraction = np.asarray(fraction, dtype=float)
        if fraction.shape != (len(self._surfaces),):
            raise InvalidArgumentError(
                f"expected {len(self._surfaces)} dose fractions (one per declared surface), "
                f"got shape {fraction.shape}"
            )
        if not self._surfaces:
            return
        self._set_time(t_s)
        centers, half_sizes, quats = [], [], []
        for s in self._surfaces:
            centers.append(s.center + _SURFACE_LIFT_M * s.normal)
            half_sizes.append([s.half_u, s.half_v, 0.5 * _SURFACE_THICKNESS_M])
            rot = np.column_stack([s.u_axis, s.v_axis, s.normal])
            quats.append(_matrix_to_quat_xyzw(rot))
        self.rec.log(
            "world/surfaces",
            rr.Boxes3D(
                centers=centers,
                half_sizes=half_sizes,
                quaternions=quats,
                colors=dose_colors(fraction),
                labels=[
                    f"{s.id} {100 * min(f, 9.99):.0f}%"
                    for s, f in zip(self._surfaces, fraction, strict=True)
                ],
                fill_mode=rr.components.FillMode.Solid,
                show_labels=False,
            ),
        )

    def log_robot_status(
        self, t_s: float, *, lamp_on: bool, fsm_state: str, subtask: str | None = None
    ) -> None:
        """Lamp state (scalar 0/1), FSM state and the current subtask (text)."""
        self._set_time(t_s)
        self.rec.log("robot/lamp_on", rr.Scalars(1.0 if lamp_on else 0.0))
        self.rec.log("robot/fsm_state", rr.TextLog(fsm_state, level="INFO"))
        if subtask is not None:
            self.rec.log("robot/subtask", rr.TextLog(subtask, level="INFO"))

    def log_event(self, t_s: float, text: str, *, level: str = "INFO") -> None:
        """An event (object moved, bystander, failure) as a text log line."""
        self._set_time(t_s)
        self.rec.log("log/events", rr.TextLog(text, level=level))

    def log_violation(self, t_s: float, rule: str, level: str, message: str = "") -> None:
        """A rule violation as a WARN text log line."""
        self._set_time(t_s)
        self.rec.log("log/violations", rr.TextLog(f"[{level}] {rule}: {message}", level="WARN"))

    def log_gat_history(self, history: Iterable[Mapping[str, Any]]) -> None:
        """GAT convergence curves: every numeric field of each iteration record, per ``k``."""
        for k, record in enumerate(history):
            self.rec.set_time(GAT_TIMELINE, sequence=int(record.get("k", k)))
            for key, value in record.items():
                if key != "k" and isinstance(value, (int, float)) and not isinstance(value, bool):
                    if np.isfinite(value):
                        self.rec.log(f"gat/{_entity(key)}", rr.Scalars(float(value)))
                elif isinstance(value, Mapping):
                    for sub, count in value.items():
                        if isinstance(count, (int, float)) and not isinstance(count, bool):
                            self.rec.log(f"gat/{_entity(key)}/{_entity(sub)}", rr.Scalars(count))

    def attach(
        self,
        executor: Executor,
        *,
        lidar: Lidar | None = None,
        cameras: Cameras | None = None,
        dose_period_s: float = 1.0,
        lidar_period_s: float = 10.0,
    ) -> None:
        """Record an executor's rollout as it runs (registers an observer on it).

        After every control step the observer logs, each at its own rate on simulated time: the
        bodies' poses (``state_period_s``), the lamp and FSM state and the current subtask (when
        they change), the dose fraction of every tracked surface (``dose_period_s``), a LiDAR scan
        in the world frame (every ``lidar_period_s``, if ``lidar`` is given) and one frame of every
        camera of ``cameras`` (``image_period_s``). The dose map is logged only when it changed.
        """
        if dose_period_s <= 0 or lidar_period_s <= 0:
            raise InvalidArgumentError(
                f"periods must be > 0 s, got dose {dose_period_s}, lidar {lidar_period_s}"
            )
        surfaces = {s.id: s for s in executor.scene.surfaces()}
        tracked = [surfaces[sid] for sid in executor.patches.surface_ids if sid in surfaces]
        self.set_surfaces(tracked)
        status: list[tuple[bool, str, str | None]] = []
        last_dose = [-np.inf]
        last_fractions: list[np.ndarray] = []
        last_scan = [-np.inf]

        def observe(ex: Executor) -> None:
            data = ex.data
            t = float(data.time)
            self.log_state(data)
            current = ex.fsm.current
            now = (ex.lamp_on, ex.fsm.state.value, None if current is None else _describe(current))
            if not status or status[0] != now:
                status[:] = [now]
                self.log_robot_status(t, lamp_on=now[0], fsm_state=now[1], subtask=now[2])
            if t - last_dose[0] >= dose_period_s:
                last_dose[0] = t
                by_id = ex.dose.surface_dose_fraction()
                fractions = np.array([by_id[s.id] for s in tracked])
                if not last_fractions or not np.array_equal(fractions, last_fractions[0]):
                    last_fractions[:] = [fractions]
                    self.log_dose(t, fractions)
            if lidar is not None and t - last_scan[0] >= lidar_period_s:
                last_scan[0] = t
                self.log_lidar(t, lidar.to_world(data, lidar.scan(data).points_m))
            if cameras is not None:
                for name in cameras.configs:
                    if t - self._last_image_s.get(name, -np.inf) >= self.image_period_s:
                        self.log_image(t, name, cameras.rgb(data, name))

        executor.observers.append(observe)

    def close(self) -> None:
        """Flush and close the file."""
        self.rec.flush()
        self.rec.disconnect()

    def __enter__(self) -> RolloutRecorder:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _describe(subtask: Any) -> str:
    parts = [subtask.op.value]
    if subtask.target is not None:
        parts.append(subtask.target)
    return " ".join(parts)


def _matrix_to_quat_xyzw(rot: np.ndarray) -> np.ndarray:
    quat = np.empty(4)
    mujoco.mju_mat2Quat(quat, np.ascontiguousarray(rot, dtype=float).ravel())
    return quat_wxyz_to_xyzw(quat)
