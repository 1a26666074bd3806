"""Depth frames: the noise model, the intrinsics and back-projection against a known scene."""

import math

import mujoco
import numpy as np
import pytest

from gat_sim.errors import InvalidArgumentError
from gat_sim.perception.sensing import DEPTH_CAMERA, DepthNoiseModel, DepthSensor, Intrinsics
from gat_sim.robot import DEPTH_RANGE_M

# A camera named like the robot's depth camera, 2 m above the floor looking straight down at a
# 0.4 x 0.3 m box whose top is 0.5 m high.
XML = f"""
<mujoco>
  <worldbody>
    <geom name="floor" type="plane" size="5 5 0.1"/>
    <body name="base" pos="4 4 0"><geom type="sphere" size="0.05"/></body>
    <body name="box_00"><geom name="box_00/body" type="box" size="0.2 0.15 0.25" pos="0 0 0.25"/></body>
    <camera name="{DEPTH_CAMERA.name}" pos="0 0 2" fovy="{DEPTH_CAMERA.fovy_deg}"/>
  </worldbody>
</mujoco>
"""


@pytest.fixture(scope="module")
def scene():
    model = mujoco.MjModel.from_xml_string(XML)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    return model, data


def test_noise_std_is_one_percent_of_the_distance():
    noise = DepthNoiseModel()
    np.testing.assert_allclose(noise.std_m(np.array([1.0, 2.0, 4.0])), [0.01, 0.02, 0.04])


def test_noise_draws_have_the_stated_spread_and_drop_out_of_range_and_grazing():
    noise = DepthNoiseModel(dropout_prob=0.0)
    rng = np.random.default_rng(0)
    depth = np.full(20000, 2.0)
    measured = noise.apply(depth, np.ones_like(depth), rng)
    assert abs(np.std(measured - 2.0) - 0.02) < 0.001
    lo, hi = DEPTH_RANGE_M
    out = noise.apply(np.array([lo / 2, hi + 0.5, 2.0, 2.0]), np.array([1, 1, 0.1, 0.2]), rng)
    # cos 80 deg = 0.174: 0.1 is more grazing (dropped), 0.2 less (kept).
    assert np.isinf(out[:3]).all() and np.isfinite(out[3])


def test_random_dropouts_follow_their_probability():
    noise = DepthNoiseModel(relative_std=0.0, dropout_prob=0.1)
    out = noise.apply(np.full(50000, 1.0), np.ones(50000), np.random.default_rng(1))
    assert abs(np.isinf(out).mean() - 0.1) < 0.01
    assert np.all(out[np.isfinite(out)] == 1.0)


def test_noise_model_rejects_bad_parameters():
    with pytest.raises(InvalidArgumentError, match="relative_std"):
        DepthNoiseModel(relative_std=-0.1)
    with pytest.raises(InvalidArgumentError, match="max_incidence_deg"):
        DepthNoiseModel(max_incidence_deg=95)


def test_intrinsics_focal_from_the_vertical_field_of_view():
    k = Intrinsics.from_fovy(224, 172, 44.0)
    assert k.focal_px == pytest.approx(86 / math.tan(math.radians(22)))
    rays = k.rays_cam()
    assert rays.shape == (172, 224, 3)
    # The top row's rays point up (camera +y) by the half field of view less half a pixel
    # (a pixel spans about 44 / 172 deg); the centre pixels straddle the optical axis.
    top = math.degrees(math.atan(rays[0, 112, 1]))
    assert 22 - 44 / 172 < top < 22
    assert rays[86, 112, 1] == pytest.approx(-rays[85, 112, 1])


def test_back_projected_exact_depth_lands_on_the_floor_and_the_box_top(scene):
    model, data = scene
    sensor = DepthSensor(
        model,
        np.random.default_rng(0),
        width=56,
        height=43,
        noise=DepthNoiseModel(relative_std=0.0, dropout_prob=0.0),
    )
    frame = sensor.capture(data)
    sensor.close()
    pts = frame.points_world()
    on_box = (np.abs(pts[:, 0]) < 0.19) & (np.abs(pts[:, 1]) < 0.14)
    np.testing.assert_allclose(pts[on_box, 2], 0.5, atol=2e-3)
    far = (np.abs(pts[:, 0]) > 0.3) | (np.abs(pts[:, 1]) > 0.3)
    np.testing.assert_allclose(pts[far, 2], 0.0, atol=5e-3)
    # The box's pixels are where the segmentation says the box geom is.
    box_geom = model.geom("box_00/body").id
    assert np.all(
        frame.segmentation.ravel()[np.isfinite(frame.depth_m).ravel()][on_box] == box_geom
    )


def test_a_frame_carries_each_returns_noise_std_and_none_where_nothing_returned(scene):
    model, data = scene
    noise = DepthNoiseModel(dropout_prob=0.2)
    sensor = DepthSensor(model, np.random.default_rng(0), width=56, height=43, noise=noise)
    frame = sensor.capture(data)
    sensor.close()
    returns = np.isfinite(frame.depth_m)
    assert 0 < returns.mean() < 0.95  # the dropouts left pixels with no return
    np.testing.assert_allclose(frame.std_m[returns], 0.01 * frame.depth_m[returns])
    assert np.isinf(frame.std_m[~returns]).all()
