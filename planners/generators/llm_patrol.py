"""The compact patrol protocol of the LLM generator: waypoints by number, the reply an order.

A patrol (experiment E1) is NAVIGATE-only, so the general protocol of
:mod:`planners.generators.llm_prompt` spends most of its tokens on JSON the model does not need:
``{"op":"NAVIGATE","target":"wp_017"}`` is about 15 tokens per visit. This protocol numbers the
waypoints 1..N in the scene's row order (0 is the start), lists each as
``17 (x,y) near 4:1.2 9:2.0 ...`` and asks for ``{"order": [17, 4, ...]}``: about 2 tokens per
visit. Measured with SmolLM2-135M-Instruct's tokenizer on E1 seed 0 (``docs/llm.md``): the
general user prompt is 3,255 tokens at 51 waypoints and 7,895 at 125 (over the model's 8,192-token
context once the system prompt and a reply are added); this one fits at 125 with the corrections
and S_c included.

The reply schema bounds the array (``minItems = maxItems = N``) and draws each item from the enum
1..N: llama.cpp turns the schema into a grammar, and with an unbounded array a small model never
closes it. Repeats are allowed by the schema (JSON schema grammars cannot express a permutation);
a repeated or missing waypoint is a logic violation the analytical model counts and repairs, as
for any other generator.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from gat_sim.tasks import Op, Subtask
from planners.generators.llm_prompt import (
    RULES,
    PromptFeedback,
    PromptScene,
    ReplyError,
)
from planners.generators.reply_json import ReplyJSONError, loads_reply

__all__ = [
    "order_of",
    "parse_order_reply",
    "patrol_response_format",
    "patrol_system_prompt",
    "patrol_user_prompt",
]

_SCHEMA_NAME = "patrol_order"


def _numbers(scene: PromptScene) -> dict[str, int]:
    return {t.id: i for i, t in enumerate(scene.targets, 1)}


def order_of(sequence: Sequence[Subtask], scene: PromptScene) -> str:
    """A patrol sequence as waypoint numbers (``"17 4 9"``); targets not in the scene are skipped."""
    num = _numbers(scene)
    return " ".join(str(num[s.target]) for s in sequence if s.op is Op.NAVIGATE and s.target in num)


def patrol_response_format(kind: str, scene: PromptScene) -> dict[str, Any] | None:
    """The ``response_format`` field for ``kind`` on a patrol of ``len(scene.targets)`` waypoints.

    ``json_schema``: an object with an array of exactly N items, each one of the numbers 1..N.
    ``json_object``: plain JSON mode. ``text``: None (the field is left out).
    """
    from planners.generators.llm_prompt import response_format

    if kind != "json_schema":
        return response_format(kind)
    n = len(scene.targets)
    schema = {
        "type": "object",
        "properties": {
            "order": {
                "type": "array",
                "items": {"type": "integer", "enum": list(range(1, n + 1))},
                "minItems": n,
                "maxItems": n,
            }
        },
        "required": ["order"],
        "additionalProperties": False,
    }
    return {
        "type": "json_schema",
        "json_schema": {"name": _SCHEMA_NAME, "strict": True, "schema": schema},
    }


def patrol_system_prompt(scene: PromptScene) -> str:
    """Role, rules, objective and output format of the compact patrol protocol."""
    n = len(scene.targets)
    tour = "then return to the start" if scene.closed else "no return to the start"
    return (
        "You order the patrol of a mobile robot. The waypoints are numbered 1 to "
        f"{n}; the robot starts at 0 and visits each waypoint exactly once ({tour}).\n"
        f"Rules: {RULES['known_target']} {RULES['visit_each_target_once']}\n"
        "Objective: the shortest total travel distance. Travel cost is the distance G [m]; "
        "each waypoint lists its nearest waypoints as number:distance. Go to a near waypoint "
        "next, avoid long jumps.\n"
        f'Output: only a JSON object {{"order": [...]}} with all {n} numbers, each once, '
        'for example {"order": [3, 1, 2]} for three waypoints.'
    )


def _near(d: np.ndarray, i: int, k: int) -> str:
    row = d[i].copy()
    row[i] = np.inf
    row[0] = np.inf  # the start is not a waypoint to go to
    nearest = np.argsort(row, kind="stable")[:k]
    return " ".join(f"{j}:{d[i, j]:.1f}" for j in nearest if np.isfinite(row[j]))


def patrol_user_prompt(
    scene: PromptScene,
    *,
    best_sequence: Sequence[Subtask] | None,
    best_length_m: float | None,
    feedback: PromptFeedback | None,
    examples: Sequence[tuple[str, str]],
    neighbours_k: int,
) -> str:
    """The per-call prompt: the scene first (the same on every call, so a local model's prompt
    cache keeps it), then the corrections, the feedback, S_c and L_c.

    Args:
        scene: A patrol scene.
        best_sequence: S_c, if any.
        best_length_m: L_c in [m].
        feedback: The AM's verdict on the last proposal.
        examples: (proposal, repair) pairs, each already written by :func:`order_of`.
        neighbours_k: Nearest waypoints listed per waypoint (from G when given, else straight
            lines between positions).
    """
    d = scene.distances_m
    if d is None:
        pts = np.array([scene.start_xy_m, *(t.position_xy_m for t in scene.targets)])
        d = np.linalg.norm(pts[:, None, :] - pts[None, :, :], axis=-1)
    k = min(neighbours_k, len(scene.targets) - 1)
    lines = [
        f"Waypoints ({len(scene.targets)}): number (x,y) [m] near number:G [m]",
        f"0 (start) ({scene.start_xy_m[0]:.1f},{scene.start_xy_m[1]:.1f}) near {_near(d, 0, k)}",
    ]
    for i, t in enumerate(scene.targets, 1):
        x, y = t.position_xy_m
        lines.append(f"{i} ({x:.1f},{y:.1f}) near {_near(d, i, k)}")
    parts = ["\n".join(lines)]
    if examples:
        ex = ["Corrections the analytical model made to your earlier orders (learn from them):"]
        for i, (proposal, repaired) in enumerate(examples, 1):
            ex.append(f"{i}. you: {proposal}\n   repaired: {repaired}")
        parts.append("\n".join(ex))
    if feedback is not None and feedback.proposal_length_m is not None:
        bad = sum(feedback.violations.values())
        parts.append(
            f"Your last order: length {feedback.proposal_length_m:.1f} m, "
            f"{bad} rule violations (repeated or missing waypoints)."
        )
    if best_sequence:
        length = "" if best_length_m is None else f" (length {best_length_m:.1f} m)"
        parts.append(
            f"Best order so far{length}: {order_of(best_sequence, scene)}\nWrite a shorter order."
        )
    else:
        parts.append("Write the order.")
    return "\n\n".join(parts)


def parse_order_reply(content: object, scene: PromptScene) -> list[Subtask]:
    """A patrol reply ``{"order": [numbers]}`` as NAVIGATE subtasks.

    Raises:
        ReplyError: not text or not JSON (whatever the decoder refuses:
            :mod:`planners.generators.reply_json`), not an object with an ``order`` list of
            integers, or a number outside 1..N (then ``unknown_targets`` names it and
            ``sequence`` holds the valid visits).
    """
    text = content
    if isinstance(text, str):  # Anything else is refused by loads_reply.
        text = text.strip()
        if not text:
            raise ReplyError('the reply was empty; answer with {"order": [...]} only')
    try:
        data = loads_reply(text)
    except ReplyJSONError as err:
        raise ReplyError(
            f"the reply is not valid JSON ({err.reason}{err.position}); "
            'answer with one JSON object {"order": [...]} and nothing else'
        ) from None
    order = data.get("order") if isinstance(data, dict) else data
    if not isinstance(order, list) or not all(
        isinstance(v, int) and not isinstance(v, bool) for v in order
    ):
        raise ReplyError('the reply must be {"order": [waypoint numbers]} with integers only')
    n = len(scene.targets)
    ids = [t.id for t in scene.targets]
    sequence = [Subtask(Op.NAVIGATE, target=ids[v - 1]) for v in order if 1 <= v <= n]
    bad = tuple(dict.fromkeys(str(v) for v in order if not 1 <= v <= n))
    if bad:
        raise ReplyError(
            f"unknown waypoint numbers: {', '.join(bad)}; use only 1 to {n}",
            unknown_targets=bad,
            sequence=sequence,
        )
    return sequence
