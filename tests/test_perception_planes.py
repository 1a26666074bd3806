"""RANSAC planes on synthetic clouds: normals, centroids, extents, disks, rejections; area IoU."""

import math
from dataclasses import replace

import numpy as np
import pytest

from gat_sim.errors import InvalidArgumentError
from gat_sim.perception.bars import _bar, find_bars
from gat_sim.perception.clouds import FusedCloud
from gat_sim.perception.evaluation import area_iou
from gat_sim.perception.planes import MeasuredPlane, PlaneFitConfig, fit_planes, plane_basis
from gat_sim.surfaces import SemanticSurface


def _patch(rng, center, normal, u, half_u, half_v, spacing, noise, disk=False):
    normal = np.asarray(normal, float) / np.linalg.norm(normal)
    u = np.asarray(u, float)
    v = np.cross(normal, u)
    a, b = np.meshgrid(np.arange(-half_u, half_u, spacing), np.arange(-half_v, half_v, spacing))
    a, b = a.ravel(), b.ravel()
    if disk:
        keep = a**2 + b**2 <= half_u**2
        a, b = a[keep], b[keep]
    pts = np.asarray(center) + a[:, None] * u + b[:, None] * v
    return pts + rng.normal(0, noise, (len(pts), 1)) * normal, normal


def _cloud(parts, noise, camera=(0.0, 0.0, 3.0)):
    pts = np.concatenate(parts)
    to_cam = np.asarray(camera) - pts
    to_cam /= np.linalg.norm(to_cam, axis=1, keepdims=True)
    return FusedCloud(pts, np.full(len(pts), noise), to_cam)


def test_a_noisy_seat_and_back_give_their_normals_centres_and_extents():
    rng = np.random.default_rng(0)
    seat, _ = _patch(rng, (0, 0, 0.46), (0, 0, 1), (1, 0, 0), 0.2, 0.23, 0.01, 0.003)
    back, _ = _patch(rng, (-0.22, 0, 0.7), (1, 0, 0), (0, 1, 0), 0.22, 0.2, 0.01, 0.003)
    planes, _ = fit_planes(_cloud([seat, back], 0.003, camera=(1.5, 0, 1.5)), rng)
    assert len(planes) == 2
    by_up = sorted(planes, key=lambda p: -p.normal[2])
    s, b = by_up
    assert math.degrees(math.acos(s.normal[2])) < 1.0
    assert math.degrees(math.acos(b.normal[0])) < 1.0  # faces the camera (+x)
    np.testing.assert_allclose(s.center, (0, 0, 0.46), atol=0.01)
    np.testing.assert_allclose(sorted([s.half_u, s.half_v]), [0.2, 0.23], atol=0.012)
    assert s.shape == "rect" and s.area_m2 == pytest.approx(0.4 * 0.46, rel=0.08)


def test_stray_rim_points_do_not_stretch_a_rectangle_and_its_extent_stays_unbiased():
    rng = np.random.default_rng(2)
    top, _ = _patch(rng, (0, 0, 0.75), (0, 0, 1), (1, 0, 0), 0.3, 0.2, 0.01, 0.002)
    # Four points 3 cm beyond the rim (fused-voxel strays); in the plane, close enough to join.
    stray = np.array(
        [[0.315, 0.0, 0.75], [-0.315, 0.05, 0.75], [0.1, 0.215, 0.75], [0.0, -0.215, 0.75]]
    )
    cloud = _cloud([top, stray], 0.002)
    trimmed = fit_planes(cloud, np.random.default_rng(0))[0][0]
    full = fit_planes(cloud, np.random.default_rng(0), PlaneFitConfig(extent_trim=0.0))[0][0]
    # The grid spans [-0.30, 0.29] x [-0.20, 0.19]: 0.59 x 0.39 m between its outer points.
    np.testing.assert_allclose(sorted([trimmed.half_u, trimmed.half_v]), [0.2, 0.3], atol=0.01)
    assert max(full.half_u, full.half_v) > 0.31  # the min-max rectangle takes the strays
    with pytest.raises(InvalidArgumentError, match="extent_trim"):
        PlaneFitConfig(extent_trim=0.3)


def test_a_round_top_is_a_disk_of_its_radius():
    rng = np.random.default_rng(1)
    top, _ = _patch(rng, (1, 2, 0.75), (0, 0, 1), (1, 0, 0), 0.45, 0.45, 0.012, 0.002, disk=True)
    # A few edge points pushed 2 cm out by noise must not make it a polygon.
    angles = rng.uniform(0, 2 * math.pi, 6)
    rim = np.stack([1 + 0.47 * np.cos(angles), 2 + 0.47 * np.sin(angles), np.full(6, 0.75)], 1)
    (plane,), _ = fit_planes(_cloud([top, rim], 0.002, camera=(1, 2, 3)), rng)
    assert plane.shape == "disk"
    assert plane.half_u == pytest.approx(0.45, abs=0.02)


def test_two_coplanar_disjoint_patches_are_two_planes():
    rng = np.random.default_rng(2)
    left, _ = _patch(rng, (0, 0.25, 0.68), (0, 0, 1), (1, 0, 0), 0.2, 0.025, 0.008, 0.002)
    right, _ = _patch(rng, (0, -0.25, 0.68), (0, 0, 1), (1, 0, 0), 0.2, 0.025, 0.008, 0.002)
    planes, _ = fit_planes(_cloud([left, right], 0.002), rng)
    ys = sorted(round(float(p.center[1]), 2) for p in planes)
    assert ys == [-0.25, 0.25]


def test_the_search_goes_on_past_a_dozen_planes():
    # An object with many faces (a pedal trainer's stand, column, console, housing and pedals):
    # sixteen patches at different heights are sixteen planes (besides bars from the strips
    # RANSAC leaves at their rims).
    rng = np.random.default_rng(5)
    parts = [
        _patch(
            rng,
            (0.3 * (k % 4), 0.3 * (k // 4), 0.2 + 0.05 * k),
            (0, 0, 1),
            (1, 0, 0),
            0.06,
            0.05,
            0.008,
            0.001,
        )[0]
        for k in range(16)
    ]
    planes, _ = fit_planes(_cloud(parts, 0.001), rng)
    heights = sorted(round(float(p.center[2]), 2) for p in planes if not p.bar)
    assert heights == [round(0.2 + 0.05 * k, 2) for k in range(16)]
    capped, _ = fit_planes(_cloud(parts, 0.001), rng, PlaneFitConfig(max_planes=12))
    assert len([p for p in capped if not p.bar]) == 12


def test_a_strip_no_wider_than_a_bar_that_no_bar_takes_is_a_facet():
    """A walker's post: a vertical strip 4 cm wide (what RANSAC cuts from a tube that is no
    bar); the seat beside it is no facet."""
    rng = np.random.default_rng(6)
    seat, _ = _patch(rng, (0, 0, 0.5), (0, 0, 1), (1, 0, 0), 0.2, 0.2, 0.01, 0.001)
    post, _ = _patch(rng, (0.4, 0.0, 0.4), (1, 0, 0), (0, 0, 1), 0.15, 0.02, 0.005, 0.001)
    planes, _ = fit_planes(_cloud([seat, post], 0.001, camera=(2.0, 0.0, 2.0)), rng)
    by_height = {round(float(p.center[2]), 1): p for p in planes}
    assert set(by_height) == {0.4, 0.5}
    assert by_height[0.4].facet and not by_height[0.4].bar
    assert min(by_height[0.4].half_u, by_height[0.4].half_v) <= PlaneFitConfig().bar_max_radius_m
    assert not by_height[0.5].facet


def test_a_frame_of_posts_and_a_rail_in_one_plane_is_sparse_and_a_board_is_not():
    """A walker's side: two posts 0.5 m apart and the rail between them, 2.5 cm tubes in one
    vertical plane, which RANSAC takes as one plane; its points cover a fraction of its
    rectangle. A solid board of the same size covers all of it."""
    rng = np.random.default_rng(8)
    side = (0.0, 1.0, 0.0)  # the frame's plane is y = 0, seen from +y
    posts = [
        _patch(rng, (x, 0.0, 0.45), side, (0, 0, 1), 0.45, 0.0125, 0.005, 0.001)[0]
        for x in (-0.25, 0.25)
    ]
    rail, _ = _patch(rng, (0.0, 0.0, 0.25), side, (1, 0, 0), 0.25, 0.0125, 0.005, 0.001)
    planes, _ = fit_planes(_cloud([*posts, rail], 0.001, camera=(0.0, 2.0, 1.0)), rng)
    frame = max(planes, key=lambda p: p.area_m2)
    assert frame.half_u > 0.2 and frame.half_v > 0.2  # one plane spans the frame
    assert frame.sparse
    board, _ = _patch(rng, (0.0, 0.0, 0.45), side, (1, 0, 0), 0.26, 0.45, 0.01, 0.001)
    (solid,), _ = fit_planes(_cloud([board], 0.001, camera=(0.0, 2.0, 1.0)), rng)
    assert not solid.sparse


def test_a_cloud_too_small_is_rejected_with_the_reason():
    rng = np.random.default_rng(3)
    pts, _ = _patch(rng, (0, 0, 1), (0, 0, 1), (1, 0, 0), 0.02, 0.02, 0.01, 0.0)
    planes, rejected = fit_planes(_cloud([pts], 0.001), rng)
    assert planes == []
    assert rejected[0].reason == "too_few_points" and "min_points" in rejected[0].detail


def test_a_tiny_plane_is_rejected_as_too_small():
    rng = np.random.default_rng(4)
    pts, _ = _patch(rng, (0, 0, 1), (0, 0, 1), (1, 0, 0), 0.02, 0.02, 0.003, 0.0)
    planes, rejected = fit_planes(_cloud([pts], 0.001), rng)
    assert planes == [] and any(r.reason == "too_small" for r in rejected)


def test_plane_basis_is_orthonormal():
    n = np.array([0.3, -0.2, 0.9])
    n /= np.linalg.norm(n)
    e1, e2 = plane_basis(n)
    np.testing.assert_allclose([e1 @ n, e2 @ n, e1 @ e2], 0, atol=1e-12)
    np.testing.assert_allclose([e1 @ e1, e2 @ e2], 1)


def _surface(center=(0, 0, 1.0), hu=0.2, hv=0.1):
    return SemanticSurface(
        "t_00/top", "top", np.array(center), np.array([0, 0, 1.0]), np.array([1.0, 0, 0]), hu, hv
    )


def _plane(center, hu, hv, shape="rect"):
    return MeasuredPlane(
        np.array(center, float),
        np.array([0, 0, 1.0]),
        np.array([1.0, 0, 0]),
        hu,
        hv,
        shape,
        100,
        0.001,
    )


def test_area_iou_is_one_for_the_same_rectangle_and_a_third_for_half_a_shift():
    s = _surface()
    assert area_iou(s, _plane((0, 0, 1.0), 0.2, 0.1)) == pytest.approx(1.0, abs=0.01)
    # Shifted by half its length: overlap 1/2, union 3/2.
    assert area_iou(s, _plane((0.2, 0, 1.0), 0.2, 0.1)) == pytest.approx(1 / 3, abs=0.02)


def test_area_iou_of_a_disk_in_its_square_is_pi_over_4():
    s = _surface(hu=0.3, hv=0.3)
    assert area_iou(s, _plane((0, 0, 1.0), 0.3, 0.3, "disk")) == pytest.approx(
        math.pi / 4, abs=0.02
    )


def _bar_top(rng, center, axis, radius, half_length, spacing=0.01, noise=0.002):
    """Points on the upper half of a horizontal cylinder (what a camera above it sees)."""
    axis = np.asarray(axis, float)
    side = np.cross([0.0, 0.0, 1.0], axis)
    t, a = np.meshgrid(
        np.arange(-half_length, half_length, spacing), np.linspace(0.3, math.pi - 0.3, 4)
    )
    pts = (
        np.asarray(center)
        + t.ravel()[:, None] * axis
        + radius * np.cos(a.ravel())[:, None] * side
        + radius * np.sin(a.ravel())[:, None] * np.array([0.0, 0.0, 1.0])
    )
    return pts + rng.normal(0, noise, pts.shape)


def test_left_over_points_of_a_handle_are_a_bar_whose_top_is_its_surface():
    # What RANSAC leaves of a handle (a sparse, noisy band on the cylinder's upper half) goes to
    # the bar stage; a seat's points beside it are not a bar.
    rng = np.random.default_rng(3)
    handle = _bar_top(rng, (0.5, 0.3, 0.6), (1, 0, 0), 0.016, 0.12)
    seat, _ = _patch(rng, (0, 0, 0.46), (0, 0, 1), (1, 0, 0), 0.2, 0.2, 0.01, 0.002)
    ((bar, members),) = find_bars(np.concatenate([handle, seat]), PlaneFitConfig())
    np.testing.assert_array_equal(members, np.arange(len(handle)))  # the handle's points
    np.testing.assert_allclose(bar.normal, (0, 0, 1))
    assert abs(bar.u_axis[0]) == pytest.approx(1.0, abs=1e-3)  # along the handle
    np.testing.assert_allclose(bar.center[:2], (0.5, 0.3), atol=0.01)
    assert bar.center[2] == pytest.approx(0.616, abs=0.01)  # the top: axis + radius
    assert bar.half_u == pytest.approx(0.12, abs=0.015)
    assert bar.half_v == pytest.approx(0.016, abs=0.006)
    assert bar.bar  # a bar, for naming (gat_sim.perception.naming)


def test_a_short_handle_of_a_fused_clouds_few_voxels_is_a_bar():
    # An arm-crank trainer's 12 cm handle in the fused cloud: 1.5 cm voxels, two across the top
    # half that a camera sees, 16 points: fewer than a plane's min_points, a bar all the same.
    rng = np.random.default_rng(8)
    t, a = np.meshgrid(np.arange(-0.06, 0.06, 0.015), (math.pi / 3, 2 * math.pi / 3))
    handle = np.column_stack(
        [0.18 + 0.016 * np.cos(a.ravel()), 0.21 + t.ravel(), 1.05 + 0.016 * np.sin(a.ravel())]
    )
    handle += rng.normal(0, 0.002, handle.shape)
    assert len(handle) == 16 < PlaneFitConfig().min_points
    ((bar, members),) = find_bars(handle, PlaneFitConfig())
    assert len(members) == 16 and abs(bar.u_axis[1]) == pytest.approx(1.0, abs=0.02)
    assert bar.half_u == pytest.approx(0.06, abs=0.015)
    assert find_bars(handle, PlaneFitConfig(bar_min_points=25)) == []
    with pytest.raises(InvalidArgumentError, match="bar_min_points"):
        PlaneFitConfig(bar_min_points=2)


def test_a_handle_at_right_angles_to_its_crank_arm_is_found_along_its_strip():
    from gat_sim.perception.bars import _bar

    # An arm-crank trainer's handle (12 cm along x, r = 1.6 cm) fixed at the end of a crank arm
    # (a 20 x 3 x 4 cm box along y, its top seen) at the same height, seen from above: one
    # cluster in every band, an L that is no bar; both are found along their strips.
    rng = np.random.default_rng(9)
    step = 0.015
    t, a = np.meshgrid(np.arange(-0.06, 0.06, step), np.linspace(0.4, math.pi - 0.4, 3))
    handle = np.column_stack(
        [0.5 + t.ravel(), 0.3 + 0.016 * np.cos(a.ravel()), 1.05 + 0.016 * np.sin(a.ravel())]
    )
    ay, ax = np.meshgrid(np.arange(0.32, 0.52, step), np.arange(0.445, 0.475, step))
    arm_top = np.column_stack([ax.ravel(), ay.ravel(), np.full(ax.size, 1.07)])
    cluster = np.vstack([handle, arm_top])
    cluster += rng.normal(0, 0.002, cluster.shape)
    assert _bar(cluster, PlaneFitConfig()) is None
    bars = find_bars(cluster, PlaneFitConfig())
    # Two bars: the crank arm's (more points, found first) and the handle's.
    assert len(bars) == 2
    (arm, _), (bar, members) = sorted(bars, key=lambda b: abs(b[0].u_axis[0]))
    assert abs(arm.u_axis[1]) == pytest.approx(1.0, abs=0.02)
    assert abs(bar.u_axis[0]) == pytest.approx(1.0, abs=0.02)  # along the handle
    np.testing.assert_allclose(bar.center[:2], (0.5, 0.3), atol=0.015)
    assert bar.half_u == pytest.approx(0.06, abs=0.02)
    assert np.mean(members < len(handle)) > 0.7  # mostly the handle's points


def test_a_vertical_pole_is_no_bar():
    rng = np.random.default_rng(4)
    pole = _bar_top(rng, (0.0, 0.0, 0.4), (1, 0, 0), 0.016, 0.3)[:, [2, 1, 0]]  # axis along z
    assert find_bars(pole, PlaneFitConfig()) == []


def test_a_handle_fixed_on_a_post_is_found_in_its_height_band():
    """Handle and post are one cluster whose main axis is vertical (no bar as a whole); the
    band at the handle's height holds the handle and a slice of the post: a bar."""
    rng = np.random.default_rng(5)
    handle = _bar_top(rng, (0.5, 0.3, 0.6), (1, 0, 0), 0.016, 0.12)
    z, a = np.meshgrid(np.arange(0.1, 0.6, 0.01), np.linspace(0.3, math.pi - 0.3, 4))
    post = np.stack(  # a vertical post under the handle's +x end, up to its axis
        [0.62 + 0.016 * np.cos(a.ravel()), 0.3 + 0.016 * np.sin(a.ravel()), z.ravel()], axis=1
    )
    points = np.concatenate([handle, post])
    assert _bar(points, PlaneFitConfig()) is None  # as a whole: no bar
    ((bar, members),) = find_bars(points, PlaneFitConfig())
    assert abs(bar.u_axis[0]) == pytest.approx(1.0, abs=0.02)
    np.testing.assert_allclose(bar.center[:2], (0.5, 0.3), atol=0.02)
    assert bar.half_u == pytest.approx(0.12, abs=0.03)
    assert np.isin(np.arange(len(handle)), members).mean() > 0.9


def test_a_fit_seen_before_comes_from_memory_as_fitting_again_gives_it():
    from gat_sim.perception import planes as module

    rng = np.random.default_rng(3)
    seat, _ = _patch(rng, (0, 0, 0.46), (0, 0, 1), (1, 0, 0), 0.2, 0.23, 0.01, 0.003)
    cloud = _cloud([seat], 0.003)

    def fit(seed):
        g = np.random.default_rng(seed)
        planes, rejected = fit_planes(cloud, g)
        return planes, rejected, g.bit_generator.state

    module._FITS.clear()
    fresh = fit(5)
    module._FITS.clear()
    again = fit(5)  # fitted again, not remembered
    assert len(module._FITS) == 1
    remembered = fit(5)
    assert len(module._FITS) == 1  # the same key: from memory
    for other in (again, remembered):
        assert other[2] == fresh[2]  # the generator left where the fit leaves it
        assert [(p.half_u, p.half_v, p.n_points) for p in other[0]] == [
            (p.half_u, p.half_v, p.n_points) for p in fresh[0]
        ]
        for a, b in zip(other[0], fresh[0], strict=True):
            np.testing.assert_array_equal(a.center, b.center)
            np.testing.assert_array_equal(a.normal, b.normal)
    fit(6)  # another generator state: another fit
    assert len(module._FITS) == 2


def _board(rng, center, normal, u, half_u, half_v, thickness, spacing=0.01, noise=0.002):
    """Both faces of a board (a chair back) and its top edge, as the cameras around it see."""
    normal = np.asarray(normal, float)
    front, _ = _patch(rng, center, normal, u, half_u, half_v, spacing, noise)
    rear, _ = _patch(
        rng, np.asarray(center) - thickness * normal, -normal, u, half_u, half_v, spacing, noise
    )
    a, b = np.meshgrid(np.arange(-half_u, half_u, spacing), np.arange(0.0, thickness, spacing))
    top = (
        np.asarray(center)
        + np.array([0.0, 0.0, half_v])
        + a.ravel()[:, None] * np.asarray(u, float)
        - b.ravel()[:, None] * normal
    )
    return np.concatenate([front, rear, top + rng.normal(0, noise, top.shape)])


def test_the_top_edge_and_height_bands_of_a_board_are_no_bars_and_no_upward_strips():
    """A chair back 3 cm thick: its top edge is a strip as narrow as a bar, and a height band of
    its two faces looks like a cylinder's sides; the back goes on right below (and above) them,
    so neither is a part of its own (seed 0's armless chairs had them named armrests)."""
    for seed in range(4):
        rng = np.random.default_rng(seed)
        back = _board(rng, (0.0, 0.0, 0.62), (1, 0, 0), (0, 1, 0), 0.22, 0.16, 0.036, noise=0.004)
        cloud = _cloud([back], 0.004, camera=(1.5, 0.0, 1.5))

        def strips(config, cloud=cloud):
            planes, _ = fit_planes(cloud, np.random.default_rng(0), config)
            return [
                p for p in planes if p.bar or (p.normal[2] > 0.9 and min(p.half_u, p.half_v) < 0.03)
            ]

        assert strips(PlaneFitConfig(bar_max_continued=1.0))  # without the test: "bars"
        assert strips(PlaneFitConfig()) == []


def test_a_grip_bar_over_a_table_top_and_a_handle_on_a_post_stay_bars():
    """What lies under a bar 8 cm lower (a grip table's top) or at one end (its post) does not
    make it a board's edge."""
    rng = np.random.default_rng(8)
    grip = _bar_top(rng, (0.18, 0.0, 0.88), (0, 1, 0), 0.018, 0.3)
    top, _ = _patch(rng, (0.0, 0.0, 0.78), (0, 0, 1), (1, 0, 0), 0.3, 0.45, 0.01, 0.002)
    cloud = FusedCloud(
        np.concatenate([grip, top]),
        np.full(len(grip) + len(top), 0.002),
        np.tile([0.0, 0.0, 1.0], (len(grip) + len(top), 1)),
    )
    planes, _ = fit_planes(cloud, np.random.default_rng(0))
    (bar,) = [p for p in planes if p.bar]
    np.testing.assert_allclose(bar.center[:2], (0.18, 0.0), atol=0.01)
    assert bar.half_u == pytest.approx(0.3, abs=0.03)
    from gat_sim.perception.bars import board_edge

    handle = _bar_top(rng, (0.5, 0.3, 0.6), (1, 0, 0), 0.016, 0.12)
    z, a = np.meshgrid(np.arange(0.1, 0.6, 0.01), np.linspace(0.3, math.pi - 0.3, 4))
    post = np.stack(
        [0.62 + 0.016 * np.cos(a.ravel()), 0.3 + 0.016 * np.sin(a.ravel()), z.ravel()], axis=1
    )
    points = np.concatenate([handle, post])
    ((found, members),) = find_bars(points, PlaneFitConfig())
    assert not board_edge(found, points[members], points, PlaneFitConfig())


def test_a_handle_jutting_from_a_box_past_its_crank_arm_is_found_without_the_boxs_strays():
    """An arm-crank trainer's handle juts out at the end of a crank arm running 0.5 cm beside the
    head's side face: handle and arm are one flat L-shaped cluster, no bar as a whole. Without
    the points within ``bar_link_m`` of the head's measured face (the arm's, here), its band
    holds the handle alone: a bar where the handle is, as the handle's strip is."""
    rng = np.random.default_rng(9)
    arm, _ = _patch(rng, (0.08, 0.14, 1.07), (0, 0, 1), (1, 0, 0), 0.1, 0.015, 0.01, 0.002)
    handle = _bar_top(rng, (0.18, 0.21, 1.05), (0, 1, 0), 0.016, 0.06, spacing=0.008)
    face = replace(_plane((0.0, 0.12, 1.05), 0.15, 0.1), normal=np.array([0.0, 1.0, 0.0]))
    points = np.concatenate([arm, handle])
    # The L is no bar, nor its one band: without the face, its strips are two bars, the arm's
    # and the handle's (_strip_bars; the handle's skewed by the points where they meet).
    arm_bar, handle_bar = (b for b, _ in find_bars(points, PlaneFitConfig()))
    assert abs(arm_bar.u_axis[0]) > 0.95 and abs(handle_bar.u_axis[1]) > 0.9
    ((bar, members),) = find_bars(points, PlaneFitConfig(), [face])
    np.testing.assert_allclose(bar.center[:2], (0.18, 0.21), atol=0.01)
    assert abs(bar.u_axis[1]) == pytest.approx(1.0, abs=0.02)  # along the handle
    assert bar.half_u == pytest.approx(0.06, abs=0.015)
    assert np.mean(members >= len(arm)) > 0.95  # the handle's points (and a corner of the arm)


def test_inlier_counts_are_the_points_near_each_plane_with_a_normal_like_its_own():
    from gat_sim.perception.planes import _SCORE_CHUNK, _inlier_counts

    rng = np.random.default_rng(4)
    pts = rng.uniform(-1, 1, (500, 3))
    pts[:200, 2] = rng.normal(0, 0.004, 200)  # 200 points on z = 0, 40 of them tilted
    nrm = rng.normal(size=(500, 3))
    nrm[:200] = [0.0, 0.0, 1.0]
    nrm[:40] = [0.0, np.sin(0.8), np.cos(0.8)]  # 46 deg off the plane's normal
    nrm /= np.linalg.norm(nrm, axis=1)[:, None]
    hyp = rng.normal(size=(3 * _SCORE_CHUNK + 5, 3))  # chunks and a remainder
    hyp[0] = [0.0, 0.0, -1.0]  # the plane, either sign
    hyp /= np.linalg.norm(hyp, axis=1)[:, None]
    offset = rng.normal(0, 0.3, len(hyp))
    offset[0] = 0.0
    tol = np.full(500, 0.01)
    cos_tol = math.cos(math.radians(25.0))
    counts = _inlier_counts(hyp, offset, pts, nrm, tol, cos_tol)
    near = np.abs(pts @ hyp.T - offset) <= tol[:, None]
    aligned = np.abs(nrm @ hyp.T) >= cos_tol
    assert counts.tolist() == np.count_nonzero(near & aligned, axis=0).tolist()
    in_plane = int(np.count_nonzero(np.abs(pts[:200, 2]) <= 0.01))
    assert counts[0] == in_plane - int(np.count_nonzero(np.abs(pts[:40, 2]) <= 0.01))
