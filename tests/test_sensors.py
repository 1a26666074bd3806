import dataclasses
import math

import mujoco
import numpy as np
import pytest

from gat_sim.errors import InvalidArgumentError, UnknownNameError
from gat_sim.sensors import VLP16_ELEVATIONS_DEG, CameraConfig, Cameras, Lidar, LidarConfig

# A robot base with a LiDAR site 0.5 m up and a mast link beside it; a wall whose near face is at
# x = 2.9 m; a camera 1 m above a box top, looking down.
XML = """
<mujoco>
  <visual><global offwidth="64" offheight="48"/></visual>
  <worldbody>
    <light pos="0 0 5"/>
    <body name="base" pos="0 0 0">
      <joint name="base_yaw_joint" type="hinge" axis="0 0 1"/>
      <geom name="base/chassis" type="cylinder" size="0.2 0.1" pos="0 0 0.1" mass="10"/>
      <site name="lidar_site" pos="0 0 0.5"/>
      <body name="mast" pos="0 0 0">
        <joint name="mast_joint" type="slide" axis="0 0 1"/>
        <geom name="mast/pole" type="box" size="0.02 0.02 0.6" pos="0 -0.3 0.6" mass="1"/>
      </body>
    </body>
    <body name="wall">
      <geom name="wall/face" type="box" size="0.1 5 3" pos="3.0 0 0" group="0"/>
    </body>
    <body name="table_01" pos="0 -4 0">
      <geom name="table_01/top" type="box" size="0.3 0.3 0.05" pos="0 0 0.45" rgba="0 1 0 1"/>
      <camera name="top_camera" pos="0 0 1.5" xyaxes="1 0 0 0 1 0" fovy="40"/>
    </body>
  </worldbody>
</mujoco>
"""


@pytest.fixture
def world():
    model = mujoco.MjModel.from_xml_string(XML)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    return model, data


def exact(**kw):
    """Noise-free, one beam per degree (the tests index azimuths in degrees)."""
    return LidarConfig(**{"noise_std_m": 0.0, "horizontal_resolution_deg": 1.0, **kw})


def test_the_default_lidar_has_the_vlp16_geometry():
    cfg = LidarConfig()
    assert VLP16_ELEVATIONS_DEG == tuple(range(-15, 16, 2))
    assert len(cfg.elevations_deg) == 16
    assert cfg.azimuth_count == 180  # the simulated 2° step (the datasheet's is 0.2°)
    assert (cfg.min_range_m, cfg.max_range_m) == (0.1, 100.0)
    assert cfg.rate_hz == 10.0


def test_a_scan_of_a_wall_at_a_known_distance_returns_that_distance(world):
    model, data = world
    lidar = Lidar.from_names(model, config=exact())
    scan = lidar.scan(data)
    assert scan.ranges_m.shape == (16, 360)
    elevations = np.deg2rad(VLP16_ELEVATIONS_DEG)
    # Azimuth 0 faces the wall: range = 2.9 / cos(elevation) on every channel.
    np.testing.assert_allclose(scan.ranges_m[:, 0], 2.9 / np.cos(elevations), rtol=1e-9)
    # Pointing away (azimuth 180°) there is nothing within 100 m.
    assert np.all(np.isinf(scan.ranges_m[:, 180]))
    # Points are in the sensor frame: the wall's returns lie on x = 2.9.
    wall_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "wall/face")
    on_wall = scan.geom_ids[scan.valid] == wall_id
    np.testing.assert_allclose(scan.points_m[on_wall, 0], 2.9, atol=1e-9)
    assert len(scan.points_m) == scan.valid.sum()


def test_points_stay_in_the_robot_frame_when_the_robot_turns(world):
    model, data = world
    data.qpos[0] = math.pi / 2  # yaw 90°: the wall is now on the robot's right (-y)
    mujoco.mj_forward(model, data)
    scan = Lidar.from_names(model, config=exact()).scan(data)
    channel = VLP16_ELEVATIONS_DEG.index(1)
    # Azimuth 260° (10° off the wall normal; 270° itself is behind the mast, now in front).
    expected = 2.9 / (math.cos(math.radians(1)) * math.cos(math.radians(10)))
    assert scan.ranges_m[channel, 260] == pytest.approx(expected, rel=1e-9)
    assert np.isinf(scan.ranges_m[channel, 0])


def test_to_world_puts_the_returns_of_a_turned_robot_on_the_wall_face(world):
    model, data = world
    data.qpos[0] = math.pi / 2
    mujoco.mj_forward(model, data)
    lidar = Lidar.from_names(model, config=exact())
    scan = lidar.scan(data)
    wall_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "wall/face")
    on_wall = scan.geom_ids[scan.valid] == wall_id
    world_points = lidar.to_world(data, scan.points_m[on_wall])
    assert world_points.shape == (int(on_wall.sum()), 3)
    # The wall's near face is at world x = 2.9 whatever the robot's yaw.
    np.testing.assert_allclose(world_points[:, 0], 2.9, atol=1e-9)


def test_the_robots_own_links_are_filtered_out(world):
    model, data = world
    mast = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "mast/pole")
    raw = Lidar.from_names(model, config=exact(self_filter=False)).scan(data)
    assert (raw.geom_ids == mast).any()
    filtered = Lidar.from_names(model, config=exact()).scan(data)
    assert not (filtered.geom_ids == mast).any()
    blocked = raw.geom_ids == mast
    assert np.all(~filtered.valid[blocked])


def test_returns_closer_than_the_minimum_range_are_dropped(world):
    model, data = world
    scan = Lidar.from_names(model, config=exact(min_range_m=3.0)).scan(data)
    assert np.isinf(scan.ranges_m[8, 0])  # the wall at 2.9 m is too close now


def test_noise_is_gaussian_with_the_configured_sigma_and_seeded(world):
    model, data = world
    cfg = LidarConfig(noise_std_m=0.03, horizontal_resolution_deg=0.5)
    a = Lidar.from_names(model, config=cfg, rng=7).scan(data)
    b = Lidar.from_names(model, config=cfg, rng=np.random.default_rng(7)).scan(data)
    np.testing.assert_array_equal(a.ranges_m, b.ranges_m)
    truth = Lidar.from_names(model, config=exact(horizontal_resolution_deg=0.5)).scan(data)
    both = a.valid & truth.valid
    err = a.ranges_m[both] - truth.ranges_m[both]
    assert err.size > 500
    assert np.std(err) == pytest.approx(0.03, rel=0.15)
    assert abs(np.mean(err)) < 0.005
    with pytest.raises(InvalidArgumentError, match="needs an rng"):
        Lidar.from_names(model, config=cfg)


def test_the_lidar_scans_at_its_own_rate(world):
    model, data = world
    lidar = Lidar.from_names(model, config=exact(rate_hz=10.0))
    assert lidar.maybe_scan(data) is not None
    data.time += 0.05
    assert lidar.maybe_scan(data) is None
    data.time += 0.05
    assert lidar.maybe_scan(data) is not None


def test_lidar_settings_and_names_are_checked(world):
    model, _ = world
    with pytest.raises(UnknownNameError, match="valid: lidar_site"):
        Lidar.from_names(model, site="velodyne")
    with pytest.raises(InvalidArgumentError, match="divide 360"):
        LidarConfig(horizontal_resolution_deg=0.7)


def test_cameras_render_rgb_depth_and_segmentation_on_request(world):
    model, data = world
    with Cameras(model, {"top_camera": CameraConfig(64, 48)}) as cams:
        rgb = cams.rgb(data, "top_camera")
        depth = cams.depth_m(data, "top_camera")
        seg = cams.segmentation(data, "top_camera")
    assert rgb.shape == (48, 64, 3) and rgb.dtype == np.uint8
    # The box top is 1.0 m below the camera (1.5 - 0.5), seen in the image centre.
    assert depth.dtype == np.float32
    assert depth[24, 32] == pytest.approx(1.0, abs=2e-3)
    top = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "table_01/top")
    assert seg[24, 32] == top
    assert rgb[24, 32, 1] > rgb[24, 32, 0]  # green box


def test_depth_beyond_the_configured_range_is_infinite(world):
    model, data = world
    with Cameras(model, default=CameraConfig(64, 48, max_depth_m=0.5)) as cams:
        assert np.isinf(cams.depth_m(data, "top_camera")[24, 32])


def test_camera_names_and_sizes_are_checked(world):
    model, _ = world
    with pytest.raises(UnknownNameError, match="valid: top_camera"):
        Cameras(model, {"lamp_rgb_camera": CameraConfig(32, 24)})
    with pytest.raises(InvalidArgumentError, match="offscreen buffer 64x48"):
        Cameras(model, {"top_camera": CameraConfig(1920, 1080)})
    with Cameras(model) as cams, pytest.raises(InvalidArgumentError, match="320x240 exceeds"):
        cams.rgb(mujoco.MjData(model), "top_camera")  # the default size, checked on first use


def _sampled_room(seed: int):
    """An env reset on a sampled room with two people: (env, its executor, the LiDAR's config
    without noise)."""
    import gymnasium as gym

    import envs  # noqa: F401  (registers the env)

    env = gym.make("gat_sim/Disinfection-v0", lidar=False)
    env.reset(seed=seed, options={"n_bystanders": 2})
    ex = env.unwrapped.executor
    return env, ex, dataclasses.replace(ex.lidar.config, noise_std_m=0.0)


def test_the_visual_geoms_alone_give_the_ranges_of_all_four_groups():
    """Every part, wall and person has a group-3 twin of its visual geom: the default groups
    (0-2, what the cameras see) see the room as casting all four groups does, ray for ray."""
    env, ex, exact = _sampled_room(seed=3)
    m, d = ex.model, ex.data
    default = Lidar(m, ex.lidar.site_id, exact)
    every = Lidar(m, ex.lidar.site_id, dataclasses.replace(exact, geom_groups=(0, 1, 2, 3)))
    rng = np.random.default_rng(0)
    person_hits = 0
    for _ in range(12):
        d.qpos[:3] = (rng.uniform(0.5, 7.5), rng.uniform(0.5, 5.5), rng.uniform(-3.0, 3.0))
        mujoco.mj_kinematics(m, d)
        a, b = default.scan(d), every.scan(d)
        np.testing.assert_array_equal(a.ranges_m, b.ranges_m)
        names = [
            mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, g) or "" for g in a.geom_ids.ravel()
        ]
        person_hits += sum(n.startswith("person") for n in names)
    assert person_hits > 0  # the people were in view
    env.close()


def test_an_incremental_scan_is_the_full_cast_bit_for_bit_and_casts_only_near_what_moved():
    """A standing robot re-casts only the beams near the geoms that moved (people, the arm, a
    moved object); every scan equals a fresh LiDAR's full cast, ranges and geoms."""
    env, ex, cfg = _sampled_room(seed=1)
    m, d = ex.model, ex.data
    lidar = Lidar(m, ex.lidar.site_id, cfg)
    rng = np.random.default_rng(4)
    d.qpos[:3] = (4.0, 3.0, 0.3)
    counts = []
    for step in range(30):
        if step % 10 == 9:
            d.qpos[:3] += (0.3, -0.2, 0.1)  # the base drives: a full cast
        if step % 3 == 1:
            d.qpos[3:] += rng.normal(0.0, 0.05, m.nq - 3)  # the arm moves
        d.mocap_pos[:] += rng.normal(0.0, 0.05, d.mocap_pos.shape) * (
            rng.random((m.nmocap, 1)) < 0.3
        )
        mujoco.mj_kinematics(m, d)
        got = lidar.scan(d)
        counts.append(lidar.last_cast_rays)
        want = Lidar(m, ex.lidar.site_id, cfg).scan(d)
        np.testing.assert_array_equal(got.ranges_m, want.ranges_m)
        np.testing.assert_array_equal(got.geom_ids, want.geom_ids)
    assert counts[0] == lidar.ray_count and counts[9] == lidar.ray_count  # first, and driven
    assert min(counts) < lidar.ray_count // 2  # standing, most beams are reused
    env.close()
