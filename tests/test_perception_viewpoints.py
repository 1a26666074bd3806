"""Next-best view: regions, the hull, visibility, and greedy selection on the real robot."""

import math

import numpy as np
import pytest

from gat_sim.perception.sensing import DEPTH_CAMERA, Intrinsics
from gat_sim.perception.viewpoints import NBVConfig, NextBestView, Region, ViewPose, visible
from gat_sim.robot import DEPTH_RANGE_M, LIMITS
from gat_sim.room import default_room
from gat_sim.scene import sample_scene

K = Intrinsics.from_fovy(DEPTH_CAMERA.width, DEPTH_CAMERA.height, DEPTH_CAMERA.fovy_deg)


def test_region_from_points_is_their_rectangle_and_top():
    pts = np.array([[0, 0, 0.1], [1, 0, 0.2], [1, 0.5, 0.7], [0, 0.5, 0.3]], float)
    r = Region.from_points(pts)
    assert r.center_xy == pytest.approx((0.5, 0.25))
    assert sorted(r.half_xy) == pytest.approx([0.25, 0.5])
    assert r.top_m == pytest.approx(0.7)


def test_hull_area_is_the_top_and_the_four_sides():
    r = Region((0, 0), (0.5, 0.25), 0.3, 1.0)
    pts, nrm, cell = r.hull(0.05)
    assert len(pts) * cell == pytest.approx(1.0 * 0.5 + 2 * (1.0 + 0.5) * 1.0, rel=1e-9)
    assert np.all(np.abs(np.linalg.norm(nrm, axis=1) - 1) < 1e-12)


def test_a_camera_sees_a_facing_point_ahead_and_not_one_behind_or_turned_away():
    # Camera at the origin looking along world +x (camera -z = +x): columns x, y, z of the
    # camera in the world.
    rot = np.array([[0, 0, -1], [-1, 0, 0], [0, 1, 0]], float)
    view = ViewPose(np.zeros(6), np.zeros(3), rot)
    pts = np.array([[2.0, 0, 0], [-2.0, 0, 0], [2.0, 0, 0], [2.0, 3.0, 0], [5.0, 0, 0]])
    nrm = np.array([[-1.0, 0, 0], [1.0, 0, 0], [1.0, 0, 0], [-1.0, 0, 0], [-1.0, 0, 0]])
    seen = visible(pts, nrm, view, K, DEPTH_RANGE_M, 75.0)
    # Ahead and facing; behind; turned away; outside the 56 deg field of view; beyond 4 m.
    assert seen.tolist() == [True, False, False, False, False]


def test_greedy_views_stand_clear_and_look_at_the_region_from_new_sides():
    scene = sample_scene(0, n_objects=1, n_bystanders=0)
    model = scene.compile()
    obj = scene.objects[0]
    (cx, cy), half, yaw = obj.obb()
    region = Region((cx, cy), half, yaw, obj.geometry.height)
    nbv = NextBestView(
        model, default_room(), K, DEPTH_RANGE_M, NBVConfig(max_views=3, min_gain_frac=0.0)
    )
    gains = []
    for _ in range(3):
        view, gain = nbv.next_view(region, np.zeros((0, 2)))
        assert view is not None
        gains.append(gain)
        d = math.hypot(view.q[0] - cx, view.q[1] - cy)
        assert d >= math.hypot(*half) + LIMITS.footprint_radius_m
        # The camera axis (-z) points at the region's vertical axis.
        axis = -view.camera_rot[:, 2]
        to_c = np.array([cx, cy]) - view.camera_pos_m[:2]
        assert axis[:2] @ to_c / np.linalg.norm(axis[:2]) / np.linalg.norm(to_c) > 0.95
    assert gains[0] >= gains[1] >= gains[2] > 0


def test_candidate_camera_poses_are_the_robots_forward_kinematics():
    from gat_sim.perception.viewpoints import _Kinematics, candidate_views

    scene = sample_scene(0, n_objects=1, n_bystanders=0)
    model = scene.compile()
    kin = _Kinematics(model)
    region = Region((5.0, 4.0), (0.3, 0.2), 0.4, 1.0)
    views = candidate_views(model, region, np.zeros((0, 2)), default_room(), NBVConfig(), kin)
    assert len(views) == 12 * 2 * 3
    for v in views[::5]:
        pos, rot = kin.camera_pose(v.q)
        np.testing.assert_allclose(v.camera_pos_m, pos, atol=1e-9)
        np.testing.assert_allclose(v.camera_rot, rot, atol=1e-9)
