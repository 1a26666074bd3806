import math

import mujoco
import numpy as np
import pytest

from gat_sim.catalog import (
    VARIANTS,
    Category,
    ObjectInstance,
    Part,
    UsageHistory,
    make_geometry,
)
from gat_sim.errors import UnknownNameError
from gat_sim.footprints import Pose2D

ALL = [(c, v) for c in Category for v in VARIANTS[c]]
USAGE = UsageHistory(2.0, (1, 2, 3))


def _inside(part: Part, p: np.ndarray) -> bool:
    d = p - np.array(part.center)
    if part.shape == "box":
        return bool(np.all(np.abs(d) <= np.array(part.size) + 1e-12))
    axis = "xyz".index(part.axis)
    radial = np.delete(d, axis)
    return bool(np.hypot(*radial) <= part.size[0] and abs(d[axis]) <= part.size[1])


@pytest.mark.parametrize(("category", "variant"), ALL)
def test_every_surface_lies_on_the_face_of_its_part_with_an_outward_normal(category, variant):
    geom = make_geometry(category, variant)
    assert geom.surfaces, "every variant declares surfaces"
    for s in geom.surfaces:
        part = geom.part(s.part)
        c, n = np.array(s.center), np.array(s.normal)
        assert np.linalg.norm(n) == pytest.approx(1.0)
        assert _inside(part, c - 1e-3 * n), f"{variant}/{s.part}: center not on the part"
        assert not _inside(part, c + 1e-3 * n), f"{variant}/{s.part}: normal points inwards"


@pytest.mark.parametrize(("category", "variant"), ALL)
def test_surfaces_sit_between_0_3_and_1_6_m_where_the_lamp_can_reach(category, variant):
    for s in make_geometry(category, variant).surfaces:
        assert 0.29 <= s.center[2] <= 1.61


def test_chairs_have_the_cited_seat_height_and_the_variants_differ_in_back_and_armrests():
    heights = {}
    for v in VARIANTS[Category.CHAIR]:
        geom = make_geometry("chair", v)
        seat = next(s for s in geom.surfaces if s.part == "seat")
        assert seat.center[2] == pytest.approx(0.46)
        heights[v] = geom.part("back").z_range()[1]
        parts = {s.part for s in geom.surfaces}
        assert ({"armrest_left", "armrest_right"} <= parts) == v.endswith("_armrests")
    assert heights["low_back"] == pytest.approx(0.78)
    assert heights["high_back"] == pytest.approx(1.05)


def test_table_tops_are_0_75_m_high_with_the_catalogue_areas():
    areas = {v: make_geometry("table", v).surfaces[0] for v in VARIANTS[Category.TABLE]}
    assert all(s.center[2] == pytest.approx(0.75) for s in areas.values())
    assert areas["round_90"].shape == "disk"
    assert 4 * areas["rect_160x80"].half_u * areas["rect_160x80"].half_v == pytest.approx(1.28)


@pytest.mark.parametrize("n", [3, 4, 5])
def test_racks_have_as_many_shelf_surfaces_as_their_variant_says(n):
    geom = make_geometry("rack", f"shelves_{n}")
    shelves = [s for s in geom.surfaces if s.part.startswith("shelf_")]
    assert len(shelves) == n
    assert shelves[0].center[2] == pytest.approx(0.30)
    assert max(s.center[2] for s in shelves) == pytest.approx(geom.height)


def test_unknown_categories_and_variants_list_the_valid_ones():
    with pytest.raises(UnknownNameError, match="valid: chair, table, rack"):
        make_geometry("sofa", "x")
    with pytest.raises(UnknownNameError, match="valid: shelves_3, shelves_4, shelves_5"):
        make_geometry("rack", "shelves_9")


def test_posing_rotates_surfaces_and_footprints_with_the_object():
    geom = make_geometry("chair", "mid_back")
    obj = ObjectInstance("chair_03", geom, Pose2D(2.0, 3.0, math.pi / 2), USAGE)
    back = next(s for s in obj.surfaces() if s.part == "back")
    np.testing.assert_allclose(back.normal, [0, 1, 0], atol=1e-12)  # front of the chair is +y
    assert back.id == "chair_03/back" and back.object_id == "chair_03"
    np.testing.assert_allclose(back.center[:2], [2.0, 3.0 - 0.2], atol=1e-12)
    xmin, ymin, xmax, ymax = obj.aabb_xy()
    assert (xmin, xmax) == pytest.approx((2.0 - 0.23, 2.0 + 0.23))
    assert (ymin, ymax) == pytest.approx((3.0 - 0.23, 3.0 + 0.23))
    assert {f.source for f in obj.footprints()} == {"chair_03"}


def test_objects_become_mocap_bodies_with_a_visual_and_a_collision_geom_per_part():
    spec = mujoco.MjSpec()
    geom = make_geometry("table", "rect_120x80")
    ObjectInstance("table_01", geom, Pose2D(1.0, 1.0, 0.3), USAGE).add_to_spec(spec)
    model = spec.compile()
    body = model.body("table_01")
    assert model.body_mocapid[body.id] == 0
    for part in geom.parts:
        visual = model.geom(f"table_01/{part.name}")
        collision = model.geom(f"table_01/{part.name}/collision")
        assert visual.group[0] == 2 and visual.contype[0] == 0 and visual.conaffinity[0] == 0
        assert collision.group[0] == 3 and collision.contype[0] == 2
        assert collision.conaffinity[0] == 1


def test_a_usage_history_estimates_its_rate_by_the_mean_count():
    assert USAGE.mean_per_day == pytest.approx(2.0)
    assert UsageHistory(1.0, ()).mean_per_day == 0.0
