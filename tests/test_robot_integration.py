"""The dose integrator, the LiDAR and the cameras on the real robot MJCF (assets/mjcf/robot)."""

import mujoco
import numpy as np
import pytest

from gat_sim.dose import DoseIntegrator, LampModel
from gat_sim.lamp import frame_from_axis
from gat_sim.patches import SurfacePatches
from gat_sim.pathogens import DoseCriterion
from gat_sim.paths import mjcf_path
from gat_sim.sensors import CameraConfig, Cameras, Lidar, LidarConfig
from gat_sim.surfaces import SemanticSurface

STANDOFF_M = 0.3
WALL_FACE_X_M = 3.0


def home_lamp_pose():
    model = mujoco.MjModel.from_xml_path(str(mjcf_path("robot/robot.xml")))
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
    mujoco.mj_forward(model, data)
    site = model.site("lamp_site").id
    return data.site_xpos[site].copy(), data.site_xmat[site].reshape(3, 3)[:, 2].copy()


@pytest.fixture(scope="module")
def robot_world():
    """The robot at its home keyframe, a panel facing the lamp at 0.3 m and a wall ahead."""
    lamp_pos, axis = home_lamp_pose()
    center = lamp_pos + STANDOFF_M * axis
    rot = frame_from_axis(axis)
    surface = SemanticSurface("panel_01/face", "face", center, -axis, rot[:, 0], 0.1, 0.1)
    spec = mujoco.MjSpec.from_file(str(mjcf_path("robot/robot.xml")))
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, rot.ravel())
    panel = spec.worldbody.add_body(name="panel_01", pos=center + 0.01 * axis, quat=quat)
    panel.add_geom(
        name="panel_01/face",
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=[0.1, 0.1, 0.01],
        group=2,  # visual: cameras render it, the LiDAR sees it and it occludes UV (SEEN_GROUPS)
    )
    wall = spec.worldbody.add_body(name="wall", pos=[WALL_FACE_X_M + 0.05, 0, 0])
    # Group 0, like the room's floor: seen by the cameras and the LiDAR, and it collides.
    wall.add_geom(name="wall/face", type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.05, 6, 3], group=0)
    model = spec.compile()
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
    mujoco.mj_forward(model, data)
    return model, data, surface


def test_the_lamp_on_the_robot_lights_a_panel_at_the_free_space_irradiance(robot_world):
    model, data, surface = robot_world
    patches = SurfacePatches.from_surfaces([surface])
    dose = DoseIntegrator.from_names(model, patches)  # lamp_site and lamp_house by name
    site = model.site("lamp_site").id
    free = LampModel().irradiance_mw_per_cm2(
        data.site_xpos[site],
        data.site_xmat[site].reshape(3, 3)[:, 2],
        patches.centers_m,
        patches.normals,
    )
    e = dose.irradiance_mw_per_cm2(data)
    np.testing.assert_allclose(e, free, rtol=1e-12)  # neither the lamp house nor the arm shadows
    assert e.max() == pytest.approx(11.2 / 9, rel=0.05)


def test_the_lidar_on_the_robot_sees_the_wall_and_never_the_robot(robot_world):
    model, data, _ = robot_world
    lidar = Lidar.from_names(model, config=LidarConfig(noise_std_m=0.0))
    scan = lidar.scan(data)
    site_x = data.site_xpos[lidar.site_id][0]
    expected = (WALL_FACE_X_M - site_x) / np.cos(lidar.elevations_rad)
    np.testing.assert_allclose(scan.ranges_m[:, 0], expected, rtol=1e-9)
    robot_root = model.body("base").id
    hit_bodies = model.geom_bodyid[scan.geom_ids[scan.valid]]
    assert not np.any(model.body_rootid[hit_bodies] == robot_root)


def test_the_three_robot_cameras_render(robot_world):
    model, data, _ = robot_world
    with Cameras(model, default=CameraConfig(32, 24)) as cams:
        for name in ("top_camera", "lamp_rgb_camera", "lamp_depth_camera"):
            assert cams.rgb(data, name).shape == (24, 32, 3)
        depth = cams.depth_m(data, "lamp_depth_camera")
    # The panel fills the lamp depth camera's view at about the stand-off distance.
    assert np.nanmin(depth) == pytest.approx(STANDOFF_M, abs=0.05)


def test_every_surface_of_a_sampled_scene_reaches_its_dwell_dose():
    """The lamp on each surface's normal at 0.3 m for the analytic dwell, in a sampled scene:
    every patch of every surface reaches Φ_target (no semantic surface lies under another part).
    """
    from gat_sim.dose import analytic_dwell, lamp_pose_along_normal
    from gat_sim.scene import reset_data, sample_scene

    scene = sample_scene(0, n_bystanders=0)
    model = scene.compile()
    data = mujoco.MjData(model)
    reset_data(model, data)
    surfaces = scene.surfaces()
    patches = SurfacePatches.from_surfaces(surfaces)
    dose = DoseIntegrator.from_names(model, patches, criterion=DoseCriterion(25.0))
    dose.track_bodies(data)  # the scene names each object's body by its id
    for surface in surfaces:
        pos, axis = lamp_pose_along_normal(surface, 0.3)
        dwell = analytic_dwell(surface, 25.0, standoff_m=0.3).dwell_s
        rot = np.tile(frame_from_axis(axis), (2, 1, 1))
        dose.integrate_lamp_poses(data, [0.0, dwell], [pos, pos], rot)
    reached = dose.dose_mj_per_cm2 >= 25.0 * (1 - 1e-9)
    for i, surface in enumerate(surfaces):
        short = ~reached & (patches.surface_index == i)
        assert not short.any(), surface.id
