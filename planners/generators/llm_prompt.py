"""What the LLM generator says to the model and how it reads the answer.

Three parts, all plain data and pure functions (no network, no ``openai``):

- :class:`PromptScene` / :class:`PromptFeedback`: the view of a planning problem and of the
  analytical model's (AM) last verdict that a prompt needs. ``planners.generators.llm`` builds them
  from the GAT loop's objects; tests build them by hand.
- :func:`system_prompt` and :func:`user_prompt`: the rules of the domain and the output format
  (system), the scene, the AM's feedback and the best sequence S_c with its length L_c (user), as
  in line 9 of Algorithm 1 of the paper, ``S_nn <- NN(G, S_c, L_c)``.
- :data:`REPLY_JSON_SCHEMA` and :func:`parse_reply`: structured output. The schema is written for
  OpenAI's strict mode (every property required, no additional properties, a union of one object
  shape per operation); :func:`parse_reply` checks a reply with pydantic, then with
  :func:`gat_sim.tasks.sequence_from_json`, then that every target exists in the scene.

Prompt size. A 125-waypoint patrol must fit a small local model's context, so the scene lists
each target's approach position once and gives distances either as the full matrix G (up to
``matrix_max_nodes`` nodes, start included) or, above that, as each target's ``neighbours_k``
nearest neighbours with their G distances; coordinates then carry the rest. Sequences already
known (S_c, the in-context examples) are written in a one-line compact notation
(``NAVIGATE chair_03; UVC_ON; DISINFECT chair_03/back 12.5; UVC_OFF``), not JSON; only the model's
own answer is JSON.

Assumptions the paper leaves open (it cites [15] for its prompting strategy without giving the
prompt): the wording of rules and objective is ours; the model is told the numeric feedback
(violations per rule with their positions, L_nn, L_c, time over budget) rather than the weighted
∇L_GAT, because the per-rule text is what a language model can act on.
"""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from functools import cache
from typing import Any

import numpy as np

from gat_sim.errors import InvalidArgumentError, SequenceFormatError
from gat_sim.rules import Rule
from gat_sim.tasks import Op, Subtask, object_of, sequence_from_json
from planners.generators.reply_json import ReplyJSONError, loads_reply

__all__ = [
    "LOCAL_TOKENS_OVERHEAD",
    "LOCAL_TOKENS_PER_SUBTASK",
    "REPLY_JSON_SCHEMA",
    "RULES",
    "PromptFeedback",
    "PromptScene",
    "ReplyError",
    "SceneTarget",
    "compact_sequence",
    "local_max_tokens",
    "parse_reply",
    "plan_length",
    "response_format",
    "system_prompt",
    "user_prompt",
]

# Rule ids and their text. The ids are the logic level's (``gat_sim.rules.PLAN_RULES``; a test
# keeps the two in step), so the AM's feedback, printed under these names, can be looked up in the
# system prompt.
RULES: dict[str, str] = {
    "known_target": "Use only the ids listed in the scene, spelled exactly.",
    "navigate_before_disinfect": (
        "DISINFECT a surface of object X only while the robot is at X: after NAVIGATE to X and "
        "before navigating anywhere else."
    ),
    "lamp_on_before_disinfect": "The lamp must be on (UVC_ON earlier, no UVC_OFF since) at every DISINFECT.",
    "lamp_off_while_navigating": "The lamp must be off at every NAVIGATE: UVC_OFF before driving on.",
    "lamp_off_at_end": "The sequence ends with the lamp off.",
    "each_surface_once": "DISINFECT every listed surface exactly once, and no other surface.",
    "visit_each_target_once": "NAVIGATE to every listed object or waypoint exactly once.",
    "perceive_before_disinfect_unknown": (
        "An object marked 'unknown' must be PERCEIVEd (after NAVIGATE to it) before any of its "
        "surfaces is disinfected."
    ),
    "dwell_meets_dose": "A DISINFECT's dwell_s must be at least the surface's dwell listed in the scene.",
}
_PATROL_RULES: tuple[str, ...] = (Rule.KNOWN_TARGET.value, Rule.VISIT_EACH_TARGET_ONCE.value)
_DISINFECTION_RULES: tuple[str, ...] = tuple(RULES)

_OUTPUT_EXAMPLE = (
    '{"sequence":[{"op":"NAVIGATE","target":"chair_03"},{"op":"PERCEIVE","target":"chair_03"},'
    '{"op":"UVC_ON"},{"op":"DISINFECT","target":"chair_03/back","dwell_s":12.5},{"op":"UVC_OFF"},'
    '{"op":"NAVIGATE","target":"table_01"}]}'
)
_PATROL_EXAMPLE = (
    '{"sequence":[{"op":"NAVIGATE","target":"wp_017"},{"op":"NAVIGATE","target":"wp_004"}]}'
)


@dataclass(frozen=True)
class SceneTarget:
    """One place the robot may be sent to.

    Attributes:
        id: Object id (``chair_03``) or waypoint id.
        position_xy_m: Approach position (x, y) in [m], world frame.
        surfaces: The requested surfaces of this object as (surface id ``object/part``, dwell time
            in [s] or None when the executor decides); empty for a waypoint.
        known: False when the object's pose and surfaces are not known yet (it must be perceived
            first).
        kind: Object type (``chair``, ``rack``...), for the model's common sense; optional.
    """

    id: str
    position_xy_m: tuple[float, float]
    surfaces: tuple[tuple[str, float | None], ...] = ()
    known: bool = True
    kind: str | None = None


@dataclass(frozen=True)
class PromptScene:
    """The planning problem as the prompt shows it.

    Attributes:
        start_xy_m: Robot start position (x, y) in [m].
        targets: The places to visit, in the row order of ``distances_m`` (after the start).
        distances_m: Distance matrix G in [m], shape (n+1, n+1), row/column 0 the start; None to
            let the prompt use straight-line distances between positions.
        closed: True when the tour returns to the start.
        time_budget_s: T_max in [s], or None when there is no time constraint.
        instruction: The user's instruction text, if any.
    """

    start_xy_m: tuple[float, float]
    targets: tuple[SceneTarget, ...]
    distances_m: np.ndarray | None = None
    closed: bool = False
    time_budget_s: float | None = None
    instruction: str | None = None

    def __post_init__(self) -> None:
        ids = [t.id for t in self.targets]
        if len(set(ids)) != len(ids):
            dup = sorted({i for i in ids if ids.count(i) > 1})
            raise InvalidArgumentError(f"target ids must be unique; repeated: {dup}")
        if self.distances_m is not None:
            d = np.asarray(self.distances_m, dtype=float)
            n = len(self.targets) + 1
            if d.shape != (n, n) or not np.all(np.isfinite(d)):
                raise InvalidArgumentError(
                    f"distances_m must be a finite ({n}, {n}) matrix (start + targets), got shape {d.shape}"
                )
            object.__setattr__(self, "distances_m", d)

    @property
    def is_patrol(self) -> bool:
        """True when no target has surfaces (waypoint patrolling, experiment E1)."""
        return not any(t.surfaces for t in self.targets)

    @property
    def place_ids(self) -> frozenset[str]:
        """Valid NAVIGATE / PERCEIVE targets."""
        return frozenset(t.id for t in self.targets)

    @property
    def surface_ids(self) -> frozenset[str]:
        """Valid DISINFECT targets."""
        return frozenset(s for t in self.targets for s, _ in t.surfaces)


@dataclass(frozen=True)
class PromptFeedback:
    """The analytical model's verdict on the generator's last proposal.

    Attributes:
        iteration: GAT iteration K of that proposal.
        proposal_length_m: Path length of the proposal, L_nn, in [m] (None if it could not be
            measured, e.g. it visited nothing).
        violations: Number of violations per rule id (:data:`RULES` keys or any rule the logic level
            reports).
        violation_notes: A few human-readable violations with their positions (shown as given).
        total_time_s: Planned total time of the repaired sequence in [s], if known.
        time_over_budget_s: total - T_max in [s] when over budget (∇L_temporal), else None.
        dropped_targets: Targets the temporal level dropped, with the reason.
    """

    iteration: int
    proposal_length_m: float | None = None
    violations: Mapping[str, int] = field(default_factory=dict)
    violation_notes: tuple[str, ...] = ()
    total_time_s: float | None = None
    time_over_budget_s: float | None = None
    dropped_targets: tuple[str, ...] = ()


class ReplyError(SequenceFormatError):
    """A reply that cannot be accepted; the message is what the model is told when re-prompted.

    Attributes:
        unknown_targets: Target names that do not exist in the scene (the reply was otherwise
            well formed when this is non-empty).
        sequence: The parsed sequence when only targets were wrong, else None.
    """

    def __init__(
        self,
        message: str,
        *,
        unknown_targets: tuple[str, ...] = (),
        sequence: list[Subtask] | None = None,
    ) -> None:
        super().__init__(message)
        self.unknown_targets = unknown_targets
        self.sequence = sequence


# --------------------------------------------------------------------------- output schema


def _variant(op: Op, props: dict[str, Any]) -> dict[str, Any]:
    properties = {"op": {"type": "string", "enum": [op.value]}, **props}
    return {
        "type": "object",
        "properties": properties,
        "required": list(properties),
        "additionalProperties": False,
    }


def _reply_schema(
    place: dict[str, Any], surface: dict[str, Any] | None, items: int | None = None
) -> dict[str, Any]:
    """A reply's schema: NAVIGATE/PERCEIVE targets under ``place``, DISINFECT targets under
    ``surface`` (None: no DISINFECT, a scene with nothing requested), exactly ``items`` subtasks
    when given."""
    variants = [
        _variant(Op.NAVIGATE, {"target": place}),
        _variant(Op.PERCEIVE, {"target": place}),
        _variant(Op.UVC_ON, {}),
    ]
    if surface is not None:
        variants.append(_variant(Op.DISINFECT, {"target": surface, "dwell_s": {"type": "number"}}))
    variants.append(_variant(Op.UVC_OFF, {}))
    sequence: dict[str, Any] = {"type": "array", "items": {"anyOf": variants}}
    if items is not None:
        sequence.update(minItems=items, maxItems=items)
    return {
        "type": "object",
        "properties": {"sequence": sequence},
        "required": ["sequence"],
        "additionalProperties": False,
    }


_TARGET = {"type": "string", "minLength": 1}
REPLY_JSON_SCHEMA: dict[str, Any] = _reply_schema(_TARGET, _TARGET)
"""JSON schema of a reply: ``{"sequence": [subtask, ...]}`` (OpenAI strict structured outputs
need an object at the root). NAVIGATE to an explicit pose is left out: the model plans over the
scene's named places only."""

_SCHEMA_NAME = "task_sequence"


def plan_length(scene: PromptScene) -> int:
    """Subtasks in the plan the rules ask for: per target NAVIGATE, PERCEIVE when it is not known,
    and, when it has requested surfaces, UVC_ON, one DISINFECT per surface and UVC_OFF (a
    waypoint: its NAVIGATE alone): the length of :func:`planners.logic.sequence_for_order`,
    counted on the prompt's scene, which a generator may be given without a problem."""
    return sum(
        1 + (not t.known) + (len(t.surfaces) + 2 if t.surfaces else 0) for t in scene.targets
    )


#: Reply bound of a local model's task sequence [tokens per subtask]: SmolLM2's tokenizer writes a
#: subtask in 10 (``{"op": "UVC_ON"}, ``) to 39 (a DISINFECT of ``hand_trainer_01/grip_bar`` with
#: a dwell of 123.4 s) tokens; the rest is headroom. A cut reply is invalid and re-prompted.
LOCAL_TOKENS_PER_SUBTASK = 48
#: ... plus this many for the object around the array [tokens].
LOCAL_TOKENS_OVERHEAD = 64


def _local_schema(scene: PromptScene) -> dict[str, Any]:
    surfaces = [sid for t in scene.targets for sid, _ in t.surfaces]
    return _reply_schema(
        {"type": "string", "enum": [t.id for t in scene.targets]},
        {"type": "string", "enum": surfaces} if surfaces else None,
        plan_length(scene),
    )


def local_max_tokens(scene: PromptScene) -> int:
    """The reply bound of a local model's task sequence for ``scene`` [tokens]."""
    return LOCAL_TOKENS_PER_SUBTASK * plan_length(scene) + LOCAL_TOKENS_OVERHEAD


def response_format(kind: str, local_scene: PromptScene | None = None) -> dict[str, Any] | None:
    """The ``response_format`` request field for ``kind`` (``json_schema``, ``json_object``, ``text``).

    ``text`` returns None (the field is left out; the prompt alone asks for JSON).

    ``local_scene`` (``json_schema`` only): the schema a local model decodes under for that scene:
    exactly :func:`plan_length` subtasks (``minItems`` = ``maxItems``), and targets named from the
    scene (enums of its object ids and of its requested surface ids). Under a grammar a small
    model closes neither an unbounded array nor an unbounded string: SmolLM2-135M wrote subtasks
    to the end of its context, about 8,000 tokens and several minutes, for E2's "Disinfect all
    chairs.", and once a target ``chair_02/seat 48.1053``; a GAT call of E2 i02 ran for over six
    minutes (docs/llm.md). A server's schema stays the shared one (OpenAI's strict mode has not
    always taken ``minItems``/``maxItems``), and every reply is validated against the scene all
    the same.
    """
    if kind == "json_schema":
        schema = REPLY_JSON_SCHEMA if local_scene is None else _local_schema(local_scene)
        return {
            "type": "json_schema",
            "json_schema": {"name": _SCHEMA_NAME, "strict": True, "schema": schema},
        }
    if kind == "json_object":
        return {"type": "json_object"}
    if kind == "text":
        return None
    raise InvalidArgumentError(
        f"unknown response format {kind!r}; valid: json_schema, json_object, text"
    )


@cache
def _reply_model() -> Any:
    """The pydantic model of a reply, built on first use (pydantic is part of the ``llm`` extra)."""
    from typing import Annotated, Literal, Union

    from pydantic import BaseModel, ConfigDict, Field

    class _Strict(BaseModel):
        model_config = ConfigDict(extra="forbid", strict=False)

    class Navigate(_Strict):
        op: Literal["NAVIGATE"]
        target: Annotated[str, Field(min_length=1)]

    class Perceive(_Strict):
        op: Literal["PERCEIVE"]
        target: Annotated[str, Field(min_length=1)]

    class UvcOn(_Strict):
        op: Literal["UVC_ON"]

    class UvcOff(_Strict):
        op: Literal["UVC_OFF"]

    class Disinfect(_Strict):
        op: Literal["DISINFECT"]
        target: Annotated[str, Field(min_length=1)]
        # None lets the executor use the dose model's analytic dwell time (gat_sim.tasks). Strict:
        # a bool or a string is no dwell (the lax mode would read true as 1.0 and "5" as 5.0);
        # the upper bound is gat_sim.tasks.Subtask's, checked by sequence_from_json.
        dwell_s: Annotated[float, Field(gt=0, allow_inf_nan=False, strict=True)] | None = None

    Item = Annotated[
        Union[Navigate, Perceive, UvcOn, UvcOff, Disinfect],  # noqa: UP007 (runtime union of classes)
        Field(discriminator="op"),
    ]

    class Reply(_Strict):
        sequence: list[Item]

    return Reply


# --------------------------------------------------------------------------- reply parsing

_FENCE = re.compile(r"^\s*```(?:json)?\s*\n?(.*?)\n?\s*```\s*$", re.DOTALL)


def _decode(content: object) -> Any:
    text = content
    if isinstance(text, str):  # Anything else is refused by loads_reply.
        text = text.strip()
        fenced = _FENCE.match(text)
        if fenced:  # Models in text or json_object mode like Markdown fences; the JSON is inside.
            text = fenced.group(1).strip()
        if not text:
            raise ReplyError("the reply was empty; answer with the JSON object only")
    try:
        return loads_reply(text)
    except ReplyJSONError as err:
        raise ReplyError(
            f"the reply is not valid JSON ({err.reason}{err.position}); "
            'answer with one JSON object {"sequence": [...]} and nothing else'
        ) from None


def _normalise_ops(data: Any) -> Any:
    # Lower-case op names are a harmless slip that gat_sim.tasks accepts too; fix before pydantic.
    if isinstance(data, dict) and isinstance(data.get("sequence"), list):
        for item in data["sequence"]:
            if isinstance(item, dict) and isinstance(item.get("op"), str):
                item["op"] = item["op"].strip().upper()
    return data


def _pydantic_message(err: Any, limit: int = 8) -> str:
    parts = []
    for e in err.errors()[:limit]:
        loc = ".".join(str(x) for x in e["loc"])
        parts.append(f"{loc}: {e['msg']}")
    more = len(err.errors()) - limit
    if more > 0:
        parts.append(f"... and {more} more")
    return "; ".join(parts)


def parse_reply(content: object, scene: PromptScene) -> list[Subtask]:
    """Validate a model reply against the output format and the scene.

    Args:
        content: The raw text of the reply message.
        scene: The scene the reply must refer to.

    Returns:
        The task sequence.

    Raises:
        ReplyError: the reply is not text or not JSON (whatever the decoder refuses: bad syntax,
            nesting too deep, an integer too long; :mod:`planners.generators.reply_json`), does
            not match the schema (a ``dwell_s`` that is not a JSON number included), fails
            :func:`gat_sim.tasks.sequence_from_json` (a dwell above
            :data:`gat_sim.budget.MAX_TIME_BUDGET_S` included), or names targets the scene does
            not have (then ``unknown_targets`` lists them, with a hint of the id meant, and
            ``sequence`` holds the parsed sequence). The message is written for the model, to be
            sent back in a re-prompt.
    """
    from pydantic import ValidationError

    data = _decode(content)
    if isinstance(
        data, list
    ):  # json_object mode forces an object, text mode may give the bare list.
        data = {"sequence": data}
    data = _normalise_ops(data)
    try:
        reply = _reply_model().model_validate(data)
    except ValidationError as err:
        raise ReplyError(f"the reply does not match the format: {_pydantic_message(err)}") from None
    items = [item.model_dump(exclude_none=True) for item in reply.sequence]
    try:
        sequence = sequence_from_json(items)
    except SequenceFormatError as err:
        raise ReplyError(f"the reply is not a valid task sequence: {err}") from None

    places, surfaces = scene.place_ids, scene.surface_ids
    unknown: dict[str, Op] = {}  # Each unknown target, with the op it was first given to.
    for s in sequence:
        if s.target is None:
            continue
        valid = surfaces if s.op is Op.DISINFECT else places
        if s.target not in valid and s.target not in unknown:
            unknown[s.target] = s.op
    if unknown:
        hint = _closest_hints(unknown, places, surfaces)
        raise ReplyError(
            f"unknown targets: {', '.join(unknown)}{hint}; use only the ids listed in the scene "
            "(objects and waypoints for NAVIGATE/PERCEIVE, object/part surfaces for DISINFECT)",
            unknown_targets=tuple(unknown),
            sequence=sequence,
        )
    return sequence


def _closest_hints(
    unknown: Mapping[str, Op], places: frozenset[str], surfaces: frozenset[str], limit: int = 5
) -> str:
    """Per unknown target (the first ``limit``), the valid id of its op it was likely meant as: a
    surface given to NAVIGATE/PERCEIVE names the object they take, anything else its closest id
    of the kind its op takes."""
    import difflib

    hints = []
    for name, op in list(unknown.items())[:limit]:
        if op is not Op.DISINFECT and name in surfaces:
            hints.append(f"{name} is a surface, {op.value} takes the object {object_of(name)}")
            continue
        valid = surfaces if op is Op.DISINFECT else places
        match = difflib.get_close_matches(name, sorted(valid), n=1)
        if match:
            hints.append(f"{name} -> {match[0]}?")
    return f" (did you mean: {'; '.join(hints)})" if hints else ""


# --------------------------------------------------------------------------- prompts


def compact_sequence(sequence: Sequence[Subtask]) -> str:
    """A sequence in one line: ``NAVIGATE chair_03; UVC_ON; DISINFECT chair_03/back 12.5; ...``.

    A sequence of NAVIGATEs to targets only (a patrol) is written ``NAVIGATE in order: wp_003,
    wp_017, ...``, which halves the length of a 125-waypoint prompt.
    """
    if sequence and all(s.op is Op.NAVIGATE and s.target is not None for s in sequence):
        return "NAVIGATE in order: " + ", ".join(str(s.target) for s in sequence)
    parts = []
    for s in sequence:
        if s.pose is not None:
            parts.append(f"{s.op.value} ({s.pose[0]:.2f},{s.pose[1]:.2f},{s.pose[2]:.2f})")
        elif s.target is None:
            parts.append(s.op.value)
        elif s.dwell_s is not None:
            parts.append(f"{s.op.value} {s.target} {s.dwell_s:g}")
        else:
            parts.append(f"{s.op.value} {s.target}")
    return "; ".join(parts)


def system_prompt(scene: PromptScene) -> str:
    """The fixed instructions: role, operations, rules by id, objective and output format."""
    if scene.is_patrol:
        rules = _PATROL_RULES
        ops = "- NAVIGATE target=<waypoint id>: drive to the waypoint."
        example = _PATROL_EXAMPLE
        goal = "Visit every waypoint once with the shortest total travel distance."
    else:
        rules = _DISINFECTION_RULES
        ops = (
            "- NAVIGATE target=<object id>: drive to the object's approach position.\n"
            "- PERCEIVE target=<object id>: observe the object (pose, surfaces) with the cameras.\n"
            "- UVC_ON / UVC_OFF: switch the UVC lamp.\n"
            "- DISINFECT target=<object id>/<part> dwell_s=<seconds>: irradiate one surface; "
            "use the dwell time given in the scene."
        )
        example = _OUTPUT_EXAMPLE
        goal = (
            "Disinfect every listed surface, obeying every rule, with the shortest total travel "
            "distance; group all surfaces of an object into one visit."
        )
    rule_lines = "\n".join(f"- {rid}: {RULES[rid]}" for rid in rules)
    return (
        "You are the task planner of a mobile UVC disinfection robot (holonomic base, 3-DOF arm "
        "with a 270 nm UVC lamp). You write the task sequence the robot executes. An analytical "
        "model checks it against the rules, repairs it and shortens its path, and tells you the "
        "result; use that feedback to do better.\n\n"
        f"Operations:\n{ops}\n\n"
        f"Rules (each violation is counted against you):\n{rule_lines}\n\n"
        f"Objective: {goal} Travel cost between places is the distance G given in the scene "
        "(or the straight-line distance between positions where G is not listed); avoid long "
        "jumps across the room.\n\n"
        'Output: only a JSON object {"sequence": [subtask, ...]}, no prose, for example:\n'
        f"{example}"
    )


def _fmt_xy(xy: tuple[float, float]) -> str:
    return f"({xy[0]:.2f},{xy[1]:.2f})"


def _neighbours(d: np.ndarray, names: Sequence[str], k: int) -> list[str]:
    """Per node, its k nearest other nodes with their G distances (``near wp_004 1.2, ...``)."""
    out = []
    for i in range(len(names)):
        row = d[i].copy()
        row[i] = np.inf
        nearest = np.argsort(row, kind="stable")[:k]
        out.append(" | near " + ", ".join(f"{names[j]} {d[i, j]:.1f}" for j in nearest))
    return out


def _scene_text(scene: PromptScene, *, matrix_max_nodes: int, neighbours_k: int) -> str:
    d = scene.distances_m
    n = len(scene.targets) + 1
    names = ["start", *(t.id for t in scene.targets)]
    full_matrix = d is not None and n <= matrix_max_nodes
    near = (
        _neighbours(d, names, min(neighbours_k, n - 1))
        if d is not None and not full_matrix and neighbours_k > 0 and n > 1
        else [""] * n
    )
    lines = [f"Start: {_fmt_xy(scene.start_xy_m)}{near[0]}"]
    lines.append(
        "Tour: closed (return to the start at the end)."
        if scene.closed
        else "Tour: open path from the start (no return)."
    )
    if scene.time_budget_s is not None:
        lines.append(
            f"Time budget T_max: {scene.time_budget_s:.0f} s (travel + arm motion + dwell + perception)."
        )
    if scene.instruction:
        lines.append(f"Instruction: {scene.instruction}")
    near_note = (
        f" | its {min(neighbours_k, n - 1)} nearest places with distance G [m]" if near[0] else ""
    )
    if scene.is_patrol:
        lines.append(f"Waypoints ({len(scene.targets)}), id (x,y) [m]{near_note}:")
        lines.extend(
            f"{t.id} {_fmt_xy(t.position_xy_m)}{near[i]}" for i, t in enumerate(scene.targets, 1)
        )
    else:
        typed = any(t.kind for t in scene.targets)
        lines.append(
            f"Objects ({len(scene.targets)}), id{' | type' if typed else ''} | approach (x,y) [m] | "
            f"known/unknown | surfaces to disinfect with dwell_s [s]{near_note}:"
        )
        for i, t in enumerate(scene.targets, 1):
            surf = ", ".join(
                f"{sid} {dwell:.1f}" if dwell is not None else f"{sid} (dwell by executor)"
                for sid, dwell in t.surfaces
            )
            kind = f" | {t.kind or '-'}" if typed else ""
            lines.append(
                f"{t.id}{kind} | {_fmt_xy(t.position_xy_m)} | "
                f"{'known' if t.known else 'unknown'} | {surf or '(none requested)'}{near[i]}"
            )
    if full_matrix and d is not None:
        lines.append(f"Distance matrix G [m], rows and columns: {' '.join(names)}")
        lines.extend(f"{names[i]}: {' '.join(f'{v:.1f}' for v in d[i])}" for i in range(n))
    elif d is not None:
        lines.append("Distances not listed: roughly the straight line between positions.")
    return "\n".join(lines)


def _feedback_text(feedback: PromptFeedback, best_length_m: float | None) -> str:
    lines = [
        f"Feedback of the analytical model on your proposal of iteration {feedback.iteration}:"
    ]
    if feedback.proposal_length_m is not None:
        vs = "" if best_length_m is None else f" (best so far L_c = {best_length_m:.2f} m)"
        lines.append(f"- path length L_nn = {feedback.proposal_length_m:.2f} m{vs}")
    bad = {rule: n for rule, n in feedback.violations.items() if n}
    if bad:
        lines.append(
            "- rule violations: " + ", ".join(f"{rule} x{n}" for rule, n in sorted(bad.items()))
        )
        lines.extend(f"  - {note}" for note in feedback.violation_notes)
    else:
        lines.append("- no rule violations")
    if feedback.total_time_s is not None:
        lines.append(f"- planned total time {feedback.total_time_s:.0f} s")
    if feedback.time_over_budget_s is not None and feedback.time_over_budget_s > 0:
        lines.append(f"- over the time budget by {feedback.time_over_budget_s:.0f} s")
    if feedback.dropped_targets:
        lines.append(f"- dropped for time: {', '.join(feedback.dropped_targets)}")
    return "\n".join(lines)


def user_prompt(
    scene: PromptScene,
    *,
    best_sequence: Sequence[Subtask] | None = None,
    best_length_m: float | None = None,
    feedback: PromptFeedback | None = None,
    examples: Sequence[tuple[str, str]] = (),
    matrix_max_nodes: int = 16,
    neighbours_k: int = 4,
) -> str:
    """The per-call prompt: scene, the AM's corrections, its feedback, S_c and L_c.

    Args:
        scene: The scene.
        best_sequence: S_c, the current best (AM-repaired) sequence, if any.
        best_length_m: L_c in [m].
        feedback: The AM's verdict on the last proposal.
        examples: In-context examples of expert knowledge transfer, oldest first, as
            (your proposal, the AM's repair) in compact notation.
        matrix_max_nodes: Largest node count (start included) for which the full matrix G is
            listed.
        neighbours_k: Nearest neighbours listed per place above that size (0: positions only).
    """
    parts = [
        "Scene:\n"
        + _scene_text(scene, matrix_max_nodes=matrix_max_nodes, neighbours_k=neighbours_k)
    ]
    if examples:
        ex = ["Corrections the analytical model made to your earlier proposals (learn from them):"]
        for i, (proposal, repaired) in enumerate(examples, 1):
            ex.append(f"{i}. you proposed: {proposal}\n   repaired to: {repaired}")
        parts.append("\n".join(ex))
    if feedback is not None:
        parts.append(_feedback_text(feedback, best_length_m))
    if best_sequence:
        length = "" if best_length_m is None else f", path length L_c = {best_length_m:.2f} m"
        parts.append(f"Current best sequence S_c{length}:\n{compact_sequence(best_sequence)}")
        parts.append(
            "Write a sequence with no rule violations and a shorter path than S_c "
            "(reorder the visits; keep what is already right)."
        )
    else:
        parts.append("Write the task sequence.")
    return "\n\n".join(parts)
