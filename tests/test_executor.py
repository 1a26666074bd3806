"""Tests of gat_sim.executor: subtasks through the FSM on a sampled scene, both modes."""

import dataclasses
import json

import numpy as np
import pytest

from gat_sim.bystanders import Bystander
from gat_sim.errors import (
    InvalidArgumentError,
    PhysicsError,
    UnknownNameError,
    UnreachableError,
)
from gat_sim.executor import ExecutionMode, Executor, ExecutorConfig, MapSource
from gat_sim.footprints import Pose2D
from gat_sim.fsm import ExecEvent, ExecState
from gat_sim.robot import STOWED_ARM
from gat_sim.rules import Rule
from gat_sim.safety import PauseScope, SafetyConfig
from gat_sim.scene import MoveEvent, sample_scene
from gat_sim.tasks import Op, Subtask

CHAIR = "chair_00"
BACK = f"{CHAIR}/back"
TRACKED = (BACK, f"{CHAIR}/seat")
SEQUENCE = [
    Subtask(Op.NAVIGATE, target=CHAIR),
    Subtask(Op.UVC_ON),
    Subtask(Op.DISINFECT, target=BACK),
    Subtask(Op.UVC_OFF),
]


@pytest.fixture(scope="module")
def scene():
    s = sample_scene(0, n_objects=12, n_bystanders=0)
    assert s.object(CHAIR).category.value == "chair"
    return s


def make(scene, **kwargs) -> Executor:
    return Executor(scene, ExecutorConfig(**kwargs), surfaces_tracked=TRACKED)


def back_dose(ex: Executor) -> np.ndarray:
    return ex.dose.dose_mj_per_cm2[ex.patches.mask(BACK)]


def test_a_full_sweep_of_a_chair_back_brings_every_patch_to_the_target_dose(scene):
    ex = make(scene)
    results = ex.run(SEQUENCE)
    assert [r.accepted for r in results] == [True] * 4
    assert ex.fsm.state is ExecState.DONE and ex.fsm.violations == []
    target = ex.dose.criterion.target_mj_per_cm2
    assert back_dose(ex).min() >= target
    assert ex.dose.disinfected()[BACK]
    sweep = results[2].sweep
    # Executed time is the planned time (no pauses), and the lamp was on for the dwells only.
    assert results[2].duration_s == pytest.approx(sweep.planned_time_s, abs=1e-6)
    assert results[2].lamp_on_s == pytest.approx(sweep.irradiation_time_s, abs=1e-6)
    assert results[0].lamp_on_s == 0.0
    # The temporal level's estimate (from the approach pose) is the executed plan's time.
    assert ex.sweeps.planned(BACK).planned_time_s == pytest.approx(sweep.planned_time_s, rel=1e-6)
    events = results[2].events
    assert events[0] is ExecEvent.DISINFECT and events[-1] is ExecEvent.DOSE_REACHED
    assert events.count(ExecEvent.POSITIONED) == len(sweep.viewpoints)
    summary = json.loads(json.dumps(results[2].to_json()))
    assert summary["sweep"]["viewpoints"] == len(sweep.viewpoints)
    assert summary["events"][-1] == "dose_reached"


@pytest.mark.slow
def test_physics_and_kinematic_modes_give_the_same_dose_on_the_same_plan(scene):
    kin = make(scene, mode=ExecutionMode.KINEMATIC)
    phy = make(scene, mode=ExecutionMode.PHYSICS)
    kin.run(SEQUENCE)
    phy.run(SEQUENCE)
    a, b = back_dose(kin), back_dose(phy)
    assert np.max(np.abs(a - b) / a) < 0.02
    # Physics rounds each followed piece up to whole control steps (10 ms).
    assert abs(kin.time_s - phy.time_s) < 0.2
    assert phy.dose.disinfected()[BACK]
    # The physics base tracked the plan: it ends where the kinematic one does.
    assert np.linalg.norm(kin.robot_q()[:2] - phy.robot_q()[:2]) < 0.02


def test_the_interlock_turns_the_lamp_off_while_a_bystander_is_within_the_radius(scene):
    # A person pacing along y = 2.1 m passes within 2 m of the lamp at the chair (y ~ 0.3 m).
    walker = Bystander("person_0", ((5.5, 2.1), (9.5, 2.1)), 1.0, 0.0)
    crowded = dataclasses.replace(scene, bystanders=(walker,))
    ex = Executor(crowded, ExecutorConfig(record_trace=True), surfaces_tracked=TRACKED)
    results = ex.run(SEQUENCE)
    dis = results[2]
    radius = ex.config.safety.radius_m
    assert ExecEvent.BYSTANDER_ENTERED in dis.events and ExecEvent.BYSTANDER_CLEARED in dis.events
    assert dis.paused_s > 0
    near = [row for row in ex.trace if row[2] < radius]
    assert near and not any(lamp for _, lamp, _, _ in near)
    assert any(v.rule is Rule.LAMP_OFF_NEAR_BYSTANDER for v in dis.violations)
    # Paused dwell resumes: the back still gets its dose, and the lamp time is the planned one.
    assert back_dose(ex).min() >= ex.dose.criterion.target_mj_per_cm2
    assert dis.lamp_on_s == pytest.approx(dis.sweep.irradiation_time_s, abs=1e-6)
    assert dis.duration_s == pytest.approx(dis.sweep.planned_time_s + dis.paused_s, abs=0.2)


def test_disinfect_before_navigate_is_rejected_and_nothing_is_irradiated(scene):
    ex = make(scene)
    r_on = ex.execute(Subtask(Op.UVC_ON), 0)
    r = ex.execute(Subtask(Op.DISINFECT, target=BACK), 1)
    assert r_on.accepted and not r.accepted
    (v,) = r.violations
    assert (v.rule, v.step) == (Rule.NAVIGATE_BEFORE_DISINFECT, 1)
    assert back_dose(ex).max() == 0.0 and r.duration_s == 0.0


def test_driving_with_the_lamp_on_is_a_violation_and_doses_nothing(scene):
    ex = make(scene)
    ex.execute(Subtask(Op.UVC_ON), 0)
    r = ex.execute(Subtask(Op.NAVIGATE, target=CHAIR), 1)
    assert r.state is ExecState.IDLE and r.lamp_on_s == 0.0
    assert [v.rule for v in r.violations] == [Rule.LAMP_OFF_WHILE_NAVIGATING]
    allowed = make(scene, safety=SafetyConfig(allow_lamp_while_moving=True))
    allowed.execute(Subtask(Op.UVC_ON), 0)
    assert allowed.execute(Subtask(Op.NAVIGATE, target=CHAIR), 1).violations == []


def test_an_unreachable_goal_becomes_a_path_blocked_event(scene):
    ex = make(scene)
    chair = scene.object(CHAIR).pose
    r = ex.execute(Subtask(Op.NAVIGATE, pose=(chair.x, chair.y, 0.0)), 0)
    assert r.events[-1] is ExecEvent.PATH_BLOCKED and r.state is ExecState.REPLANNING
    assert "unreachable" in r.message
    # The planner reacts with the next subtask.
    assert ex.execute(Subtask(Op.NAVIGATE, target=CHAIR), 1).state is ExecState.IDLE


def test_exceeding_the_time_budget_fails_the_episode(scene):
    ex = make(scene, time_budget_s=5.0)
    r = ex.execute(Subtask(Op.NAVIGATE, target=CHAIR), 0)
    assert r.state is ExecState.FAILED and r.events[-1] is ExecEvent.TIME_BUDGET_EXCEEDED
    assert 5.0 < r.end_time_s < 5.2


def test_nan_in_the_physics_raises_a_physics_error(scene):
    ex = make(scene, mode=ExecutionMode.PHYSICS)
    lift = int(ex.index.dof_adr[3])
    ex.data.qvel[lift] = np.nan
    # Found before the first mj_step, so MuJoCo never resets the data: the state stays.
    with pytest.raises(PhysicsError, match=rf"t = 0\.000 s: qvel\[{lift}\] \(lift_joint\) = nan"):
        ex.execute(Subtask(Op.PERCEIVE, target=CHAIR), 0)
    assert ex.fsm.state is ExecState.FAILED
    assert ex.time_s == 0.0


def test_a_nan_in_the_kinematic_state_fails_the_episode_with_a_physics_error(scene):
    ex = make(scene)
    ex.execute(SEQUENCE[0], 0)
    ex.execute(SEQUENCE[1], 1)
    t = ex.time_s
    x = int(ex.index.qpos_adr[0])
    ex.data.qpos[x] = np.nan
    with pytest.raises(
        PhysicsError, match=rf"NaN/Inf in the state at t = .*: qpos\[{x}\] \(base_x_joint\)"
    ):
        ex.execute(SEQUENCE[2], 2)
    assert ex.fsm.state is ExecState.FAILED
    assert ex.fsm.history[-1].event is ExecEvent.PHYSICS_ERROR
    assert ex.time_s == t and not back_dose(ex).any()


def test_move_events_are_checked_when_the_executor_is_made(scene):
    chair = scene.object(CHAIR).pose
    unknown = dataclasses.replace(scene, events=(MoveEvent(1.0, "nosuch_00", chair, chair),))
    with pytest.raises(UnknownNameError, match="unknown moving object 'nosuch_00'") as err:
        Executor(unknown)
    assert err.value.valid == scene.object_ids
    far = MoveEvent(1.0, CHAIR, chair, Pose2D(1e5, 1e5, 0.0))
    with pytest.raises(InvalidArgumentError, match=r"chair_00 at \(100000, 100000\) m, off the"):
        Executor(dataclasses.replace(scene, events=(far,)))
    # The room's floor decides: a pose in the corridor is on it, one in a wall is not.
    corridor = scene.room.corridor
    inside = Pose2D((corridor.xmin + corridor.xmax) / 2, (corridor.ymin + corridor.ymax) / 2)
    Executor(dataclasses.replace(scene, events=(MoveEvent(1.0, CHAIR, chair, inside),)))
    wall = Pose2D(inside.x, corridor.ymax + 0.05)
    with pytest.raises(InvalidArgumentError, match="off the room's floor"):
        Executor(dataclasses.replace(scene, events=(MoveEvent(1.0, CHAIR, chair, wall),)))


def test_kinematic_execution_is_deterministic(scene):
    a, b = make(scene), make(scene)
    for ex in (a, b):
        ex.execute(SEQUENCE[0], 0)
    assert np.array_equal(a.data.qpos, b.data.qpos) and a.time_s == b.time_s


def test_an_object_moving_during_its_disinfection_becomes_an_object_moved_event(scene):
    chair = scene.object(CHAIR)
    after = Pose2D(chair.pose.x + 0.6, chair.pose.y + 0.8, chair.pose.yaw)
    moving = dataclasses.replace(scene, events=(MoveEvent(40.0, CHAIR, chair.pose, after),))
    ex = Executor(moving, ExecutorConfig(), surfaces_tracked=TRACKED)
    results = ex.run(SEQUENCE[:3])
    dis = results[2]
    assert dis.events[-1] is ExecEvent.OBJECT_MOVED and dis.state is ExecState.REPLANNING
    assert 40.0 <= dis.end_time_s < 40.2
    assert ex.fsm.at_object is None  # the robot must navigate to it again
    # The dose received so far moved with the chair: its back patches are now near the new pose.
    centers, _ = ex.dose.patch_geometry(ex.data)
    back = centers[ex.patches.mask(BACK)]
    assert np.linalg.norm(back[:, :2].mean(axis=0) - (after.x, after.y)) < 0.4
    assert back_dose(ex).max() > 0


def test_a_lidar_scan_adds_an_object_missing_from_the_prior_map():
    scene = sample_scene(0, n_objects=12, n_bystanders=2, prior_added=1)
    (missing,) = scene.prior.added
    obj = scene.object(missing)
    ex = Executor(
        scene, ExecutorConfig(map_source=MapSource.PRIOR_AND_LIDAR), surfaces_tracked=TRACKED
    )
    feet = [(f.center_xy, f.name) for f in obj.footprints()]
    before = ex.grid.free.copy()
    # Drive next to it; the NAVIGATE scans before planning, and scans again on the way back.
    ex.execute(Subtask(Op.NAVIGATE, target=missing), 0)
    hits = ex.update_map_from_lidar()
    assert hits > 0
    newly_blocked = before & ~ex.grid.free
    cells = [ex.grid.cell_of(c) for c, _ in feet]
    assert any(newly_blocked[c] for c in cells)


def test_unknown_targets_are_rejected_with_a_logic_violation_naming_the_valid_ones(scene):
    ex = make(scene)
    r = ex.execute(Subtask(Op.NAVIGATE, target="sofa_09"), 0)
    assert not r.accepted and r.violations[0].rule is Rule.KNOWN_TARGET
    assert "chair_00" in r.violations[0].message
    ex.execute(Subtask(Op.NAVIGATE, target=CHAIR), 1)
    ex.execute(Subtask(Op.UVC_ON), 2)
    r = ex.execute(Subtask(Op.DISINFECT, target=f"{CHAIR}/cushion"), 3)
    assert not r.accepted and "chair_00/back" in r.violations[0].message
    assert r.to_json()["violations"][0]["rule"] == "known_target"


def test_planning_an_unknown_part_of_a_known_object_raises_unreachable_naming_the_surfaces(scene):
    ex = make(scene)
    with pytest.raises(UnreachableError, match="chair_00/back"):
        ex.sweeps.planned(f"{CHAIR}/cushion")
    with pytest.raises(UnreachableError, match="chair_00/back"):
        ex.sweeps.plan(f"{CHAIR}/cushion")


def test_a_bystander_pauses_driving_only_when_the_pause_scope_says_always(scene):
    walker = Bystander("person_0", ((5.5, 2.1), (9.5, 2.1)), 1.0, 0.0)
    crowded = dataclasses.replace(scene, bystanders=(walker,))
    drive = Subtask(Op.NAVIGATE, target=CHAIR)
    default = Executor(crowded, ExecutorConfig(), surfaces_tracked=TRACKED).execute(drive, 0)
    assert ExecEvent.BYSTANDER_ENTERED not in default.events and default.paused_s == 0.0
    strict = ExecutorConfig(safety=SafetyConfig(pause_scope=PauseScope.ALWAYS), max_pause_s=20.0)
    r = Executor(crowded, strict, surfaces_tracked=TRACKED).execute(drive, 0)
    assert ExecEvent.BYSTANDER_ENTERED in r.events
    assert r.paused_s > 0 or r.events[-1] is ExecEvent.TIME_BUDGET_EXCEEDED


def test_a_seat_unreachable_from_the_approach_pose_is_planned_and_swept_from_another_one():
    # A recumbent bike: from its approach pose (facing the backrest) the seat behind it is boxed
    # in; the estimate includes the short drive to another approach pose, as the DISINFECT does.
    scene = sample_scene(8, n_objects=2, n_bystanders=0)
    seat = "leg_trainer_00/seat"
    ex = Executor(scene, ExecutorConfig(), surfaces_tracked=(seat,))
    q = ex.data.qpos.copy()
    q[:6] = [*ex.approach_pose_of("leg_trainer_00"), *STOWED_ARM]
    with pytest.raises(UnreachableError, match=seat):
        ex.sweeps.plan(seat, q)
    estimate = ex.sweeps.planned(seat)
    assert 0.0 < estimate.reposition_s < estimate.planned_time_s
    assert estimate.lamp_intervals_s[0][0] > 0.0
    assert estimate.q_end[:3] == pytest.approx(q[:3], abs=1e-6)
    results = ex.run(
        [
            Subtask(Op.NAVIGATE, target="leg_trainer_00"),
            Subtask(Op.UVC_ON),
            Subtask(Op.DISINFECT, target=seat),
            Subtask(Op.UVC_OFF),
        ]
    )
    assert [r.accepted for r in results] == [True] * 4
    assert ex.fsm.violations == []
    assert results[2].duration_s == pytest.approx(estimate.planned_time_s, abs=1e-6)
    assert results[2].lamp_on_s == pytest.approx(estimate.irradiation_time_s, abs=1e-6)
    # It ends back at the approach pose, where the next surface's sweep is estimated from.
    assert ex.robot_q()[:2] == pytest.approx(q[:2], abs=1e-6)
    dose = ex.dose.dose_mj_per_cm2[ex.patches.mask(seat)]
    assert dose.min() >= ex.dose.criterion.target_mj_per_cm2


@pytest.mark.slow
def test_in_physics_mode_a_repositioned_sweep_doses_the_seat_and_returns_to_a_free_pose():
    scene = sample_scene(8, n_objects=2, n_bystanders=0)
    seat = "leg_trainer_00/seat"
    ex = Executor(scene, ExecutorConfig(mode=ExecutionMode.PHYSICS), surfaces_tracked=(seat,))
    results = ex.run(
        [
            Subtask(Op.NAVIGATE, target="leg_trainer_00"),
            Subtask(Op.UVC_ON),
            Subtask(Op.DISINFECT, target=seat),
            Subtask(Op.UVC_OFF),
        ]
    )
    assert [r.accepted for r in results] == [True] * 4
    assert ex.fsm.state is ExecState.DONE and ex.fsm.violations == []
    assert (
        ex.dose.dose_mj_per_cm2[ex.patches.mask(seat)].min() >= ex.dose.criterion.target_mj_per_cm2
    )
    pose = ex.approach_pose_of("leg_trainer_00")
    assert np.linalg.norm(ex.robot_q()[:2] - np.asarray(pose[:2])) < 0.05


@pytest.mark.slow
def test_the_planning_graphs_travel_time_is_the_time_a_navigate_takes(scene):
    from gat_sim.approach import leg_time_s
    from gat_sim.navigation import geodesic_legs

    ex = make(scene)
    ids = [CHAIR, "chair_01"]
    graph = ex.planning_graph(ids)
    times = graph.travel_time_s
    assert np.array_equal(times, times.T) and np.all(np.diag(times) == 0.0)
    nodes = [tuple(ex.robot_q()[:3]), *(graph.poses[o] for o in ids)]
    _, legs = geodesic_legs(ex.grid, nodes)
    for (i, j), path in legs.items():
        assert times[i, j] == leg_time_s(path, nodes[i][2], nodes[j][2], ex.base_limits)
        assert times[i, j] > graph.distance_m[i, j] / ex.base_limits.max_speed_m_s
    # The executor drives its own A* path from where it stands: the same time within 5 %.
    for k, oid in enumerate(ids, start=1):
        result = ex.execute(Subtask(Op.NAVIGATE, target=oid), k)
        assert result.duration_s == pytest.approx(times[k - 1, k], rel=0.05)
