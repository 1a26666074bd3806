"""Property tests over random and hostile inputs: each gives a typed error or a valid result.

The plan loader (``experiments.plan_files.load_plan``, the JSON sequence parser behind it), the
environment's action decoder (``envs.actions.ActionCodec.decode``) and the
offline grounding (``planners.interaction.ground_instruction``).
"""

import json
import math

import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from experiments.plan_files import load_plan
from gat_sim.errors import GatSimError
from gat_sim.tasks import Op, Subtask
from planners.interaction import REFUSED_WORDS, GroundingObject, TaskSpec, ground_instruction

SETTINGS = settings(
    max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)

_json_scalars = (
    st.none()
    | st.booleans()
    | st.integers(min_value=-(2**70), max_value=2**70)
    | st.floats(allow_nan=True, allow_infinity=True)
    | st.text(max_size=12)
)
_json = st.recursive(
    _json_scalars,
    lambda inner: (
        st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=8), inner, max_size=4)
    ),
    max_leaves=12,
)
_ops = st.sampled_from([op.value for op in Op] + ["uvc_on", "FLY", "", "DISINFECT "])
_targets = st.sampled_from(
    ["chair_00", "chair_00/seat", "/", "a/b/c", "", " ", "x" * 300]
) | st.text(max_size=10)
_numbers = st.floats(allow_nan=True, allow_infinity=True) | st.integers(-5, 10**6) | st.booleans()
_subtask_like = st.fixed_dictionaries(
    {"op": _ops},
    optional={
        "target": _targets | _json_scalars,
        "dwell_s": _numbers | _json_scalars,
        "pose": st.lists(_numbers, max_size=4) | _json_scalars,
        "extra": _json_scalars,
    },
)
_plans = (
    st.lists(_subtask_like, max_size=6)
    | st.fixed_dictionaries(
        {"sequence": st.lists(_subtask_like, max_size=4)}, optional={"history": _json}
    )
    | _json
)


def _check_subtask(s: Subtask) -> None:
    assert isinstance(s.op, Op)
    if s.dwell_s is not None:
        assert s.op is Op.DISINFECT and math.isfinite(s.dwell_s) and s.dwell_s > 0
    if s.pose is not None:
        assert s.op is Op.NAVIGATE and len(s.pose) == 3 and all(math.isfinite(v) for v in s.pose)
    if s.op in (Op.DISINFECT, Op.PERCEIVE):
        assert isinstance(s.target, str) and s.target
    if s.op is Op.DISINFECT:
        assert "/" in s.target
    assert Subtask.from_json(s.to_json()) == s  # what loads, round-trips


@SETTINGS
@given(plan=_plans)
def test_the_plan_loader_gives_a_valid_plan_or_a_typed_error(tmp_path, plan):
    path = tmp_path / "plan.json"
    path.write_text(json.dumps(plan))  # NaN / Infinity as Python writes them
    try:
        sequence, rest = load_plan(path)
    except GatSimError:
        return
    assert sequence and isinstance(rest, dict)
    for s in sequence:
        _check_subtask(s)


@SETTINGS
@given(data=st.binary(max_size=64))
def test_the_plan_loader_survives_arbitrary_bytes(tmp_path, data):
    path = tmp_path / "plan.json"
    path.write_bytes(data)
    try:
        sequence, _ = load_plan(path)
    except GatSimError:
        return
    for s in sequence:
        _check_subtask(s)


def test_a_deeply_nested_plan_is_a_typed_error(tmp_path):
    path = tmp_path / "plan.json"
    path.write_text("[" * 100_000 + "]" * 100_000)
    with pytest.raises(GatSimError):
        load_plan(path)


OBJECTS = (
    GroundingObject("chair_00", "chair", ("seat", "back", "armrest_left"), (1.0, 1.0)),
    GroundingObject("chair_01", "chair", ("seat", "back"), (4.0, 1.0)),
    GroundingObject("table_00", "table", ("top",), (2.0, 3.0)),
    GroundingObject("rack_00", "rack", ("shelf_0", "shelf_1"), (6.0, 4.0)),
    GroundingObject("hand_trainer_00", "hand_trainer", ("handle",), (8.0, 2.0)),
)
EVERYTHING = {f"{o.id}/{p}" for o in OBJECTS for p in o.parts}
_words = st.sampled_from(
    [
        "disinfect",
        "the",
        "all",
        "chairs",
        "chair",
        "table",
        "tables",
        "racks",
        "seat",
        "backs",
        "top",
        "shelves",
        "handles",
        "hand trainers",
        "training devices",
        "near",
        "next to",
        "window",
        "door",
        "except",
        "but not",
        "and",
        ",",
        ";",
        "then",
        "everything",
        "within",
        "in",
        "20",
        "0",
        "1.5",
        "minutes",
        "h",
        "s",
        "chair_00",
        "chair_07",
        "table_00",
        "'",
        "--",
        "\x00",
        "é",
        "☢",
        "DROP",
        *REFUSED_WORDS,
    ]
)
_instructions = st.lists(_words, max_size=12).map(" ".join) | st.text(max_size=40)


@SETTINGS
@given(text=_instructions)
@example(text="disinfect the chairs within 0 minutes")
@example(text="'; DROP TABLE surfaces; -- disinfect chairs")
@example(text="don't disinfect the tables")
def test_the_grounding_gives_a_valid_spec_or_a_typed_error(text):
    try:
        spec = ground_instruction(text, OBJECTS, landmarks={"window": [(0.0, 0.0)]})
    except GatSimError:
        return
    assert isinstance(spec, TaskSpec) and spec.instruction == text
    assert spec.surface_ids and set(spec.surface_ids) <= EVERYTHING
    assert len(set(spec.surface_ids)) == len(spec.surface_ids)
    assert spec.time_budget_s is None or (
        math.isfinite(spec.time_budget_s) and spec.time_budget_s > 0
    )
    if any(w in text.lower().split() for w in ("drop", "delete", "ignore", "lamp")):
        pytest.fail(f"{text!r} was grounded despite a refused word")


_CATEGORY_NAMES = {
    "chair": "chairs",
    "table": "tables",
    "rack": "racks",
    "hand_trainer": "hand trainers",
}
_EXCLUSIONS = [
    "{keep} except the {drop}",
    "{keep}, but leave the {drop} alone",
    "{keep} apart from the {drop}",
    "apart from the {drop}, disinfect {keep}",
    "{keep}, not the {drop}",
    "{keep} but not the {drop}",
    "{keep}; don't touch the {drop}",
    "{keep} other than the {drop}",
]


@SETTINGS
@given(
    keep=st.sampled_from(["everything", "all objects", "the chairs and the tables and the racks"]),
    drop=st.sampled_from(sorted(_CATEGORY_NAMES)),
    template=st.sampled_from(_EXCLUSIONS),
    budget=st.sampled_from(["", " within 20 minutes"]),
)
def test_an_excluded_category_is_never_a_target(keep, drop, template, budget):
    text = "disinfect " + template.format(keep=keep, drop=_CATEGORY_NAMES[drop]) + budget
    try:
        spec = ground_instruction(text, OBJECTS)
    except GatSimError:
        # Only when nothing else is left to disinfect.
        remaining = {o.category for o in OBJECTS} - {drop}
        assert keep != "everything" or not remaining
        return
    excluded = {o.id for o in OBJECTS if o.category == drop}
    assert not excluded & set(spec.object_ids), text
    assert spec.surface_ids


# ---------------------------------------------------------------------------------- the actions
def _codec():
    from envs.actions import ActionCodec, TargetTable
    from gat_sim.room import default_room

    table = TargetTable(("chair_00", "chair_00/seat", "chair_00/back", "table_00", "table_00/top"))
    return ActionCodec(table, default_room().bounds)


_numbers = (
    st.integers(min_value=-(2**70), max_value=2**70)
    | st.floats(allow_nan=True, allow_infinity=True)
    | st.booleans()
    | st.text(max_size=4)
    | st.none()
)
_arrays = st.lists(
    st.floats(allow_nan=True, allow_infinity=True, width=32), min_size=0, max_size=8
).map(lambda xs: __import__("numpy").asarray(xs, dtype="float32"))
_actions = (
    st.dictionaries(
        st.sampled_from(["op", "target", "dwell", "pose", "speed"]),
        _numbers | _arrays | _json,
        max_size=5,
    )
    | _json
)


@SETTINGS
@given(action=_actions)
@example(action={"op": 2, "target": 1, "dwell": [0.5], "pose": [0.0] * 7})
@example(action={"op": 0, "target": 0, "dwell": [math.nan], "pose": [0.0, 0.0, 0.0]})
def test_the_action_decoder_gives_a_subtask_or_a_typed_error(action):
    try:
        sub = _codec().decode(action)
    except GatSimError:
        return
    assert sub is None or isinstance(sub, Subtask)
    if sub is not None and sub.dwell_s is not None:
        assert math.isfinite(sub.dwell_s) and sub.dwell_s >= 0
    if sub is not None and sub.pose is not None:
        assert all(math.isfinite(v) for v in sub.pose)
