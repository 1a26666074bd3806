"""Tests of gat_sim.sweep: viewpoints, dwells and the robot trajectory of one surface."""

import math

import mujoco
import numpy as np
import pytest

from gat_sim.approach import object_approach_pose
from gat_sim.dwell import analytic_dwell
from gat_sim.errors import InvalidArgumentError, UnreachableError
from gat_sim.ik import LampIK
from gat_sim.navigation import OccupancyGrid
from gat_sim.pathogens import DoseCriterion
from gat_sim.robot import LIMITS, STOWED_ARM, robot_joint_limits
from gat_sim.scene import sample_scene
from gat_sim.surfaces import SemanticSurface
from gat_sim.sweep import SweepConfig, plan_sweep, robot_move
from gat_sim.sweep_candidates import ranked_candidates, viewpoint_candidates

TOL = 1e-6


@pytest.fixture(scope="module")
def setup():
    scene = sample_scene(0, n_objects=12, n_bystanders=0)
    model = scene.compile()
    ik = LampIK(model)
    b = scene.room.bounds
    grid = OccupancyGrid.from_footprints(
        scene.footprints(),
        (b.xmin, b.ymin, b.xmax, b.ymax),
        LIMITS.footprint_radius_m,
    )
    chair = [s for s in scene.surfaces() if s.object_id == "chair_00"]
    pose = object_approach_pose(grid, chair, 0.2, reach_m=0.9)
    q = model.qpos0.copy()
    q[:6] = [*pose, *STOWED_ARM]
    return scene, ik, q


def free_space_dose(surface, plan, dwells_s):
    """Each patch's free-space dose [mJ/cm²] from the plan's viewpoints held for ``dwells_s``."""
    return sum(
        analytic_dwell(
            surface, plan.target_mj_per_cm2, viewpoints=[(vp.lamp_position, vp.lamp_axis)]
        ).patch_irradiance_mw_per_cm2
        * d
        for vp, d in zip(plan.viewpoints, dwells_s, strict=True)
    )


def test_the_sweep_of_a_chair_back_doses_every_patch_by_the_analytic_model(setup):
    scene, ik, q = setup
    back = scene.surface("chair_00/back")
    plan = plan_sweep(ik, q, back)
    dwells = [vp.dwell_s for vp in plan.viewpoints]
    assert dwells == pytest.approx([d * 1.02 for d in plan.analytic_dwells_s])
    dose = free_space_dose(back, plan, plan.analytic_dwells_s)
    assert dose.min() == pytest.approx(plan.target_mj_per_cm2, rel=1e-9)  # no dwell too long
    vps = [(vp.lamp_position, vp.lamp_axis) for vp in plan.viewpoints]
    uniform = analytic_dwell(back, plan.target_mj_per_cm2, viewpoints=vps)
    assert sum(plan.analytic_dwells_s) <= uniform.total_s * (1 + 1e-9)
    for vp in plan.viewpoints:
        full = q.copy()
        full[:6] = vp.q
        p, a = ik.lamp_pose(full)
        assert np.linalg.norm(p - vp.lamp_position) <= 0.01
        assert np.degrees(np.arccos(np.clip(a @ vp.lamp_axis, -1, 1))) <= 2.0
    assert plan.irradiation_time_s == pytest.approx(sum(dwells))
    assert plan.planned_time_s == pytest.approx(plan.trajectory.duration_s)
    assert plan.planned_time_s > plan.irradiation_time_s
    assert plan.q_end[3:] == pytest.approx(STOWED_ARM)


def test_the_sweep_trajectory_holds_still_while_lit_and_respects_the_limits(setup):
    scene, ik, q = setup
    plan = plan_sweep(ik, q, scene.surface("chair_00/back"))
    base, arm = robot_joint_limits(ik.index.joint_range)
    t = np.linspace(0.0, plan.planned_time_s, 3000)
    p, v, _ = plan.trajectory.sample_many(t)
    lit = np.array([plan.lamp_on_at(x) for x in t])
    assert lit.any() and np.allclose(v[lit], 0.0)
    assert np.linalg.norm(v[:, :2], axis=1).max() <= base.max_speed_m_s + TOL
    assert np.all(np.abs(v[:, 3:]) <= np.asarray(arm.max_velocity) + TOL)
    assert np.all(p[:, 3:] >= np.asarray(arm.lower) - TOL)
    assert np.all(p[:, 3:] <= np.asarray(arm.upper) + TOL)
    for x in t[::30]:
        full = q.copy()
        full[:6] = plan.trajectory.sample(x)[0]
        assert ik.contacts(full) == []


def test_an_imposed_total_dwell_replaces_the_analytic_one(setup):
    scene, ik, q = setup
    plan = plan_sweep(ik, q, scene.surface("chair_00/back"), total_dwell_s=12.0)
    assert plan.irradiation_time_s == pytest.approx(12.0)


def test_a_robot_move_is_a_straight_line_within_the_planar_speed_limit():
    model = mujoco.MjModel.from_xml_string("<mujoco/>")
    del model
    base, arm = robot_joint_limits(
        np.array([[-np.inf, np.inf]] * 3 + [[0, 1.25], [-1.4, 1.45], [-2.4, 1.6]])
    )
    q0 = np.array([0.0, 0.0, 0.0, 0.1, 1.3, -1.3])
    q1 = np.array([0.6, 0.6, 0.5, 0.5, 0.2, -0.4])
    move = robot_move(q0, q1, base, arm)
    t = np.linspace(0, move.duration_s, 500)
    p, v, _ = move.sample_many(t)
    s = (p - q0) / (q1 - q0)
    assert np.allclose(s, s[:, :1], atol=1e-6)  # phase synchronised: one path parameter
    assert np.linalg.norm(v[:, :2], axis=1).max() <= base.max_speed_m_s + TOL


def test_a_surface_out_of_reach_is_reported_by_name(setup):
    _, ik, q = setup
    ceiling = SemanticSurface(
        "lamp_00/shade",
        "shade",
        np.array([q[0] + 0.8, q[1], 2.9]),
        np.array([0, 0, 1.0]),
        np.array([1.0, 0, 0]),
        0.1,
        0.1,
    )
    with pytest.raises(UnreachableError, match="lamp_00/shade"):
        plan_sweep(ik, q, ceiling, SweepConfig(max_candidates=3))


@pytest.fixture(scope="module")
def rack_scene():
    # A room with one four-shelf rack (shelves 0.35 m apart, 0.33 m clear between them).
    scene = sample_scene(0, n_objects=1, n_bystanders=0)
    assert [o.id for o in scene.objects] == ["rack_00"]
    return scene


def test_a_lower_rack_shelf_is_unreachable_with_the_lamp_on_the_normal(rack_scene):
    from gat_sim.executor import Executor, ExecutorConfig

    ex = Executor(rack_scene, ExecutorConfig(sweep=SweepConfig(tilts_deg=(0.0,))))
    with pytest.raises(UnreachableError, match="rack_00/shelf_0"):
        ex.sweeps.planned("rack_00/shelf_0")


def test_a_lower_rack_shelf_is_swept_with_a_tilted_lamp_to_the_target_dose_everywhere(rack_scene):
    from gat_sim.executor import ExecutionMode, Executor, ExecutorConfig
    from gat_sim.fsm import ExecState
    from gat_sim.tasks import Op, Subtask

    shelf = "rack_00/shelf_0"
    ex = Executor(
        rack_scene, ExecutorConfig(mode=ExecutionMode.KINEMATIC), surfaces_tracked=(shelf,)
    )
    plan = ex.sweeps.planned(shelf)
    surface = rack_scene.surface(shelf)
    assert plan.tilt_deg > 10.0
    for vp in plan.viewpoints:
        angle = np.degrees(np.arccos(np.clip(-vp.lamp_axis @ surface.normal, -1, 1)))
        assert angle == pytest.approx(plan.tilt_deg, abs=1e-6)
        # The lamp is between this shelf and the one above.
        assert surface.center[2] < vp.lamp_position[2] < surface.center[2] + 0.33
    # The dwells are the lamp model's at the tilted poses: every patch gets Φ_target.
    dose = free_space_dose(surface, plan, plan.analytic_dwells_s)
    assert dose.min() == pytest.approx(plan.target_mj_per_cm2, rel=1e-9)
    results = ex.run(
        [
            Subtask(Op.NAVIGATE, target="rack_00"),
            Subtask(Op.UVC_ON),
            Subtask(Op.DISINFECT, target=shelf),
            Subtask(Op.UVC_OFF),
        ]
    )
    assert [r.accepted for r in results] == [True] * 4
    assert ex.fsm.state is ExecState.DONE and ex.fsm.violations == []
    # The executor's dose integrator (with occlusion by the rack) agrees.
    dose = ex.dose.dose_mj_per_cm2[ex.patches.mask(shelf)]
    assert dose.min() >= ex.dose.criterion.target_mj_per_cm2
    assert ex.dose.disinfected()[shelf]
    assert results[2].sweep.tilt_deg == pytest.approx(plan.tilt_deg)


def test_tilted_lamps_lean_toward_the_robot_and_above_a_vertical_surface():
    from gat_sim.sweep_candidates import tilt_directions

    shelf = SemanticSurface(
        "rack_00/shelf_0", "shelf_0", [0, 0, 0.3], [0, 0, 1], [1, 0, 0], 0.2, 0.4
    )
    dirs = tilt_directions(shelf, [1.2, 0.1])
    assert len(dirs) == 1 and dirs[0] == pytest.approx([1, 0, 0])
    # Diagonal: both axes within ~70° of the way to the robot, nearest first.
    dirs = tilt_directions(shelf, [1.0, -0.9])
    assert [tuple(np.round(d, 6)) for d in dirs] == [(1, 0, 0), (0, -1, 0)]
    back = SemanticSurface("chair_00/back", "back", [0, 0, 0.8], [1, 0, 0], [0, 1, 0], 0.2, 0.25)
    dirs = tilt_directions(back, [1.0, 0.0])
    assert len(dirs) == 1 and dirs[0] == pytest.approx([0, 0, 1])


def test_a_tilt_out_of_range_is_rejected_by_name():
    with pytest.raises(InvalidArgumentError, match="tilts_deg"):
        SweepConfig(tilts_deg=(0.0, 80.0))
    with pytest.raises(InvalidArgumentError, match="tilts_deg"):
        SweepConfig(tilts_deg=())


def test_ranked_candidates_solve_lazily_and_come_in_the_order_of_their_exact_estimates():
    top = SemanticSurface("table_00/top", "top", [0, 0, 0.75], [0, 0, 1], [1, 0, 0], 0.6, 0.4)
    cfg, crit = SweepConfig(dwell_allocation="optimal"), DoseCriterion()

    def groups():
        return [
            viewpoint_candidates(top, cfg, crit),
            viewpoint_candidates(top, cfg, crit, tilt_deg=35.0, tilt_toward=[1, 0, 0]),
        ]

    lazy = groups()
    first = next(ranked_candidates(lazy, cfg.max_candidates))
    solved = sum(c.solved for g in lazy for c in g)
    assert solved < sum(len(g) for g in lazy) // 2  # the best one needed few solves
    eager = groups()
    every = sorted(
        (c.estimate_s, gi, ci)
        for gi, g in enumerate(eager)
        for ci, c in enumerate(g)
        if math.isfinite(c.estimate_s)  # a grid that leaves a patch dark is never ranked
    )
    order = [(gi, ci) for _, gi, ci in every]
    index = {id(c): (gi, ci) for gi, g in enumerate(lazy) for ci, c in enumerate(g)}
    got = [index[id(c)] for c in ranked_candidates(lazy, 10**6)]
    assert got == order and got[0] == index[id(first)]
    # The uniform rule holds one dwell everywhere and is never shorter.
    uniform = SweepConfig(dwell_allocation="uniform")
    best_uniform = next(ranked_candidates([viewpoint_candidates(top, uniform, crit)], 1))
    assert len(set(best_uniform.allocation().dwells_s)) == 1
    assert best_uniform.estimate_s > first.estimate_s


def test_an_unknown_dwell_allocation_is_refused_with_the_valid_ones():
    with pytest.raises(InvalidArgumentError, match=r"uniform.*optimal.*'fair'"):
        SweepConfig(dwell_allocation="fair")  # type: ignore[arg-type]
