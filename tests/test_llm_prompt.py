"""Prompts, output schema and reply validation of the LLM generator (no server involved)."""

from __future__ import annotations

import json
import sys

import numpy as np
import pytest

from gat_sim.errors import InvalidArgumentError, SequenceFormatError
from gat_sim.tasks import Op, Subtask
from planners.generators.llm_prompt import (
    REPLY_JSON_SCHEMA,
    RULES,
    PromptFeedback,
    PromptScene,
    ReplyError,
    SceneTarget,
    compact_sequence,
    parse_reply,
    response_format,
    system_prompt,
    user_prompt,
)

SCENE = PromptScene(
    start_xy_m=(0.0, 0.0),
    targets=(
        SceneTarget("chair_03", (1.0, 2.0), (("chair_03/back", 12.5),)),
        SceneTarget("table_01", (4.0, 0.5), (("table_01/top", 20.0),), known=False),
    ),
    distances_m=np.array([[0.0, 2.4, 4.1], [2.4, 0.0, 3.5], [4.1, 3.5, 0.0]]),
    time_budget_s=600.0,
    instruction="disinfect the chair back and the table",
)


def patrol(n: int, seed: int = 0) -> PromptScene:
    rng = np.random.default_rng(seed)
    pts = rng.uniform(0.0, 30.0, (n + 1, 2))
    d = np.linalg.norm(pts[:, None] - pts[None], axis=-1)
    targets = tuple(SceneTarget(f"wp_{i:03d}", tuple(p)) for i, p in enumerate(pts[1:]))
    return PromptScene(start_xy_m=tuple(pts[0]), targets=targets, distances_m=d, closed=True)


def test_a_valid_reply_is_parsed_into_subtasks():
    text = json.dumps(
        {
            "sequence": [
                {"op": "NAVIGATE", "target": "chair_03"},
                {"op": "UVC_ON"},
                {"op": "DISINFECT", "target": "chair_03/back", "dwell_s": 12.5},
                {"op": "UVC_OFF"},
            ]
        }
    )
    assert parse_reply(text, SCENE) == [
        Subtask(Op.NAVIGATE, target="chair_03"),
        Subtask(Op.UVC_ON),
        Subtask(Op.DISINFECT, target="chair_03/back", dwell_s=12.5),
        Subtask(Op.UVC_OFF),
    ]


def test_fenced_lower_case_and_bare_list_replies_are_accepted():
    text = '```json\n[{"op": "navigate", "target": "table_01"}, {"op": "Perceive", "target": "table_01"}]\n```'
    assert parse_reply(text, SCENE) == [
        Subtask(Op.NAVIGATE, target="table_01"),
        Subtask(Op.PERCEIVE, target="table_01"),
    ]


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("", "the reply was empty"),
        ('{"sequence": [', "not valid JSON (Expecting value at line 1 column 15)"),
        ('{"plan": []}', "sequence: Field required"),
        (
            '{"sequence": [{"op": "FLY"}]}',
            "sequence.0: Input tag 'FLY' found using 'op' does not match",
        ),
        (
            '{"sequence": [{"op": "UVC_ON", "target": "x"}]}',
            "sequence.0.UVC_ON.target: Extra inputs",
        ),
        (
            '{"sequence": [{"op": "DISINFECT", "target": "chair_03/back", "dwell_s": -2}]}',
            "dwell_s: Input should be greater than 0",
        ),
        (
            '{"sequence": [{"op": "DISINFECT", "target": "chair_03", "dwell_s": 2}]}',
            "DISINFECT target must be a surface id",
        ),
    ],
)
def test_bad_replies_are_refused_with_a_message_the_model_can_act_on(text, message):
    with pytest.raises(ReplyError) as info:
        parse_reply(text, SCENE)
    assert isinstance(info.value, SequenceFormatError)
    assert message in str(info.value)
    assert info.value.sequence is None and info.value.unknown_targets == ()


def test_unknown_targets_are_named_with_the_closest_valid_id_and_the_sequence_kept():
    text = json.dumps(
        {
            "sequence": [
                {"op": "NAVIGATE", "target": "tabel_01"},
                {"op": "DISINFECT", "target": "table_01/legs", "dwell_s": 3},
                {"op": "NAVIGATE", "target": "tabel_01"},
            ]
        }
    )
    with pytest.raises(ReplyError) as info:
        parse_reply(text, SCENE)
    assert info.value.unknown_targets == ("tabel_01", "table_01/legs")
    assert "tabel_01 -> table_01?" in str(info.value)
    assert info.value.sequence is not None and len(info.value.sequence) == 3


def test_a_navigate_to_a_surface_or_a_disinfect_of_an_object_id_is_an_unknown_target():
    text = '[{"op": "NAVIGATE", "target": "chair_03/back"}]'
    with pytest.raises(ReplyError, match=r"unknown targets: chair_03/back"):
        parse_reply(text, SCENE)


def test_the_schema_is_strict_and_has_one_shape_per_operation():
    assert REPLY_JSON_SCHEMA["additionalProperties"] is False
    variants = REPLY_JSON_SCHEMA["properties"]["sequence"]["items"]["anyOf"]
    assert sorted(v["properties"]["op"]["enum"][0] for v in variants) == sorted(o.value for o in Op)
    for v in variants:  # OpenAI strict mode: every property required, nothing else allowed
        assert v["additionalProperties"] is False and set(v["required"]) == set(v["properties"])
    rf = response_format("json_schema")
    assert rf["type"] == "json_schema" and rf["json_schema"]["strict"] is True
    assert response_format("json_object") == {"type": "json_object"}
    assert response_format("text") is None
    with pytest.raises(InvalidArgumentError, match="valid: json_schema, json_object, text"):
        response_format("yaml")


def test_the_system_prompt_states_every_rule_for_disinfection_and_only_visits_for_patrols():
    text = system_prompt(SCENE)
    assert all(f"- {rule}: " in text for rule in RULES)
    assert '{"op":"DISINFECT","target":"chair_03/back","dwell_s":12.5}' in text
    patrol_text = system_prompt(patrol(5))
    assert "- visit_each_target_once: " in patrol_text and "UVC_ON" not in patrol_text


def test_a_small_scene_lists_the_whole_distance_matrix():
    text = user_prompt(SCENE)
    assert "Distance matrix G [m], rows and columns: start chair_03 table_01" in text
    assert "chair_03: 2.4 0.0 3.5" in text
    assert "table_01 | (4.00,0.50) | unknown | table_01/top 20.0" in text
    assert "Time budget T_max: 600 s" in text and "Instruction: disinfect the chair back" in text
    assert "Tour: open path" in text


def test_a_125_waypoint_patrol_gets_nearest_neighbours_instead_of_the_matrix():
    scene = patrol(125)
    best = [Subtask(Op.NAVIGATE, target=t.id) for t in scene.targets]
    text = user_prompt(scene, best_sequence=best, best_length_m=733.07)
    assert "Distance matrix" not in text and "Tour: closed" in text
    line = next(s for s in text.splitlines() if s.startswith("wp_000 "))
    d = scene.distances_m[1]
    nearest = np.argsort(np.where(np.arange(126) == 1, np.inf, d))[:4]
    names = ["start", *(t.id for t in scene.targets)]
    assert line.endswith("near " + ", ".join(f"{names[j]} {d[j]:.1f}" for j in nearest))
    assert "NAVIGATE in order: wp_000, wp_001, wp_002" in text and "L_c = 733.07 m" in text
    # about 3 characters a token: this stays near 4 k tokens
    assert len(system_prompt(scene)) + len(text) < 13_000


def test_feedback_lists_rules_that_were_violated_with_their_notes():
    fb = PromptFeedback(
        iteration=4,
        proposal_length_m=30.0,
        violations={"lamp_off_at_end": 2, "known_target": 0},
        violation_notes=("position 7: lamp on at the end",),
        total_time_s=700.0,
        time_over_budget_s=100.0,
        dropped_targets=("rack_02 (least used)",),
    )
    text = user_prompt(SCENE, feedback=fb, best_length_m=12.0)
    assert "iteration 4" in text and "L_nn = 30.00 m (best so far L_c = 12.00 m)" in text
    assert "rule violations: lamp_off_at_end x2" in text and "known_target" not in text
    assert "  - position 7: lamp on at the end" in text
    assert "planned total time 700 s" in text and "over the time budget by 100 s" in text
    assert "dropped for time: rack_02 (least used)" in text
    clean = user_prompt(SCENE, feedback=PromptFeedback(iteration=1))
    assert "- no rule violations" in clean


def test_compact_notation_is_one_line_per_sequence():
    seq = [
        Subtask(Op.NAVIGATE, target="chair_03"),
        Subtask(Op.UVC_ON),
        Subtask(Op.DISINFECT, target="chair_03/back", dwell_s=12.5),
        Subtask(Op.DISINFECT, target="chair_03/seat"),
        Subtask(Op.NAVIGATE, pose=(1.0, 2.0, 0.5)),
    ]
    assert compact_sequence(seq) == (
        "NAVIGATE chair_03; UVC_ON; DISINFECT chair_03/back 12.5; DISINFECT chair_03/seat; "
        "NAVIGATE (1.00,2.00,0.50)"
    )
    assert compact_sequence([Subtask(Op.NAVIGATE, target="wp_001")] * 2) == (
        "NAVIGATE in order: wp_001, wp_001"
    )


def test_a_scene_with_repeated_ids_or_a_mis_sized_matrix_is_refused():
    t = SceneTarget("chair_03", (1.0, 2.0))
    with pytest.raises(InvalidArgumentError, match=r"repeated: \['chair_03'\]"):
        PromptScene((0.0, 0.0), (t, t))
    with pytest.raises(InvalidArgumentError, match=r"\(2, 2\) matrix"):
        PromptScene((0.0, 0.0), (t,), distances_m=np.zeros((3, 3)))


def test_a_local_schema_bounds_the_sequence_and_names_only_the_scenes_ids():
    from planners.generators.llm_prompt import local_max_tokens, plan_length

    scene = PromptScene(
        (0.0, 0.0),
        (
            SceneTarget("chair_03", (1.0, 2.0), (("chair_03/back", 12.5), ("chair_03/seat", 8.0))),
            SceneTarget("table_01", (4.0, 0.5), (("table_01/top", 20.0),), known=False),
        ),
    )
    rf = response_format("json_schema", scene)
    sequence = rf["json_schema"]["schema"]["properties"]["sequence"]
    assert sequence["minItems"] == sequence["maxItems"] == plan_length(scene) == 10
    by_op = {v["properties"]["op"]["enum"][0]: v["properties"] for v in sequence["items"]["anyOf"]}
    assert list(by_op) == ["NAVIGATE", "PERCEIVE", "UVC_ON", "DISINFECT", "UVC_OFF"]
    assert by_op["NAVIGATE"]["target"]["enum"] == ["chair_03", "table_01"]
    assert by_op["DISINFECT"]["target"]["enum"] == [
        "chair_03/back",
        "chair_03/seat",
        "table_01/top",
    ]
    assert local_max_tokens(scene) == 48 * 10 + 64
    # The shared schema (a server's) is left alone.
    assert "maxItems" not in REPLY_JSON_SCHEMA["properties"]["sequence"]
    shared = response_format("json_schema")["json_schema"]["schema"]
    assert shared == REPLY_JSON_SCHEMA and "enum" not in str(
        shared["properties"]["sequence"]["items"]["anyOf"][0]["properties"]["target"]
    )


def test_the_bound_on_a_plan_is_the_length_of_the_logic_levels_canonical_plan():
    from planners.generators.llm_prompt import plan_length
    from planners.generators.llm_scene import prompt_scene
    from planners.logic import sequence_for_order
    from planners.problem import PlanningProblem, SurfaceTask, TargetObject

    chair = TargetObject(
        "chair", (1.0, 0.0, 0.0), (SurfaceTask("chair/seat", 10.0), SurfaceTask("chair/back", 8.0))
    )
    rack = TargetObject("rack", (4.0, 0.0, 0.0), (SurfaceTask("rack/shelf_1", 20.0),), known=False)
    problem = PlanningProblem.euclidean([chair, rack])
    canonical = sequence_for_order(problem, ["chair", "rack"])
    assert plan_length(prompt_scene(problem)) == len(canonical) == 10
    waypoints = PlanningProblem.patrol(np.array([[1.0, 0.0], [2.0, 0.0]]))
    assert plan_length(prompt_scene(waypoints)) == len(
        sequence_for_order(waypoints, [t.object_id for t in waypoints.targets])
    )


def _disinfect(dwell_json: str) -> str:
    return (
        '{"sequence": [{"op": "DISINFECT", "target": "chair_03/back", "dwell_s": '
        + dwell_json
        + "}]}"
    )


@pytest.mark.parametrize(
    ("text", "message"),
    [
        (  # 1e308 planned as inf s, 1e6 a plan the budget empties: both longer than any budget
            _disinfect("1e308"),
            "the reply is not a valid task sequence: subtask 0: dwell_s must be at most 86400 s",
        ),
        (_disinfect("1e6"), "subtask 0: dwell_s must be at most 86400 s, the longest time budget"),
        (_disinfect("true"), "sequence.0.DISINFECT.dwell_s: Input should be a valid number"),
        (_disinfect('"5"'), "sequence.0.DISINFECT.dwell_s: Input should be a valid number"),
    ],
)
def test_a_dwell_that_is_no_number_or_longer_than_any_budget_is_a_reply_error(text, message):
    with pytest.raises(ReplyError) as info:
        parse_reply(text, SCENE)
    assert message in str(info.value)


def test_a_dwell_at_the_longest_budget_is_accepted_as_given():
    (step,) = parse_reply(_disinfect("86400"), SCENE)
    assert step == Subtask(Op.DISINFECT, target="chair_03/back", dwell_s=86400.0)


@pytest.mark.parametrize(
    ("content", "reason"),
    [
        ("[" * 20_000 + "]" * 20_000, "arrays or objects nested too deeply"),
        (_disinfect("9" * 5000), f"a number of more than {sys.get_int_max_str_digits()} digits"),
        (None, "no text, got NoneType"),
    ],
)
def test_replies_the_json_decoder_itself_refuses_are_reply_errors(content, reason):
    with pytest.raises(ReplyError) as info:
        parse_reply(content, SCENE)
    assert str(info.value) == (
        f"the reply is not valid JSON ({reason}); "
        'answer with one JSON object {"sequence": [...]} and nothing else'
    )


def test_a_navigate_to_a_surface_is_told_the_object_it_takes():
    text = (
        '[{"op": "NAVIGATE", "target": "chair_03/back"}, {"op": "PERCEIVE", "target": "tabel_01"}]'
    )
    with pytest.raises(ReplyError) as info:
        parse_reply(text, SCENE)
    assert str(info.value).startswith(
        "unknown targets: chair_03/back, tabel_01 (did you mean: chair_03/back is a surface, "
        "NAVIGATE takes the object chair_03; tabel_01 -> table_01?); use only the ids"
    )
