"""The compact patrol protocol: numbered waypoints, a bounded order schema, order replies."""

import sys

import numpy as np
import pytest

from gat_sim.tasks import Op, Subtask
from planners.generators.llm_patrol import (
    order_of,
    parse_order_reply,
    patrol_response_format,
    patrol_system_prompt,
    patrol_user_prompt,
)
from planners.generators.llm_prompt import PromptFeedback, PromptScene, ReplyError, SceneTarget

#: The decoder's limit on an integer's digits (4300 unless the interpreter was told otherwise).
MAX_DIGITS = sys.get_int_max_str_digits()


def patrol(n: int) -> PromptScene:
    pts = np.random.default_rng(3).uniform(0, 20, size=(n + 1, 2))
    targets = tuple(SceneTarget(f"wp_{i:03d}", tuple(p)) for i, p in enumerate(pts[1:]))
    d = np.linalg.norm(pts[:, None] - pts[None, :], axis=-1)
    return PromptScene(start_xy_m=tuple(pts[0]), targets=targets, distances_m=d, closed=True)


def test_the_schema_bounds_the_order_to_exactly_n_numbers_from_1_to_n():
    fmt = patrol_response_format("json_schema", patrol(7))
    order = fmt["json_schema"]["schema"]["properties"]["order"]
    assert order["minItems"] == order["maxItems"] == 7
    assert order["items"]["enum"] == [1, 2, 3, 4, 5, 6, 7]
    assert patrol_response_format("json_object", patrol(7)) == {"type": "json_object"}


def test_an_order_reply_becomes_navigate_subtasks_in_that_order():
    scene = patrol(4)
    seq = parse_order_reply('{"order": [3, 1, 4, 2]}', scene)
    assert seq == [Subtask(Op.NAVIGATE, target=f"wp_{i:03d}") for i in (2, 0, 3, 1)]
    assert order_of(seq, scene) == "3 1 4 2"


def test_numbers_outside_1_to_n_are_named_and_the_valid_visits_kept():
    with pytest.raises(ReplyError, match="unknown waypoint numbers: 0, 9; use only 1 to 4") as info:
        parse_order_reply('{"order": [0, 2, 9, 9]}', patrol(4))
    assert info.value.unknown_targets == ("0", "9")
    assert info.value.sequence == [Subtask(Op.NAVIGATE, target="wp_001")]


@pytest.mark.parametrize(
    ("text", "message"),
    [("", "empty"), ("[1, 2", "not valid JSON"), ('{"order": ["a"]}', "integers only")],
)
def test_malformed_order_replies_are_rejected_with_a_message_for_the_model(text, message):
    with pytest.raises(ReplyError, match=message):
        parse_order_reply(text, patrol(3))


def test_each_waypoint_lists_its_nearest_waypoints_by_number_never_the_start():
    scene = patrol(6)
    text = patrol_user_prompt(
        scene, best_sequence=None, best_length_m=None, feedback=None, examples=(), neighbours_k=2
    )
    d = scene.distances_m
    row = d[3].copy()
    row[[0, 3]] = np.inf
    a, b = np.argsort(row)[:2]
    line = next(s for s in text.splitlines() if s.startswith("3 ("))
    assert line.endswith(f"near {a}:{d[3, a]:.1f} {b}:{d[3, b]:.1f}")
    assert "all 6 numbers" in patrol_system_prompt(scene)


def test_the_scene_comes_first_and_is_the_same_on_every_call():
    scene = patrol(5)
    first = patrol_user_prompt(
        scene, best_sequence=None, best_length_m=None, feedback=None, examples=(), neighbours_k=3
    )
    seq = [Subtask(Op.NAVIGATE, target=f"wp_{i:03d}") for i in (4, 3, 2, 1, 0)]
    later = patrol_user_prompt(
        scene,
        best_sequence=seq,
        best_length_m=42.0,
        feedback=PromptFeedback(iteration=1, proposal_length_m=50.0, violations={"x": 2}),
        examples=(("1 2 3 4 5", "5 4 3 2 1"),),
        neighbours_k=3,
    )
    scene_text = first.split("\n\n")[0]
    assert later.startswith(scene_text + "\n\n")
    assert "Best order so far (length 42.0 m): 5 4 3 2 1" in later
    assert "length 50.0 m, 2 rule violations" in later


@pytest.mark.parametrize(
    ("text", "reason"),
    [
        ("[" * 20_000 + "]" * 20_000, "arrays or objects nested too deeply"),
        ('{"order": [' + "9" * 5000 + "]}", f"a number of more than {MAX_DIGITS} digits"),
        (None, "no text, got NoneType"),
    ],
)
def test_order_replies_the_json_decoder_itself_refuses_are_reply_errors(text, reason):
    with pytest.raises(ReplyError) as info:
        parse_order_reply(text, patrol(3))
    assert str(info.value) == (
        f"the reply is not valid JSON ({reason}); "
        'answer with one JSON object {"order": [...]} and nothing else'
    )
