"""Tests of gat_sim.ik: the lamp's inverse kinematics with mink."""

import math

import mujoco
import numpy as np
import pytest

from gat_sim.errors import InvalidArgumentError, UnreachableError
from gat_sim.ik import IKConfig, LampIK, lamp_target
from gat_sim.paths import mjcf_path
from gat_sim.robot import STOWED_ARM
from gat_sim.scene import sample_scene

BOX = mujoco.mjtGeom.mjGEOM_BOX


def chair_scene(slab: bool = False) -> mujoco.MjModel:
    """The robot, a floor, a wall at x = 3.5 m and a chair-like block at x = 2 m (with a slab
    hanging 0.3 m above its seat when ``slab``)."""
    spec = mujoco.MjSpec.from_file(str(mjcf_path("robot/robot.xml")))
    world = spec.worldbody
    world.add_geom(name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[5, 5, 0.1], group=3)
    world.add_geom(name="wall", type=BOX, size=[0.05, 3, 1.4], pos=[3.5, 0, 1.4], group=3)
    chair = world.add_body(name="chair_01", pos=[2.0, 0, 0])
    chair.add_geom(
        name="chair_01/seat", type=BOX, size=[0.22, 0.22, 0.02], pos=[0, 0, 0.45], group=3
    )
    chair.add_geom(
        name="chair_01/back", type=BOX, size=[0.02, 0.22, 0.2], pos=[0.2, 0, 0.7], group=3
    )
    chair.add_geom(name="chair_01/legs", type=BOX, size=[0.2, 0.2, 0.21], pos=[0, 0, 0.21], group=3)
    if slab:
        world.add_geom(name="slab", type=BOX, size=[0.4, 0.4, 0.02], pos=[2.0, 0, 0.77], group=3)
    return spec.compile()


@pytest.fixture(scope="module")
def ik() -> LampIK:
    return LampIK(chair_scene())


def start_qpos(model: mujoco.MjModel, x: float = 0.9) -> np.ndarray:
    q = model.qpos0.copy()
    q[:6] = [x, 0.0, 0.0, *STOWED_ARM]
    return q


def axis_angle_deg(a: np.ndarray, b: np.ndarray) -> float:
    return math.degrees(
        math.acos(float(np.clip(a @ b / np.linalg.norm(a) / np.linalg.norm(b), -1, 1)))
    )


@pytest.mark.parametrize(
    ("point", "normal"),
    [
        ([2.18, 0.0, 0.70], [-1.0, 0.0, 0.0]),  # chair back, facing the robot
        ([2.18, 0.15, 0.85], [-1.0, 0.0, 0.0]),  # its upper corner
        ([2.0, 0.0, 0.47], [0.0, 0.0, 1.0]),  # seat
        ([1.9, -0.15, 0.47], [0.0, 0.0, 1.0]),  # seat corner
        ([2.18, 0.0, 0.60], [-0.8, 0.0, 0.6]),  # a tilted normal
    ],
)
def test_ik_places_the_lamp_within_1_cm_and_2_degrees_without_collision(ik, point, normal):
    q = start_qpos(ik.model)
    position, axis = lamp_target(point, normal, 0.2)
    sol = ik.solve(q, position, axis)
    full = q.copy()
    full[:6] = sol.q
    reached, reached_axis = ik.lamp_pose(full)  # independent forward kinematics
    assert np.linalg.norm(reached - position) <= 0.01
    assert axis_angle_deg(reached_axis, axis) <= 2.0
    assert ik.contacts(full) == []
    assert ik.clearance_m(full, 0.05) >= ik.config.clearance_m  # not grazing anything
    lo, hi = ik.index.joint_range[:, 0], ik.index.joint_range[:, 1]
    assert np.all(sol.q >= lo - 1e-9) and np.all(sol.q <= hi + 1e-9)
    # The optical axis points at the surface: the surface point lies on it, 0.2 m ahead.
    assert np.linalg.norm(reached + 0.2 * reached_axis - np.asarray(point)) <= 0.011


def test_out_of_reach_targets_are_reported_with_their_errors(ik):
    q = start_qpos(ik.model)
    position, axis = lamp_target([2.0, 0.0, 3.2], [0.0, 0.0, 1.0], 0.2)
    with pytest.raises(UnreachableError, match=r"ceiling_spot.*position error"):
        ik.solve(q, position, axis, name="ceiling_spot")


def test_a_lamp_pose_blocked_by_an_obstacle_is_unreachable_because_of_collision():
    blocked = LampIK(chair_scene(slab=True))
    q = start_qpos(blocked.model)
    # 0.2 m above the seat the 0.18 m deep lamp house would cross the slab at 0.75-0.79 m.
    position, axis = lamp_target([2.0, 0.0, 0.47], [0.0, 0.0, 1.0], 0.2)
    with pytest.raises(UnreachableError, match=r"seat_center.*(collide|collision)"):
        blocked.solve(q, position, axis, name="seat_center")
    # Without the slab the same target is reached.
    assert LampIK(chair_scene()).solve(q, position, axis).position_error_m <= 0.01


def test_a_pose_outside_the_joint_ranges_is_unreachable():
    ik = LampIK(chair_scene())
    q = start_qpos(ik.model)
    # Pointing straight up from under the seat needs the wrist beyond its range.
    position, axis = lamp_target([2.0, 0.0, 0.43], [0.0, 0.0, -1.0], 0.1)
    with pytest.raises(UnreachableError, match="position error"):
        ik.solve(q, position, axis, name="under_seat")


def test_with_the_base_frozen_only_the_arm_moves(ik):
    q = start_qpos(ik.model, x=1.2)
    q[3:6] = [0.3, 0.2, -0.2]
    # A pose reachable from x = 1.2 by the arm alone, in the arm's plane.
    full = q.copy()
    full[3:6] = [0.35, 0.1, -0.1]
    position, axis = ik.lamp_pose(full)
    sol = ik.solve(q, position, axis, freeze_base=True)
    assert sol.q[:3] == pytest.approx(q[:3], abs=1e-9)
    assert sol.position_error_m <= 0.01 and sol.angle_error_deg <= 2.0


def test_bad_targets_and_settings_are_refused():
    with pytest.raises(InvalidArgumentError, match="normal"):
        lamp_target([0, 0, 0], [0, 0, 0], 0.2)
    with pytest.raises(InvalidArgumentError, match="standoff"):
        lamp_target([0, 0, 0], [0, 0, 1], -0.1)
    with pytest.raises(InvalidArgumentError):
        IKConfig(position_tol_m=0.0)
    with pytest.raises(InvalidArgumentError, match="shoulder_samples must be >= 2, got 1"):
        IKConfig(shoulder_samples=1)
    with pytest.raises(InvalidArgumentError, match="max_iterations must be >= 0, got -1"):
        IKConfig(max_iterations=-1)


@pytest.mark.slow
def test_every_surface_of_a_sampled_scene_is_reached_or_reported_unreachable():
    scene = sample_scene(3, n_objects=10, n_bystanders=0)
    model = scene.compile()
    ik = LampIK(model)
    q0 = model.qpos0.copy()
    reached = 0
    for surface in scene.surfaces():
        position, axis = lamp_target(surface.center, surface.normal, 0.2)
        q = q0.copy()
        # Start 1.2 m out along the (horizontal) normal, or beside a horizontal surface.
        n_h = surface.normal[:2]
        out = n_h / np.linalg.norm(n_h) if np.linalg.norm(n_h) > 0.2 else np.array([1.0, 0.0])
        q[:6] = [*(surface.center[:2] + 1.2 * out), 0.0, *STOWED_ARM]
        try:
            sol = ik.solve(q, position, axis, name=surface.id)
        except UnreachableError as err:
            assert surface.id in str(err)
            continue
        full = q.copy()
        full[:6] = sol.q
        p, a = ik.lamp_pose(full)
        assert np.linalg.norm(p - position) <= 0.01
        assert axis_angle_deg(a, axis) <= 2.0
        assert ik.contacts(full) == []
        reached += 1
    assert reached >= len(scene.surfaces()) // 2
