import math

import mujoco
import numpy as np
import pytest

from gat_sim.errors import ModelError, UnknownNameError
from gat_sim.paths import MJCF_DIR, mjcf_path
from gat_sim.robot import (
    ACTUATORS,
    CAMERAS,
    HOME_ARM,
    JOINTS,
    LIDAR,
    LIMITS,
    RGB_FOVY_DEG,
    TRAVEL_LIFT_MAX_M,
    RobotIndex,
    fovy_deg_from_sensor,
)

# Every MJCF file shipped (robot.xml, scene.xml and whatever is added later).
ROBOT_FILES = sorted(str(p.relative_to(MJCF_DIR)) for p in MJCF_DIR.rglob("*.xml"))


@pytest.fixture(scope="module")
def model() -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_path(str(mjcf_path("robot/scene.xml")))


def _home(model: mujoco.MjModel) -> mujoco.MjData:
    data = mujoco.MjData(model)
    if model.nkey:
        mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
    mujoco.mj_forward(model, data)
    return data


@pytest.mark.parametrize("relative", ROBOT_FILES)
def test_every_mjcf_file_compiles_and_simulates_one_second_without_warnings(relative):
    m = mujoco.MjModel.from_xml_path(str(mjcf_path(relative)))
    d = _home(m)
    for _ in range(round(1.0 / m.opt.timestep)):
        mujoco.mj_step(m, d)
    assert all(w.number == 0 for w in d.warning)
    assert np.all(np.isfinite(d.qpos))


def test_every_model_element_is_named(model):
    kinds = {
        mujoco.mjtObj.mjOBJ_BODY: model.nbody,
        mujoco.mjtObj.mjOBJ_JOINT: model.njnt,
        mujoco.mjtObj.mjOBJ_GEOM: model.ngeom,
        mujoco.mjtObj.mjOBJ_SITE: model.nsite,
        mujoco.mjtObj.mjOBJ_CAMERA: model.ncam,
        mujoco.mjtObj.mjOBJ_ACTUATOR: model.nu,
        mujoco.mjtObj.mjOBJ_LIGHT: model.nlight,
        mujoco.mjtObj.mjOBJ_MATERIAL: model.nmat,
        mujoco.mjtObj.mjOBJ_KEY: model.nkey,
    }
    for kind, count in kinds.items():
        start = 1 if kind == mujoco.mjtObj.mjOBJ_BODY else 0  # body 0 is the world
        for i in range(start, count):
            assert mujoco.mj_id2name(model, kind, i), f"unnamed {kind.name} #{i}"


def test_the_index_resolves_the_names_everyone_relies_on(model):
    index = RobotIndex.from_model(model)
    assert [model.joint(int(j)).name for j in index.joint_ids] == list(JOINTS)
    assert [model.actuator(int(a)).name for a in index.actuator_ids] == list(ACTUATORS)
    assert set(index.site) == {"base_site", "lidar_site", "lamp_site"}
    assert set(index.camera) == {"top_camera", "lamp_rgb_camera", "lamp_depth_camera"}
    assert model.body(index.lamp_house_body_id).name == "lamp_house"
    assert {model.geom(int(g)).name for g in index.lamp_geom_ids} == {
        "lamp_housing_visual",
        "lamp_emitter_visual",
        "lamp_housing_collision",
    }
    assert index.range_of("lift_joint") == pytest.approx((0.0, 1.3))
    assert index.range_of("base_x_joint") == (-math.inf, math.inf)
    with pytest.raises(UnknownNameError, match="valid: base_x_joint"):
        index.range_of("elbow_joint")


def test_the_index_refuses_a_model_that_is_not_the_robot():
    m = mujoco.MjModel.from_xml_string("<mujoco><worldbody><body name='b'/></worldbody></mujoco>")
    with pytest.raises(ModelError, match="unknown joint 'base_x_joint'"):
        RobotIndex.from_model(m)


def test_geom_groups_follow_the_visual_and_collision_convention(model):
    index = RobotIndex.from_model(model)
    for g in index.robot_geom_ids:
        name = model.geom(int(g)).name
        if name.endswith("_visual"):
            assert model.geom_group[g] == 2 and model.geom_contype[g] == 0
            assert model.geom_conaffinity[g] == 0
        else:
            assert name.endswith("_collision")
            assert model.geom_group[g] == 3 and model.geom_contype[g] == 1


def test_base_velocity_commands_act_in_the_base_frame_after_a_yaw(model):
    index = RobotIndex.from_model(model)
    d = _home(model)
    d.qpos[index.base_qpos_adr[2]] = math.pi / 2  # base facing world +y
    mujoco.mj_forward(model, d)
    d.ctrl[index.actuator_ids[0]] = 0.5  # base_x: forward
    for _ in range(500):
        mujoco.mj_step(model, d)
    v = d.qvel[index.base_dof_adr]
    assert v[0] == pytest.approx(0.0, abs=1e-3)
    assert v[1] == pytest.approx(0.5, abs=1e-3)
    x, y, yaw = index.base_pose(d)
    assert y > 0.4 and abs(x) < 1e-3 and yaw == pytest.approx(math.pi / 2, abs=1e-4)


def test_base_yaw_command_turns_the_base_at_the_commanded_rate(model):
    index = RobotIndex.from_model(model)
    d = _home(model)
    d.ctrl[index.actuator_ids[2]] = 1.0
    for _ in range(500):
        mujoco.mj_step(model, d)
    assert d.qvel[index.base_dof_adr[2]] == pytest.approx(1.0, abs=1e-2)


@pytest.mark.parametrize("end", [0, 1])
@pytest.mark.parametrize("joint", [3, 4, 5])
def test_each_arm_joint_reaches_the_ends_of_its_range_without_leaving_it(model, joint, end):
    index = RobotIndex.from_model(model)
    d = _home(model)
    arm_act = index.arm_actuator_ids
    # Start from lift 1.0 m with the arm level (stowed for the lift itself), then drive one joint.
    start = np.array([1.0, 0.0, 0.0]) if joint != 3 else np.array([0.1, 1.45, -1.45])
    d.qpos[index.arm_qpos_adr] = start
    d.ctrl[arm_act] = start
    target = start.copy()
    target[joint - 3] = index.ctrl_range[arm_act[joint - 3], end]
    lo, hi = index.joint_range[3:, 0], index.joint_range[3:, 1]
    # Ramp the set point at the joint's velocity limit, as the motion layer does.
    vmax = np.array([LIMITS.arm_velocity[j] for j in JOINTS[3:]])
    duration = float(np.max(np.abs(target - start) / vmax)) + 0.5
    for step in range(int(duration / model.opt.timestep)):
        t = step * model.opt.timestep
        d.ctrl[arm_act] = start + np.clip(target - start, -vmax * t, vmax * t)
        mujoco.mj_step(model, d)
        q = d.qpos[index.arm_qpos_adr]
        assert np.all(q >= lo - 1e-3) and np.all(q <= hi + 1e-3)
    np.testing.assert_allclose(d.qpos[index.arm_qpos_adr], target, atol=0.01)
    assert all(w.number == 0 for w in d.warning)
    assert d.ncon == 0


def _lamp_down_pose(model, d, index, surface_z, standoff):
    """Search lift and shoulder for the lamp pointing down ``standoff`` above ``surface_z``."""
    best = None
    for shoulder in np.linspace(-1.4, 1.5, 59):
        wrist = -math.pi / 2 - shoulder
        lo, hi = index.range_of("wrist_joint")
        if not lo <= wrist <= hi:
            continue
        d.qpos[index.arm_qpos_adr] = (0.0, shoulder, wrist)
        mujoco.mj_kinematics(model, d)
        lift = surface_z + standoff - d.site_xpos[index.site["lamp_site"]][2]
        lift_lo, lift_hi = index.range_of("lift_joint")
        if lift_lo <= lift <= lift_hi:
            d.qpos[index.arm_qpos_adr] = (lift, shoulder, wrist)
            mujoco.mj_kinematics(model, d)
            reach = float(np.hypot(*d.site_xpos[index.site["lamp_site"]][:2]))
            if best is None or reach > best[0]:
                best = (reach, d.site_xmat[index.site["lamp_site"]].reshape(3, 3)[:, 2].copy())
    return best


@pytest.mark.parametrize("surface_z", [0.3, 0.46, 0.75, 1.05, 1.6])
def test_the_lamp_can_point_down_at_surfaces_from_0_3_to_1_6_m_beyond_the_footprint(
    model, surface_z
):
    index = RobotIndex.from_model(model)
    d = _home(model)
    best = _lamp_down_pose(model, d, index, surface_z, standoff=0.25)
    assert best is not None
    reach, axis = best
    np.testing.assert_allclose(axis, [0, 0, -1], atol=1e-6)
    assert reach > LIMITS.footprint_radius_m + 0.2


@pytest.mark.parametrize("height", [0.55, 0.9, 1.6])
def test_the_lamp_can_point_horizontally_at_vertical_surfaces(model, height):
    index = RobotIndex.from_model(model)
    d = _home(model)
    lift = height - 0.4
    d.qpos[index.arm_qpos_adr] = (lift, 0.0, 0.0)
    mujoco.mj_kinematics(model, d)
    site = index.site["lamp_site"]
    assert d.site_xpos[site][2] == pytest.approx(height)
    np.testing.assert_allclose(d.site_xmat[site].reshape(3, 3)[:, 2], [1, 0, 0], atol=1e-9)


def test_home_pose_keeps_the_whole_robot_inside_its_footprint_radius(model):
    index = RobotIndex.from_model(model)
    d = _home(model)
    signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
    for g in index.robot_geom_ids:
        center, half = model.geom_aabb[g, :3], model.geom_aabb[g, 3:]
        corners = d.geom_xpos[g] + (center + signs * half) @ d.geom_xmat[g].reshape(3, 3).T
        radius = np.hypot(corners[:, 0], corners[:, 1]).max()
        upright = abs(d.geom_xmat[g].reshape(3, 3)[2, 2]) > 0.999
        if model.geom_type[g] == mujoco.mjtGeom.mjGEOM_CYLINDER and upright:
            radius = np.hypot(*d.geom_xpos[g][:2]) + model.geom_size[g, 0]  # a box AABB overstates
        assert radius <= LIMITS.footprint_radius_m + 0.02, model.geom(int(g)).name
    assert d.ncon == 0


def test_the_folded_arm_at_the_travel_lift_stays_inside_the_footprint_and_below_the_mast(model):
    index = RobotIndex.from_model(model)
    lift = model.joint("lift_joint")
    d = _home(model)

    def top_and_radius(lift_m: float) -> tuple[float, float]:
        d.qpos[lift.qposadr[0]] = lift_m
        mujoco.mj_kinematics(model, d)
        arm = [g for g in index.robot_geom_ids if model.geom_bodyid[g] != index.body["base"]]
        top = max(d.geom_xpos[g][2] + model.geom_rbound[g] for g in arm)
        radius = max(np.hypot(*d.geom_xpos[g][:2]) for g in arm)
        return float(top), float(radius)

    top, radius = top_and_radius(TRAVEL_LIFT_MAX_M)
    assert top <= LIMITS.height_m
    assert radius <= LIMITS.footprint_radius_m
    # The cap is the highest such lift to 0.05 m: a little higher, the arm rises over the mast.
    assert top_and_radius(TRAVEL_LIFT_MAX_M + 0.05)[0] > LIMITS.height_m


def test_the_rgb_field_of_view_follows_from_sensor_height_and_focal_length():
    # 1080 rows of 3.0 um on a 2.7 mm lens: 2 atan(1.62 / 2.7) = 61.93 deg.
    assert fovy_deg_from_sensor(3.24e-3, 2.7e-3) == pytest.approx(61.9275, abs=1e-3)
    assert RGB_FOVY_DEG == pytest.approx(61.9275, abs=1e-3)


def test_model_cameras_match_their_specs(model):
    for spec in CAMERAS:
        assert model.camera(spec.name).fovy[0] == pytest.approx(spec.fovy_deg, abs=0.01)
    depth = next(c for c in CAMERAS if c.kind == "depth")
    assert (depth.width, depth.height, depth.fovx_deg, depth.fovy_deg) == (224, 172, 56.0, 44.0)
    assert LIDAR.channels == len(LIDAR.elevation_deg) == 16
    assert LIDAR.elevation_deg[0] == -15 and LIDAR.elevation_deg[-1] == 15


def test_lamp_cameras_look_along_the_lamp_optical_axis(model):
    d = _home(model)
    axis = d.site("lamp_site").xmat.reshape(3, 3)[:, 2]
    for name in ("lamp_rgb_camera", "lamp_depth_camera"):
        view = -d.camera(name).xmat.reshape(3, 3)[:, 2]  # MuJoCo cameras look along -z
        np.testing.assert_allclose(view, axis, atol=1e-9)


def test_cameras_render_rgb_and_depth_headless(model):
    d = _home(model)
    with mujoco.Renderer(model, 43, 56) as renderer:
        renderer.update_scene(d, "lamp_depth_camera")
        renderer.enable_depth_rendering()
        depth = renderer.render()
        renderer.disable_depth_rendering()
        renderer.update_scene(d, "top_camera")
        rgb = renderer.render()
    assert rgb.shape == (43, 56, 3) and rgb.std() > 1.0
    assert depth.shape == (43, 56) and np.all(np.isfinite(depth))
    # The lamp looks level over an empty floor: the lower rows see the floor a few metres away.
    assert 0.5 < float(np.median(depth[-5:])) < 20.0


def test_lidar_rays_see_the_world_once_the_base_body_is_excluded(model):
    index = RobotIndex.from_model(model)
    d = _home(model)
    origin = d.site_xpos[index.site["lidar_site"]].copy()
    down = np.array([math.cos(math.radians(-15)), 0.0, math.sin(math.radians(-15))])
    groups = np.array([1, 0, 0, 1, 0, 0], dtype=np.uint8)  # floor (0) and collision geoms (3)
    geom = np.array([-1], dtype=np.int32)
    own = mujoco.mj_ray(model, d, origin, down, groups, 1, -1, geom)
    assert own == pytest.approx(0.0515 / math.cos(math.radians(15)), abs=1e-4)  # own housing
    dist = mujoco.mj_ray(model, d, origin, down, groups, 1, index.lidar_exclude_body_id, geom)
    assert model.geom(int(geom[0])).name == "floor"
    assert dist == pytest.approx(origin[2] / math.sin(math.radians(15)), rel=1e-6)


def test_the_base_stops_at_a_wall_without_warnings():
    xml = mjcf_path("robot/robot.xml").read_text()
    spec = mujoco.MjSpec.from_string(xml)
    spec.worldbody.add_geom(
        name="wall",
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=[0.05, 2, 1],
        pos=[1.0, 0, 1],
        contype=2,
        conaffinity=1,
    )
    m = spec.compile()
    d = _home(m)
    d.ctrl[RobotIndex.from_model(m).actuator_ids[0]] = 0.5
    for _ in range(2000):
        mujoco.mj_step(m, d)
    assert 0.6 < d.qpos[0] < 0.66  # chassis radius 0.30 against the wall face at 0.95
    assert abs(d.qvel[0]) < 1e-2 and d.ncon > 0
    assert all(w.number == 0 for w in d.warning)


def test_limits_are_read_only_data_ordered_like_the_arm_joints():
    np.testing.assert_allclose(LIMITS.arm_array("velocity"), [0.15, 1.0, 1.5])
    with pytest.raises(TypeError):
        LIMITS.arm_velocity["lift_joint"] = 9.0  # type: ignore[index]
    with pytest.raises(UnknownNameError, match="valid: velocity, accel, jerk"):
        LIMITS.arm_array("snap")


def test_the_home_keyframe_matches_the_stowed_arm_constant(model):
    key = model.key("home")
    np.testing.assert_allclose(key.qpos[3:], list(HOME_ARM.values()))
    np.testing.assert_allclose(key.ctrl[3:], list(HOME_ARM.values()))
