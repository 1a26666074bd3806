"""Tests of gat_sim.control: the trajectory follower, its merged holds and its physics checks."""

import math

import mujoco
import numpy as np
import pytest

import gat_sim.control as control
from gat_sim.control import ExecutionMode
from gat_sim.errors import PhysicsError
from gat_sim.executor import Executor, ExecutorConfig
from gat_sim.fsm import ExecEvent, ExecState
from gat_sim.scene import sample_scene
from gat_sim.tasks import Op, Subtask

SEAT = [
    Subtask(Op.NAVIGATE, target="chair_00"),
    Subtask(Op.UVC_ON),
    Subtask(Op.DISINFECT, target="chair_00/seat"),
    Subtask(Op.UVC_OFF),
]


def _physics_run(n_bystanders: int) -> Executor:
    ex = Executor(
        sample_scene(0, n_objects=4, n_bystanders=n_bystanders),
        ExecutorConfig(mode=ExecutionMode.PHYSICS, record_trace=True),
    )
    ex.control.ctrl_log = []
    ex.run(SEAT)
    return ex


@pytest.mark.slow
def test_a_hold_with_nobody_near_runs_as_few_merged_steps_with_the_same_dose(monkeypatch):
    merged = _physics_run(0)
    monkeypatch.setattr(control, "MAX_MERGED_HOLD_S", 0.0)
    single = _physics_run(0)
    n_sub = single.control.ctrl_log[0][1]
    assert all(n == n_sub for _, n in single.control.ctrl_log)
    assert max(n for _, n in merged.control.ctrl_log) == round(0.5 / 0.01) * n_sub
    assert len(merged.control.ctrl_log) < 0.5 * len(single.control.ctrl_log)
    # The same simulated substeps, the same time, and the dose the same to the servo's jitter.
    assert sum(n for _, n in merged.control.ctrl_log) == sum(n for _, n in single.control.ctrl_log)
    # The loop timed its own mj_step calls for the benchmark (bench_execution's concurrent figure).
    assert merged.control.step_wall_s > 0 and single.control.step_wall_s > 0
    assert merged.time_s == pytest.approx(single.time_s, abs=1e-9)
    a = merged.dose.surface_min_dose_mj_per_cm2()["chair_00/seat"]
    b = single.dose.surface_min_dose_mj_per_cm2()["chair_00/seat"]
    assert a == pytest.approx(b, rel=1e-3)
    assert merged.dose.disinfected()["chair_00/seat"]


def test_no_merge_when_a_person_could_reach_the_radius_within_it():
    ex = Executor(sample_scene(0, n_objects=4, n_bystanders=1))
    follower, cfg = ex.control, ExecutorConfig(mode=ExecutionMode.PHYSICS)
    speed = ex.scene.bystanders[0].speed_mps
    radius = cfg.safety.radius_m
    far = follower.hold_calls(cfg, 0.0, 10.0, radius + 10.0, math.inf, math.inf)
    assert far == round(control.MAX_MERGED_HOLD_S / cfg.control_dt_s)
    # 0.1 s of walking from the radius: at most 10 periods, the interlock still reacts in time.
    near = follower.hold_calls(cfg, 0.0, 10.0, radius + 0.1 * speed, math.inf, math.inf)
    assert near <= 10
    assert follower.hold_calls(cfg, 0.0, 10.0, radius + 0.001, math.inf, math.inf) == 1
    # The next scene event and the next dose sample bound it too.
    assert follower.hold_calls(cfg, 0.0, 10.0, math.inf, 0.05, math.inf) == 5
    assert follower.hold_calls(cfg, 0.0, 10.0, math.inf, math.inf, 0.2) == 20


def test_a_nan_in_the_state_is_a_physics_error_naming_the_entry_and_its_joint():
    ex = Executor(sample_scene(0, n_objects=2))
    lift = int(ex.index.dof_adr[3])
    ex.data.qvel[lift] = np.nan
    with pytest.raises(PhysicsError, match="NaN/Inf in the state") as err:
        ex.control.check_physics()
    assert str(err.value) == f"NaN/Inf in the state at t = 0.000 s: qvel[{lift}] (lift_joint) = nan"
    mujoco.mj_resetData(ex.model, ex.data)
    ex.control.check_physics()


@pytest.fixture
def inject_nan_qvel():
    """``inject(dof, t_s, when=...)``: from inside ``mj_step`` (MuJoCo's control callback), set
    ``qvel[dof]`` to NaN once, in the first substep starting at or after ``t_s`` [s] where
    ``when()`` holds; the substep start times it fired at are returned in a list."""
    fired: list[float] = []

    def inject(dof, t_s, when=lambda: True):
        def callback(model, data):
            if not fired and data.time >= t_s and when():
                fired.append(float(data.time))
                data.qvel[dof] = math.nan

        mujoco.set_mjcb_control(callback)
        return fired

    yield inject
    mujoco.set_mjcb_control(None)


def _physics_executor(**kwargs) -> Executor:
    return Executor(
        sample_scene(0, n_objects=4, n_bystanders=0),
        ExecutorConfig(mode=ExecutionMode.PHYSICS),
        **kwargs,
    )


def test_a_fault_inside_a_merged_hold_is_reported_at_its_substep_and_the_clock_stays_there(
    inject_nan_qvel,
):
    ex = _physics_executor()
    ex.control.ctrl_log = []
    x = int(ex.index.dof_adr[0])
    # A 1 s PERCEIVE hold runs as two merged 0.5 s calls; the NaN comes in the second one, in
    # the substep from 0.738 s, and the integration carries it into qpos[x]: MuJoCo finds it at
    # the start of the next substep (0.740 s), resets the data (qpos0, time 0) and steps the
    # reset model for the call's remaining 0.262 s.
    fired = inject_nan_qvel(x, 0.7371)
    with pytest.raises(PhysicsError) as err:
        ex.execute(Subtask(Op.PERCEIVE, target="chair_00"), 0)
    assert fired == [pytest.approx(0.738, abs=1e-9)]
    assert [n for _, n in ex.control.ctrl_log] == [250, 250]
    assert str(err.value) == (
        "MuJoCo warning mjWARN_BADQPOS at t = 0.740 s: qpos[0] (base_x_joint) NaN, Inf or over "
        "mjMAXVAL in substep 121 of the 250-substep step call from t = 0.500 s; "
        "MuJoCo reset the state (qpos0) and the episode cannot go on"
    )
    # The clock ends at the fault, not at the reset model's 0.262 s; the FSM failed there.
    assert ex.time_s == pytest.approx(0.740, abs=1e-9)
    assert ex.fsm.state is ExecState.FAILED
    last = ex.fsm.history[-1]
    assert last.event is ExecEvent.PHYSICS_ERROR and last.time_s == pytest.approx(0.740, abs=1e-9)


def test_a_fault_while_the_lamp_is_on_fails_the_episode_and_keeps_the_dose_finite(
    inject_nan_qvel,
):
    ex = _physics_executor(surfaces_tracked=("chair_00/seat",))
    ex.execute(Subtask(Op.NAVIGATE, target="chair_00"), 0)
    ex.execute(Subtask(Op.UVC_ON), 1)
    fired = inject_nan_qvel(int(ex.index.dof_adr[0]), ex.data.time + 2.0, lambda: ex.lamp_on)
    # Switching the lamp off samples the dose at data.time: a clock the reset had put back
    # before the last sample made that a "time went backwards" error hiding the PhysicsError.
    with pytest.raises(PhysicsError, match="MuJoCo reset the state"):
        ex.execute(Subtask(Op.DISINFECT, target="chair_00/seat"), 2)
    (t_fault,) = fired
    assert ex.data.time == pytest.approx(t_fault + ex.model.opt.timestep, abs=1e-9)
    assert ex.fsm.state is ExecState.FAILED and not ex.lamp_on
    dose = ex.dose.dose_mj_per_cm2
    assert np.isfinite(dose).all() and dose.max() > 0
