"""Tests of envs.actions: the subtask <-> action encoding."""

import math
import re

import numpy as np
import pytest

from envs.actions import (
    ACTION_RESOLUTION,
    END_OP,
    MAX_DWELL_S,
    TARGET_SLOTS,
    ActionCodec,
    TargetTable,
    action_space,
)
from gat_sim.errors import InvalidArgumentError, SequenceFormatError, UnknownNameError
from gat_sim.knowledge import knowledge_from_prior
from gat_sim.room import default_room
from gat_sim.scene import sample_scene
from gat_sim.tasks import Op, Subtask


@pytest.fixture(scope="module")
def codec():
    view = knowledge_from_prior(sample_scene(0, n_objects=3, n_bystanders=0))
    return ActionCodec(TargetTable.from_knowledge(view), default_room().bounds)


def test_the_table_lists_each_object_followed_by_its_surfaces(codec):
    ids = codec.table.ids
    assert ids[0] == "chair_00" and ids[1].startswith("chair_00/")
    assert codec.table.slot_of("chair_00") == 1 and codec.table.id_of(1) == "chair_00"
    assert codec.table.id_of(0) is None
    assert all("/" in ids[k - 1] for k in codec.table.surface_slots())


@pytest.mark.parametrize(
    "subtask",
    [
        Subtask(Op.NAVIGATE, target="chair_00"),
        Subtask(Op.NAVIGATE, pose=(3.25, 4.5, -2.0)),
        Subtask(Op.PERCEIVE, target="chair_01"),
        Subtask(Op.UVC_ON),
        Subtask(Op.DISINFECT, target="chair_00/back"),
        Subtask(Op.DISINFECT, target="chair_00/seat", dwell_s=12.5),
        Subtask(Op.UVC_OFF),
    ],
)
def test_every_subtask_round_trips_through_an_action_in_the_space(codec, subtask):
    action = codec.encode(subtask)
    assert action in action_space()
    back = codec.decode(action)
    assert back.op is subtask.op and back.target == subtask.target
    if subtask.dwell_s is None:
        assert back.dwell_s is None
    else:
        assert abs(back.dwell_s - subtask.dwell_s) <= ACTION_RESOLUTION * subtask.dwell_s
    if subtask.pose is not None:
        b = codec.bounds
        half = np.array([(b.xmax - b.xmin) / 2, (b.ymax - b.ymin) / 2, math.pi])
        yaw = math.remainder(subtask.pose[2], 2 * math.pi)
        err = np.abs(np.subtract(back.pose, (*subtask.pose[:2], yaw)))
        assert np.all(err <= ACTION_RESOLUTION * half)


def test_the_action_boxes_are_float32_and_encoded_actions_are_too(codec):
    space = action_space()
    assert space["dwell"].dtype == np.float32 and space["pose"].dtype == np.float32
    a = codec.encode(Subtask(Op.DISINFECT, target="chair_00/seat", dwell_s=12.5))
    assert a["dwell"].dtype == np.float32 and a["pose"].dtype == np.float32


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        ("pose", np.zeros(7), r"action\['pose'\] must have shape \(3,\), got shape \(7,\)"),
        (
            "dwell",
            np.zeros((1, 2)),
            r"action\['dwell'\] must have shape \(1,\), got shape \(1, 2\)",
        ),
        ("pose", ["a", "b", "c"], r"action\['pose'\] must be 3 number\(s\), got \['a', 'b', 'c'\]"),
        ("dwell", np.array([np.nan]), r"action\['dwell'\] must be finite, got array\(\[nan\]"),
        ("op", 2.5, r"action\['op'\] must be an integer, got 2.5"),
        ("target", "chair_00", r"action\['target'\] must be an integer, got 'chair_00'"),
    ],
)
def test_an_action_not_of_the_space_form_is_refused_naming_the_bad_value(
    codec, field, value, message
):
    action = {**codec.encode(Subtask(Op.UVC_ON)), field: value}
    with pytest.raises(InvalidArgumentError, match=message):
        codec.decode(action)


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("dwell", np.array([50.0])),  # once clipped to a dwell of MAX_DWELL_S
        ("dwell", np.array([-3.0])),  # once clipped to 0: the executor's default dwell
        ("dwell", np.array([np.nextafter(1.0, 2.0)])),  # float64 just above the bound
        ("pose", np.array([50.0, 50.0, 0.0])),  # once clipped to the venue's corner
        ("pose", np.array([0.0, 0.0, -1.5], dtype=np.float32)),
    ],
)
def test_a_dwell_or_pose_outside_its_box_is_refused_naming_the_box_not_clipped(codec, field, value):
    space = action_space()[field]
    action = {**codec.encode(Subtask(Op.DISINFECT, target="chair_00/seat")), field: value}
    message = rf"action\['{field}'\] must lie in the action space's {re.escape(str(space))}"
    with pytest.raises(InvalidArgumentError, match=message + rf", got {re.escape(repr(value))}"):
        codec.decode(action)


def test_a_dwell_and_a_pose_are_judged_on_the_box_bounds_exactly(codec):
    space = action_space()
    high = {"dwell": space["dwell"].high, "pose": space["pose"].high}
    action = {**codec.encode(Subtask(Op.DISINFECT, target="chair_00/seat")), **high}
    assert action in space
    assert codec.decode(action).dwell_s == MAX_DWELL_S
    nav = {**codec.encode(Subtask(Op.NAVIGATE, pose=(5.0, 4.0, 0.0))), "pose": space["pose"].low}
    b = codec.bounds
    assert codec.decode(nav).pose == (b.xmin, b.ymin, -math.pi)
    # The next float64 beyond a bound is outside the Box (once clipped back onto it).
    below = np.nextafter(space["pose"].low.astype(np.float64), -2.0)
    with pytest.raises(InvalidArgumentError, match=r"action\['pose'\] must lie in"):
        codec.decode({**nav, "pose": below})


def test_an_action_with_an_unknown_key_is_refused_naming_it_and_the_valid_ones(codec):
    action = {**codec.encode(Subtask(Op.UVC_ON)), "foo": 1}
    with pytest.raises(
        InvalidArgumentError,
        match=re.escape("unknown key(s) ['foo']")
        + ".*"
        + re.escape(f"valid: {sorted(action_space().spaces)}"),
    ):
        codec.decode(action)


def test_an_action_missing_a_key_is_refused_naming_it(codec):
    action = codec.encode(Subtask(Op.UVC_ON))
    del action["pose"]
    with pytest.raises(InvalidArgumentError, match=r"lacks \['pose'\]"):
        codec.decode(action)


def test_json_subtasks_are_encoded_and_none_is_end(codec):
    a = codec.encode({"op": "DISINFECT", "target": "chair_00/back", "dwell_s": 30})
    assert int(a["op"]) == 3 and a["dwell"][0] == pytest.approx(30 / MAX_DWELL_S)
    assert int(codec.encode(None)["op"]) == END_OP
    assert codec.decode(codec.encode(None)) is None


def test_yaw_is_wrapped_into_the_normalised_range(codec):
    a = codec.encode(Subtask(Op.NAVIGATE, pose=(5.0, 4.0, 3 * math.pi / 2)))
    assert codec.decode(a).pose[2] == pytest.approx(-math.pi / 2)


def test_bad_subtasks_are_refused_with_clear_errors(codec):
    with pytest.raises(UnknownNameError, match="chair_09"):
        codec.encode(Subtask(Op.NAVIGATE, target="chair_09"))
    with pytest.raises(InvalidArgumentError, match="outside the venue"):
        codec.encode(Subtask(Op.NAVIGATE, pose=(40.0, 4.0, 0.0)))
    with pytest.raises(InvalidArgumentError, match="exceeds"):
        codec.encode(Subtask(Op.DISINFECT, target="chair_00/back", dwell_s=MAX_DWELL_S + 1))


def test_decoding_reports_empty_slots_and_malformed_combinations(codec):
    base = {"dwell": np.zeros(1), "pose": np.zeros(3)}
    with pytest.raises(UnknownNameError, match="target slot"):
        codec.decode({**base, "op": 0, "target": TARGET_SLOTS - 1})
    with pytest.raises(SequenceFormatError, match="surface"):
        codec.decode({**base, "op": 3, "target": 1})  # DISINFECT of the object chair_00
    with pytest.raises(SequenceFormatError, match="needs a target"):
        codec.decode({**base, "op": 1, "target": 0})
    # Unused fields are ignored: UVC_ON with a target is UVC_ON.
    assert codec.decode({**base, "op": 2, "target": 5}) == Subtask(Op.UVC_ON)


def test_a_table_larger_than_the_slots_is_refused():
    with pytest.raises(InvalidArgumentError, match="slots"):
        TargetTable(tuple(f"obj_{k}" for k in range(TARGET_SLOTS)))


def test_a_table_with_a_repeated_id_is_refused_naming_it():
    with pytest.raises(InvalidArgumentError, match=r"repeated: \['chair_00'\]"):
        TargetTable(("chair_00", "table_01", "chair_00"))
