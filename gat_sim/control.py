"""The control level: following a 6-joint robot trajectory in simulated time.

:class:`TrajectoryFollower` is what turns a planned motion (a ruckig base trajectory, a sweep)
into simulated time on the scene's ``MjData``: every step it moves the people along their loops,
asks the safety interlock (:mod:`gat_sim.safety`) whether the lamp may be on and whether the robot
must pause, switches the lamp, advances the robot, and feeds the dose integrator. The executor
(:mod:`gat_sim.executor`) owns it and decides *what* to follow; the follower decides nothing about
the task.

Two modes (:class:`ExecutionMode`), same plan, same dose model:

* ``physics``: every control step (``control_dt_s``) the base's velocity actuators get the
  trajectory's velocity (rotated into the base frame) plus a proportional correction of the
  position error, the arm's position servos get the reference, and ``mj_step`` runs
  ``control_dt_s / timestep`` times. A pause brakes to a stop (a velocity step, outside the jerk
  limit: an emergency stop). NaN/Inf or a MuJoCo instability warning raises
  :class:`~gat_sim.errors.PhysicsError` (:meth:`TrajectoryFollower.check_physics`).
* ``kinematic``: ``qpos`` is set exactly along the trajectory and ``mj_kinematics`` run at
  ``kinematic_dt_s``.

A step that ends the running subtask early (the time budget, a pause beyond ``max_pause_s``, a
scene event the caller's ``tick`` reports) raises :class:`ControlAbort` with the FSM event.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from enum import Enum
from typing import TYPE_CHECKING, Protocol

import mujoco
import numpy as np

from gat_sim.bystanders import Bystander
from gat_sim.dose import DoseIntegrator
from gat_sim.errors import InvalidArgumentError, PhysicsError
from gat_sim.fsm import ExecEvent, ExecState, ExecutionFSM
from gat_sim.robot import ARM, BASE, BASE_XY, YAW, RobotIndex
from gat_sim.safety import ExposureMeter, PauseScope, SafetyInterlock, reaction_time_s
from gat_sim.trajectory import PiecewiseTrajectory

if TYPE_CHECKING:  # the config module imports ExecutionMode from here
    from gat_sim.execution_config import ExecutorConfig

__all__ = [
    "MAX_MERGED_HOLD_S",
    "ControlAbort",
    "ExecutionMode",
    "FollowTally",
    "TrajectoryFollower",
]

_INSTABILITY_WARNINGS = (
    mujoco.mjtWarning.mjWARN_BADQACC,
    mujoco.mjtWarning.mjWARN_BADQPOS,
    mujoco.mjtWarning.mjWARN_BADQVEL,
)
# The quantity each warning's ``lastinfo`` indexes (a qpos address for BADQPOS, a DOF otherwise).
_WARNING_QUANTITY = {
    mujoco.mjtWarning.mjWARN_BADQACC: "qacc",
    mujoco.mjtWarning.mjWARN_BADQPOS: "qpos",
    mujoco.mjtWarning.mjWARN_BADQVEL: "qvel",
}
#: Most non-finite entries a :class:`~gat_sim.errors.PhysicsError` message names one by one.
_MAX_NAMED_ENTRIES = 6


def _joint_of(model: mujoco.MjModel, quantity: str, i: int) -> str:
    """The name of the joint that entry ``i`` of ``qpos`` or of a DOF-sized vector belongs to."""
    if quantity == "qpos":
        # jnt_qposadr increases with the joint id: the joint is the last one starting at or before i.
        jnt = int(np.searchsorted(model.jnt_qposadr, i, side="right")) - 1
    else:
        jnt = int(model.dof_jntid[i])
    return model.joint(jnt).name or f"joint {jnt}"


def _nonfinite_entries(model: mujoco.MjModel, data: mujoco.MjData) -> list[str]:
    """The entries of ``qpos`` and ``qvel`` that are NaN or Inf, as ``"qvel[3] (lift_joint) =
    nan"`` (empty when the state is finite)."""
    out = []
    for quantity, values in (("qpos", data.qpos), ("qvel", data.qvel)):
        for i in np.flatnonzero(~np.isfinite(values)).tolist():
            out.append(f"{quantity}[{i}] ({_joint_of(model, quantity, i)}) = {values[i]}")
    return out


#: Longest stretch of a physics-mode hold run as one ``mj_step`` call [s] (see
#: :meth:`TrajectoryFollower.hold_calls`): 0.5 s, in which the fastest simulated person (1.2 m/s)
#: walks 0.6 m; merging only happens when everyone is farther than that from the safety radius.
MAX_MERGED_HOLD_S = 0.5


class ExecutionMode(str, Enum):
    """How the robot follows its trajectories."""

    PHYSICS = "physics"
    KINEMATIC = "kinematic"


class ControlAbort(Exception):
    """The running subtask ended early with an FSM event (caught by the executor)."""

    def __init__(self, event: ExecEvent, message: str) -> None:
        super().__init__(message)
        self.event = event


class FollowTally(Protocol):
    """What a follow adds to the subtask's result: time paused and time lit [s]."""

    paused_s: float
    lamp_on_s: float


class TrajectoryFollower:
    """Follows robot trajectories on one scene's ``MjData`` (see the module docstring).

    Args:
        model, data: The scene.
        index: The robot's joint, actuator and site ids in ``model``.
        dose: The dose integrator the lamp feeds.
        interlock: The lamp and motion interlock.
        fsm: The execution FSM (pauses are its events).
        bystanders: The people, each on the mocap body named by its id.
        control_dt_s: Control period in physics mode [s]; a whole multiple of the timestep.
        t0_s: ``data.time`` at the start of the episode [s].

    Raises:
        InvalidArgumentError: ``control_dt_s`` is not a whole multiple of the model's timestep.
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        data: mujoco.MjData,
        index: RobotIndex,
        *,
        dose: DoseIntegrator,
        interlock: SafetyInterlock,
        fsm: ExecutionFSM,
        bystanders: Sequence[Bystander],
        control_dt_s: float,
        t0_s: float,
    ) -> None:
        self.model, self.data = model, data
        self.dose, self.interlock, self.fsm = dose, interlock, fsm
        self._n_sub = round(control_dt_s / model.opt.timestep)
        if abs(self._n_sub * model.opt.timestep - control_dt_s) > 1e-9 or self._n_sub < 1:
            raise InvalidArgumentError(
                f"control_dt_s {control_dt_s} must be a whole multiple of the timestep "
                f"{model.opt.timestep}"
            )
        self._bystanders = list(bystanders)
        self._max_person_speed_m_s = max((b.speed_mps for b in self._bystanders), default=0.0)
        self._bystander_mocap = np.array(
            [model.body_mocapid[model.body(b.id).id] for b in self._bystanders], dtype=np.int64
        )
        self._lamp_site = index.site["lamp_site"]
        self._qadr = index.qpos_adr
        self._aadr = index.actuator_ids
        # The same ids as plain ints, for the per-step code (numpy scalar reads and writes by an
        # int cost a fraction of a fancy-indexed read or write of a few elements).
        self._qadr_ints = [int(a) for a in index.qpos_adr]
        self._aadr_ints = [int(a) for a in index.actuator_ids]
        self._people_rows = [int(r) for r in self._bystander_mocap]
        self._t0 = float(t0_s)
        # Views of MjData's fixed buffers (no struct access per step).
        self._qpos, self._qvel, self._ctrl = data.qpos, data.qvel, data.ctrl
        self._mocap_pos = data.mocap_pos
        self._warnings = data.warning.number
        self._warning_ids = [int(w) for w in _INSTABILITY_WARNINGS]
        #: Whether the lamp is physically on now (the plan's wish, after the interlock).
        self.lamp_on = False
        self._pause_ref = data.qpos[self._qadr].copy()
        #: One (time [s], lamp on, nearest bystander [m], base speed [m/s]) row per step, when
        #: :meth:`follow` is asked to record it.
        self.trace: list[tuple[float, bool, float, float]] = []
        #: When a list: every physics-mode control call is appended as (ctrl copy, substeps), so a
        #: benchmark can replay the same ``mj_step`` calls bare (``benchmarks/bench_execution.py``),
        #: and :attr:`step_wall_s` sums the wall time of those calls' ``mj_step`` in the loop.
        self.ctrl_log: list[tuple[np.ndarray, int]] | None = None
        #: Wall time [s] of the loop's own ``mj_step`` calls while :attr:`ctrl_log` is a list.
        self.step_wall_s = 0.0
        #: Lamp-on time with a person inside the safety radius beyond the interlock's reaction
        #: time, measured apart from the interlock (:class:`gat_sim.safety.ExposureMeter`).
        self.exposure = ExposureMeter(interlock.config.radius_m, reaction_time_s(control_dt_s))
        self._exposure_t_s = 0.0
        #: The agent's own pause, asked every step of a lamp task: ``hold(t_s, lamp_xy)``
        #: (episode time [s], the lamp's (x, y) [m]) True shutters the lamp and stops the
        #: trajectory time as a safety pause does, but it is the plan's pause, not the
        #: interlock's: the lamp is not planned on while held, so a person entering the radius
        #: then is no safety stop, and the FSM gets no BYSTANDER event for it. Held time counts
        #: in the tally's ``paused_s`` and against ``max_pause_s``. None (the default): never;
        #: the interlock stays the last line of defence either way.
        self.hold: Callable[[float, np.ndarray], bool] | None = None

    @property
    def time_s(self) -> float:
        """Simulated time since the start of the episode [s]."""
        return float(self.data.time) - self._t0

    def bystanders_xy(self, t_s: float) -> np.ndarray:
        """The people's positions (n, 2) [m] at episode time ``t_s`` [s]."""
        if not self._bystanders:
            return np.zeros((0, 2))
        out = np.empty((len(self._bystanders), 2))
        for k, b in enumerate(self._bystanders):
            x, y, _ = b.position_at(t_s)
            out[k] = (x, y)
        return out

    def _move_people(self, t_s: float) -> list[tuple[float, float]]:
        """Put the people where they are at episode time ``t_s`` [s] (their mocap bodies);
        their positions (x, y) [m]. Plain floats: it runs every control step."""
        out = []
        mocap = self._mocap_pos
        for b, row in zip(self._bystanders, self._people_rows, strict=True):
            x, y, _ = b.position_at(t_s)
            mocap[row, 0] = x
            mocap[row, 1] = y
            out.append((x, y))
        return out

    def set_lamp(self, on: bool) -> None:
        """Switch the lamp (the dose integrator takes a sample at the switch)."""
        if on != self.lamp_on:
            mujoco.mj_kinematics(self.model, self.data)
            self.dose.set_lamp(self.data, on)
            self.lamp_on = on

    def follow(
        self,
        traj: PiecewiseTrajectory,
        cfg: ExecutorConfig,
        *,
        tally: FollowTally,
        tick: Callable[[], None],
        after_step: Callable[[], None],
        next_event_s: Callable[[], float] = lambda: math.inf,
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
        ``tick`` runs before every step (the executor applies due scene events there and may
        raise :class:`ControlAbort`), ``after_step`` after it (the executor's observers);
        ``next_event_s`` gives the episode time [s] of the next scene event (a merged hold stops
        before it, see :meth:`hold_calls`).

        Raises:
            ControlAbort: the time budget ran out, or a pause lasted over ``cfg.max_pause_s``.
            PhysicsError: physics mode went unstable.
        """
        physics = cfg.mode is ExecutionMode.PHYSICS
        dt = cfg.control_dt_s if physics else cfg.kinematic_dt_s
        self.exposure.reaction_s = reaction_time_s(dt)
        d, m, fsm = self.data, self.model, self.fsm
        end = traj.duration_s if t_to is None else min(t_to, traj.duration_s)
        tau = max(0.0, t_from)
        paused_since: float | None = None
        was_static = False
        last_hold_sample = -math.inf
        while True:
            t = self.time_s
            if cfg.time_budget_s is not None and t > cfg.time_budget_s:
                raise ControlAbort(
                    ExecEvent.TIME_BUDGET_EXCEEDED, f"time budget {cfg.time_budget_s} s exceeded"
                )
            tick()
            people = self._move_people(t)
            in_interval = any(a <= tau < b for a, b in lamp_intervals)
            held = (
                lamp_task
                and self.hold is not None
                and self.hold(t, d.site_xpos[self._lamp_site, :2])
            )
            plan_on = fsm.lamp_on and in_interval and not held
            q_ref, v_ref = traj.position_velocity(tau)
            moving = paused_since is None and tau < end
            # sqrt(v . v): what np.linalg.norm computes, bit for bit, without its overhead.
            base_speed = math.sqrt(v_ref[BASE_XY].dot(v_ref[BASE_XY])) if moving else 0.0
            decision = self.interlock.update(
                d.site_xpos[self._lamp_site, :2],
                people,
                plan_lamp_on=fsm.lamp_on if drive else plan_on,
                base_speed_m_s=base_speed,
                fsm=fsm,
            )
            # The step that ended now: was the lamp on over it with someone inside the radius?
            self.exposure.update(
                t - self._exposure_t_s, lamp_was_on=self.lamp_on, nearest_m=decision.nearest_m
            )
            self._exposure_t_s = t
            safety_pause = decision.pause and (
                lamp_task or (drive and fsm.lamp_on) or cfg.safety.pause_scope is PauseScope.ALWAYS
            )
            if safety_pause and fsm.state is not ExecState.PAUSED_FOR_SAFETY:
                fsm.fire(ExecEvent.BYSTANDER_ENTERED, self.time_s)
            elif not safety_pause and fsm.state is ExecState.PAUSED_FOR_SAFETY:
                fsm.fire(ExecEvent.BYSTANDER_CLEARED, self.time_s)
            want_pause = safety_pause or held
            if want_pause and paused_since is None:
                paused_since = t
                self._pause_ref = q_ref.copy()
            elif not want_pause and paused_since is not None:
                tally.paused_s += t - paused_since
                paused_since = None
            if paused_since is not None and t - paused_since > cfg.max_pause_s:
                why = "for safety" if safety_pause else "for a person predicted near"
                raise ControlAbort(
                    ExecEvent.TIME_BUDGET_EXCEEDED, f"paused {why} over {cfg.max_pause_s} s"
                )
            lamp = plan_on and decision.lamp_allowed and paused_since is None
            if lamp and not self.lamp_on and on_lamp is not None:
                on_lamp()
            self.set_lamp(lamp)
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
                calls = 1
                if static and paused_since is None and not decision.pause:
                    edges = [e for ab in lamp_intervals for e in ab if e > tau]
                    calls = self.hold_calls(
                        cfg,
                        t,
                        min([limit, *edges]) - tau,
                        decision.nearest_m,
                        next_event_s() - t,
                        last_hold_sample + cfg.hold_dose_period_s - t if self.lamp_on else math.inf,
                    )
                    step = calls * dt
                self._physics_step(cfg, q_ref, v_ref, paused_since is not None, calls, t)
            else:
                if paused_since is None:
                    d.qpos[self._qadr] = traj.position(tau + step)
                d.time += step
                if not static:
                    mujoco.mj_kinematics(m, d)
                elif was_static is False and self.lamp_on:
                    # Entering a static hold lit: make sure the last motion sample is taken.
                    self.dose.flush(d)
            if paused_since is None:
                tau += step
            if self.lamp_on:
                tally.lamp_on_s += step
            if not static:
                self.dose.step(d)
            elif physics and self.lamp_on and t - last_hold_sample >= cfg.hold_dose_period_s:
                # Physics mode, robot held by its servos: sample the (nearly constant) irradiance
                # at a lower rate; the trapezoid over a constant is exact.
                self.dose.flush(d)
                last_hold_sample = t
            was_static = static
            after_step()
        if self.lamp_on:
            mujoco.mj_kinematics(m, d)
            self.dose.flush(d)

    def hold_calls(
        self,
        cfg: ExecutorConfig,
        t_s: float,
        hold_left_s: float,
        nearest_m: float,
        to_event_s: float,
        to_dose_sample_s: float,
    ) -> int:
        """How many control periods of a physics-mode hold may run as one ``mj_step`` call.

        While the robot holds a pose its references are constant, so the control period only
        matters for the interlock. Periods are merged (up to :data:`MAX_MERGED_HOLD_S`) only when
        nothing can happen inside them that a single period would have seen: every person is so
        far from the lamp that walking at the fastest person's speed they cannot reach the safety
        radius, and the hold, the next scene event, the next dose sample and the time budget all
        lie beyond them (``hold_left_s`` ends at the hold's end or the next lamp-interval edge,
        whichever is first). Otherwise 1 (every period checked, the interlock's one-step reaction).
        """
        dt = cfg.control_dt_s
        horizon = min(MAX_MERGED_HOLD_S, hold_left_s, to_event_s, to_dose_sample_s)
        if cfg.time_budget_s is not None:
            horizon = min(horizon, cfg.time_budget_s - t_s)
        if self._max_person_speed_m_s > 0:
            reach = (nearest_m - cfg.safety.radius_m) / self._max_person_speed_m_s
            horizon = min(horizon, reach)
        if not horizon >= 2 * dt:
            return 1
        return int(horizon / dt + 1e-9)

    def _physics_step(
        self,
        cfg: ExecutorConfig,
        q_ref: np.ndarray,
        v_ref: np.ndarray,
        paused: bool,
        calls: int,
        t_s: float,
    ) -> None:
        """One control call: set the controls, run ``calls`` control periods of ``mj_step`` as
        one call from episode time ``t_s`` [s], then :meth:`check_physics`."""
        d, m = self.data, self.model
        # Plain floats, the same operations as on the arrays (so the same controls, bit for bit).
        qpos, i = self._qpos, self._qadr_ints
        qx, qy, qyaw = float(qpos[i[0]]), float(qpos[i[1]]), float(qpos[i[YAW]])
        rx, ry, ryaw, *arm = (self._pause_ref if paused else q_ref).tolist()
        vx, vy, vyaw = (0.0, 0.0, 0.0) if paused else v_ref[BASE].tolist()
        gain = cfg.base_gain_per_s
        wx = vx + gain * (rx - qx)
        wy = vy + gain * (ry - qy)
        wyaw = vyaw + gain * math.remainder(ryaw - qyaw, 2 * math.pi)
        c, s = math.cos(qyaw), math.sin(qyaw)
        ctrl, a = self._ctrl, self._aadr_ints
        ctrl[a[0]] = c * wx + s * wy
        ctrl[a[1]] = -s * wx + c * wy
        ctrl[a[2]] = wyaw
        for k, value in zip(a[ARM], arm, strict=True):
            ctrl[k] = value
        n = self._n_sub * calls
        if self.ctrl_log is None:
            mujoco.mj_step(m, d, n)
        else:
            self.ctrl_log.append((ctrl.copy(), n))
            t0 = time.perf_counter()
            mujoco.mj_step(m, d, n)
            self.step_wall_s += time.perf_counter() - t0
        self.check_physics(t_s, n)

    def check_physics(self, call_t_s: float | None = None, substeps: int = 0) -> None:
        """Raise :class:`PhysicsError` on NaN/Inf in the state or a MuJoCo instability warning.

        Runs after every control call, so its cost on a good state is two dot products and three
        reads: a NaN or an Inf anywhere in ``qpos`` / ``qvel`` makes their squared norm
        non-finite, and the warning counters are read as they are. Everything else is done only
        on the way to the error, which names what went bad:

        * NaN/Inf in the state: the entries of ``qpos`` / ``qvel`` and their joints, at the time
          of ``data`` now.
        * A MuJoCo warning (``mjWARN_BADQPOS``, ``mjWARN_BADQVEL``, ``mjWARN_BADQACC``): MuJoCo
          met a NaN or a value over ``mjMAXVAL`` in that quantity in a substep (``qpos`` and
          ``qvel`` are checked at its start, ``qacc`` after its forward dynamics; the warning's
          ``lastinfo`` is the ``qpos`` address or the DOF, named with its joint) and reset
          ``data`` (``qpos0``, time 0), and a merged call went on stepping the reset model. With ``call_t_s`` and ``substeps`` (the call just made, as
          :meth:`follow` passes them) the fault's time is the start of the substep that reset:
          the call's start plus the substeps before it, which are the call's substeps less those
          run after the reset (``data.time / timestep``); ``data.time`` is put back there, so the
          episode's clock never runs backwards and ends at the fault (the state stays MuJoCo's
          reset one). Were the reset state to fault again within the same call, that is the
          last reset's time; the message gives the call's start too.

        Args:
            call_t_s: Episode time [s] when the ``mj_step`` call just made began; None: no call
                (a check of the state as it is).
            substeps: The substeps (``mj_step`` timesteps) of that call.
        """
        # q . q is NaN or Inf when any element is (MuJoCo keeps |q| far below 1e154).
        if not math.isfinite(self._qpos.dot(self._qpos) + self._qvel.dot(self._qvel)):
            bad = _nonfinite_entries(self.model, self.data)
            shown = ", ".join(bad[:_MAX_NAMED_ENTRIES]) + (
                " ..." if len(bad) > _MAX_NAMED_ENTRIES else ""
            )
            raise PhysicsError(f"NaN/Inf in the state at t = {self.data.time:.3f} s: {shown}")
        counts = self._warnings
        for k, w in zip(self._warning_ids, _INSTABILITY_WARNINGS, strict=True):
            if counts[k]:
                raise self._reset_error(w, call_t_s, substeps)

    def _reset_error(
        self, warning: mujoco.mjtWarning, call_t_s: float | None, substeps: int
    ) -> PhysicsError:
        """The error for an instability warning (see :meth:`check_physics`); puts ``data.time``
        back at the fault when the call is known."""
        d, m = self.data, self.model
        quantity = _WARNING_QUANTITY[warning]
        i = int(d.warning[int(warning)].lastinfo)
        what = f"{quantity}[{i}] ({_joint_of(m, quantity, i)}) NaN, Inf or over mjMAXVAL"
        reset = "MuJoCo reset the state (qpos0) and the episode cannot go on"
        if call_t_s is None or substeps < 1:
            return PhysicsError(
                f"MuJoCo warning {warning.name} at t = {d.time:.3f} s: {what}; {reset}"
            )
        dt = m.opt.timestep
        start = call_t_s + self._t0
        before = min(max(substeps - round(d.time / dt), 0), substeps - 1)
        fault = start + before * dt
        d.time = fault
        return PhysicsError(
            f"MuJoCo warning {warning.name} at t = {fault:.3f} s: {what} in substep {before + 1} "
            f"of the {substeps}-substep step call from t = {start:.3f} s; {reset}"
        )
