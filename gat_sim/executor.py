"""Execution of a task sequence, one subtask at a time, through the FSM, on a MuJoCo scene.

:class:`Executor` owns the scene's ``MjModel``/``MjData``, the occupancy grid, the lamp IK, the
dose integrator, the FSM (:mod:`gat_sim.fsm`) and the safety interlock (:mod:`gat_sim.safety`).
:meth:`Executor.execute` runs one :class:`~gat_sim.tasks.Subtask` to its end and returns a
:class:`SubtaskResult`; the env wraps exactly this.

Subtasks:

* NAVIGATE: fold the arm if it is out, plan a path on the grid (A* + shortcutting) to the
  object's approach pose (:func:`~gat_sim.approach.object_approach_pose`) or to the given pose,
  and drive the ruckig base trajectory. Unreachable -> ``PATH_BLOCKED`` (REPLANNING).
* PERCEIVE: hold still for ``perceive_s`` (a LiDAR revolution and a camera frame; rendering and
  perception are the env's business, so here it is a time cost; with ``PRIOR_AND_LIDAR`` the scan
  updates the grid) and mark the object as perceived.
* UVC_ON / UVC_OFF: switch the planned lamp state (instant).
* DISINFECT: plan the sweep (:func:`~gat_sim.sweep.plan_sweep`) from where the robot stands; if
  no sweep works from there, from the surface's own approach poses (reached by a short drive;
  :meth:`Executor.planned_sweep`, the temporal level's estimate, includes that drive and the
  drive back at the end);
  none -> ``IK_FAILED`` (REPLANNING). Then follow it: moves with the lamp shuttered, dwells with
  the lamp on (if the plan has it on and the interlock allows), then back to where the sweep began
  with the arm folded. The FSM sees POSITIONING -> IRRADIATING per viewpoint (NEXT_VIEWPOINT
  between them) and DOSE_REACHED at the end. A near bystander pauses the sweep (the trajectory
  time stops; the dwell resumes where it stopped). A ``dwell_s``
  given in the subtask replaces the sweep's analytic total dwell (split evenly over the
  viewpoints): a plan with too short a dwell leaves the surface under-dosed, which the dose shows.

Two modes, same plan, same dose model:

* ``physics``: every control step (``control_dt_s``) the base's velocity actuators get the
  trajectory's velocity (rotated into the base frame) plus a proportional correction of the
  position error, the arm's position servos get the reference, and ``mj_step`` runs
  ``control_dt_s / timestep`` times; dose is sampled at the dose integrator's rate while the lamp
  is on and the robot moves, and every ``hold_dose_period_s`` (1 s) while the servos hold a
  viewpoint. A pause brakes to a stop (a velocity step, outside the jerk limit: an emergency
  stop). NaN/Inf or a MuJoCo instability warning raises :class:`~gat_sim.errors.PhysicsError`.
* ``kinematic``: ``qpos`` is set exactly along the trajectory and ``mj_kinematics`` run at
  ``kinematic_dt_s``; dose (with occlusion) is sampled at the integrator's rate while the lamp is
  on *and the robot moves*, and at both ends of every static hold (the irradiance of a static lamp
  is constant, so the trapezoid is exact). Not seen in kinematic mode: a bystander crossing a beam
  in the middle of a hold (the interlock keeps people ``radius_m`` from the lamp, beyond the
  beams that reach the target surface).

Bad targets: a subtask naming an object or surface the scene does not have is rejected with a
``known_target`` violation (logic level), like the FSM's own precondition checks.

Time: every subtask advances ``data.time``. Bystanders follow their seeded loops
(``Bystander.position_at``) on their mocap bodies. The time budget is checked every control step
(``TIME_BUDGET_EXCEEDED`` -> FAILED).

Map: by default the executor plans on the grid of the *true* objects (what a LiDAR-updated map
converges to); ``MapSource.PRIOR`` uses the planner's prior map, and ``PRIOR_AND_LIDAR`` adds the
hits of a LiDAR scan (:class:`gat_sim.sensors.Lidar`, bystanders filtered) before every drive.
The LiDAR sits 0.40 m above the floor with ±15° beams, so it sees legs and bases but may miss an
overhang (a table top) near the robot: the prior map covers those. Scene events (objects moved
during the episode) are applied to the mocap bodies when their time comes, the grid is rebuilt,
the moved object's patches move with it (``DoseIntegrator.track_bodies``), and a move of the
current target object fires ``OBJECT_MOVED``.
"""

from __future__ import annotations

import dataclasses
import logging
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from enum import Enum

import mujoco
import numpy as np

from gat_sim.approach import (
    PlanningGraph,
    approach_candidates,
    object_approach_pose,
    planning_graph,
)
from gat_sim.budget import check_time_budget_s
from gat_sim.dose import DoseConfig, DoseIntegrator
from gat_sim.errors import InvalidArgumentError, PhysicsError, UnreachableError
from gat_sim.fsm import ExecEvent, ExecState, ExecutionFSM, Violation
from gat_sim.ik import LampIK
from gat_sim.navigation import (
    DEFAULT_GRID_RESOLUTION_M,
    OccupancyGrid,
    Path2D,
    plan_path,
    room_grid,
)
from gat_sim.patches import SurfacePatches
from gat_sim.pathogens import DoseCriterion
from gat_sim.robot import ARM, BASE, BASE_XY, STOWED_ARM, YAW, RobotIndex, robot_joint_limits
from gat_sim.rules import Rule
from gat_sim.safety import PauseScope, SafetyConfig, SafetyInterlock
from gat_sim.scene import Scene, apply_object_pose
from gat_sim.sensors import Lidar, LidarConfig
from gat_sim.streams import Stream, stream_rng
from gat_sim.sweep import (
    SweepConfig,
    SweepPlan,
    plan_sweep,
    safe_move,
)
from gat_sim.tasks import Op, Subtask, object_of
from gat_sim.trajectory import PiecewiseTrajectory, base_trajectory, hold

__all__ = ["ExecutionMode", "Executor", "ExecutorConfig", "MapSource", "SubtaskResult"]

logger = logging.getLogger(__name__)

#: Longest drive [m] a DISINFECT makes on its own to reach a better approach pose of its surface.
LOCAL_MOVE_MAX_M = 3.0
#: How many other approach poses of a surface a DISINFECT tries when none works from where it is.
ALTERNATIVE_POSES = 3


class MapSource(str, Enum):
    """What the navigation grid is built from.

    TRUE: the true objects as they are now (what a LiDAR-updated map converges to).
    PRIOR: the prior map the planner was given (moved or added objects are not in it).
    PRIOR_AND_LIDAR: the prior map, plus the obstacles a LiDAR scan sees before every drive
    (bystanders filtered out: they move).
    """

    TRUE = "true"
    PRIOR = "prior"
    PRIOR_AND_LIDAR = "prior_and_lidar"


class ExecutionMode(str, Enum):
    """How the robot follows its trajectories."""

    PHYSICS = "physics"
    KINEMATIC = "kinematic"


@dataclass(frozen=True)
class ExecutorConfig:
    """Settings of the executor.

    Attributes:
        mode: Physics or kinematic.
        map_source: What the navigation grid is built from (see :class:`MapSource`).
        control_dt_s: Control period in physics mode [s]; a whole multiple of the timestep.
        kinematic_dt_s: Sampling period of motions in kinematic mode [s].
        base_gain_per_s: Proportional gain of the base's position correction [1/s].
        safety: The interlock's settings.
        sweep: How sweeps are planned.
        dose: Dose integration settings (rate, occlusion).
        lidar: The robot's LiDAR (:class:`gat_sim.sensors.LidarConfig`; one per episode).
        criterion: When a surface counts as disinfected (Φ_target, area fraction): the one value
            sweep planning plans the dwell for and the dose integrator judges by.
        approach_standoff_m: Stand-off used to place approach poses [m].
        approach_reach_m: Horizontal distance from the base center to the lamp with the arm
            forward [m] (0.65 m upper arm + 0.2 m lamp house of the MJCF, rounded up).
        grid_resolution_m: Occupancy grid cell [m].
        perceive_s: Duration of a PERCEIVE [s] (assumption: one 10 Hz LiDAR revolution plus a
            camera frame and the vision pipeline, about 1 s).
        time_budget_s: Episode time budget [s]; None: no budget (:mod:`gat_sim.budget`).
        max_pause_s: Longest safety pause per subtask before it gives up with
            ``TIME_BUDGET_EXCEEDED`` [s].
        hold_dose_period_s: Physics mode: dose sampling period [s] while the robot holds a
            viewpoint (the servos keep the lamp within a fraction of a millimetre, so its
            irradiance is constant; moves are sampled at the dose integrator's own rate).
        record_trace: Keep :attr:`Executor.trace`, one (time [s], lamp on, nearest bystander
            [m], base speed [m/s]) row per control step (for tests and plots).
    """

    mode: ExecutionMode = ExecutionMode.KINEMATIC
    map_source: MapSource = MapSource.TRUE
    control_dt_s: float = 0.01
    kinematic_dt_s: float = 0.05
    base_gain_per_s: float = 4.0
    safety: SafetyConfig = field(default_factory=SafetyConfig)
    sweep: SweepConfig = field(default_factory=SweepConfig)
    dose: DoseConfig = field(default_factory=DoseConfig)
    criterion: DoseCriterion = field(default_factory=DoseCriterion)
    lidar: LidarConfig = field(default_factory=LidarConfig)
    approach_standoff_m: float = 0.2
    approach_reach_m: float = 0.9
    grid_resolution_m: float = DEFAULT_GRID_RESOLUTION_M
    perceive_s: float = 1.0
    time_budget_s: float | None = None
    max_pause_s: float = 600.0
    record_trace: bool = False
    hold_dose_period_s: float = 1.0

    def __post_init__(self) -> None:
        if not isinstance(self.mode, ExecutionMode):
            valid = [m.value for m in ExecutionMode]
            raise InvalidArgumentError(
                f"mode must be an ExecutionMode ({valid}), got {self.mode!r}"
            )
        for name in ("control_dt_s", "kinematic_dt_s", "perceive_s", "max_pause_s"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise InvalidArgumentError(f"{name} must be finite and > 0, got {v}")
        check_time_budget_s(self.time_budget_s)


@dataclass
class SubtaskResult:
    """What one subtask did.

    Attributes:
        step: Index in the sequence.
        subtask: The subtask.
        accepted: False when the FSM rejected it (a violation says why).
        state: FSM state after it.
        start_time_s / end_time_s: Simulation time [s].
        planned_time_s: The motion's planned duration [s] (0 for instant subtasks).
        events: FSM events fired, in order.
        violations: Violations recorded during it.
        lamp_on_s: Time the physical lamp was on [s].
        paused_s: Time spent paused for safety [s].
        sweep: The sweep plan of a DISINFECT (None otherwise).
        message: A note on a failure.
    """

    step: int
    subtask: Subtask
    accepted: bool
    state: ExecState
    start_time_s: float
    end_time_s: float
    planned_time_s: float = 0.0
    events: list[ExecEvent] = field(default_factory=list)
    violations: list[Violation] = field(default_factory=list)
    lamp_on_s: float = 0.0
    paused_s: float = 0.0
    sweep: SweepPlan | None = None
    message: str = ""

    @property
    def duration_s(self) -> float:
        return self.end_time_s - self.start_time_s

    def to_json(self) -> dict[str, object]:
        """A JSON-ready summary (for the env's ``info`` and the results log)."""
        out: dict[str, object] = {
            "step": self.step,
            "subtask": self.subtask.to_json(),
            "accepted": self.accepted,
            "state": self.state.value,
            "start_time_s": round(self.start_time_s, 6),
            "end_time_s": round(self.end_time_s, 6),
            "planned_time_s": round(self.planned_time_s, 6),
            "events": [e.value for e in self.events],
            "violations": [v.to_json() for v in self.violations],
            "lamp_on_s": round(self.lamp_on_s, 6),
            "paused_s": round(self.paused_s, 6),
            "message": self.message,
        }
        if self.sweep is not None:
            out["sweep"] = {
                "surface_id": self.sweep.surface_id,
                "standoff_m": self.sweep.standoff_m,
                "grid": list(self.sweep.grid),
                "viewpoints": len(self.sweep.viewpoints),
                "dwell_s": round(self.sweep.viewpoints[0].dwell_s, 6),
                "planned_time_s": round(self.sweep.planned_time_s, 6),
                "irradiation_time_s": round(self.sweep.irradiation_time_s, 6),
            }
        return out


class _Abort(Exception):
    """Internal: the running subtask ended early with an FSM event."""

    def __init__(self, event: ExecEvent, message: str) -> None:
        super().__init__(message)
        self.event = event


class Executor:
    """Runs subtasks on one scene.

    Args:
        scene: The sampled scene (true objects, bystanders, events).
        config: Settings.
        model: The compiled scene (default: ``scene.compile()``).
        data: Its data (default: a new one reset to the ``home`` keyframe).
        surfaces_tracked: Surface ids whose dose is integrated (default: all of the scene's).
    """

    def __init__(
        self,
        scene: Scene,
        config: ExecutorConfig | None = None,
        *,
        model: mujoco.MjModel | None = None,
        data: mujoco.MjData | None = None,
        surfaces_tracked: Sequence[str] | None = None,
    ) -> None:
        self.scene = scene
        self.config = cfg = config or ExecutorConfig()
        self.model = model if model is not None else scene.compile()
        if data is None:
            data = mujoco.MjData(self.model)
            mujoco.mj_resetDataKeyframe(self.model, data, self.model.key("home").id)
            mujoco.mj_forward(self.model, data)
        self.data = data
        m = self.model
        self.index = RobotIndex.from_model(m)
        self._n_sub = round(cfg.control_dt_s / m.opt.timestep)
        if abs(self._n_sub * m.opt.timestep - cfg.control_dt_s) > 1e-9 or self._n_sub < 1:
            raise InvalidArgumentError(
                f"control_dt_s {cfg.control_dt_s} must be a whole multiple of the timestep "
                f"{m.opt.timestep}"
            )
        self.ik = LampIK(m)
        self.base_limits, self.arm_limits = robot_joint_limits(self.index.joint_range)
        surfaces = scene.surfaces()
        if surfaces_tracked is not None:
            wanted = set(surfaces_tracked)
            surfaces = tuple(s for s in surfaces if s.id in wanted)
        self.patches = SurfacePatches.from_surfaces(surfaces, cfg.sweep.patch_spacing_m)
        self.dose = DoseIntegrator.from_names(
            m, self.patches, cfg.sweep.lamp, config=cfg.dose, criterion=cfg.criterion
        )
        self.fsm = ExecutionFSM()
        self.interlock = SafetyInterlock(cfg.safety)
        self._bystanders = list(scene.bystanders)
        self._bystander_mocap = np.array(
            [m.body_mocapid[m.body(b.id).id] for b in self._bystanders], dtype=np.int64
        )
        self._lamp_site = self.index.site["lamp_site"]
        self._qadr = self.index.qpos_adr
        self._dadr = self.index.dof_adr
        self._aadr = self.index.actuator_ids
        self._events = sorted(scene.events, key=lambda e: e.time_s)
        self._next_event = 0
        self._approach: dict[str, tuple[float, float, float]] = {}
        self.perceived: set[str] = set()
        self._lamp_physical = False
        self._pause_ref = self.robot_q()
        self.trace: list[tuple[float, bool, float, float]] = []
        #: Called with the executor after every control (or kinematic) step of a motion, e.g. the
        #: observer :meth:`gat_sim.recording.RolloutRecorder.attach` registers. Empty by default
        #: (no cost).
        self.observers: list[Callable[[Executor], None]] = []
        #: Wall-clock time spent planning sweeps (IK, moves) [s], for benchmarks.
        self.planning_wall_s = 0.0
        self._sweep_cache: dict[tuple[object, ...], SweepPlan | str] = {}
        self._candidate_cache: dict = {}
        self._t0 = float(self.data.time)
        # Range noise seeded from the scene (a stream of its own), so runs are reproducible.
        #: The robot's one LiDAR of the episode: the map updates, the env's observation and the
        #: recording all read its scans. Range noise from the scene's LiDAR stream.
        self.lidar = Lidar.from_names(m, config=cfg.lidar, rng=stream_rng(scene.seed, Stream.LIDAR))
        person_bodies = [m.body(b.id).id for b in self._bystanders]
        self._person_geom = np.isin(m.geom_bodyid, person_bodies)
        self.grid = self._build_grid()
        # Patches ride on their objects' bodies, so moved objects carry their dose along.
        mujoco.mj_kinematics(m, self.data)
        self.dose.track_bodies(self.data)

    # ------------------------------------------------------------------ world state
    def _build_grid(self) -> OccupancyGrid:
        if self.config.map_source is MapSource.TRUE:
            objects = self.scene.objects_at(self.time_s)
        else:
            objects = self.scene.prior.objects
        return room_grid(
            self.scene.room,
            self.scene.footprints(objects=objects),
            resolution_m=self.config.grid_resolution_m,
        )

    def update_map_from_lidar(self) -> int:
        """Add the obstacles of one LiDAR scan from where the robot is to the grid.

        Returns the number of grid cells hit. Hits on bystanders are dropped (they move).
        """
        mujoco.mj_kinematics(self.model, self.data)
        scan = self.lidar.scan(self.data)
        geoms = scan.geom_ids[scan.valid]
        keep = ~self._person_geom[geoms]
        return self.grid.add_points(self.lidar.to_world(self.data, scan.points_m[keep]))

    @property
    def lamp_on(self) -> bool:
        """Whether the physical lamp is on now (after the interlock)."""
        return self._lamp_physical

    @property
    def time_s(self) -> float:
        """Episode time [s] (simulation time since the executor was made)."""
        return float(self.data.time) - self._t0

    def robot_q(self) -> np.ndarray:
        """The robot's joints now (x, y, yaw, lift, shoulder, wrist)."""
        return self.data.qpos[self._qadr].copy()

    def approach_pose_of(self, object_id: str) -> tuple[float, float, float]:
        """The approach pose of an object (cached until an object moves).

        Objects with only horizontal surfaces are approached from the side of the robot's start
        pose (deterministic, whatever the order of the queries).
        """
        if object_id not in self._approach:
            surfaces = [s for s in self._current_surfaces() if s.object_id == object_id]
            if not surfaces:
                valid = sorted({s.object_id for s in self._current_surfaces()})
                raise UnreachableError(f"unknown object {object_id!r}; objects: {valid}")
            start = self.scene.robot_start
            self._approach[object_id] = object_approach_pose(
                self.grid,
                surfaces,
                self.config.approach_standoff_m,
                reach_m=self.config.approach_reach_m,
                prefer_xy=(start.x, start.y),
            )
        return self._approach[object_id]

    def planning_graph(self, object_ids: Sequence[str]) -> PlanningGraph:
        """The graph G of the planner's spatial level on the true room
        (:func:`gat_sim.approach.planning_graph`): node 0 the robot where it stands, then the
        approach poses of ``object_ids``, which become their NAVIGATE goals (cached until an
        object moves). ``inf`` where no path exists; an object without a free approach pose
        raises :class:`UnreachableError`.
        """
        surfaces_of: dict[str, list] = {oid: [] for oid in object_ids}
        for s in self._current_surfaces():
            if s.object_id in surfaces_of:
                surfaces_of[s.object_id].append(s)
        missing = sorted(oid for oid, surfaces in surfaces_of.items() if not surfaces)
        if missing:
            valid = sorted({s.object_id for s in self._current_surfaces()})
            raise UnreachableError(f"unknown objects {missing}; objects: {valid}")
        start = self.scene.robot_start
        graph = planning_graph(
            self.grid,
            tuple(self.robot_q()[BASE]),
            surfaces_of,
            standoff_m=self.config.approach_standoff_m,
            reach_m=self.config.approach_reach_m,
            prefer_xy=(start.x, start.y),
        )
        self._approach.update(graph.poses)
        return graph

    def _current_surfaces(self) -> list:
        objects = self.scene.objects_at(self.time_s)
        return [s for o in objects for s in o.surfaces()]

    def _apply_due_events(self) -> None:
        while (
            self._next_event < len(self._events)
            and self._events[self._next_event].time_s <= self.time_s
        ):
            ev = self._events[self._next_event]
            self._next_event += 1
            apply_object_pose(self.model, self.data, ev.object_id, ev.after)
            mujoco.mj_kinematics(self.model, self.data)
            self._approach.clear()  # a moved object may block another's approach pose
            self._sweep_cache.clear()
            self.perceived.discard(ev.object_id)
            self.grid = self._build_grid()
            logger.info("t=%.1f s: %s moved", self.time_s, ev.object_id)
            cur = self.fsm.current
            if cur is not None and cur.object_id == ev.object_id:
                raise _Abort(ExecEvent.OBJECT_MOVED, f"{ev.object_id} moved during the subtask")
            if self.fsm.at_object == ev.object_id:
                self.fsm.at_object = None

    # ------------------------------------------------------------------ stepping
    def _bystanders_xy(self, t: float) -> np.ndarray:
        if not self._bystanders:
            return np.zeros((0, 2))
        out = np.empty((len(self._bystanders), 2))
        for k, b in enumerate(self._bystanders):
            x, y, _ = b.position_at(t)
            out[k] = (x, y)
        return out

    def _update_bystanders(self, xy: np.ndarray) -> None:
        if len(xy):
            self.data.mocap_pos[self._bystander_mocap, :2] = xy

    def _set_lamp(self, on: bool) -> None:
        if on != self._lamp_physical:
            mujoco.mj_kinematics(self.model, self.data)
            self.dose.set_lamp(self.data, on)
            self._lamp_physical = on

    def _check_physics(self) -> None:
        d = self.data
        if not (np.all(np.isfinite(d.qpos)) and np.all(np.isfinite(d.qvel))):
            raise PhysicsError(f"NaN/Inf in the state at t = {d.time:.3f} s")
        for w in (
            mujoco.mjtWarning.mjWARN_BADQACC,
            mujoco.mjtWarning.mjWARN_BADQPOS,
            mujoco.mjtWarning.mjWARN_BADQVEL,
        ):
            if d.warning[w].number > 0:
                raise PhysicsError(f"MuJoCo warning {w.name} at t = {d.time:.3f} s")

    def _follow(
        self,
        traj: PiecewiseTrajectory,
        *,
        result: SubtaskResult,
        t_from: float = 0.0,
        t_to: float | None = None,
        lamp_intervals: Sequence[tuple[float, float]] = (),
        drive: bool = False,
        lamp_task: bool = False,
        on_lamp: Callable[[], None] | None = None,
    ) -> None:
        """Follow a 6-joint robot trajectory from ``t_from`` to ``t_to`` (trajectory time [s]).

        The lamp is on where the plan has it on (``fsm.lamp_on`` and trajectory time inside one
        of ``lamp_intervals``) and the interlock allows it. ``drive``: a NAVIGATE, where a lamp
        the plan left on counts as "on while moving". Bystanders pause the trajectory time.
        After every step, each of :attr:`observers` is called with the executor.
        """
        cfg = self.config
        physics = cfg.mode is ExecutionMode.PHYSICS
        dt = cfg.control_dt_s if physics else cfg.kinematic_dt_s
        d, m, fsm = self.data, self.model, self.fsm
        end = traj.duration_s if t_to is None else min(t_to, traj.duration_s)
        tau = max(0.0, t_from)
        paused_since: float | None = None
        was_static = False
        last_hold_sample = -math.inf
        while True:
            t = self.time_s
            if cfg.time_budget_s is not None and t > cfg.time_budget_s:
                raise _Abort(
                    ExecEvent.TIME_BUDGET_EXCEEDED, f"time budget {cfg.time_budget_s} s exceeded"
                )
            self._apply_due_events()
            people = self._bystanders_xy(t)
            self._update_bystanders(people)
            in_interval = any(a <= tau < b for a, b in lamp_intervals)
            plan_on = fsm.lamp_on and in_interval
            q_ref, v_ref, _ = traj.sample(tau)
            moving = paused_since is None and tau < end
            base_speed = float(np.linalg.norm(v_ref[BASE_XY])) if moving else 0.0
            decision = self.interlock.update(
                d.site_xpos[self._lamp_site, :2],
                people,
                plan_lamp_on=fsm.lamp_on if drive else plan_on,
                base_speed_m_s=base_speed,
                fsm=fsm,
            )
            want_pause = decision.pause and (
                lamp_task or (drive and fsm.lamp_on) or cfg.safety.pause_scope is PauseScope.ALWAYS
            )
            if want_pause and paused_since is None:
                if fsm.state is not ExecState.PAUSED_FOR_SAFETY:
                    fsm.fire(ExecEvent.BYSTANDER_ENTERED, self.time_s)
                paused_since = t
                self._pause_ref = q_ref.copy()
            elif not want_pause and paused_since is not None:
                if fsm.state is ExecState.PAUSED_FOR_SAFETY:
                    fsm.fire(ExecEvent.BYSTANDER_CLEARED, self.time_s)
                result.paused_s += t - paused_since
                paused_since = None
            if paused_since is not None and t - paused_since > cfg.max_pause_s:
                raise _Abort(
                    ExecEvent.TIME_BUDGET_EXCEEDED, f"paused for safety over {cfg.max_pause_s} s"
                )
            lamp = plan_on and decision.lamp_allowed and paused_since is None
            if lamp and not self._lamp_physical and on_lamp is not None:
                on_lamp()
            self._set_lamp(lamp)
            if cfg.record_trace:
                self.trace.append((t, lamp, decision.nearest_m, base_speed))
            if tau >= end and paused_since is None:
                break
            seg_start, seg_end, is_hold = traj.segment_at(tau)
            static = paused_since is not None or (is_hold and tau >= seg_start)
            if paused_since is not None:
                step = dt
            else:
                # Land exactly on segment ends, where the lamp intervals begin and end.
                limit = min(end, seg_end) if seg_end > tau else end
                step = max(min(dt, limit - tau), 1e-9)
            if physics:
                self._physics_step(q_ref, v_ref, paused_since is not None)
            else:
                if paused_since is None:
                    d.qpos[self._qadr] = traj.sample(tau + step)[0]
                d.time += step
                if not static:
                    mujoco.mj_kinematics(m, d)
                elif was_static is False and self._lamp_physical:
                    # Entering a static hold lit: make sure the last motion sample is taken.
                    self.dose.flush(d)
            if paused_since is None:
                tau += step
            if self._lamp_physical:
                result.lamp_on_s += step
            if not static:
                self.dose.step(d)
            elif physics and self._lamp_physical and t - last_hold_sample >= cfg.hold_dose_period_s:
                # Physics mode, robot held by its servos: sample the (nearly constant) irradiance
                # at a lower rate; the trapezoid over a constant is exact.
                self.dose.flush(d)
                last_hold_sample = t
            was_static = static
            for observer in self.observers:
                observer(self)
        if self._lamp_physical:
            mujoco.mj_kinematics(m, d)
            self.dose.flush(d)

    def _physics_step(self, q_ref: np.ndarray, v_ref: np.ndarray, paused: bool) -> None:
        d, m, cfg = self.data, self.model, self.config
        q = d.qpos[self._qadr]
        if paused:
            v_ref = np.zeros(6)
            q_ref = self._pause_ref
        err = q_ref[BASE] - q[BASE]
        err[2] = math.remainder(err[2], 2 * math.pi)
        vw = v_ref[BASE] + cfg.base_gain_per_s * err
        c, s = math.cos(q[YAW]), math.sin(q[YAW])
        a = self._aadr
        d.ctrl[a[0]] = c * vw[0] + s * vw[1]
        d.ctrl[a[1]] = -s * vw[0] + c * vw[1]
        d.ctrl[a[2]] = vw[2]
        d.ctrl[a[ARM]] = q_ref[ARM]
        mujoco.mj_step(m, d, self._n_sub)
        self._check_physics()

    # ------------------------------------------------------------------ subtasks
    def execute(self, subtask: Subtask, step: int) -> SubtaskResult:
        """Run one subtask to its end (or its failure event)."""
        fsm = self.fsm
        n_viol = len(fsm.violations)
        n_hist = len(fsm.history)
        t0 = self.time_s
        result = SubtaskResult(step, subtask, True, fsm.state, t0, t0)
        try:
            self._apply_due_events()
        except _Abort:  # no subtask running: nothing to abort
            pass
        unknown = self._unknown_target(subtask)
        if unknown is not None:
            fsm.record(Rule.KNOWN_TARGET, unknown, step=step)
            accepted = False
        else:
            accepted = fsm.submit(subtask, step, self.time_s)
        result.accepted = accepted
        if accepted:
            try:
                if subtask.op is Op.NAVIGATE:
                    self._navigate(subtask, result)
                elif subtask.op is Op.PERCEIVE:
                    self._perceive(subtask, result)
                elif subtask.op is Op.DISINFECT:
                    self._disinfect(subtask, result)
            except _Abort as abort:
                self._set_lamp(False)
                result.message = str(abort)
                if fsm.state is not ExecState.FAILED:
                    fsm.fire(abort.event, self.time_s)
            except PhysicsError as err:
                self._set_lamp(False)
                result.message = str(err)
                fsm.fire(ExecEvent.PHYSICS_ERROR, self.time_s)
                raise
        result.events = [tr.event for tr in fsm.history[n_hist:]]
        result.violations = fsm.violations[n_viol:]
        result.state = fsm.state
        result.end_time_s = self.time_s
        return result

    def _unknown_target(self, subtask: Subtask) -> str | None:
        """Why the subtask's target does not exist in the scene now, or None."""
        if subtask.target is None or (subtask.op is Op.NAVIGATE and subtask.pose is not None):
            return None
        surfaces = self._current_surfaces()
        if subtask.op is Op.DISINFECT:
            ids = sorted(s.id for s in surfaces)
            if subtask.target not in ids:
                return f"{subtask.op.value} {subtask.target!r}: no such surface; surfaces: {ids}"
            return None
        objects = sorted({s.object_id for s in surfaces})
        if subtask.object_id not in objects:
            return f"{subtask.op.value} {subtask.target!r}: no such object; objects: {objects}"
        return None

    def run(self, sequence: Sequence[Subtask]) -> list[SubtaskResult]:
        """Run a whole sequence (stops at FAILED), then :meth:`finish`."""
        out = []
        for k, sub in enumerate(sequence):
            out.append(self.execute(sub, k))
            if self.fsm.terminal:
                break
        self.finish()
        return out

    def finish(self) -> ExecState:
        """End of the task: the FSM checks the lamp is off; the dose is flushed."""
        self._set_lamp(False)
        return self.fsm.finish(self.time_s)

    # ---- NAVIGATE
    def _drive(
        self,
        goal: tuple[float, float, float],
        name: str,
        result: SubtaskResult,
        *,
        planned: bool = True,
    ) -> None:
        """Fold the arm if needed and drive to ``goal``. ``planned``: a NAVIGATE of the plan
        (a lamp the plan left on counts as on while moving); False for the executor's own
        repositioning inside a DISINFECT (the lamp is shuttered, no violation)."""
        q = self.robot_q()
        if np.max(np.abs(q[ARM] - np.asarray(STOWED_ARM))) > 1e-3:
            stow = safe_move(
                self.ik,
                self.data.qpos.copy(),
                q,
                np.concatenate([q[BASE], STOWED_ARM]),
                self.base_limits,
                self.arm_limits,
                self.config.sweep.collision_check_dt_s,
            )
            if stow is None:
                raise _Abort(ExecEvent.PATH_BLOCKED, f"cannot fold the arm at {q[BASE].round(2)}")
            result.planned_time_s += stow.duration_s
            self._follow(stow, result=result, drive=planned, lamp_task=not planned)
            q = self.robot_q()
        if self.config.map_source is MapSource.PRIOR_AND_LIDAR:
            self.update_map_from_lidar()
        try:
            path = plan_path(self.grid, q[BASE], goal, goal_name=name)
        except UnreachableError as err:
            raise _Abort(ExecEvent.PATH_BLOCKED, str(err)) from None
        base = base_trajectory(path.waypoints, float(q[YAW]), goal[2], self.base_limits)
        traj = _with_fixed_arm(base, q[ARM])
        result.planned_time_s += traj.duration_s
        self._follow(traj, result=result, drive=planned, lamp_task=not planned)

    def _navigate(self, sub: Subtask, result: SubtaskResult) -> None:
        if sub.pose is not None:
            goal = sub.pose
            name = f"pose {tuple(round(v, 2) for v in sub.pose)}"
        else:
            try:
                goal = self.approach_pose_of(str(sub.object_id))
            except UnreachableError as err:
                raise _Abort(ExecEvent.PATH_BLOCKED, str(err)) from None
            name = str(sub.target)
        self._drive(goal, name, result)
        self.fsm.fire(ExecEvent.ARRIVED, self.time_s)

    # ---- PERCEIVE
    def _perceive(self, sub: Subtask, result: SubtaskResult) -> None:
        traj = hold(self.robot_q(), self.config.perceive_s)
        result.planned_time_s += traj.duration_s
        self._follow(traj, result=result)
        if self.config.map_source is MapSource.PRIOR_AND_LIDAR:
            self.update_map_from_lidar()
        if sub.object_id is not None:
            self.perceived.add(sub.object_id)
        self.fsm.fire(ExecEvent.PERCEIVED, self.time_s)

    # ---- DISINFECT
    def plan_disinfection(
        self,
        surface_id: str,
        qpos: np.ndarray | None = None,
        *,
        total_dwell_s: float | None = None,
    ) -> SweepPlan:
        """The sweep of a surface from ``qpos`` (default: now); raises UnreachableError.

        Plans (and failures) are cached per surface, robot configuration and dwell until an
        object moves, so the temporal level's estimate and the execution share one plan.
        """
        surfaces = self._current_surfaces()
        surface = next((s for s in surfaces if s.id == surface_id), None)
        if surface is None:
            valid = sorted(s.id for s in surfaces)
            raise UnreachableError(f"unknown surface {surface_id!r}; surfaces: {valid}")
        q = self.data.qpos.copy() if qpos is None else np.asarray(qpos, dtype=float)
        q_key = q[self._qadr].copy()
        q_key[2] = math.remainder(q_key[2], 2 * math.pi)  # the same heading, whatever its turns
        key = (surface_id, tuple(np.round(q_key, 4)), total_dwell_s)
        cached = self._sweep_cache.get(key)
        if isinstance(cached, SweepPlan):
            return cached
        if isinstance(cached, str):
            raise UnreachableError(cached)
        started = time.perf_counter()
        self.ik.sync_mocap(self.data)
        try:
            plan = plan_sweep(
                self.ik,
                q,
                surface,
                self.config.sweep,
                self.config.criterion,
                base_limits=self.base_limits,
                arm_limits=self.arm_limits,
                total_dwell_s=total_dwell_s,
                candidate_cache=self._candidate_cache,
            )
        except UnreachableError as err:
            self._sweep_cache[key] = str(err)
            raise
        finally:
            self.planning_wall_s += time.perf_counter() - started
        self._sweep_cache[key] = plan
        return plan

    def planned_sweep(self, surface_id: str, *, total_dwell_s: float | None = None) -> SweepPlan:
        """The sweep of a surface from its object's approach pose, arm stowed: what the
        planner's temporal level uses (``planned_time_s``). Raises UnreachableError.

        When no sweep works from the object's approach pose, a DISINFECT drives a short way to
        another approach pose of the surface, sweeps from there (:meth:`_sweep_elsewhere`) and
        drives back; the plan returned is then that drive (lamp shuttered, arm stowed), the sweep
        from there and the drive back (the two drives' time in
        :attr:`~gat_sim.sweep.SweepPlan.reposition_s`), so ``planned_time_s`` is what the
        DISINFECT takes and it ends where it began. (Its yaw at the start may differ from
        the approach pose's by whole turns; it is an estimate, the execution re-plans.)
        """
        pose = self.approach_pose_of(object_of(surface_id))
        q = self.data.qpos.copy()
        q[self._qadr] = [*pose, *STOWED_ARM]
        try:
            return self.plan_disinfection(surface_id, q, total_dwell_s=total_dwell_s)
        except UnreachableError:
            found = self._alternative_sweep(surface_id, np.asarray(pose, dtype=float), q)
            if found is None:
                raise
        _, path, plan = found
        start = plan.trajectory.sample(0.0)[0]
        drive = base_trajectory(path.waypoints, float(pose[2]), float(start[2]), self.base_limits)
        turns = float(start[2] - drive.final[2])
        if abs(turns) > 1e-6:  # whole turns: start the estimate that many turns off
            drive = base_trajectory(
                path.waypoints, float(pose[2]) + turns, float(start[2]), self.base_limits
            )
        lead = _with_fixed_arm(drive, np.asarray(STOWED_ARM))
        # ... and back to the approach pose at the end, as the DISINFECT does.
        end = plan.trajectory.final
        back_path = plan_path(self.grid, end[BASE], pose)
        back = _with_fixed_arm(
            base_trajectory(back_path.waypoints, float(end[2]), float(pose[2]), self.base_limits),
            np.asarray(STOWED_ARM),
        )
        t0 = lead.duration_s
        return dataclasses.replace(
            plan,
            trajectory=lead.then(plan.trajectory).then(back),
            lamp_intervals_s=tuple((a + t0, b + t0) for a, b in plan.lamp_intervals_s),
            reposition_s=t0 + back.duration_s,
        )

    def _alternative_sweep(
        self,
        surface_id: str,
        base_pose: np.ndarray,
        qpos: np.ndarray,
        dwell_s: float | None = None,
    ) -> tuple[tuple[float, float, float], Path2D, SweepPlan] | None:
        """Another approach pose of the surface (the first :data:`ALTERNATIVE_POSES`, nearest
        the base pose (x, y, yaw) first, within a path of :data:`LOCAL_MOVE_MAX_M`) from which
        a sweep works: (pose, grid path to it, plan from it, arm stowed), or None. ``qpos``
        gives the non-robot DOFs."""
        surface = next((s for s in self._current_surfaces() if s.id == surface_id), None)
        if surface is None:
            return None
        poses = approach_candidates(
            self.grid,
            surface,
            self.config.approach_standoff_m,
            reach_m=self.config.approach_reach_m,
            prefer_xy=(base_pose[0], base_pose[1]),
        )
        for pose in poses[:ALTERNATIVE_POSES]:
            q = np.asarray(qpos, dtype=float).copy()
            q[self._qadr] = [*pose, *STOWED_ARM]
            try:
                path = plan_path(self.grid, base_pose[BASE], pose)
                plan = self.plan_disinfection(surface_id, q, total_dwell_s=dwell_s)
            except UnreachableError:
                continue
            if path.length_m > LOCAL_MOVE_MAX_M:
                continue
            return pose, path, plan
        return None

    def _disinfect(self, sub: Subtask, result: SubtaskResult) -> None:
        target = str(sub.target)
        start_pose: tuple[float, float, float] | None = None
        try:
            plan = self.plan_disinfection(target, total_dwell_s=sub.dwell_s)
        except UnreachableError as first:
            q0 = self.robot_q()
            start_pose = (float(q0[0]), float(q0[1]), float(q0[2]))
            plan = self._sweep_elsewhere(target, result, first, sub.dwell_s)
        result.sweep = plan
        result.planned_time_s += plan.planned_time_s
        fsm = self.fsm

        def on_lamp() -> None:
            if fsm.state is ExecState.POSITIONING:
                fsm.fire(ExecEvent.POSITIONED, self.time_s)

        t_prev = 0.0
        for k, (a, b) in enumerate(plan.lamp_intervals_s):
            if k > 0 and fsm.state is ExecState.IRRADIATING:
                fsm.fire(ExecEvent.NEXT_VIEWPOINT, self.time_s)
            self._follow(
                plan.trajectory,
                result=result,
                t_from=t_prev,
                t_to=b,
                lamp_intervals=[(a, b)],
                lamp_task=True,
                on_lamp=on_lamp,
            )
            if fsm.state is ExecState.POSITIONING:  # the lamp never came on (plan had it off)
                fsm.fire(ExecEvent.POSITIONED, self.time_s)
            t_prev = b
        self._follow(plan.trajectory, result=result, t_from=t_prev, lamp_task=True)
        if start_pose is not None:
            self._drive_back(start_pose, target, result)
        fsm.fire(ExecEvent.DOSE_REACHED, self.time_s)

    def _drive_back(
        self, start_pose: tuple[float, float, float], surface_id: str, result: SubtaskResult
    ) -> None:
        """After a sweep from another approach pose: back to where the DISINFECT began (the
        object's approach pose after a NAVIGATE), as a sweep planned there would end, so the
        next sweep's estimate starts there too. A start the physics left a few millimetres
        inside the grid's clearance falls back to the object's nominal approach pose; when
        neither has a path the robot stays (the sweep ended on a free cell)."""
        goals = [start_pose]
        try:
            goals.append(self.approach_pose_of(object_of(surface_id)))
        except UnreachableError:
            pass
        q = self.robot_q()
        for goal in goals:
            try:
                plan_path(self.grid, q[BASE], goal)
            except UnreachableError:
                continue
            self._drive(goal, surface_id, result, planned=False)
            return
        logger.info("%s: no path back to %s; staying", surface_id, np.round(start_pose, 3))

    def _sweep_elsewhere(
        self, surface_id: str, result: SubtaskResult, first: Exception, dwell_s: float | None
    ) -> SweepPlan:
        """Drive a short way to another approach pose of the surface and sweep from there."""
        q = self.robot_q()
        found = self._alternative_sweep(surface_id, q, self.data.qpos.copy(), dwell_s)
        if found is None:
            raise _Abort(ExecEvent.IK_FAILED, str(first))
        pose, _, plan = found
        self._drive(pose, surface_id, result, planned=False)
        # Re-plan from where the drive really ended (physics tracking is not exact).
        try:
            return self.plan_disinfection(surface_id, total_dwell_s=dwell_s)
        except UnreachableError:
            return plan


def _with_fixed_arm(base: PiecewiseTrajectory, arm_q: np.ndarray) -> PiecewiseTrajectory:
    """A 6-joint trajectory: the base's 3-DOF trajectory with the arm held at ``arm_q``."""
    return base.extended(np.asarray(arm_q, dtype=float))
