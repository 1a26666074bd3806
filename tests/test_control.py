"""Tests of gat_sim.control: the trajectory follower, its merged holds and its physics checks."""

import math

import mujoco
import numpy as np
import pytest

import gat_sim.control as control
from gat_sim.control import ExecutionMode
from gat_sim.errors import PhysicsError
from gat_sim.executor import Executor, ExecutorConfig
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


def test_a_nan_in_the_state_is_a_physics_error():
    ex = Executor(sample_scene(0, n_objects=2))
    ex.data.qvel[0] = np.nan
    with pytest.raises(PhysicsError, match="NaN/Inf in the state"):
        ex.control.check_physics()
    mujoco.mj_resetData(ex.model, ex.data)
    ex.control.check_physics()
