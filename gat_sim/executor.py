"""Execution of a task sequence, one subtask at a time, through the FSM, on a MuJoCo scene.

:class:`Executor` owns the scene's ``MjModel``/``MjData``, the occupancy grid, the lamp IK, the
dose integrator, the FSM (:mod:`gat_sim.fsm`) and the safety interlock (:mod:`gat_sim.safety`).
:meth:`Executor.execute` runs one :class:`~gat_sim.tasks.Subtask` to its end and returns a
:class:`SubtaskResult`; the env wraps exactly this.

Subtasks:

* NAVIGATE: fold the arm if it is out, plan a path on the grid (A* + shortcutting) to the
  object's approach pose (:func:`~gat_sim.approach.object_approach_pose`) or to the given pose,
  and drive the ruckig base trajectory. Unreachable -> ``PATH_BLOCKED`` (REPLANNING).
* PERCEIVE: a :attr:`Executor.perceive_hook` that takes it (:mod:`gat_sim.perception.driven`)
  drives to every scan pose and view and holds for each capture; otherwise hold still for
  ``perceive_s`` (a LiDAR revolution and a camera frame; with ``PRIOR_AND_LIDAR`` the scan
  updates the grid) and mark the object as perceived. :attr:`Executor.measured_surfaces` are
  navigated to and swept as true ones are; the dose is integrated on the true surfaces only.
* UVC_ON / UVC_OFF: switch the planned lamp state (instant).
* DISINFECT: plan the sweep (:func:`~gat_sim.sweep.plan_sweep`) from where the robot stands; if
  no sweep works from there, from the surface's own approach poses (reached by a short drive;
  :meth:`gat_sim.sweep_planning.SweepPlanner.planned`, the temporal level's estimate, includes that drive and the
  drive back at the end); none -> ``IK_FAILED`` (REPLANNING). Then follow it: moves with the lamp
  shuttered, dwells with the lamp on (if the plan has it on and the interlock allows), then back
  to where the sweep began with the arm folded. The FSM sees POSITIONING -> IRRADIATING per
  viewpoint (NEXT_VIEWPOINT between them) and DOSE_REACHED at the end. A near bystander pauses
  the sweep (the trajectory time stops; the dwell resumes where it stopped). A ``dwell_s`` given
  in the subtask replaces the sweep's analytic total dwell (split evenly over the viewpoints): a
  plan with too short a dwell leaves the surface under-dosed, which the dose shows.

Two modes, same plan, same dose model (the control level, :mod:`gat_sim.control`, follows the
trajectories):

* ``physics``: every control step (``control_dt_s``) the base's velocity actuators get the
  trajectory's velocity (rotated into the base frame) plus a proportional correction of the
  position error, the arm's position servos get the reference, and ``mj_step`` runs
  ``control_dt_s / timestep`` times; dose is sampled at the dose integrator's rate while the lamp
  is on and the robot moves, and every ``hold_dose_period_s`` (1 s) while the servos hold a
  viewpoint. A pause brakes to a stop (a velocity step, outside the jerk limit: an emergency
  stop). NaN/Inf or a MuJoCo instability warning raises :class:`~gat_sim.errors.PhysicsError`
  at the time of the fault (:meth:`gat_sim.control.TrajectoryFollower.check_physics`).
* ``kinematic``: ``qpos`` is set exactly along the trajectory and ``mj_kinematics`` run at
  ``kinematic_dt_s``; dose (with occlusion) is sampled at the integrator's rate while the lamp is
  on *and the robot moves*, and at both ends of every static hold (the irradiance of a static lamp
  is constant, so the trapezoid is exact). Not seen in kinematic mode: a bystander crossing a beam
  in the middle of a hold (the interlock keeps people ``radius_m`` from the lamp, beyond the
  beams that reach the target surface).

Bad targets: a subtask naming an object or surface the scene does not have is rejected with a
``known_target`` violation (logic level), like the FSM's own precondition checks.

Bad state: in either mode, a NaN/Inf in ``qpos`` / ``qvel`` when an accepted subtask starts raises
:class:`~gat_sim.errors.PhysicsError` (naming the entries and their joints) and fails the FSM
(``PHYSICS_ERROR``), as a physics-mode instability does.

Time: every subtask advances ``data.time``. Bystanders follow their seeded loops
(``Bystander.position_at``) on their mocap bodies. The time budget is checked every control step
(``TIME_BUDGET_EXCEEDED`` -> FAILED).

Map: by default the executor plans on the grid of the *true* objects (what a LiDAR-updated map
converges to); ``MapSource.PRIOR`` uses the planner's prior map, and ``PRIOR_AND_LIDAR`` adds the
hits of a LiDAR scan (:class:`gat_sim.sensors.Lidar`, bystanders filtered) before every drive.
The LiDAR sits 0.40 m above the floor with ±15° beams, so it sees legs and bases but may miss an
overhang (a table top) near the robot: the prior map covers those. Scene events (objects moved
during the episode) are checked when the executor is made (an object of the scene, moved onto the
room's floor), applied to the mocap bodies when their time comes, the grid is rebuilt,
the moved object's patches move with it (``DoseIntegrator.track_bodies``), and a move of the
current target object fires ``OBJECT_MOVED``.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable, Sequence
from typing import Any

import mujoco
import numpy as np

from gat_sim.approach import (
    PlanningGraph,
    object_approach_pose,
    planning_graph,
)
from gat_sim.control import ControlAbort, ExecutionMode, TrajectoryFollower
from gat_sim.dose import DoseIntegrator
from gat_sim.errors import (
    InvalidArgumentError,
    PhysicsError,
    UnknownNameError,
    UnreachableError,
)
from gat_sim.execution_config import ExecutorConfig, MapSource, SubtaskResult
from gat_sim.fsm import ExecEvent, ExecState, ExecutionFSM
from gat_sim.ik import LampIK
from gat_sim.navigation import (
    OccupancyGrid,
    Path2D,
    plan_path,
    room_grid,
)
from gat_sim.patches import SurfacePatches
from gat_sim.robot import (
    ARM,
    BASE,
    STOWED_ARM,
    TRAVEL_LIFT_MAX_M,
    YAW,
    RobotIndex,
    robot_joint_limits,
)
from gat_sim.rules import Rule
from gat_sim.safety import SafetyInterlock
from gat_sim.scene import MoveEvent, Scene, apply_object_pose
from gat_sim.sensors import Lidar
from gat_sim.streams import Stream, stream_rng
from gat_sim.surfaces import SemanticSurface
from gat_sim.sweep import SweepPlan, safe_move
from gat_sim.sweep_planning import SweepPlanner
from gat_sim.sweep_store import SweepStore
from gat_sim.tasks import Op, Subtask, object_of
from gat_sim.trajectory import PiecewiseTrajectory, base_trajectory, hold

__all__ = ["ExecutionMode", "Executor", "ExecutorConfig", "MapSource", "SubtaskResult"]

# The settings and results (gat_sim.execution_config) are part of this module's API too.
logger = logging.getLogger(__name__)


class Executor:
    """Runs subtasks on one scene.

    Args:
        scene: The sampled scene (true objects, bystanders, events).
        config: Settings.
        model: The compiled scene (default: ``scene.compile()``).
        data: Its data (default: a new one reset to the ``home`` keyframe).
        surfaces_tracked: Surface ids whose dose is integrated (default: all of the scene's).
        sweep_store: Sweep planning shared with the episode's other executors
            (:class:`~gat_sim.sweep_store.SweepStore`). Default: its own.

    Raises:
        UnknownNameError: a scene event moves an object the scene does not have.
        InvalidArgumentError: a scene event moves an object off the room's floor.
    """

    def __init__(
        self,
        scene: Scene,
        config: ExecutorConfig | None = None,
        *,
        model: mujoco.MjModel | None = None,
        data: mujoco.MjData | None = None,
        surfaces_tracked: Sequence[str] | None = None,
        sweep_store: SweepStore | None = None,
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
        self._qadr = self.index.qpos_adr
        self._events = sorted(_checked_events(scene), key=lambda e: e.time_s)
        self._next_event = 0
        self._approach: dict[str, tuple[float, float, float]] = {}
        self.perceived: set[str] = set()
        #: Measured surfaces by id (perception): planned on as the true ones are, never dosed.
        self.measured_surfaces: dict[str, SemanticSurface] = {}
        #: Runs a PERCEIVE it returns True for (``gat_sim.perception.driven``); None: a hold.
        self.perceive_hook: Callable[[Executor, Subtask, SubtaskResult], bool] | None = None
        #: Called with the executor after every control (or kinematic) step of a motion, e.g. the
        #: observer :func:`gat_sim.recording_observer.attach_recorder` registers. Empty by default
        #: (no cost).
        self.observers: list[Callable[[Executor], None]] = []
        #: Its sweep planning (cached per surface and configuration; shared geometries).
        self.sweeps = SweepPlanner(self, SweepStore() if sweep_store is None else sweep_store)
        self._t0 = float(self.data.time)
        #: The control level: follows trajectories, runs the interlock and the dose per step.
        self.control = TrajectoryFollower(
            m,
            self.data,
            self.index,
            dose=self.dose,
            interlock=self.interlock,
            fsm=self.fsm,
            bystanders=scene.bystanders,
            control_dt_s=cfg.control_dt_s,
            t0_s=self._t0,
        )
        # Range noise seeded from the scene (a stream of its own), so runs are reproducible.
        #: The robot's one LiDAR of the episode: the map updates, the env's observation and the
        #: recording all read its scans. Range noise from the scene's LiDAR stream.
        self.lidar = Lidar.from_names(m, config=cfg.lidar, rng=stream_rng(scene.seed, Stream.LIDAR))
        person_bodies = [m.body(b.id).id for b in scene.bystanders]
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
        return self.control.lamp_on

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
            surfaces = [s for s in self.current_surfaces() if s.object_id == object_id]
            if not surfaces:
                valid = sorted({s.object_id for s in self.current_surfaces()})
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
        object moves); travel times with this executor's base limits. ``inf`` where no path
        exists; an object without a free approach pose raises :class:`UnreachableError`."""
        surfaces_of: dict[str, list] = {oid: [] for oid in object_ids}
        for s in self.current_surfaces():
            if s.object_id in surfaces_of:
                surfaces_of[s.object_id].append(s)
        missing = sorted(oid for oid, surfaces in surfaces_of.items() if not surfaces)
        if missing:
            valid = sorted({s.object_id for s in self.current_surfaces()})
            raise UnreachableError(f"unknown objects {missing}; objects: {valid}")
        start = self.scene.robot_start
        graph = planning_graph(
            self.grid,
            tuple(self.robot_q()[BASE]),
            surfaces_of,
            standoff_m=self.config.approach_standoff_m,
            reach_m=self.config.approach_reach_m,
            prefer_xy=(start.x, start.y),
            base_limits=self.base_limits,
        )
        self._approach.update(graph.poses)
        return graph

    def current_surfaces(self) -> list[SemanticSurface]:
        """The surfaces of the objects where they are now, and the measured ones."""
        objects = self.scene.objects_at(self.time_s)
        return [s for o in objects for s in o.surfaces()] + list(self.measured_surfaces.values())

    def _next_event_time_s(self) -> float:
        """Episode time [s] of the next scene event (``inf`` when none is left)."""
        if self._next_event < len(self._events):
            return self._events[self._next_event].time_s
        return math.inf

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
            self.sweeps.clear()
            self.perceived.discard(ev.object_id)
            self.grid = self._build_grid()
            logger.info("t=%.1f s: %s moved", self.time_s, ev.object_id)
            cur = self.fsm.current
            if cur is not None and cur.object_id == ev.object_id:
                raise ControlAbort(
                    ExecEvent.OBJECT_MOVED, f"{ev.object_id} moved during the subtask"
                )
            if self.fsm.at_object == ev.object_id:
                self.fsm.at_object = None

    # ------------------------------------------------------------------ stepping
    @property
    def trace(self) -> list[tuple[float, bool, float, float]]:
        """One (time [s], lamp on, nearest bystander [m], base speed [m/s]) row per control step
        (with ``record_trace``)."""
        return self.control.trace

    def _follow(self, traj: PiecewiseTrajectory, *, result: SubtaskResult, **kwargs: Any) -> None:
        """Follow ``traj`` on the control level (:meth:`TrajectoryFollower.follow`), with this
        executor's config, scene events and observers."""
        self.control.follow(
            traj,
            self.config,
            tally=result,
            tick=self._apply_due_events,
            after_step=self._notify_observers,
            next_event_s=self._next_event_time_s,
            **kwargs,
        )

    def _notify_observers(self) -> None:
        for observer in self.observers:
            observer(self)

    # ------------------------------------------------------------------ subtasks
    def execute(self, subtask: Subtask, step: int) -> SubtaskResult:
        """Run one subtask to its end (or its failure event).

        Raises:
            PhysicsError: the state is not finite when an accepted subtask starts (either mode),
                or physics mode went unstable during it; the FSM is FAILED (``PHYSICS_ERROR``).
        """
        fsm = self.fsm
        n_viol = len(fsm.violations)
        n_hist = len(fsm.history)
        t0 = self.time_s
        result = SubtaskResult(step, subtask, True, fsm.state, t0, t0)
        try:
            self._apply_due_events()
        except ControlAbort:  # no subtask running: nothing to abort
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
                # A state made non-finite between subtasks (kinematic mode never steps MuJoCo, so
                # nothing else would see it) fails the episode here, as in physics mode.
                self.control.check_physics()
                if subtask.op is Op.NAVIGATE:
                    self._navigate(subtask, result)
                elif subtask.op is Op.PERCEIVE:
                    self._perceive(subtask, result)
                elif subtask.op is Op.DISINFECT:
                    self._disinfect(subtask, result)
            except ControlAbort as abort:
                self.control.set_lamp(False)
                result.message = str(abort)
                if fsm.state is not ExecState.FAILED:
                    fsm.fire(abort.event, self.time_s)
            except PhysicsError as err:
                self.control.set_lamp(False)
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
        if subtask.op is Op.PERCEIVE:
            return None  # looking for an object is how the robot finds it gone
        surfaces = self.current_surfaces()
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
        self.control.set_lamp(False)
        return self.fsm.finish(self.time_s)

    # ---- NAVIGATE
    def _drive(
        self,
        goal: tuple[float, float, float],
        name: str,
        result: SubtaskResult,
        *,
        planned: bool = True,
        keep_lift: bool = False,
    ) -> None:
        """Fold the arm if needed and drive to ``goal``. ``planned``: a NAVIGATE of the plan
        (a lamp the plan left on counts as on while moving); False for the executor's own
        repositioning inside a DISINFECT (the lamp is shuttered, no violation). ``keep_lift``:
        fold the shoulder and wrist only, and lower the lift no further than
        :data:`gat_sim.robot.TRAVEL_LIFT_MAX_M` (PERCEIVE's drives between views, whose lifts
        are 0.5-1.3 m: at 0.15 m/s, lowering the lift to the stowed 0.1 m and raising it again
        was most of a view's time); a DISINFECT's sweep is planned from the stowed arm, so a
        NAVIGATE folds it all."""
        q = self.robot_q()
        travel = self.travel_arm(keep_lift)
        if np.max(np.abs(q[ARM] - travel)) > 1e-3:
            stow = safe_move(
                self.ik,
                self.data.qpos.copy(),
                q,
                np.concatenate([q[BASE], travel]),
                self.base_limits,
                self.arm_limits,
                self.config.sweep.collision_check_dt_s,
            )
            if stow is None:
                raise ControlAbort(
                    ExecEvent.PATH_BLOCKED, f"cannot fold the arm at {q[BASE].round(2)}"
                )
            result.planned_time_s += stow.duration_s
            self._follow(stow, result=result, drive=planned, lamp_task=not planned)
            q = self.robot_q()
        path = self.path_to(goal, name)
        base = base_trajectory(path.waypoints, float(q[YAW]), goal[2], self.base_limits)
        traj = base.extended(q[ARM])
        result.planned_time_s += traj.duration_s
        self._follow(traj, result=result, drive=planned, lamp_task=not planned)

    def travel_arm(self, keep_lift: bool = False) -> np.ndarray:
        """The arm's joints (lift, shoulder, wrist) the base drives with from here: stowed, or with
        ``keep_lift`` the shoulder and wrist folded and the lift lowered no further than
        :data:`gat_sim.robot.TRAVEL_LIFT_MAX_M` (:meth:`_drive`)."""
        travel = np.asarray(STOWED_ARM)
        if keep_lift:
            travel[0] = min(float(self.robot_q()[ARM][0]), TRAVEL_LIFT_MAX_M)
        return travel

    def path_to(self, goal: tuple[float, float, float], name: str) -> Path2D:
        """The base's path from where it stands to ``goal`` on this executor's map (updated from
        the LiDAR first with :attr:`MapSource.PRIOR_AND_LIDAR`).

        Raises:
            ControlAbort: PATH_BLOCKED, when no path reaches ``goal`` (named ``name``).
        """
        if self.config.map_source is MapSource.PRIOR_AND_LIDAR:
            self.update_map_from_lidar()
        try:
            return plan_path(self.grid, self.robot_q()[BASE], goal, goal_name=name)
        except UnreachableError as err:
            raise ControlAbort(ExecEvent.PATH_BLOCKED, str(err)) from None

    def _navigate(self, sub: Subtask, result: SubtaskResult) -> None:
        if sub.pose is not None:
            goal = sub.pose
            name = f"pose {tuple(round(v, 2) for v in sub.pose)}"
        else:
            try:
                goal = self.approach_pose_of(str(sub.object_id))
            except UnreachableError as err:
                raise ControlAbort(ExecEvent.PATH_BLOCKED, str(err)) from None
            name = str(sub.target)
        self._drive(goal, name, result)
        self.fsm.fire(ExecEvent.ARRIVED, self.time_s)

    # ---- PERCEIVE
    def _perceive(self, sub: Subtask, result: SubtaskResult) -> None:
        if self.perceive_hook is not None and self.perceive_hook(self, sub, result):
            self.fsm.fire(ExecEvent.PERCEIVED, self.time_s)
            return
        traj = hold(self.robot_q(), self.config.perceive_s)
        result.planned_time_s += traj.duration_s
        self._follow(traj, result=result)
        if self.config.map_source is MapSource.PRIOR_AND_LIDAR:
            self.update_map_from_lidar()
        if sub.object_id is not None:
            self.perceived.add(sub.object_id)
        self.fsm.fire(ExecEvent.PERCEIVED, self.time_s)

    # ---- DISINFECT
    def _disinfect(self, sub: Subtask, result: SubtaskResult) -> None:
        target = str(sub.target)
        start_pose: tuple[float, float, float] | None = None
        try:
            plan = self.sweeps.plan(target, total_dwell_s=sub.dwell_s)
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
        found = self.sweeps.alternative(surface_id, q, self.data.qpos.copy(), dwell_s)
        if found is None:
            raise ControlAbort(ExecEvent.IK_FAILED, str(first))
        pose, _, plan = found
        self._drive(pose, surface_id, result, planned=False)
        # Re-plan from where the drive really ended (physics tracking is not exact).
        try:
            return self.sweeps.plan(surface_id, total_dwell_s=dwell_s)
        except UnreachableError:
            return plan


def _checked_events(scene: Scene) -> tuple[MoveEvent, ...]:
    """The scene's move events, each checked where it will be applied: an object of the scene
    (each is a mocap body of the model), moved to a pose on the room's walkable floor
    (:meth:`gat_sim.room.Room.is_walkable`).

    Raises:
        UnknownNameError: an event moves an object the scene does not have (the message lists
            the scene's objects).
        InvalidArgumentError: an event moves an object off the room's floor.
    """
    objects = set(scene.object_ids)
    room = scene.room
    for ev in scene.events:
        if ev.object_id not in objects:
            raise UnknownNameError("moving object", ev.object_id, scene.object_ids)
        x, y = ev.after.x, ev.after.y
        if not room.is_walkable(x, y):
            floor = ", ".join(
                f"[{r.xmin:g}, {r.xmax:g}] x [{r.ymin:g}, {r.ymax:g}]" for r in room.walkable
            )
            raise InvalidArgumentError(
                f"move event at t = {ev.time_s:g} s puts {ev.object_id} at ({x:g}, {y:g}) m, "
                f"off the room's floor; valid: (x, y) [m] inside one of {floor}"
            )
    return scene.events
