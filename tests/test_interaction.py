import pytest

from gat_sim.errors import UnknownNameError
from planners.interaction import GroundingError, GroundingObject, ground_instruction

OBJECTS = [
    GroundingObject(
        "chair_01", "chair", ("seat", "back", "armrest_left", "armrest_right"), (1.0, 1.0)
    ),
    GroundingObject("chair_02", "chair", ("seat", "back"), (5.0, 7.5)),
    GroundingObject("table_01", "table", ("top",), (2.0, 1.0)),
    GroundingObject("rack_01", "rack", ("shelf_1", "shelf_2", "shelf_3"), (9.0, 4.0)),
    GroundingObject(
        "hand_trainer_01", "hand_trainer", ("head", "handle_left", "handle_right"), (6.0, 2.0)
    ),
    GroundingObject(
        "leg_trainer_01", "leg_trainer", ("seat", "pedal_left", "pedal_right"), (3.0, 6.0)
    ),
]
ALL = [f"{o.id}/{p}" for o in OBJECTS for p in o.parts]


def ground(text, **kw):
    return ground_instruction(text, OBJECTS, **kw)


def test_no_instruction_asks_for_every_surface():
    assert list(ground(None).surface_ids) == ALL
    assert list(ground("Disinfect everything.").surface_ids) == ALL


def test_a_category_selects_all_its_objects():
    assert ground("disinfect all chairs").object_ids == ("chair_01", "chair_02")


def test_a_part_restricts_the_surfaces():
    spec = ground("disinfect the backs of all chairs")
    assert spec.surface_ids == ("chair_01/back", "chair_02/back")


def test_parts_without_an_object_borrow_the_next_clause_objects():
    spec = ground("disinfect the seat and the back of chair_01")
    assert spec.surface_ids == ("chair_01/seat", "chair_01/back")


def test_clauses_add_up():
    spec = ground("clean the table tops, then the shelves of rack_01")
    assert spec.surface_ids == (
        "table_01/top",
        "rack_01/shelf_1",
        "rack_01/shelf_2",
        "rack_01/shelf_3",
    )


def test_training_devices_mean_both_kinds_and_parts_match_by_stem():
    spec = ground("disinfect the handles and pedals of the training devices")
    assert set(spec.surface_ids) == {
        "hand_trainer_01/handle_left",
        "hand_trainer_01/handle_right",
        "leg_trainer_01/pedal_left",
        "leg_trainer_01/pedal_right",
    }


def test_except_removes_objects():
    spec = ground("disinfect everything except the chairs")
    assert not any(s.startswith("chair") for s in spec.surface_ids)
    assert "table_01/top" in spec.surface_ids


def test_near_keeps_objects_close_to_the_reference():
    spec = ground("disinfect the chairs near the window", landmarks={"window": [(1.0, 0.0)]})
    assert spec.object_ids == ("chair_01",)
    spec = ground("disinfect the chair next to table_01")
    assert spec.object_ids == ("chair_01",)


def test_an_ambiguous_singular_takes_all_and_says_so():
    spec = ground("disinfect the chair")
    assert spec.object_ids == ("chair_01", "chair_02")
    assert any("ambiguous" in n for n in spec.notes)


def test_the_time_budget_is_parsed_in_seconds():
    assert ground("disinfect the tables within 20 minutes").time_budget_s == 1200.0
    assert ground("disinfect the racks in 1.5 h").time_budget_s == 5400.0
    assert ground("disinfect rack_01 in under 300 s").time_budget_s == 300.0


def test_an_unknown_object_id_is_an_error_listing_the_known_ones():
    with pytest.raises(UnknownNameError, match=r"chair_09.*valid: chair_01"):
        ground("disinfect chair_09")


def test_an_instruction_naming_nothing_known_is_refused():
    with pytest.raises(GroundingError, match="names no known object"):
        ground("make me a sandwich")


def test_a_selection_with_no_surface_is_refused():
    with pytest.raises(GroundingError, match="selects no surface"):
        ground("disinfect the pedals of the chairs")


@pytest.mark.parametrize(
    ("text", "word"),
    [
        ("'; DROP TABLE surfaces; -- disinfect chairs", "drop"),  # issue 17.8: added the tables
        ("don't disinfect the tables", "don't"),
        ("disinfect the chairs, do not touch the tables", "do not"),
        ("never disinfect the table", "never"),
    ],
)
def test_negations_and_other_commands_are_refused_not_read_as_targets(text, word):
    with pytest.raises(GroundingError, match=f"says '{word}'|says \"{word}\""):
        ground_instruction(text, OBJECTS)


def test_but_not_is_still_an_exclusion():
    spec = ground_instruction("disinfect everything but not the tables", OBJECTS)
    assert spec.surface_ids and not any(s.startswith("table") for s in spec.surface_ids)


def test_a_zero_time_budget_is_refused():
    with pytest.raises(GroundingError, match="budget must be a positive"):
        ground_instruction("disinfect the chairs within 0 minutes", OBJECTS)
