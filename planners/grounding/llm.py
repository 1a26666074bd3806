"""Grounding an instruction with an LLM into the same :class:`planners.interaction.TaskSpec`.

The paper grounds instructions with GPT-4; the default grounding is the offline grammar of
:mod:`planners.interaction`. :class:`LLMGrounder` asks a chat model instead, through the same
record/replay cache as the LLM generator (:mod:`planners.generators.llm_cache`), and
:func:`ground_with_llm` turns its reply into a TaskSpec or falls back to the grammar:

- **Prompt**: the known objects, one line each (id, category, variant, position [m], mean daily
  uses, parts), the landmarks (door, windows), the instruction, and a short statement of the
  reply's meaning. Two worked examples in the system message (one with a budget, one without).
- **Structured output**: a JSON schema built from the known objects,
  ``{"targets": [{"object": ID, "parts": [PART, ...]}], "time_budget_min": number | null}``:
  ``object`` is an enum of the known ids, ``parts`` an enum of their part names (empty: every
  part of the object), arrays bounded (``maxItems``) because a small model under a grammar
  with an unbounded array never closes it (``docs/llm.md``). A local model decodes under the
  schema's grammar; an endpoint may not, so the reply is validated all the same.
- **Validation** against the known objects (:func:`spec_from_reply`): a reply that is not JSON
  of that shape (exactly the schema's keys, none missing, none added: the schema sent says
  nothing of other keys, and adding ``additionalProperties`` to it would change the key of
  every recorded request), names an object that is not known
  (:class:`UnknownObjectInReplyError`, which names it and the valid ids), a part the object
  lacks, or a budget that is not a positive finite time, raises an :class:`LLMGroundingError`.
  Targets keep the order of the known objects, as the grammar's do.
- **Fallback**: :func:`ground_with_llm` grounds by the grammar when the reply is rejected (the
  TaskSpec's notes say so and why). Refusals are the grammar's in both paths: an instruction with
  a refused word ("ignore", "lamp", "drop", ...) is refused before any model is asked.

Determinism: temperature 0 and a fixed seed; every request names the model and the SHA-256 of its
weights, so a replay of a recording made with other weights misses.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol

from gat_sim.budget import SECONDS_PER_MINUTE
from gat_sim.errors import InvalidArgumentError
from planners.generators.llm_cache import CacheEntry, LLMCache, request_key
from planners.generators.llm_config import LLMCacheMissError, LLMConfigError
from planners.generators.reply_json import ReplyJSONError, loads_reply
from planners.grounding.errors import GroundingError
from planners.grounding.text import BUDGET_RULE, budget_is_valid

if TYPE_CHECKING:
    from planners.interaction import TaskSpec

__all__ = [
    "GROUNDING_MAX_TOKENS",
    "GROUNDING_TEMPERATURE",
    "LLMGrounder",
    "LLMGroundingError",
    "UnknownObjectInReplyError",
    "ground_with_llm",
    "grounding_messages",
    "grounding_schema",
    "spec_from_reply",
]

#: Sampling temperature of a grounding request: greedy, so the same prompt gives the same reply.
GROUNDING_TEMPERATURE = 0.0
#: Reply bound [tokens]: 15 targets of ~12 tokens each with parts, plus the budget.
GROUNDING_MAX_TOKENS = 384
#: The seed sent with every grounding request (llama.cpp's sampler; irrelevant at temperature 0).
_SEED = 0
#: The keys of a reply and of each of its targets: the schema requires them all and the parser
#: accepts no other (a reply is held to the schema it was sent, whether or not it was decoded
#: under it).
_REPLY_KEYS = ("targets", "time_budget_min")
_TARGET_KEYS = ("object", "parts")

_SYSTEM = (
    "You turn a cleaning instruction for a UV disinfection robot into JSON. "
    "Reply with the objects the instruction asks to disinfect, each with the parts it names "
    "(an empty list means every part of that object), and the time budget in minutes if the "
    "instruction gives one (else null). Use only the object ids and part names listed. "
    'Examples, with objects "chair_00: chair, parts: seat, back" and "table_00: table, parts: '
    'top": "Disinfect the seat of chair_00 within 5 minutes." -> '
    '{"targets": [{"object": "chair_00", "parts": ["seat"]}], "time_budget_min": 5}; '
    '"Disinfect the table." -> {"targets": [{"object": "table_00", "parts": []}], '
    '"time_budget_min": null}'
)


class LLMGroundingError(GroundingError):
    """The model's grounding reply is unusable (not the schema's JSON, an unknown part, a bad
    budget, no target); :func:`ground_with_llm` then grounds by the grammar."""


class UnknownObjectInReplyError(LLMGroundingError):
    """The reply names an object that is not among the known objects."""

    def __init__(self, name: str, valid: Sequence[str]) -> None:
        super().__init__(
            f"the LLM's grounding names object {name!r}, which is not known; "
            f"known objects: {', '.join(sorted(valid))}"
        )
        self.name = name
        self.valid = tuple(sorted(valid))


class _Transport(Protocol):
    model_name: str
    weights_sha256: str

    def complete(self, material: dict[str, Any]) -> Any: ...


def grounding_schema(objects: Sequence[Any]) -> dict[str, Any]:
    """The reply's JSON schema for these known objects (``GroundingObject``-like: ``id``,
    ``parts``): object ids and part names as enums, every array bounded."""
    ids = [o.id for o in objects]
    parts = sorted({p for o in objects for p in o.parts})
    most_parts = max((len(o.parts) for o in objects), default=1)
    return {
        "type": "object",
        "properties": {
            "targets": {
                "type": "array",
                "minItems": 1,
                "maxItems": max(1, len(ids)),
                "items": {
                    "type": "object",
                    "properties": {
                        "object": {"type": "string", "enum": ids},
                        "parts": {
                            "type": "array",
                            "minItems": 0,
                            "maxItems": max(1, most_parts),
                            "items": {"type": "string", "enum": parts},
                        },
                    },
                    "required": list(_TARGET_KEYS),
                },
            },
            "time_budget_min": {"type": ["number", "null"]},
        },
        "required": list(_REPLY_KEYS),
    }


def grounding_messages(
    instruction: str,
    objects: Sequence[Any],
    landmarks: Mapping[str, Sequence[tuple[float, float]]] | None = None,
) -> list[dict[str, str]]:
    """The chat messages of one grounding request (system, then the scene and the instruction)."""
    lines = ["Known objects (position in m, mean uses per day, parts):"]
    for o in objects:
        variant = f" ({o.variant})" if getattr(o, "variant", "") else ""
        x, y = o.position_xy
        usage = getattr(o, "usage_per_day", 0.0)
        lines.append(
            f"{o.id}: {o.category}{variant} at ({x:.1f}, {y:.1f}), {usage:.1f} uses/day, "
            f"parts: {', '.join(o.parts)}"
        )
    for kind, points in sorted((landmarks or {}).items()):
        where = "; ".join(f"({x:.1f}, {y:.1f})" for x, y in points)
        lines.append(f"{kind}: {where}")
    lines.append(f"Instruction: {instruction}")
    return [{"role": "system", "content": _SYSTEM}, {"role": "user", "content": "\n".join(lines)}]


def spec_from_reply(
    content: object, instruction: str, objects: Sequence[Any], *, model: str
) -> TaskSpec:
    """Validate a grounding reply against the known objects and build its TaskSpec.

    The reply is held to :func:`grounding_schema`'s keys: the object has exactly ``targets``
    and ``time_budget_min`` (null for no budget), each target exactly ``object`` and ``parts``
    (an empty list means every part of the object).

    Raises:
        UnknownObjectInReplyError: a target names an object that is not known.
        LLMGroundingError: not text, not JSON (whatever the decoder refuses:
            :mod:`planners.generators.reply_json`), not of the schema's shape (a key missing or
            one it does not have), a part the object lacks, a budget that is not a positive
            finite time, or no target.
    """
    from planners.interaction import TaskSpec

    try:
        data = loads_reply(content)
    except ReplyJSONError as err:
        raise LLMGroundingError(f"the LLM's grounding reply is not JSON ({err.reason})") from None
    if not isinstance(data, dict) or not isinstance(data.get("targets"), list):
        raise LLMGroundingError(
            "the LLM's grounding reply must be an object with a list 'targets'; got "
            f"{str(content)[:200]!r}"
        )
    _check_keys("the LLM's grounding reply", data, _REPLY_KEYS)
    by_id = {o.id: o for o in objects}
    wanted: dict[str, set[str]] = {}
    for t in data["targets"]:
        if not isinstance(t, dict) or not isinstance(t.get("object"), str):
            raise LLMGroundingError(f"a target must be {{'object': id, 'parts': [...]}}; got {t!r}")
        _check_keys(f"the LLM's target {t['object']!r}", t, _TARGET_KEYS)
        oid = t["object"]
        if oid not in by_id:
            raise UnknownObjectInReplyError(oid, list(by_id))
        parts = t["parts"]
        if not isinstance(parts, list) or not all(isinstance(p, str) for p in parts):
            raise LLMGroundingError(f"the parts of {oid} must be a list of names; got {parts!r}")
        bad = [p for p in parts if p not in by_id[oid].parts]
        if bad:
            raise LLMGroundingError(
                f"the LLM's grounding names parts {bad} of {oid}, which has: "
                f"{', '.join(by_id[oid].parts)}"
            )
        wanted.setdefault(oid, set()).update(parts or by_id[oid].parts)
    if not wanted:
        raise LLMGroundingError("the LLM's grounding names no target")
    budget_min = data["time_budget_min"]
    budget_s: float | None = None
    if budget_min is not None:
        if (
            isinstance(budget_min, bool)
            or not isinstance(budget_min, int | float)
            or not budget_is_valid(SECONDS_PER_MINUTE * float(budget_min))
        ):
            raise LLMGroundingError(
                f"the LLM's time budget must be a number of minutes or null ({BUDGET_RULE}); "
                f"got {budget_min!r}"
            )
        budget_s = SECONDS_PER_MINUTE * float(budget_min)
    surfaces = tuple(
        f"{o.id}/{p}" for o in objects if o.id in wanted for p in o.parts if p in wanted[o.id]
    )
    return TaskSpec(instruction, surfaces, budget_s, notes=(f"grounded by the LLM {model}",))


def _check_keys(what: str, data: Mapping[str, Any], keys: Sequence[str]) -> None:
    """Refuse an object of a reply that lacks one of ``keys`` or has another key."""
    missing = [k for k in keys if k not in data]
    extra = sorted(str(k) for k in data if k not in keys)
    if missing or extra:
        raise LLMGroundingError(
            f"{what} must have exactly the keys {', '.join(map(repr, keys))}"
            + (f"; missing {', '.join(map(repr, missing))}" if missing else "")
            + (f"; unknown {', '.join(map(repr, extra))}" if extra else "")
        )


@dataclass
class LLMGrounder:
    """Asks a chat model to ground instructions, through a record/replay cache.

    Args:
        cache_dir: The cache folder (one JSON file per request, :mod:`llm_cache`).
        model: The model's name (part of every request and key).
        weights_sha256: SHA-256 of its weights (part of every request and key).
        transport: A local model (``complete(material)``, e.g.
            :class:`planners.generators.llm_local.LocalLlama`) to record with; None replays only
            (a request that is not in the cache raises :class:`LLMCacheMissError`).

    Attributes:
        calls: Requests made (recorded or replayed).
        latency_s: Their summed recorded latency [s].
    """

    cache_dir: Path
    model: str
    weights_sha256: str
    transport: _Transport | None = None
    calls: int = field(default=0, init=False)
    latency_s: float = field(default=0.0, init=False)

    def __post_init__(self) -> None:
        self._cache = LLMCache(self.cache_dir)
        if self.transport is not None and self.transport.weights_sha256 != self.weights_sha256:
            raise LLMConfigError(
                f"the local model's weights have sha256 {self.transport.weights_sha256}, the "
                f"grounder names {self.weights_sha256}"
            )

    def material(
        self,
        instruction: str,
        objects: Sequence[Any],
        landmarks: Mapping[str, Sequence[tuple[float, float]]] | None = None,
    ) -> dict[str, Any]:
        """The request material (the cache key's input) of one instruction on these objects."""
        return {
            "model": self.model,
            "weights_sha256": self.weights_sha256,
            "messages": grounding_messages(instruction, objects, landmarks),
            "response_format": {
                "type": "json_schema",
                "json_schema": {
                    "name": "grounding",
                    "schema": grounding_schema(objects),
                    "strict": True,
                },
            },
            "temperature": GROUNDING_TEMPERATURE,
            "seed": _SEED,
            "max_tokens": GROUNDING_MAX_TOKENS,
        }

    def reply(
        self,
        instruction: str,
        objects: Sequence[Any],
        landmarks: Mapping[str, Sequence[tuple[float, float]]] | None = None,
    ) -> CacheEntry:
        """The model's reply to one grounding request, from the cache or recorded now.

        Raises:
            LLMCacheMissError: replay only, and the request was never recorded.
        """
        material = self.material(instruction, objects, landmarks)
        key = request_key({**material, "occurrence": 0})
        entry = self._cache.get(key)
        if entry is None:
            if self.transport is None:
                raise LLMCacheMissError(key, self._cache.cache_dir)
            t0 = time.perf_counter()
            out = self.transport.complete(material)
            entry = CacheEntry(
                key=key,
                request=material,
                outcome="reply",
                content=out.content,
                latency_s=time.perf_counter() - t0,
                finish_reason=out.finish_reason,
                usage=out.usage,
            )
            self._cache.put(entry)
        self.calls += 1
        self.latency_s += entry.latency_s
        return entry


def ground_with_llm(
    instruction: str,
    objects: Sequence[Any],
    grounder: LLMGrounder,
    *,
    landmarks: Mapping[str, Sequence[tuple[float, float]]] | None = None,
    room_xy: tuple[float, float, float, float] | None = None,
) -> tuple[TaskSpec, LLMGroundingError | None]:
    """Ground ``instruction`` with the model; the grammar when its reply is rejected.

    Returns:
        ``(spec, rejection)``: the TaskSpec, and the error that sent it to the grammar (None when
        the model's grounding was used).

    Raises:
        GroundingError: the instruction is refused (the grammar's refused words), or the model's
            reply was rejected and the grammar cannot ground it either.
        LLMCacheMissError: a replay of a request that was never recorded.
    """
    from planners.grounding.text import find_refused, normalise
    from planners.interaction import ground_instruction

    if not isinstance(instruction, str) or not instruction.strip():
        raise InvalidArgumentError(f"an instruction must be non-empty text, got {instruction!r}")
    if find_refused(normalise(instruction)):  # the grammar raises its refusal
        return ground_instruction(instruction, objects, landmarks=landmarks, room_xy=room_xy), None
    entry = grounder.reply(instruction, objects, landmarks)
    try:
        return spec_from_reply(entry.content, instruction, objects, model=grounder.model), None
    except LLMGroundingError as err:
        spec = ground_instruction(instruction, objects, landmarks=landmarks, room_xy=room_xy)
        note = f"the LLM's grounding was rejected ({err}); grounded by the grammar"
        return dataclasses.replace(spec, notes=(*spec.notes, note)), err
