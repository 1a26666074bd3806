"""Perceived objects as planner objects: the coverage margin and where neighbours bound it."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from gat_sim.errors import UnreachableError
from gat_sim.executor import Executor
from gat_sim.perception.instances import (
    BEHIND_TOL_M,
    COVERAGE_MARGIN_M,
    HAND_REACH_M,
    edge_margins,
    perceived_instance,
    within_reach,
)
from gat_sim.perception.perceiver import PerceivedObject
from gat_sim.perception.planes import MeasuredPlane
from gat_sim.scene import sample_scene

X, Y, Z = np.eye(3)
M = COVERAGE_MARGIN_M


def _plane(center, normal, u_axis, half_u, half_v, shape="rect"):
    return MeasuredPlane(
        np.asarray(center, float), normal, u_axis, half_u, half_v, shape, 500, 0.001
    )


# A chair's seat (0.4 x 0.4 m at 0.46 m), its back standing on the rear edge (x = -0.2,
# facing +x) and an armrest 0.22 m above the seat's +y side.
SEAT = _plane((0.0, 0.0, 0.46), Z, X, 0.2, 0.2)
BACK = _plane((-0.2, 0.0, 0.61), X, Y, 0.2, 0.15)  # v = normal x u = up
ARMREST = _plane((0.0, 0.23, 0.68), Z, X, 0.2, 0.025)


def test_a_lone_plane_grows_by_the_margin_on_every_side():
    assert edge_margins(SEAT, [], M) == (M, M, M, M)


def test_a_seat_does_not_grow_into_the_back_standing_on_its_rear_edge():
    up, un, vp, vn = edge_margins(SEAT, [BACK], M)
    assert (up, vp, vn) == (M, M, M)
    assert un == pytest.approx(0.0, abs=1e-12)


def test_a_back_does_not_grow_into_the_seat_but_its_sides_still_do():
    """The bottom side runs along the seat; the sides only touch it at their lower end."""
    up, un, vp, vn = edge_margins(BACK, [SEAT], M)
    assert (up, un, vp) == (M, M, M)
    assert vn == pytest.approx(0.0, abs=1e-12)


def test_an_armrest_above_a_seat_side_bounds_it_through_its_projection():
    """The armrest is 22 cm above the seat (3-D gap 0.22 m), but its projection onto the seat
    starts 0.5 cm beyond the side: the side grows by that much only."""
    up, un, vp, vn = edge_margins(SEAT, [ARMREST], M)
    assert (up, un, vn) == (M, M, M)
    assert vp == pytest.approx(0.23 - 0.025 - 0.2)
    # Below the seat (behind it, farther than the margin) it bounds nothing.
    under = _plane((0.0, 0.23, 0.2), Z, X, 0.2, 0.025)
    assert edge_margins(SEAT, [under], M) == (M, M, M, M)


def test_a_neighbour_behind_the_plane_bounds_none_of_its_sides():
    """The seat's own front edge face, a 4 cm strip hanging from its +x side that the fit puts
    up to 2 cm above the top, and a leg under it bound nothing; the back still does."""
    edge = _plane((0.2, 0.0, 0.46), X, Y, 0.2, 0.03)  # v = up: from 0.43 to 0.49 m
    leg = _plane((0.18, 0.18, 0.23), X, Y, 0.02, 0.23)
    assert edge_margins(SEAT, [edge, leg], M) == (M, M, M, M)
    up, un, vp, vn = edge_margins(SEAT, [edge, leg, BACK], M)
    assert (up, vp, vn) == (M, M, M)
    assert un == pytest.approx(0.0, abs=1e-12)
    # Rising farther in front than BEHIND_TOL_M (a rim above the top), it bounds the side.
    rim = _plane((0.2, 0.0, 0.46 + BEHIND_TOL_M), X, Y, 0.2, 0.03)
    assert edge_margins(SEAT, [rim], M)[0] == pytest.approx(0.0, abs=1e-12)


def test_the_planner_surface_grows_asymmetrically_where_a_neighbour_bounds_it():
    obj = PerceivedObject(0, "chair", (SEAT, BACK), ("seat", "back"), (), 3, 1000)
    inst = perceived_instance(obj)
    assert inst is not None
    surfaces = {s.id.split("/")[1]: s for s in inst.surfaces()}
    seat = surfaces["seat"]
    # -x side stays at the back (x = -0.2), the +x side grows by the margin.
    extent_x = seat.half_u if abs(seat.u_axis @ X) > 0.99 else seat.half_v
    assert extent_x == pytest.approx(0.2 + M / 2)
    assert seat.center[0] == pytest.approx(M / 2)
    assert seat.center[0] - extent_x == pytest.approx(-0.2)
    back = surfaces["back"]
    assert back.center[2] - back.half_v == pytest.approx(0.46)  # its bottom stays on the seat
    assert back.center[2] + back.half_v == pytest.approx(0.76 + M)


def test_a_disk_grows_by_its_smallest_side_margin():
    disk = _plane((0.0, 0.0, 0.46), Z, X, 0.2, 0.2, "disk")
    obj = PerceivedObject(0, "stool", (disk, BACK), ("plane_0", "plane_1"), (), 3, 1000)
    inst = perceived_instance(obj)
    assert inst is not None
    (top,) = [s for s in inst.surfaces() if s.id.endswith("/plane_0")]
    assert top.shape == "disk" and top.half_u == top.half_v == pytest.approx(0.2)
    np.testing.assert_allclose(top.center, disk.center, atol=1e-12)


def test_an_unknown_categorys_facet_is_a_part_but_no_surface():
    post = dataclasses.replace(_plane((0.25, 0.0, 0.3), X, Z, 0.15, 0.02), facet=True)
    unknown = perceived_instance(
        PerceivedObject(0, "stool", (SEAT, post), ("plane_0", "plane_1"), (), 3, 1000)
    )
    assert unknown is not None
    assert [s.id for s in unknown.surfaces()] == ["stool_p00/plane_0"]
    assert [p.name for p in unknown.geometry.parts] == ["plane_0", "plane_1"]
    # A known category's template names its narrow parts: a named armrest stays a surface.
    armrest = dataclasses.replace(ARMREST, facet=True)
    known = perceived_instance(
        PerceivedObject(0, "chair", (SEAT, armrest), ("seat", "armrest_left"), (), 3, 1000)
    )
    assert known is not None
    assert sorted(s.id for s in known.surfaces()) == ["chair_p00/armrest_left", "chair_p00/seat"]


def test_an_unknown_categorys_sparse_plane_is_no_part_and_no_surface():
    """A walker's side frame, posts and rail RANSAC joined into one plane, is mostly empty
    space: no surface to dose, and no slab walling in the seat's lamp poses."""
    frame = dataclasses.replace(_plane((0.0, 0.3, 0.45), Y, X, 0.3, 0.45), sparse=True)
    walker = perceived_instance(
        PerceivedObject(0, "walker", (SEAT, frame), ("plane_0", "plane_1"), (), 3, 1000)
    )
    assert walker is not None
    assert [s.id for s in walker.surfaces()] == ["walker_p00/plane_0"]
    assert [p.name for p in walker.geometry.parts] == ["plane_0"]


def test_a_known_categorys_unnamed_strip_or_bar_is_an_obstacle_and_a_wide_one_is_not():
    """A table leg's side (a strip) and a bar its template names none of are parts of the
    believed room, no surfaces; an unnamed plane wider than a bar is neither (it may span
    several struts and the empty space between them)."""
    top = _plane((0.0, 0.0, 0.75), Z, X, 0.6, 0.4)
    leg = dataclasses.replace(_plane((0.55, 0.35, 0.37), X, Z, 0.37, 0.02), facet=True)
    bar = dataclasses.replace(_plane((-0.55, 0.35, 0.37), X, Z, 0.37, 0.02), bar=True)
    apron = _plane((0.0, -0.4, 0.6), -Y, X, 0.6, 0.1)
    names = ("top", "plane_0", "plane_1", "plane_2")
    table = perceived_instance(PerceivedObject(0, "table", (top, leg, bar, apron), names, (), 3, 1))
    assert table is not None
    assert [s.id for s in table.surfaces()] == ["table_p00/top"]
    assert sorted(p.name for p in table.geometry.parts) == ["plane_0", "plane_1", "top"]
    leg_part = next(p for p in table.geometry.parts if p.name == "plane_0")
    assert leg_part.size[2] == pytest.approx(0.37, abs=1e-6)  # half the leg's height, measured


def test_a_sweep_falls_back_to_the_measured_plane_when_the_grown_one_is_infeasible():
    """The seat grown past reach has no feasible sweep; with the measured plane as its fallback
    the same id is swept (the true seat's geometry here), and without one it stays refused."""
    scene = sample_scene(0, n_objects=2, n_bystanders=0)
    true = scene.surface("chair_00/seat")
    sid = "chair_p00/seat"
    ex = Executor(scene, surfaces_tracked=["chair_00/seat"])
    ex.measured_surfaces = {sid: dataclasses.replace(true, id=sid, half_u=1.5, half_v=1.5)}
    pose = ex.approach_pose_of("chair_00")
    q = ex.data.qpos.copy()
    q[ex.index.qpos_adr[:3]] = pose
    with pytest.raises(UnreachableError):
        ex.sweeps.plan(sid, q)
    ex.sweeps.clear()
    ex.sweeps.fallback = {sid: dataclasses.replace(true, id=sid)}
    plan = ex.sweeps.plan(sid, q)
    reference = ex.sweeps.plan("chair_00/seat", q)
    np.testing.assert_array_equal(
        [v.lamp_position for v in plan.viewpoints], [v.lamp_position for v in reference.viewpoints]
    )


def _tilted(axis, deg, vec):
    """``vec`` turned by ``deg`` about ``axis`` (x or y)."""
    c, s = np.cos(np.radians(deg)), np.sin(np.radians(deg))
    rot = (
        np.array([[1, 0, 0], [0, c, -s], [0, s, c]])
        if axis == "x"
        else np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])
    )
    return rot @ np.asarray(vec, float)


def test_a_known_categorys_named_planes_are_levelled_or_upright_as_their_template_parts():
    """A pedal measured 20 deg off level and a backrest 10 deg off upright (the fit's error on
    small, edged planes) become level and upright; the extents stay; an unknown category keeps
    what was measured."""
    pedal = _plane((0.5, 0.13, 0.315), _tilted("x", 20, Z), X, 0.06, 0.05)
    backrest = _plane((-0.5, 0.0, 0.82), _tilted("y", 10, X), Y, 0.2, 0.22)
    planes = (SEAT, pedal, backrest)
    known = perceived_instance(
        PerceivedObject(0, "leg_trainer", planes, ("seat", "pedal_left", "backrest"), (), 3, 1000)
    )
    assert known is not None
    by_part = {s.id.split("/")[1]: s for s in known.surfaces()}
    np.testing.assert_allclose(by_part["pedal_left"].normal, Z, atol=1e-9)
    assert abs(by_part["pedal_left"].u_axis @ X) == pytest.approx(1.0)
    assert by_part["backrest"].normal[2] == pytest.approx(0.0, abs=1e-9)
    assert by_part["backrest"].normal @ X == pytest.approx(1.0)
    assert abs(by_part["backrest"].u_axis @ Y) == pytest.approx(1.0)  # u stays horizontal
    # The unknown category's plane is within hands' reach (HAND_REACH_M), as a pedal is not.
    within = (SEAT, dataclasses.replace(pedal, center=np.array([0.5, 0.13, 0.6])), backrest)
    unknown = perceived_instance(
        PerceivedObject(0, "stool", within, ("plane_0", "plane_1", "plane_2"), (), 3, 1000)
    )
    assert unknown is not None
    tilted = {s.id.split("/")[1]: s for s in unknown.surfaces()}["plane_1"]
    assert tilted.normal @ Z == pytest.approx(np.cos(np.radians(20)))


def test_an_unknown_categorys_upright_plane_is_a_surface_only_within_hands_reach():
    """A cabinet's side from the floor to its top (0.78 m) is planned from the lowest reach
    height up (the top edge grown by the margin); a base plate near the floor is a part, no
    surface; a known category's pedal, below the reach, stays a surface (its template names it)."""
    lo, hi = HAND_REACH_M
    side = _plane((0.0, 0.0, 0.39), Y, Z, 0.39, 0.2)  # u up, from z = 0 to 0.78
    plate = _plane((0.3, 0.0, 0.04), Z, X, 0.25, 0.2)
    cabinet = perceived_instance(
        PerceivedObject(0, "cabinet", (side, plate), ("plane_0", "plane_1"), (), 3, 1000)
    )
    assert cabinet is not None
    (planned,) = cabinet.surfaces()
    assert planned.id == "cabinet_p00/plane_0"
    assert planned.center[2] - planned.half_u == pytest.approx(lo)
    assert planned.center[2] + planned.half_u == pytest.approx(0.78 + M)
    assert planned.half_v == pytest.approx(0.2 + M)
    assert [p.name for p in cabinet.geometry.parts] == ["plane_0", "plane_1"]  # both obstacles
    # With u pointing down the +u side is the bottom, moved in; wholly above the reach: none.
    flipped = dataclasses.replace(side, u_axis=-Z, normal=-Y)
    assert within_reach(flipped, (M, M, M, M)) == pytest.approx((-lo, M, M, M))
    assert within_reach(_plane((0.0, 0.0, hi + 0.3), Y, Z, 0.2, 0.2), (M, M, M, M)) is None
    pedal = _plane((0.0, 0.0, 0.315), Z, X, 0.06, 0.05)
    trainer = perceived_instance(
        PerceivedObject(0, "leg_trainer", (pedal,), ("pedal_left",), (), 3, 1000)
    )
    assert trainer is not None and [s.id for s in trainer.surfaces()] == [
        "leg_trainer_p00/pedal_left"
    ]
