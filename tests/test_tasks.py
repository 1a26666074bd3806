import json

import pytest

from gat_sim.errors import SequenceFormatError
from gat_sim.tasks import Op, Subtask, object_of, parse_sequence, sequence_to_json


def test_a_sequence_round_trips_through_json():
    seq = [
        Subtask(Op.NAVIGATE, target="chair_03"),
        Subtask(Op.UVC_ON),
        Subtask(Op.DISINFECT, target="chair_03/back", dwell_s=12.5),
        Subtask(Op.UVC_OFF),
        Subtask(Op.NAVIGATE, pose=(1.0, 2.0, 0.5)),
    ]
    text = json.dumps(sequence_to_json(seq))
    assert parse_sequence(text) == seq
    assert json.loads(text)[2] == {"op": "DISINFECT", "target": "chair_03/back", "dwell_s": 12.5}


def test_the_plan_output_wrapper_is_accepted():
    assert parse_sequence('{"sequence": [{"op": "UVC_ON"}]}') == [Subtask(Op.UVC_ON)]


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("[{'op': 1}", "not valid JSON"),
        ('[{"op": "FLY"}]', "unknown op 'FLY'; valid: NAVIGATE"),
        ('[{"op": "UVC_ON", "target": "x"}]', "does not take ['target']"),
        ('[{"op": "DISINFECT", "target": "chair_03"}]', "surface id"),
        ('[{"op": "DISINFECT", "target": "a/b", "dwell_s": -1}]', "> 0 s"),
        ('[{"op": "DISINFECT", "target": "a/b", "dwell_s": NaN}]', "finite"),
        ('[{"op": "NAVIGATE"}]', "exactly one of target and pose"),
        ('{"plan": []}', "got keys ['plan']"),
        ('"UVC_ON"', "expected a list"),
    ],
)
def test_malformed_sequences_are_refused_with_a_message_that_says_why(text, message):
    with pytest.raises(SequenceFormatError, match=None) as info:
        parse_sequence(text)
    assert message in str(info.value)


def test_errors_name_the_position_of_the_bad_subtask():
    with pytest.raises(SequenceFormatError, match="subtask 1"):
        parse_sequence('[{"op": "UVC_ON"}, {"op": "NOPE"}]')


def test_object_of_strips_the_part():
    assert object_of("rack_01/shelf_2") == "rack_01"
    assert object_of("rack_01") == "rack_01"


def test_a_dwell_up_to_the_longest_time_budget_is_kept_and_a_longer_one_is_refused():
    from gat_sim.budget import MAX_TIME_BUDGET_S

    at_bound = Subtask(Op.DISINFECT, target="a/b", dwell_s=MAX_TIME_BUDGET_S)
    assert at_bound.dwell_s == 86400.0
    for dwell in (MAX_TIME_BUDGET_S * (1 + 1e-12), 1e6, 1e308):
        with pytest.raises(SequenceFormatError) as info:
            Subtask(Op.DISINFECT, target="a/b", dwell_s=dwell)
        assert str(info.value) == (
            "dwell_s must be at most 86400 s, the longest time budget (a longer dwell fits no "
            f"plan), got {dwell!r}"
        )


def test_a_plan_file_with_an_over_long_dwell_is_refused_naming_the_subtask():
    text = '[{"op": "UVC_ON"}, {"op": "DISINFECT", "target": "a/b", "dwell_s": 1e7}]'
    with pytest.raises(SequenceFormatError, match=r"^subtask 1: dwell_s must be at most 86400 s"):
        parse_sequence(text)


@pytest.mark.parametrize("dwell", [True, "5"])
def test_a_dwell_that_is_not_a_number_is_refused(dwell):
    with pytest.raises(SequenceFormatError, match="dwell_s must be a number"):
        Subtask(Op.DISINFECT, target="a/b", dwell_s=dwell)
