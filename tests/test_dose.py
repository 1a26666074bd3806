import math

import mujoco
import numpy as np
import pytest

from gat_sim.dose import DoseConfig, DoseIntegrator, LampModel, analytic_dwell
from gat_sim.errors import InvalidArgumentError, UnknownNameError
from gat_sim.lamp import frame_from_axis
from gat_sim.patches import SurfacePatches
from gat_sim.pathogens import DoseCriterion
from gat_sim.surfaces import SemanticSurface

# A table top (surface at z = 0, normal +z) under a lamp house on a mocap body at 0.3 m pointing
# down, a blocker parked far away, and a lamp on a slide joint for the kinematic qpos mode.
XML = """
<mujoco>
  <option timestep="0.01"/>
  <worldbody>
    <body name="lamp_house" mocap="true" pos="0 0 0.3">
      <geom name="lamp_shell" type="cylinder" size="0.05 0.03" pos="0 0 0.02" group="2"/>
      <site name="lamp_site" zaxis="0 0 -1"/>
    </body>
    <body name="table_01">
      <geom name="table_01/top" type="box" size="0.3 0.2 0.02" pos="0 0 -0.02" group="3"/>
      <geom name="table_01/top_visual" type="box" size="0.3 0.2 0.02" pos="0 0 -0.02" group="2"
            contype="0" conaffinity="0"/>
    </body>
    <body name="person_0" mocap="true" pos="5 5 5">
      <geom name="person_0/body" type="box" size="0.06 0.06 0.005" group="2"/>
    </body>
    <body name="rail" pos="0 0 0.3">
      <joint name="rail_joint" type="slide" axis="1 0 0"/>
      <geom name="rail_lamp" type="sphere" size="0.02" pos="0 0 0.03" mass="1"/>
      <site name="rail_lamp_site" zaxis="0 0 -1"/>
    </body>
  </worldbody>
</mujoco>
"""

SURFACE = SemanticSurface("table_01/top", "top", [0, 0, 0], [0, 0, 1], [1, 0, 0], 0.3, 0.2)


@pytest.fixture
def world():
    model = mujoco.MjModel.from_xml_string(XML)
    data = mujoco.MjData(model)
    model.opt.gravity[:] = 0
    mujoco.mj_forward(model, data)
    return model, data


def integrator(model, criterion=None, **config):
    patches = SurfacePatches.from_surfaces([SURFACE])
    return DoseIntegrator.from_names(
        model, patches, config=DoseConfig(**config), criterion=criterion
    )


def free_space(dose: DoseIntegrator, pos=(0, 0, 0.3)):
    p = dose.patches
    return LampModel().irradiance_mw_per_cm2(pos, [0, 0, -1], p.centers_m, p.normals)


def run_physics(model, data, seconds):
    end = data.time + seconds
    while data.time < end - 1e-12:
        mujoco.mj_step(model, data)
        yield


def test_unshadowed_patches_get_the_free_space_irradiance(world):
    model, data = world
    dose = integrator(model)
    np.testing.assert_allclose(dose.irradiance_mw_per_cm2(data), free_space(dose), rtol=1e-12)
    # The patch nearest the axis gets nearly the on-axis value at 0.3 m: 11.2 / 9.
    assert dose.irradiance_mw_per_cm2(data).max() == pytest.approx(11.2 / 9, rel=0.03)


def test_a_patch_behind_an_occluder_receives_zero(world):
    model, data = world
    data.mocap_pos[1] = [0.0, 0.0, 0.15]  # person_0 between lamp and table centre
    mujoco.mj_forward(model, data)
    dose = integrator(model)
    e = dose.irradiance_mw_per_cm2(data)
    centers = dose.patches.centers_m
    under = np.linalg.norm(centers[:, :2], axis=1) < 0.05
    assert under.any()
    np.testing.assert_array_equal(e[under], 0.0)
    corner = np.linalg.norm(centers[:, :2], axis=1) > 0.25
    np.testing.assert_allclose(e[corner], free_space(dose)[corner], rtol=1e-12)
    # With occlusion switched off the same patches are lit.
    assert np.all(integrator(model, occlusion=False).irradiance_mw_per_cm2(data)[under] > 0)


def test_the_lamp_house_is_excluded_from_the_occlusion_rays(world):
    model, data = world
    patches = SurfacePatches.from_surfaces([SURFACE])
    no_exclusion = DoseIntegrator.from_names(model, patches, lamp_body=None)
    # The lamp site is inside the lamp shell geom: without the exclusion every ray hits the shell.
    assert np.all(integrator(model).irradiance_mw_per_cm2(data) > 0)
    np.testing.assert_array_equal(no_exclusion.irradiance_mw_per_cm2(data), 0.0)


def test_the_lamp_off_accumulates_nothing(world):
    model, data = world
    dose = integrator(model)
    for _ in run_physics(model, data, 1.0):
        dose.step(data)
    np.testing.assert_array_equal(dose.dose_mj_per_cm2, 0.0)
    assert dose.lamp_on_time_s == 0.0


def test_dose_at_constant_irradiance_is_irradiance_times_time(world):
    model, data = world
    dose = integrator(model, rate_hz=20.0)
    for _ in run_physics(model, data, 0.25):
        dose.step(data)
    t_on = data.time
    dose.set_lamp(data, True)
    for _ in run_physics(model, data, 2.0):
        dose.step(data)
    dose.set_lamp(data, False)
    t_off = data.time
    for _ in run_physics(model, data, 0.5):
        dose.step(data)
    np.testing.assert_allclose(dose.dose_mj_per_cm2, free_space(dose) * (t_off - t_on), rtol=1e-9)
    assert dose.lamp_on_time_s == pytest.approx(t_off - t_on)


def test_dose_is_trapezoidal_in_time_for_a_moving_lamp(world):
    model, data = world
    dose = integrator(model, rate_hz=10.0, occlusion=False)
    dose.set_lamp(data, True)
    heights = []
    for _ in run_physics(model, data, 1.0):
        data.mocap_pos[0, 2] = 0.3 + 0.2 * data.time  # rises 0.2 m/s
        mujoco.mj_forward(model, data)
        if dose.step(data):
            heights.append(data.time)
    dose.set_lamp(data, False)
    assert len(heights) == pytest.approx(10, abs=1)
    # Against a fine quadrature of the lamp model along the same path (10 Hz vs 1 kHz).
    ts = np.linspace(0.0, data.time, 1001)
    fine = np.array([free_space(dose, (0, 0, 0.3 + 0.2 * t)) for t in ts])
    reference = np.trapezoid(fine, ts, axis=0)
    np.testing.assert_allclose(dose.dose_mj_per_cm2, reference, rtol=0.01)
    # And the on-axis law: ∫ E0 (0.3 / (0.3 + 0.2 t))² dt is 0.6 E0 over [0, 1] s (E0 = 11.2/9).
    assert reference.max() / free_space(dose).max() == pytest.approx(0.6, rel=0.02)


def test_a_surface_held_for_the_analytic_dwell_reaches_the_target_in_simulation(world):
    model, data = world
    target = 25.0
    plan = analytic_dwell(SURFACE, target, standoff_m=0.3)
    np.testing.assert_allclose(plan.lamp_positions_m[0], [0, 0, 0.3])
    dose = integrator(model, DoseCriterion(target))
    dose.set_lamp(data, True)
    for _ in run_physics(model, data, plan.dwell_s):
        dose.step(data)
    dose.set_lamp(data, False)
    lowest = dose.surface_min_dose_mj_per_cm2()["table_01/top"]
    assert target <= lowest <= target * 1.03
    assert dose.disinfected() == {"table_01/top": True}
    assert dose.surface_dose_fraction()["table_01/top"] == 1.0


def test_half_the_dwell_leaves_the_surface_not_disinfected_unless_the_threshold_allows(world):
    model, data = world
    plan = analytic_dwell(SURFACE, 25.0, standoff_m=0.3)
    dose = integrator(model, DoseCriterion(25.0, area_fraction=0.3))
    dose.set_lamp(data, True)
    for _ in run_physics(model, data, 0.5 * plan.dwell_s):
        dose.step(data)
    dose.flush(data)
    fraction = dose.surface_dose_fraction()["table_01/top"]
    assert 0.0 < fraction < 1.0
    assert dose.disinfected()["table_01/top"] == (fraction >= 0.3)
    assert integrator(model).disinfected() == {"table_01/top": False}


def test_kinematic_lamp_poses_give_the_same_dose_as_physics(world):
    model, data = world
    dose = integrator(model)
    times = np.linspace(0.0, 2.0, 41)
    rot = data.site_xmat[dose.lamp_site_id].reshape(3, 3)
    positions = np.tile([0.0, 0.0, 0.3], (41, 1))
    dose.integrate_lamp_poses(data, times, positions, np.tile(rot, (41, 1, 1)))
    np.testing.assert_allclose(dose.dose_mj_per_cm2, 2.0 * free_space(dose), rtol=1e-9)
    # Lamp off for the second half: only the first second counts.
    dose.reset()
    on = times <= 1.0
    dose.integrate_lamp_poses(data, times, positions, np.tile(rot, (41, 1, 1)), lamp_on=on)
    np.testing.assert_allclose(dose.dose_mj_per_cm2, 1.0 * free_space(dose), rtol=1e-9)


def test_sample_times_that_go_back_are_refused_naming_the_first_bad_one(world):
    model, data = world
    dose = integrator(model)
    rot = data.site_xmat[dose.lamp_site_id].reshape(3, 3)
    positions = np.tile([0.0, 0.0, 0.3], (3, 1))
    with pytest.raises(InvalidArgumentError, match=r"non-decreasing, got 0\.5 at index 2"):
        dose.integrate_lamp_poses(data, [0.0, 1.0, 0.5], positions, np.tile(rot, (3, 1, 1)))
    with pytest.raises(InvalidArgumentError, match="got nan at index 1"):
        dose.integrate_lamp_poses(data, [0.0, np.nan, 2.0], positions, np.tile(rot, (3, 1, 1)))


def test_kinematic_qpos_trajectory_moves_the_lamp_with_the_joints(world):
    model, data = world
    patches = SurfacePatches.from_surfaces([SURFACE])
    dose = DoseIntegrator.from_names(model, patches, lamp_site="rail_lamp_site", lamp_body="rail")
    times = np.linspace(0.0, 1.0, 11)
    qpos = np.zeros((11, model.nq))
    qpos[:, 0] = 0.1  # lamp 0.1 m along x throughout
    dose.integrate_qpos(data, times, qpos)
    expected = LampModel().irradiance_mw_per_cm2(
        [0.1, 0, 0.3], [0, 0, -1], patches.centers_m, patches.normals
    )
    np.testing.assert_allclose(dose.dose_mj_per_cm2, expected, rtol=1e-9)
    assert data.site_xpos[dose.lamp_site_id][0] == pytest.approx(0.1)


def test_names_and_bad_settings_are_checked(world):
    model, _ = world
    patches = SurfacePatches.from_surfaces([SURFACE])
    with pytest.raises(UnknownNameError, match="valid: lamp_site, rail_lamp_site"):
        DoseIntegrator.from_names(model, patches, lamp_site="uv_site")
    with pytest.raises(UnknownNameError, match="unknown body 'lamp'"):
        DoseIntegrator.from_names(model, patches, lamp_body="lamp")
    with pytest.raises(InvalidArgumentError, match="area_fraction must be in"):
        DoseCriterion(area_fraction=1.5)
    with pytest.raises(InvalidArgumentError, match="occluder_groups"):
        DoseConfig(occluder_groups=(7,))
    assert math.isclose(DoseCriterion().target_mj_per_cm2, 25.0)
    assert math.isclose(DoseCriterion.for_pathogen("c_difficile_spores").target_mj_per_cm2, 45.9)


def test_a_finite_lamp_casts_soft_shadows_with_one_ray_batch_per_emitter(world):
    model, data = world
    data.mocap_pos[1] = [0.0, 0.0, 0.15]
    mujoco.mj_forward(model, data)
    patches = SurfacePatches.from_surfaces([SURFACE])
    lamp = LampModel.ring(0.04, count=6)
    dose = DoseIntegrator.from_names(model, patches, lamp)
    e = dose.irradiance_mw_per_cm2(data)
    free = lamp.irradiance_mw_per_cm2([0, 0, 0.3], [0, 0, -1], patches.centers_m, patches.normals)
    penumbra = (e > 0) & (e < free * (1 - 1e-9))
    assert penumbra.any()  # lit by some emitters, shadowed from others
    assert (e == 0).any()  # umbra under the blocker's centre


MOVING_XML = """
<mujoco>
  <worldbody>
    <body name="lamp_house" mocap="true" pos="0 0 0.3">
      <site name="lamp_site" zaxis="0 0 -1"/>
    </body>
    <body name="table_01" mocap="true" pos="0 0 0">
      <geom name="table_01/top" type="box" size="0.3 0.2 0.02" pos="0 0 -0.02" group="2"/>
    </body>
  </worldbody>
</mujoco>
"""


def test_tracked_patches_move_with_their_object_and_keep_their_dose():
    model = mujoco.MjModel.from_xml_string(MOVING_XML)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    patches = SurfacePatches.from_surfaces([SURFACE])
    dose = DoseIntegrator.from_names(model, patches)
    dose.track_bodies(data)
    before = dose.irradiance_mw_per_cm2(data)
    np.testing.assert_allclose(before, free_space(dose), rtol=1e-12)
    # Move the table 2 m away and turn it upside down: nothing is lit any more.
    data.mocap_pos[1] = [2.0, 0.0, 0.0]
    data.mocap_quat[1] = [0.0, 1.0, 0.0, 0.0]
    mujoco.mj_forward(model, data)
    centers, normals = dose.patch_geometry(data)
    np.testing.assert_allclose(centers[:, 0].mean(), 2.0, atol=1e-12)
    np.testing.assert_allclose(normals, np.tile([0, 0, -1.0], (len(patches), 1)), atol=1e-12)
    np.testing.assert_array_equal(dose.irradiance_mw_per_cm2(data), 0.0)
    # Moved back under the lamp (a mocap teleport), the same patches are lit again.
    data.mocap_pos[1] = [0.0, 0.0, 0.0]
    data.mocap_quat[1] = [1.0, 0.0, 0.0, 0.0]
    mujoco.mj_forward(model, data)
    np.testing.assert_allclose(dose.irradiance_mw_per_cm2(data), before, rtol=1e-12)


def test_tracking_needs_a_body_per_object():
    model = mujoco.MjModel.from_xml_string(MOVING_XML)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    other = SemanticSurface("shelf_09/top", "top", [0, 0, 0], [0, 0, 1], [1, 0, 0], 0.1, 0.1)
    dose = DoseIntegrator.from_names(model, SurfacePatches.from_surfaces([other]))
    with pytest.raises(UnknownNameError, match="unknown body 'shelf_09'"):
        dose.track_bodies(data)
    with pytest.raises(InvalidArgumentError, match="body_ids must be 1 ids"):
        dose.track_bodies(data, [0, 1])


def test_the_seen_groups_shadow_a_sampled_room_as_all_four_groups_do():
    """The default occluders (SEEN_GROUPS, groups 0-2) give the irradiance of casting the
    group-3 collision twins too, patch for patch, with the lamp over the room's surfaces, the
    arm and the people in the scene."""
    import dataclasses

    import gymnasium as gym

    import envs  # noqa: F401  (registers the env)

    env = gym.make("gat_sim/Disinfection-v0", lidar=False)
    env.reset(seed=2, options={"n_bystanders": 2})
    ex = env.unwrapped.executor
    m, d = ex.model, ex.data
    site, body = ex.dose.lamp_site_id, ex.dose.lamp_body_id

    def dose(**config):
        cfg = dataclasses.replace(ex.dose.config, **config)
        return DoseIntegrator(m, ex.dose.patches, lamp_site_id=site, lamp_body_id=body, config=cfg)

    default, every, free = dose(), dose(occluder_groups=(0, 1, 2, 3)), dose(occlusion=False)
    rng = np.random.default_rng(0)
    shadowed = 0
    for s in rng.choice(ex.scene.surfaces(), 10, replace=False):
        # The lamp 0.5 m off the surface, aimed at it from 40 degrees off its normal.
        n = np.asarray(s.normal, float)
        side = np.cross(n, [0.0, 0.0, 1.0] if abs(n[2]) < 0.9 else [1.0, 0.0, 0.0])
        side /= np.linalg.norm(side)
        axis = -(np.cos(0.7) * n + np.sin(0.7) * side)
        pos = np.asarray(s.center, float) - 0.5 * axis
        rot = frame_from_axis(axis)
        a = default.irradiance_at_pose_mw_per_cm2(d, pos, rot)
        np.testing.assert_array_equal(a, every.irradiance_at_pose_mw_per_cm2(d, pos, rot))
        shadowed += int(np.sum((a == 0) & (free.irradiance_at_pose_mw_per_cm2(d, pos, rot) > 0)))
    assert shadowed > 100  # the rays did shadow patches
    env.close()
