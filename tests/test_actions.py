"""Tests of envs.actions: the subtask <-> action encoding."""

import math

import numpy as np
import pytest

from envs.actions import END_OP, MAX_DWELL_S, TARGET_SLOTS, ActionCodec, TargetTable, action_space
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
        assert back.dwell_s == pytest.approx(subtask.dwell_s, rel=1e-12)
    if subtask.pose is not None:
        np.testing.assert_allclose(back.pose, subtask.pose, rtol=0, atol=1e-12)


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
