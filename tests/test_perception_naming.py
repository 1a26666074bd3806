"""Part names for measured planes: template names for known categories, plane_k otherwise."""

import numpy as np

from gat_sim.perception.naming import known_categories, missing_part_spots, name_planes, part_slots
from gat_sim.perception.planes import MeasuredPlane

UP = (0.0, 0.0, 1.0)


def _plane(center, normal, hu=0.2, hv=0.2):
    n = np.asarray(normal, float)
    u = np.array([1.0, 0, 0]) if abs(n[0]) < 0.9 else np.array([0, 1.0, 0])
    return MeasuredPlane(np.asarray(center, float), n, u, hu, hv, "rect", 100, 0.002)


def test_known_categories_are_the_catalogs():
    assert set(known_categories()) == {"chair", "table", "rack", "hand_trainer", "leg_trainer"}
    assert part_slots("walker") == {}


def test_a_chair_seat_back_and_armrests_get_their_names_and_sides():
    # The chair faces +y (its back's normal): left is -x.
    planes = [
        _plane((0, 0, 0.46), UP),
        _plane((0, -0.22, 0.67), (0, 1, 0), 0.22, 0.21),
        _plane((-0.25, 0, 0.68), UP, 0.025, 0.2),
        _plane((0.25, 0, 0.68), UP, 0.025, 0.2),
        _plane((0, 0.23, 0.3), (0, 1, 0), 0.2, 0.02),
    ]
    names = name_planes("chair", planes)
    assert names == ["seat", "back", "armrest_left", "armrest_right", "plane_0"]


def test_racks_shelves_are_named_by_height():
    planes = [_plane((0, 0, z), UP, 0.2, 0.45) for z in (1.0, 0.3, 0.65)]
    assert name_planes("rack", planes) == ["shelf_2", "shelf_0", "shelf_1"]


def test_an_unknown_category_gets_plane_k_by_decreasing_area():
    planes = [_plane((0, 0, 0.9), UP, 0.1, 0.1), _plane((0, 0, 0.5), UP, 0.3, 0.3)]
    assert name_planes("walker", planes) == ["plane_1", "plane_0"]


def test_the_back_is_the_face_towards_the_seat_not_its_rear():
    # Chair facing +y: the back's front face (normal +y, towards the seat) at y = -0.21, its
    # rear face (normal -y) at y = -0.23, both as large and as high.
    planes = [
        _plane((0, 0, 0.46), UP),
        _plane((0, -0.23, 0.67), (0, -1, 0), 0.22, 0.21),
        _plane((0, -0.21, 0.67), (0, 1, 0), 0.22, 0.21),
    ]
    assert name_planes("chair", planes) == ["seat", "plane_0", "back"]


def _bar(center, half_len=0.12, radius=0.016):
    return MeasuredPlane(
        np.asarray(center, float),
        np.array(UP),
        np.array([1.0, 0, 0]),
        half_len,
        radius,
        "rect",
        60,
        0.004,
        bar=True,
    )


def test_a_bar_is_named_after_a_part_no_wider_than_a_bar_never_a_pedal():
    # The pedal trainer's pedals are 12 x 10 cm tops at 0.315 m: a bar at that height (a crank)
    # is no pedal, a plane there is.
    bar_at_pedal = _bar((0.3, 0.0, 0.33))
    assert name_planes("leg_trainer", [bar_at_pedal]) == ["plane_0"]
    pedal = _plane((0.12, 0.13, 0.315), UP, 0.06, 0.05)
    assert name_planes("leg_trainer", [pedal])[0].startswith("pedal_")
    # A chair's armrest top is 5 cm wide: a bar may be one.
    seat = _plane((0, 0, 0.46), UP)
    back = _plane((0, -0.22, 0.67), (0, 1, 0), 0.22, 0.21)
    arm = _bar((-0.25, 0, 0.68), 0.2, 0.02)
    assert name_planes("chair", [seat, back, arm]) == ["seat", "back", "armrest_left"]
    # With a narrower bar limit the armrest is too wide for it.
    narrow = name_planes("chair", [seat, back, arm], bar_max_radius_m=0.02)
    assert narrow == ["seat", "back", "plane_0"]


def test_a_plane_far_from_where_the_layout_puts_its_part_is_not_named_after_it():
    # Seat and back fix the chair's pose (it faces +y); a strip at armrest height 0.5 m off to
    # the side, closer to an armrest in area than the true left armrest, is another object's.
    planes = [
        _plane((0, 0, 0.46), UP),
        _plane((0, -0.22, 0.67), (0, 1, 0), 0.22, 0.21),
        _plane((-0.25, 0, 0.68), UP, 0.037, 0.195),  # the left armrest, wider as measured
        _plane((0.25, 0, 0.68), UP, 0.025, 0.2),
        _plane((-0.75, 0, 0.68), UP, 0.025, 0.2),
    ]
    assert name_planes("chair", planes) == [
        "seat",
        "back",
        "armrest_left",
        "armrest_right",
        "plane_0",
    ]


def test_a_swapped_pair_is_registered_both_ways_and_named_by_where_it_sits():
    # A pedal trainer facing +x (console behind the pedals): the pedal at +y is the left one.
    planes = [
        _plane((-0.12, 0, 0.94), UP, 0.08, 0.15),
        _plane((0.12, 0.13, 0.315), UP, 0.06, 0.05),
        _plane((0.12, -0.13, 0.315), UP, 0.06, 0.05),
    ]
    assert name_planes("leg_trainer", planes) == ["console", "pedal_left", "pedal_right"]
    turned = [
        _plane((-p.center[1], p.center[0], p.center[2]), UP, p.half_u, p.half_v) for p in planes
    ]  # the same trainer turned 90 degrees: facing +y, its left is -x
    assert name_planes("leg_trainer", turned) == ["console", "pedal_left", "pedal_right"]


def test_a_missing_part_is_looked_for_where_the_registered_template_puts_it():
    # The pedal trainer facing +x turned 90 degrees (its left is -x): console and right pedal
    # measured, the left pedal not. The template registered to them puts it at (-0.13, 0.12).
    planes = [_plane((0, -0.12, 0.94), UP, 0.08, 0.15), _plane((0.13, 0.12, 0.315), UP, 0.06, 0.05)]
    names = name_planes("leg_trainer", planes)
    assert names[0] == "console" and names[1].startswith("pedal_")
    spots = missing_part_spots("leg_trainer", planes)
    # The other pedal: two parts fix the pose only up to a reflection across the line through
    # them, so both of its spots are looked at; the measured pedal's own is left out.
    other = {"pedal_left": "pedal_right"}.get(names[1], "pedal_left")
    assert [s.part for s, _ in spots] == [other, other]
    assert any(np.allclose(at, (-0.13, 0.12, 0.315), atol=0.01) for _, at in spots)
    assert all(np.linalg.norm(at[:2] - (0.13, 0.12)) > 0.1 for _, at in spots)
    # Nothing to look for once every upward part is named, or without a pose, or unknown.
    both = [*planes, _plane((-0.13, 0.12, 0.315), UP, 0.06, 0.05)]
    assert missing_part_spots("leg_trainer", both) == []
    assert missing_part_spots("leg_trainer", planes[:1]) == []
    assert missing_part_spots("walker", planes) == []


def test_an_upward_plane_is_named_within_a_few_centimetres_of_its_parts_height_and_45_deg():
    """A pedal trainer facing +x: its crank housing's top (0.42 m, 10.5 cm above the pedals,
    no surface of the template) is no pedal; the pedal it stands beside, measured 28 deg off
    level (the fit's error on a small edged plane), is."""
    console = _plane((-0.12, 0, 0.94), UP, 0.08, 0.15)
    housing = _plane((0.0, 0.0, 0.42), UP, 0.12, 0.07)
    tilt = np.radians(28.0)
    pedal = _plane((0.12, -0.13, 0.303), (np.sin(tilt), 0.0, np.cos(tilt)), 0.05, 0.045)
    assert name_planes("leg_trainer", [console, housing]) == ["console", "plane_0"]
    assert name_planes("leg_trainer", [console, housing, pedal]) == [
        "console",
        "plane_0",
        "pedal_right",
    ]
    # With the side parts' 12 cm for upward ones too, the housing takes a pedal's name.
    loose = name_planes("leg_trainer", [console, housing], max_dz_up_m=0.12)
    assert loose[1].startswith("pedal_")


def test_of_two_planes_at_one_part_the_one_nearer_its_orientation_takes_the_name():
    """Seed 1's pedal trainer: RANSAC cut two planes from its right pedal, 2.6 and 26 deg off
    level, a centimetre apart in height; the level one is the pedal's top."""
    console = _plane((-0.12, 0, 0.94), UP, 0.08, 0.15)
    left = _plane((0.12, 0.13, 0.315), UP, 0.06, 0.05)
    tilt = np.radians(26.0)
    edge = _plane((0.12, -0.13, 0.31), (np.sin(tilt), 0.0, np.cos(tilt)), 0.05, 0.045)
    level = np.radians(2.6)
    top = _plane((0.12, -0.13, 0.30), (np.sin(level), 0.0, np.cos(level)), 0.05, 0.045)
    planes = [console, left, edge, top]
    assert name_planes("leg_trainer", planes) == ["console", "pedal_left", "plane_0", "pedal_right"]
    untilted = name_planes("leg_trainer", planes, tilt_weight_m=0.0)
    assert untilted == ["console", "pedal_left", "pedal_right", "plane_0"]  # 1 cm of height


def test_a_crank_arm_beside_one_handle_does_not_take_the_other_handles_name():
    # An arm-crank trainer facing +x (no-prior seed 1's, in its own frame): the head's top at
    # 1.15 m, the handles' tops at 1.066 m at (0.18, +-0.21), a crank arm's top at 1.07 m at
    # (0.08, -0.14): a bar nearer a handle's area than the left handle's plane, which the fit
    # made 15 x 7 cm. By cost alone both handle names go to the two bars on the right; the
    # template registered to the three puts neither handle near a plane.
    head = _plane((0.0, 0.0, 1.15), UP, 0.14, 0.11)
    crank_arm = _bar((0.08, -0.17, 1.069), 0.104, 0.019)
    handle_right = _bar((0.16, -0.24, 1.067), 0.049, 0.014)
    handle_left = _plane((0.18, 0.18, 1.064), (0.09, -0.01, 1.0), 0.076, 0.034)
    names = name_planes("hand_trainer", [head, crank_arm, handle_right, handle_left])
    assert names[0] == "head"
    assert names[2:] == ["handle_right", "handle_left"]
    assert names[1].startswith("plane_")
