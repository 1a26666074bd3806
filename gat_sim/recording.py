"""Recording of rollouts to Rerun (``.rrd``), headless, with a default layout.

One :class:`RolloutRecorder` owns an explicit ``rerun.RecordingStream`` that writes to a file, so
tests and parallel runs never share global state (:func:`gat_sim.recording_observer.attach_recorder`
drives it from an executor's run). What it logs (entity paths are the constants
below):

- ``world/bodies/<body>/<geom>``: every visible geom of the model, once, as static geometry in its
  body's frame. Every body that can move (joints or mocap: the robot's links, the objects, the
  people) gets a world-frame transform on the ``sim_time`` timeline (seconds of simulated time)
  at its first :meth:`~RolloutRecorder.log_state` and again whenever it moved; fixed bodies one
  static transform.
- ``world/paths/planned``: the route the plan implies (grid paths between its NAVIGATE goals),
  static; ``world/paths/driven``: the base's driven path, one segment per logged move (the default
  layout shows all segments up to the time cursor); ``world/tracks/<person>``: people's tracks,
  the same way (the layout shows the last :data:`PERSON_TRAIL_S`).
- ``world/surfaces``: each semantic surface as a thin box coloured by its dose fraction
  (red = no dose, green = Φ_target reached; grey = not requested), riding on its object's body.
- ``world/bodies/lamp_house/beam/cone``: the lamp's half-intensity cone while the lamp is on.
- ``world/lidar``: the LiDAR scan the environment produced (:meth:`~RolloutRecorder.log_lidar`).
- ``world/perceived/<object>/planes``, ``.../surfaces`` and ``.../points``: in the perception
  scenarios, what the robot measured (:meth:`~RolloutRecorder.log_perceived`): each perceived
  object's planes as fitted, blue outlines labelled ``<id>/<part name>`` over the true,
  dose-coloured surfaces (the gap between the two is the measurement's error), the surfaces the
  planner planned its sweeps on as white outlines (a known category's plane levelled or made
  upright as its part, every plane grown by the coverage margin) and its fused cloud, from the
  end of perception.
- ``cameras/<name>``: a camera frame when a subtask begins (what the robot sees on arrival and
  before a sweep), at most one per ``image_period_s``; frames during a subtask say little and
  rendering them was most of what recording cost.
- ``robot/lamp_on`` (0/1, a step plot), ``robot/fsm_state`` (state timeline), ``robot/subtask``
  (text log) and ``robot/status`` (a text document: subtask, FSM state, lamp, time).
- ``dose/disinfected_requested`` (count) and ``dose/current_surface`` (fraction of the surface
  being disinfected): scalars on ``sim_time``.
- ``log/events``, ``log/violations``: text logs.
- ``gat/*``: the GAT convergence curves as scalars on the ``gat_iteration`` timeline only.

:func:`gat_sim.recording_layout.default_blueprint` is the layout sent with the recording: the
room from above, a view that follows the robot, the camera, the status, the events and violations
log, and tabs of plots. The entity paths are named in :mod:`gat_sim.recording_layout`.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import mujoco
import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from gat_sim.catalog import COLLISION_GROUP
from gat_sim.errors import InvalidArgumentError
from gat_sim.recording_geometry import geom_archetype
from gat_sim.recording_layout import (
    BODIES,
    DRIVEN_PATH,
    GAT_TIMELINE,
    LIDAR,
    PERCEIVED,
    PERCEIVED_RGBA,
    PLANNED_PATH,
    PLANNED_SURFACE_RGBA,
    SIM_TIMELINE,
    SURFACES,
    UNREQUESTED_RGBA,
    dose_colors,
    entity,
)
from gat_sim.rotations import matrix_to_quat_xyzw, quat_wxyz_to_xyzw
from gat_sim.surfaces import SemanticSurface, shape_polygon
from gat_sim.tasks import object_of

if TYPE_CHECKING:
    from gat_sim.perception.perceiver import PerceivedObject

__all__ = ["UNREQUESTED_RGBA", "RolloutRecorder", "dose_colors"]

logger = logging.getLogger(__name__)

_SURFACE_THICKNESS_M = 0.004  # drawn 4 mm thick, lifted 3 mm off the part so it is not z-fighting
_SURFACE_LIFT_M = 0.003
_POSE_EPS = 1e-6  # [m] and quaternion units: a body that moved less is not logged again
_PATH_STEP_M = 0.02  # a path or track gets a new segment once it moved this far [m]
_PATH_Z_M = {"planned": 0.015, "driven": 0.03, "track": 0.02}  # drawn just above the floor [m]
_JPEG_QUALITY = 80  # camera frames are stored JPEG-compressed (about 10x smaller than raw RGB)
_FLUSH_ROWS = 2000  # poses and segments sent as columns once this many wait
_BEAM_RGBA = (140, 77, 242, 255)  # the emitter's uvc_violet (robot.xml)


class RolloutRecorder:
    """Logs one rollout of a MuJoCo model to an ``.rrd`` file.

    Args:
        model: The compiled scene.
        path: Output ``.rrd`` file; its folder is created.
        image_period_s: Minimum simulated time between two logged frames of one camera in [s]
            (:func:`gat_sim.recording_observer.attach_recorder` logs frames only when a
            subtask begins).
        state_period_s: Minimum simulated time between two logged body poses in [s].
        application_id: Rerun application id shown in the viewer.
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        path: str | Path,
        *,
        image_period_s: float = 2.0,
        state_period_s: float = 0.1,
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
            f"{BODIES}/{entity(model.body(i).name or f'body_{i}')}" for i in range(model.nbody)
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
        # Poses last logged (inf: never, so that every moving body is logged the first time).
        self._last_pose = np.full((len(self._moving_bodies), 7), np.inf)
        # Mocap bodies (children of the world) are read from mocap_pos/quat, which are current
        # even where the executor skips the kinematics (static holds) while people walk on.
        mocap = model.body_mocapid[self._moving_bodies]
        self._mocap_rows = np.flatnonzero(mocap >= 0)
        self._mocap_ids = mocap[self._mocap_rows]
        # Body poses and path segments wait here and go out as columns (one message per entity
        # instead of one per row: logging row by row cost more than the rollout itself).
        self._pending_t: list[float] = []
        self._pending_pose: list[np.ndarray] = []  # (bodies, 7) per logged state
        self._pending_changed: list[np.ndarray] = []  # which bodies moved, per logged state
        self._pending_seg_t: dict[str, list[float]] = {}
        self._pending_seg: dict[str, list[np.ndarray]] = {}
        self._pending_rows = 0
        # Paths and tracks: row of the moving body -> (entity path, last point drawn or None).
        self._trails: dict[int, tuple[str, tuple[float, float] | None]] = {}
        self._surfaces: list[SemanticSurface] = []
        self._requested: np.ndarray = np.zeros(0, dtype=bool)
        self._surface_body = np.zeros(0, dtype=int)  # body each surface rides on (-1: world)
        # Per row of the moving bodies: whether some surface rides on that body.
        self._carries_surface = np.zeros(len(self._moving_bodies), dtype=bool)
        self._surface_local: list[tuple[np.ndarray, np.ndarray]] = []  # (center, rotation) local
        self._geometry_pending = False  # surfaces declared without a state: log at first dose
        self._last_subtask: str | None = None  # the subtask log gets a line when it changes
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
            visual = [g for g in geoms if m.geom_group[g] != COLLISION_GROUP]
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
            path = f"{self._body_paths[m.geom_bodyid[g]]}/{entity(m.geom(g).name or f'geom_{g}')}"
            self.rec.log(
                path,
                rr.Transform3D(
                    translation=m.geom_pos[g],
                    quaternion=rr.Quaternion(xyzw=quat_wxyz_to_xyzw(m.geom_quat[g])),
                ),
                static=True,
            )
            archetype = geom_archetype(m, g)
            if archetype is not None:
                self.rec.log(path, archetype, static=True)

    def send_blueprint(self, blueprint: rrb.Blueprint) -> None:
        """Send a layout with the recording (the default one the viewer opens with)."""
        self.rec.send_blueprint(blueprint, make_active=True, make_default=True)

    def log_planned_path(self, legs: Sequence[np.ndarray]) -> None:
        """The planned route, one (n, 2) polyline [m] per leg (:func:`planned_route`), static."""
        strips = [
            np.column_stack(
                [np.asarray(leg, dtype=float)[:, :2], np.full(len(leg), _PATH_Z_M["planned"])]
            )
            for leg in legs
            if len(leg) >= 2
        ]
        self.rec.log(
            PLANNED_PATH,
            rr.LineStrips3D(strips, radii=0.015, colors=[(70, 130, 255, 255)]),
            static=True,
        )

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

    def _poses(self, data: mujoco.MjData) -> np.ndarray:
        """(x, y, z, qw, qx, qy, qz) of every moving body now, shape (n, 7)."""
        bodies = self._moving_bodies
        pose = np.concatenate([data.xpos[bodies], data.xquat[bodies]], 1)
        pose[self._mocap_rows, :3] = data.mocap_pos[self._mocap_ids]
        pose[self._mocap_rows, 3:] = data.mocap_quat[self._mocap_ids]
        return pose

    def track(self, body: str, path: str) -> None:
        """Draw the path of a moving body as segments under the entity ``path``, a segment
        whenever it moved :data:`_PATH_STEP_M` (checked at each :meth:`log_state`)."""
        rows = np.flatnonzero(self._moving_bodies == self.model.body(body).id)
        if len(rows) == 0:
            raise InvalidArgumentError(f"body {body!r} does not move; it has no path to draw")
        self._trails[int(rows[0])] = (path, None)

    def log_state(self, data: mujoco.MjData, *, force: bool = False) -> bool:
        """Log the poses of the moving bodies that moved at ``data.time`` (all of them the first
        time), at most once per state period, and extend the tracked paths.

        Returns:
            True if the state was logged.
        """
        t = float(data.time)
        if not force and t - self._last_state_s < self.state_period_s:
            return False
        self._last_state_s = t
        pose = self._poses(data)
        changed = (np.abs(pose - self._last_pose) > _POSE_EPS).any(axis=1)
        n_changed = int(np.count_nonzero(changed))
        if n_changed:
            # One row per state; the columns per body are cut out at the flush.
            self._pending_t.append(t)
            self._pending_pose.append(pose)
            self._pending_changed.append(changed)
            self._pending_rows += n_changed
            moved = changed & np.isfinite(self._last_pose[:, 0])  # not their first pose
            self._last_pose[changed] = pose[changed]
            if (moved & self._carries_surface).any():
                self._set_time(t)
                self._log_surface_geometry(data)  # an object moved: its surfaces ride along
        for row, (path, last) in self._trails.items():
            x, y = float(pose[row, 0]), float(pose[row, 1])  # row: of the moving body
            if last is None:
                self._trails[row] = (path, (x, y))
            elif math.hypot(x - last[0], y - last[1]) >= _PATH_STEP_M:
                z = _PATH_Z_M["driven" if path == DRIVEN_PATH else "track"]
                self._pending_seg_t.setdefault(path, []).append(t)
                self._pending_seg.setdefault(path, []).append(
                    np.array([[last[0], last[1], z], [x, y, z]])
                )
                self._pending_rows += 1
                self._trails[row] = (path, (x, y))
        if self._pending_rows >= _FLUSH_ROWS:
            self.flush_state()
        return True

    def flush_state(self) -> None:
        """Send the poses and path segments that wait (:meth:`close` does it too)."""
        if self._pending_t:
            times = np.asarray(self._pending_t)
            poses = np.stack(self._pending_pose)  # (states, bodies, 7)
            changed = np.stack(self._pending_changed)  # (states, bodies)
            for row in np.flatnonzero(changed.any(axis=0)):
                rows = changed[:, row]
                p = poses[rows, row]
                xyzw = np.column_stack([p[:, 4:7], p[:, 3]])
                self.rec.send_columns(
                    self._body_paths[int(self._moving_bodies[row])],
                    indexes=[rr.TimeColumn(SIM_TIMELINE, duration=times[rows])],
                    columns=rr.Transform3D.columns(translation=p[:, :3], quaternion=xyzw),
                )
        for path, seg_times in self._pending_seg_t.items():
            self.rec.send_columns(
                path,
                indexes=[rr.TimeColumn(SIM_TIMELINE, duration=seg_times)],
                # One (segments, 2, 3) array: rerun's conversion of an array is not per strip.
                columns=rr.LineStrips3D.columns(strips=np.stack(self._pending_seg[path])),
            )
        self._pending_t.clear()
        self._pending_pose.clear()
        self._pending_changed.clear()
        self._pending_seg_t.clear()
        self._pending_seg.clear()
        self._pending_rows = 0

    def log_lidar(self, t_s: float, points_world: np.ndarray) -> None:
        """LiDAR returns in the world frame, shape (n, 3) in [m]."""
        self._set_time(t_s)
        pts = np.asarray(points_world, dtype=np.float32).reshape(-1, 3)
        self.rec.log(LIDAR, rr.Points3D(pts, radii=0.01, colors=[[80, 160, 255]]))

    def log_perceived(
        self,
        t_s: float,
        objects: Sequence[PerceivedObject],
        clouds: Mapping[str, np.ndarray] | None = None,
        surfaces: Sequence[SemanticSurface] = (),
    ) -> None:
        """What perception measured, shown from ``t_s`` on: every object's planes as outlines
        labelled ``<id>/<part name>``, the ``surfaces`` the planner plans on (ids
        ``<object id>/<part name>``, e.g. :attr:`gat_sim.executor.Executor.measured_surfaces`)
        as outlines under their object, and, from ``clouds`` (object id -> fused points [m],
        world frame, (N, 3)), its fused cloud."""
        self._set_time(t_s)
        rgba = np.array(PERCEIVED_RGBA, dtype=np.uint8)
        planned: dict[str, list[SemanticSurface]] = {}
        for s in surfaces:
            planned.setdefault(object_of(s.id), []).append(s)
        for oid, group in planned.items():
            self.rec.log(
                f"{PERCEIVED}/{entity(oid)}/surfaces",
                rr.LineStrips3D(
                    [_closed(shape_polygon(s, s.center)) for s in group],
                    radii=0.006,
                    colors=np.array(PLANNED_SURFACE_RGBA, dtype=np.uint8),
                    labels=[s.id for s in group],
                    show_labels=False,
                ),
            )
        for obj in objects:
            path = f"{PERCEIVED}/{entity(obj.id)}"
            if obj.planes:
                self.rec.log(
                    f"{path}/planes",
                    rr.LineStrips3D(
                        [_closed(shape_polygon(p, p.center)) for p in obj.planes],
                        radii=0.006,
                        colors=rgba,
                        labels=[f"{obj.id}/{name}" for name in obj.names],
                        show_labels=False,
                    ),
                )
            points = (clouds or {}).get(obj.id)
            if points is not None and len(points):
                self.rec.log(
                    f"{path}/points",
                    rr.Points3D(
                        np.asarray(points, dtype=np.float32), radii=0.004, colors=rgba // 2
                    ),
                )

    def image_due(self, t_s: float, camera: str) -> bool:
        """Whether a frame of ``camera`` at ``t_s`` [s] would be logged (one image period has
        passed since its last): ask before rendering one."""
        return t_s - self._last_image_s.get(camera, -np.inf) >= self.image_period_s

    def log_image(self, t_s: float, camera: str, image: np.ndarray, *, depth: bool = False) -> bool:
        """A camera frame (RGB uint8 HxWx3, or depth in [m] HxW), at most once per image period."""
        if not self.image_due(t_s, camera):
            return False
        self._last_image_s[camera] = t_s
        self._set_time(t_s)
        path = f"cameras/{entity(camera)}"
        if depth:
            self.rec.log(path, rr.DepthImage(np.asarray(image, dtype=np.float32), meter=1.0))
        else:
            frame = rr.Image(np.asarray(image, dtype=np.uint8)).compress(jpeg_quality=_JPEG_QUALITY)
            self.rec.log(path, frame)
        return True

    def set_surfaces(
        self,
        surfaces: Sequence[SemanticSurface],
        *,
        requested: Iterable[str] | None = None,
        data: mujoco.MjData | None = None,
    ) -> None:
        """Declare the semantic surfaces whose dose fraction :meth:`log_dose` colours.

        Args:
            surfaces: The surfaces, world frame, as they are in ``data``.
            requested: Ids of the requested surfaces (None: all); the others are drawn grey.
            data: The state the surfaces are in; when given, each surface rides on the body of
                its object (a body named after the object id) when that body moves, and the
                geometry is logged now.
        """
        self._surfaces = list(surfaces)
        wanted = None if requested is None else set(requested)
        self._requested = np.array([wanted is None or s.id in wanted for s in self._surfaces])
        self._surface_body = np.full(len(self._surfaces), -1, dtype=int)
        self._surface_local = []
        for k, s in enumerate(self._surfaces):
            rot = np.column_stack([s.u_axis, s.v_axis, s.normal])
            center = s.center + _SURFACE_LIFT_M * s.normal
            body = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_BODY, s.id.split("/")[0])
            if data is not None and body > 0:
                self._surface_body[k] = body
                frame = data.xmat[body].reshape(3, 3)
                self._surface_local.append((frame.T @ (center - data.xpos[body]), frame.T @ rot))
            else:
                self._surface_local.append((center, rot))
        self._carries_surface = np.isin(self._moving_bodies, self._surface_body)
        self._geometry_pending = data is None
        if data is not None and self._surfaces:
            self._set_time(float(data.time))
            self._log_surface_geometry(data)

    def _log_surface_geometry(self, data: mujoco.MjData | None) -> None:
        self._geometry_pending = False
        centers, quats = [], []
        for body, (center, rot) in zip(self._surface_body, self._surface_local, strict=True):
            if body > 0 and data is not None:
                frame = data.xmat[body].reshape(3, 3)
                center, rot = data.xpos[body] + frame @ center, frame @ rot
            centers.append(center)
            quats.append(matrix_to_quat_xyzw(rot))
        self.rec.log(
            SURFACES,
            rr.Boxes3D(
                centers=centers,
                half_sizes=[
                    [s.half_u, s.half_v, 0.5 * _SURFACE_THICKNESS_M] for s in self._surfaces
                ],
                quaternions=quats,
                fill_mode=rr.components.FillMode.Solid,
                show_labels=False,
            ),
        )

    def log_dose(self, t_s: float, fraction: np.ndarray) -> None:
        """Colour every declared surface by its dose fraction (dose / Φ_target, per surface);
        surfaces that are not requested are grey whatever their dose."""
        fraction = np.asarray(fraction, dtype=float)
        if fraction.shape != (len(self._surfaces),):
            raise InvalidArgumentError(
                f"expected {len(self._surfaces)} dose fractions (one per declared surface), "
                f"got shape {fraction.shape}"
            )
        if not self._surfaces:
            return
        self._set_time(t_s)
        if self._geometry_pending:
            self._log_surface_geometry(None)
        colors = dose_colors(fraction)
        colors[~self._requested] = UNREQUESTED_RGBA
        self.rec.log(
            SURFACES,
            rr.Boxes3D.from_fields(
                colors=colors,
                labels=[
                    f"{s.id} {100 * min(f, 9.99):.0f}%" + ("" if req else " (not requested)")
                    for s, f, req in zip(self._surfaces, fraction, self._requested, strict=True)
                ],
            ),
        )
        done = int(np.sum((fraction >= 1.0) & self._requested))
        self.rec.log("dose/disinfected_requested", rr.Scalars(float(done)))

    def log_robot_status(
        self,
        t_s: float,
        *,
        lamp_on: bool,
        fsm_state: str,
        subtask: str | None = None,
    ) -> None:
        """Lamp state (0/1, plotted as steps), FSM state (state timeline), the current subtask
        (a text log line when it changes) and a status document."""
        self._set_time(t_s)
        self.rec.log("robot/lamp_on", rr.Scalars(1.0 if lamp_on else 0.0))
        self.rec.log("robot/fsm_state", rr.StateChange(state=[fsm_state]))
        if subtask is not None and subtask != self._last_subtask:
            self.rec.log("robot/subtask", rr.TextLog(subtask, level="INFO"))
        self._last_subtask = subtask
        minutes, seconds = divmod(t_s, 60.0)
        self.rec.log(
            "robot/status",
            rr.TextDocument(
                f"### {subtask or '(no subtask)'}\n\n"
                f"- FSM state: **{fsm_state}**\n- lamp: **{'on' if lamp_on else 'off'}**\n"
                f"- sim time: {int(minutes)} min {seconds:04.1f} s",
                media_type=rr.MediaType.MARKDOWN,
            ),
        )

    def log_lamp_beam(
        self, t_s: float, on: bool, *, length_m: float, half_angle_rad: float
    ) -> None:
        """The lamp's cone (apex at ``lamp_site``, along its +z) while on; cleared when off."""
        self._set_time(t_s)
        path = f"{BODIES}/lamp_house/beam/cone"
        if not on:
            self.rec.log(path, rr.Clear(recursive=False))
            return
        r = length_m * math.tan(half_angle_rad)
        ang = np.linspace(0.0, 2 * math.pi, 25)
        rim = np.column_stack([r * np.cos(ang), r * np.sin(ang), np.full(len(ang), length_m)])
        spokes = [[[0.0, 0.0, 0.0], rim[k].tolist()] for k in range(0, 24, 3)]
        self.rec.log(path, rr.LineStrips3D([rim, *spokes], radii=0.004, colors=[_BEAM_RGBA]))

    def log_beam_frame(self) -> None:
        """The beam's frame on the lamp house (static: the lamp site's pose in its body)."""
        m = self.model
        site = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "lamp_site")
        self.rec.log(
            f"{BODIES}/lamp_house/beam",
            rr.Transform3D(
                translation=m.site_pos[site],
                quaternion=rr.Quaternion(xyzw=quat_wxyz_to_xyzw(m.site_quat[site])),
            ),
            static=True,
        )

    def log_event(self, t_s: float, text: str, *, level: str = "INFO") -> None:
        """An event (object moved, bystander, failure) as a text log line."""
        self._set_time(t_s)
        self.rec.log("log/events", rr.TextLog(text, level=level))

    def log_violation(self, t_s: float, rule: str, level: str, message: str = "") -> None:
        """A rule violation as a WARN text log line."""
        self._set_time(t_s)
        self.rec.log("log/violations", rr.TextLog(f"[{level}] {rule}: {message}", level="WARN"))

    def log_gat_history(self, history: Iterable[Mapping[str, Any]]) -> None:
        """GAT convergence curves: every numeric field of each iteration record, per ``k``, on the
        ``gat_iteration`` timeline only (sent as columns: no other timeline is stamped on them,
        and nothing logged later gets a ``gat_iteration``)."""
        series: dict[str, tuple[list[int], list[float]]] = {}

        def add(path: str, k: int, value: object) -> None:
            if isinstance(value, (int, float)) and not isinstance(value, bool):
                if np.isfinite(value):
                    ks, vs = series.setdefault(path, ([], []))
                    ks.append(k)
                    vs.append(float(value))

        for k, record in enumerate(history):
            it = int(record.get("k", k))
            for key, value in record.items():
                if key == "k":
                    continue
                if isinstance(value, Mapping):
                    for sub, count in value.items():
                        add(f"gat/{entity(key)}/{entity(sub)}", it, count)
                else:
                    add(f"gat/{entity(key)}", it, value)
        for path, (ks, vs) in series.items():
            self.rec.send_columns(
                path,
                indexes=[rr.TimeColumn(GAT_TIMELINE, sequence=ks)],
                columns=rr.Scalars.columns(scalars=vs),
            )

    def close(self) -> None:
        """Send what waits, flush and close the file."""
        self.flush_state()
        self.rec.flush()
        self.rec.disconnect()

    def __enter__(self) -> RolloutRecorder:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _closed(polygon: np.ndarray) -> np.ndarray:
    """A polygon (K, 3) as a closed line strip (K + 1, 3)."""
    return np.vstack([polygon, polygon[:1]])
