"""Next-best view: regions, the hull, visibility, and greedy selection on the real robot."""

import math

import numpy as np
import pytest

from gat_sim.perception.sensing import DEPTH_CAMERA, Intrinsics
from gat_sim.perception.viewpoints import (
    NBVConfig,
    NextBestView,
    Region,
    ViewPose,
    _Cameras,
    visible,
)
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
    # Each point lies on the face its normal points out of, inside the face.
    c, s = np.cos(0.3), np.sin(0.3)
    local = pts @ np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    n_local = nrm @ np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    half = np.array([0.5, 0.25, 0.5])
    centre = np.array([0.0, 0.0, 0.5])
    on_face = np.abs(np.sum((local - centre) * n_local, axis=1) - np.abs(n_local) @ half)
    assert np.all(on_face < 1e-9)
    assert np.all(np.abs(local - centre) <= half + 1e-9)
    assert np.sum(n_local[:, 2] > 0.5) * cell == pytest.approx(0.5, rel=1e-9)


def test_views_evaluated_together_see_what_each_sees_alone():
    from gat_sim.perception.viewpoints import _visible

    rng = np.random.default_rng(3)
    pts, nrm, _ = Region((0.3, -0.2), (0.4, 0.3), 0.7, 0.9).hull(0.05)
    views = []
    for _ in range(7):
        axis = rng.normal(size=3)
        c, s = math.cos(1.0), math.sin(1.0)
        k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
        k /= np.linalg.norm(axis)
        rot = np.eye(3) + s * k + (1 - c) * k @ k  # Rodrigues: a rotation
        views.append(ViewPose(np.zeros(6), rng.uniform(-2, 2, 3), rot))
    together = _visible(pts, nrm, _Cameras.of(views), K, DEPTH_RANGE_M, 75.0, 3.0)
    assert together.shape == (7, len(pts)) and together.any()
    for k, v in enumerate(views):
        assert (together[k] == visible(pts, nrm, v, K, DEPTH_RANGE_M, 75.0, 3.0)).all()
    assert _visible(pts, nrm, _Cameras.of([]), K, DEPTH_RANGE_M, 75.0, 0.0).shape == (0, len(pts))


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


def _one_object():
    """Scene seed 0 with one object: the compiled model, the object and its true region."""
    scene = sample_scene(0, n_objects=1, n_bystanders=0)
    obj = scene.objects[0]
    (cx, cy), half, yaw = obj.obb()
    return scene.compile(), obj, Region((cx, cy), half, yaw, obj.geometry.height)


def test_greedy_views_stand_clear_and_look_at_the_region_from_new_sides():
    model, obj, region = _one_object()
    (cx, cy), half, _ = obj.obb()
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


def test_no_candidate_looks_at_a_region_through_a_wall():
    from gat_sim.perception.viewpoints import _Kinematics, candidate_views

    scene = sample_scene(0, n_objects=1, n_bystanders=0)
    model = scene.compile()
    room = default_room()
    # A chair against the training room's east wall: the rings reach into the lounge behind it.
    region = Region((9.7, 4.0), (0.25, 0.25), 0.0, 1.0)
    views = candidate_views(model, region, np.zeros((0, 2)), room, NBVConfig(), _Kinematics(model))
    bases = np.array([v.q[:2] for v in views])
    assert len(views) and np.all(bases[:, 0] < room.training_room.xmax)
    assert not any(room.wall_between(tuple(b), region.center_xy) for b in bases)
    # Without the wall test, bases on the rings' lounge side are walkable.
    r = math.hypot(*region.half_xy) + NBVConfig().ring_gaps_m[0] + LIMITS.footprint_radius_m
    assert room.is_walkable(9.7 + r, 4.0, margin=LIMITS.footprint_radius_m + NBVConfig().margin_m)


def _camera_along_x() -> ViewPose:
    # Camera at the origin looking along world +x (camera x = -y, camera y = +z).
    rot = np.array([[0, 0, -1], [-1, 0, 0], [0, 1, 0]], float)
    return ViewPose(np.zeros(6), np.zeros(3), rot)


def test_a_frontier_point_is_resolved_only_by_a_view_that_sees_its_surface_well_inside():
    model, _, _ = _one_object()
    nbv = NextBestView(model, default_room(), K, DEPTH_RANGE_M, NBVConfig())
    view = _camera_along_x()
    half_w = math.tan(math.atan(K.width / 2 / K.focal_px))  # the image's edge at 1 m ahead
    pts = np.array(
        [
            [2.0, 0.0, 0.0],  # on the axis, facing the camera
            [2.0, -2.0 * half_w * 0.99, 0.0],  # at the image's right edge
            [2.0, 0.0, 0.0],  # on the axis, facing away
            [5.0, 0.0, 0.0],  # beyond the range
            # On the axis, on a surface the camera looks along (no-prior seed 2: the top of a
            # chair's front face, seen from the front and up at 47 deg, and a view level with the
            # back's plane, on that camera's side, that could not image it).
            [2.0, 0.0, 0.0],
            [2.0, 0.0, 0.0],  # ... and one it sees at 70 deg, within max_view_deg
        ]
    )
    tilt = math.radians(70.0)
    normals = np.array(
        [
            [-1.0, 0, 0],
            [-1.0, 0, 0],
            [1.0, 0, 0],
            [-1.0, 0, 0],
            [0, 0, 1.0],
            [-math.cos(tilt), 0, math.sin(tilt)],
        ]
    )
    cams = _Cameras.of([view])
    assert nbv._resolves(pts, normals, cams)[0].tolist() == [True, False, False, False, False, True]
    # What the view sees at the edge, it does not see well inside.
    assert visible(pts[1:2], normals[1:2], view, K, DEPTH_RANGE_M, 75.0, 0.0).tolist() == [True]


def test_frontier_cells_bin_points_and_average_their_normals():
    from gat_sim.perception.viewpoints import frontier_cells

    pts = np.array([[0.01, 0.01, 0.5], [0.02, 0.03, 0.51], [0.3, 0.0, 0.5]])
    nrm = np.array([[1.0, 0, 0], [0, 1.0, 0], [0, 0, 1.0]])
    cells, dirs = frontier_cells(pts, nrm, 0.05)
    assert len(cells) == 2
    first = int(np.argmin(cells[:, 0]))
    np.testing.assert_allclose(cells[first], [0.015, 0.02, 0.505])
    np.testing.assert_allclose(dirs[first], [math.sqrt(0.5), math.sqrt(0.5), 0.0])
    assert frontier_cells(np.zeros((0, 3)), np.zeros((0, 3)), 0.05)[0].shape == (0, 3)


def test_an_unresolved_frontier_asks_for_a_view_the_hull_alone_does_not():
    model, obj, region = _one_object()
    (cx, cy), half, yaw = obj.obb()
    cfg = NBVConfig(max_views=6, min_gain_frac=0.99)  # no hull gain is ever enough

    plain = NextBestView(model, default_room(), K, DEPTH_RANGE_M, cfg)
    assert plain.next_view(region, np.zeros((0, 2)), force=True)[0] is not None
    assert plain.next_view(region, np.zeros((0, 2)))[0] is None

    # A strip of frontier points on a side (at a sixth, half or five sixths of its height), its
    # normal outward, that the first view does not see well inside: for one of them there is a
    # view worth taking, one that resolves it; views stop once it is resolved.
    from gat_sim.perception.viewpoints import candidate_views, frontier_cells

    nbv = NextBestView(model, default_room(), K, DEPTH_RANGE_M, cfg)
    first, _ = nbv.next_view(region, np.zeros((0, 2)), force=True)
    assert first is not None
    c, s_ = math.cos(yaw), math.sin(yaw)
    strips = []
    for out, along, h in (
        ((c, s_), (-s_, c), half[0]),
        ((-c, -s_), (-s_, c), half[0]),
        ((-s_, c), (c, s_), half[1]),
        ((s_, -c), (c, s_), half[1]),
    ):
        for z in (0.15, 0.5, 0.85) * np.array(obj.geometry.height):
            pts = np.array(
                [
                    [cx + h * out[0] + t * along[0], cy + h * out[1] + t * along[1], z]
                    for t in np.linspace(-0.15, 0.15, 7)
                ]
            )
            strips.append((pts, np.tile([out[0], out[1], 0.0], (len(pts), 1))))
    cands = candidate_views(model, region, np.zeros((0, 2)), default_room(), cfg)

    def resolves(points, normals, view):
        return nbv._resolves(points, normals, _Cameras.of([view]))[0]

    def asks(strip):
        trial = NextBestView(model, default_room(), K, DEPTH_RANGE_M, cfg)
        trial._taken = [first]
        return trial.next_view(region, np.zeros((0, 2)), frontier=strip)[0] is not None

    strip, out_n = next(st for st in strips if not resolves(*st, first).any() and asks(st))
    view, gain = nbv.next_view(region, np.zeros((0, 2)), frontier=(strip, out_n))
    assert view is not None and gain > 0
    cells, dirs = frontier_cells(strip, out_n, cfg.hull_step_m)
    assert resolves(cells, dirs, view).sum() >= cfg.frontier_min_cells
    taken = [first, view]
    while (view := nbv.next_view(region, np.zeros((0, 2)), frontier=(strip, out_n))[0]) is not None:
        taken.append(view)
    resolved = np.zeros(len(cells), dtype=bool)
    for v in taken:
        resolved |= resolves(cells, dirs, v)
    assert resolved.sum() >= cfg.frontier_min_cells
    # It stops when no candidate left resolves frontier_min_cells of the rest.
    assert len(taken) < cfg.max_views
    left_cells, left_dirs = cells[~resolved], dirs[~resolved]
    for v in cands:
        if not any(np.allclose(v.q, t.q) for t in taken):
            n = resolves(left_cells, left_dirs, v).sum()
            assert n < cfg.frontier_min_cells


def test_a_missing_parts_spot_asks_for_a_view_aimed_at_it_until_one_sees_it():
    model, obj, region = _one_object()
    (cx, cy), half, _ = obj.obb()
    cfg = NBVConfig(max_views=6, min_gain_frac=0.99)  # no hull gain is ever enough
    nbv = NextBestView(model, default_room(), K, DEPTH_RANGE_M, cfg)
    first, _ = nbv.next_view(region, np.zeros((0, 2)), force=True)
    assert first is not None
    assert nbv.next_view(region, np.zeros((0, 2)))[0] is None  # the hull alone: stop
    # A pedal-sized spot on the object's top, at a corner the first view does not see,
    # looking up.
    up = np.tile([0.0, 0.0, 1.0], (9, 1))
    grid = np.array([[dx, dy, 0.0] for dx in (-0.05, 0, 0.05) for dy in (-0.05, 0, 0.05)])
    corners = [
        np.array([cx + sx * 0.5 * half[0], cy + sy * 0.5 * half[1], obj.geometry.height])
        for sx in (-1, 1)
        for sy in (-1, 1)
    ]
    unseen = [c for c in corners if not nbv._sees_part(c + grid, up, _Cameras.of([first])).any()]
    assert unseen
    pts = unseen[0] + grid
    parts = (pts, up, np.tile(unseen[0], (len(pts), 1)))
    view, gain = nbv.next_view(region, np.zeros((0, 2)), parts=parts)
    seen = (
        nbv._sees_part(pts, up, _Cameras.of([view]))[0]
        if view is not None
        else np.zeros(len(pts), bool)
    )
    assert view is not None and gain > 0 and seen.any()
    assert float(np.linalg.norm(view.camera_pos_m - unseen[0])) <= cfg.part_range_m
    # Points a view taken sees ask for nothing more.
    done = (pts[seen], up[seen], parts[2][seen])
    assert nbv.next_view(region, np.zeros((0, 2)), parts=done)[0] is None


def test_nbv_config_rejects_bad_frontier_settings():
    from gat_sim.errors import InvalidArgumentError

    for bad in ({"frontier_border_px": -1}, {"frontier_margin_px": -1}, {"frontier_min_cells": 0}):
        with pytest.raises(InvalidArgumentError, match="frontier"):
            NBVConfig(**bad)
