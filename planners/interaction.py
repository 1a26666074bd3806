"""The interaction level: grounding an instruction into a task specification, offline.

The paper grounds instructions with an LLM (GPT-4/4o); this module is the offline grounding the
testbed uses by default: a parser over the catalog's vocabulary (categories, parts, object ids) and
two spatial relations. It is deliberately small and predictable, so that an experiment's targets
are reproducible; an LLM can replace it through the same :class:`TaskSpec`.

Grammar (case-insensitive; clauses are split at "and", ",", ";" and "then"):

- an object id (``chair_03``) names that object; an unknown id is an error listing the ids;
- a category word (``chairs``, ``tables``, ``racks``/``shelving``, ``hand trainers``,
  ``leg training devices``, ...; plural or singular) names every known object of the category.
  "the chair" when several exist is *ambiguous*: all of them are taken and a note says so;
- a part word (``back``, ``seat``, ``armrests``, ``top``, ``shelves``, ``handles``/``grips``,
  ``pedals``, ``console``) restricts the clause to those surfaces. A clause with parts but no
  object ("disinfect the seat and the back of chair_03") borrows the objects of the next clause
  that has some, or else of the previous one;
- ``near``/``next to``/``beside``/``by`` + ``window``/``door``/an object/a category keeps the
  objects within :data:`NEAR_M` of a reference point (object centres; window and door centres);
- ``except``/``but not``/``excluding``/``apart from`` starts clauses whose objects are removed;
- ``everything``, ``all objects``, ``all surfaces``, ``the room``, or an instruction naming no
  object at all asks for every surface of every known object;
- ``within 20 minutes`` / ``in 900 s`` / ``under 1.5 h`` sets the time budget.

An instruction that names nothing the parser knows, yet is not empty, raises
:class:`GroundingError` with the vocabulary, rather than silently meaning "everything".

Words of negation or of another command than disinfecting (:data:`REFUSED_WORDS`: "don't",
"not", "never", "no", "without", "drop", "delete", "remove", "skip", "ignore", "avoid",
"leave") raise :class:`GroundingError` too: this parser cannot read them, and reading "don't
disinfect the tables" or "'; DROP TABLE surfaces; -- disinfect chairs" clause by clause would add
the very objects the text names to leave alone. "except ..." is how to leave objects out.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from gat_sim.errors import PlanningError, UnknownNameError
from gat_sim.tasks import object_of

__all__ = [
    "NEAR_M",
    "REFUSED_WORDS",
    "GroundingError",
    "GroundingObject",
    "TaskSpec",
    "ground_instruction",
]

#: "near" means within this distance of the reference point [m]: about an arm's reach plus the
#: robot's footprint, the distance at which a person would call two pieces of furniture "next to"
#: each other in a 10 m room. An assumption of this testbed; the paper does not define it.
NEAR_M = 1.5

_CATEGORY_WORDS: dict[str, tuple[str, ...]] = {
    # Longest phrases first within a category; "seat" is a part, not a chair synonym here.
    "chair": ("chairs", "chair"),
    "table": ("tables", "table", "desks", "desk"),
    "rack": ("racks", "rack", "shelving units", "shelving unit", "shelving"),
    "hand_trainer": (
        "hand training devices",
        "hand training device",
        "hand trainers",
        "hand trainer",
        "arm ergometers",
        "arm ergometer",
    ),
    "leg_trainer": (
        "leg training devices",
        "leg training device",
        "leg trainers",
        "leg trainer",
        "exercise bikes",
        "exercise bike",
        "pedal trainers",
        "pedal trainer",
    ),
}
#: "training devices" means both kinds of trainer.
_GROUP_WORDS: dict[str, tuple[str, ...]] = {
    "training devices": ("hand_trainer", "leg_trainer"),
    "training device": ("hand_trainer", "leg_trainer"),
    "trainers": ("hand_trainer", "leg_trainer"),
}
#: Part words -> stems of part names (a part matches a stem exactly or as ``stem_*``).
_PART_WORDS: dict[str, tuple[str, ...]] = {
    "backrests": ("back", "backrest"),
    "backrest": ("back", "backrest"),
    "backs": ("back", "backrest"),
    "back": ("back", "backrest"),
    "seats": ("seat",),
    "seat": ("seat",),
    "armrests": ("armrest",),
    "armrest": ("armrest",),
    "arms": ("armrest",),
    "tabletops": ("top",),
    "tabletop": ("top",),
    "tops": ("top",),
    "top": ("top",),
    "shelves": ("shelf",),
    "shelf": ("shelf",),
    "handles": ("handle", "grip_bar"),
    "handle": ("handle", "grip_bar"),
    "grips": ("handle", "grip_bar"),
    "grip": ("handle", "grip_bar"),
    "pedals": ("pedal",),
    "pedal": ("pedal",),
    "consoles": ("console", "head"),
    "console": ("console", "head"),
}
_EVERYTHING = (
    "everything",
    "all objects",
    "all surfaces",
    "every object",
    "every surface",
    "the room",
    "whole room",
)
_NEAR = ("next to", "close to", "near", "beside", "by")
_EXCEPT = ("except for", "except", "but not", "excluding", "apart from", "other than")
#: Words the parser refuses to guess around (see the module docstring); "but not" is an except
#: phrase and is read as one before this check.
REFUSED_WORDS = (
    "don't",
    "do not",
    "not",
    "never",
    "no",
    "without",
    "drop",
    "delete",
    "remove",
    "skip",
    "ignore",
    "avoid",
    "leave",
)
_REFUSED = re.compile(
    r"\b(?:"
    + "|".join(
        re.escape(w).replace("'", "[’']?") for w in sorted(REFUSED_WORDS, key=len, reverse=True)
    )
    + r")\b"
)
_LANDMARK_WORDS = {"windows": "window", "window": "window", "door": "door", "doors": "door"}
_ID = re.compile(r"\b[a-z]+(?:_[a-z]+)*_\d+\b")
_BUDGET = re.compile(
    r"\b(?:within|in|under|in under|less than|no more than|at most)\s+(\d+(?:\.\d+)?)\s*"
    r"(h|hours?|hrs?|min|mins|minutes?|s|sec|secs|seconds?)\b"
)
_UNIT_S = {"h": 3600.0, "hr": 3600.0, "min": 60.0, "s": 1.0, "sec": 1.0}


class GroundingError(PlanningError):
    """The instruction names nothing the grounding knows."""


@dataclass(frozen=True)
class GroundingObject:
    """What the planner knows of one object, for grounding.

    Attributes:
        id: Object id, e.g. ``chair_03``.
        category: Catalog category, e.g. ``chair``.
        parts: Names of its disinfectable surfaces (``back``, ``seat``, ``shelf_2``, ...).
        position_xy: Its centre in the world frame [m].
    """

    id: str
    category: str
    parts: tuple[str, ...]
    position_xy: tuple[float, float]


@dataclass(frozen=True)
class TaskSpec:
    """A grounded instruction.

    Attributes:
        instruction: The text as given.
        surface_ids: Requested surfaces (``object/part``), in the order of the known objects.
        time_budget_s: The time budget the instruction states [s], or None.
        notes: What the grounding assumed (ambiguities resolved, clauses borrowed).
    """

    instruction: str
    surface_ids: tuple[str, ...]
    time_budget_s: float | None = None
    notes: tuple[str, ...] = field(default_factory=tuple)

    @property
    def object_ids(self) -> tuple[str, ...]:
        return tuple(dict.fromkeys(object_of(s) for s in self.surface_ids))


def _find_phrases(text: str, phrases: Sequence[str]) -> list[tuple[int, int, str]]:
    """Non-overlapping whole-word matches, longest phrase first."""
    taken = np.zeros(len(text) + 1, dtype=bool)
    found: list[tuple[int, int, str]] = []
    for phrase in sorted(phrases, key=len, reverse=True):
        for m in re.finditer(rf"\b{re.escape(phrase)}\b", text):
            if not taken[m.start() : m.end()].any():
                taken[m.start() : m.end()] = True
                found.append((m.start(), m.end(), phrase))
    return sorted(found)


@dataclass
class _Clause:
    text: str
    excluded: bool
    objects: set[str] | None = None  # None: the clause names no object
    parts: set[str] = field(default_factory=set)  # part stems


def _part_matches(part: str, stems: set[str]) -> bool:
    return any(part == s or part.startswith(s + "_") for s in stems)


def ground_instruction(
    instruction: str | None,
    objects: Sequence[GroundingObject],
    *,
    landmarks: Mapping[str, Sequence[tuple[float, float]]] | None = None,
) -> TaskSpec:
    """Ground an instruction on the known objects (see the module docstring for the grammar).

    Args:
        instruction: The user's text; None or blank asks for every surface.
        objects: The objects the planner knows (prior map plus perception).
        landmarks: Reference points for "near": ``{"window": [(x, y), ...], "door": [...]}``.

    Raises:
        UnknownNameError: the text names an object id that is not known.
        GroundingError: the text names nothing known, or selects no surface.
    """
    by_id = {o.id: o for o in objects}
    everything = tuple(f"{o.id}/{p}" for o in objects for p in o.parts)
    if instruction is None or not instruction.strip():
        return TaskSpec(instruction or "", everything)
    text = " ".join(instruction.lower().split())
    notes: list[str] = []
    budget = None
    m = _BUDGET.search(text)
    if m:
        unit = m.group(2)
        key = next(k for k in ("min", "sec", "hr", "h", "s") if unit.startswith(k))
        budget = float(m.group(1)) * _UNIT_S[key]
        if not (math.isfinite(budget) and budget > 0):
            raise GroundingError(
                f"the instruction {instruction!r} gives a time budget of {m.group(0)!r}; "
                "a budget must be a positive, finite time"
            )
        text = text[: m.start()] + text[m.end() :]

    for oid in _ID.findall(text):
        if oid not in by_id:
            raise UnknownNameError("object", oid, sorted(by_id))

    # Split into include / exclude segments, then clauses.
    clauses: list[_Clause] = []
    except_at = _find_phrases(text, _EXCEPT)
    segments = [(text[: except_at[0][0]] if except_at else text, False)]
    segments += [(text[e[1] :], True) for e in except_at[:1]]
    for segment, _ in segments:
        refused = _REFUSED.search(segment)
        if refused:
            raise GroundingError(
                f"the instruction {instruction!r} says {refused.group(0)!r}: the offline grounding "
                "reads no negation and no command other than disinfecting; name what to "
                "disinfect, and leave objects out with 'except ...'"
            )
    for segment, excluded in segments:
        for piece in re.split(r"\band\b|,|;|\bthen\b", segment):
            if piece.strip():
                clauses.append(_Clause(piece.strip(), excluded))

    recognised = False
    for clause in clauses:
        objs, parts, hit = _parse_clause(clause.text, objects, landmarks or {}, notes)
        clause.objects, clause.parts = objs, parts
        recognised |= hit
    if any(phrase in text for phrase in _EVERYTHING):
        recognised = True
    if not recognised:
        categories = sorted({w for ws in _CATEGORY_WORDS.values() for w in ws[:2]})
        raise GroundingError(
            f"the instruction {instruction!r} names no known object, category or part; "
            f"known ids: {', '.join(sorted(by_id)) or '(none)'}; categories: "
            f"{', '.join(categories)}; parts: {', '.join(sorted(set(_PART_WORDS)))}"
        )

    # Clauses with parts but no objects borrow from the next (else previous) clause with objects.
    for i, clause in enumerate(clauses):
        if clause.objects is None and clause.parts:
            later = [
                c
                for c in clauses[i + 1 :]
                if c.objects is not None and c.excluded == clause.excluded
            ]
            earlier = [
                c for c in clauses[:i] if c.objects is not None and c.excluded == clause.excluded
            ]
            source = later[0] if later else (earlier[-1] if earlier else None)
            if source is not None:
                clause.objects = set(source.objects or ())
                if not source.parts:
                    source.parts = set(clause.parts)  # "the seat and the back of chair_03"
                    notes.append(f"'{clause.text}' and '{source.text}' read as one target")
                else:
                    notes.append(f"'{clause.text}' applies to the objects of '{source.text}'")

    selected: dict[str, None] = {}
    removed: set[str] = set()
    include = [c for c in clauses if not c.excluded]
    if all(c.objects is None for c in include):
        # No object named: the parts (if any) of every object.
        stems = set().union(*(c.parts for c in include)) if include else set()
        for sid in everything:
            if not stems or _part_matches(sid.split("/", 1)[1], stems):
                selected[sid] = None
    for clause in clauses:
        if clause.objects is None:
            continue
        for o in objects:
            if o.id not in clause.objects:
                continue
            for p in o.parts:
                if clause.parts and not _part_matches(p, clause.parts):
                    continue
                if clause.excluded:
                    removed.add(f"{o.id}/{p}")
                else:
                    selected.setdefault(f"{o.id}/{p}")
    surface_ids = tuple(s for s in everything if s in selected and s not in removed)
    if not surface_ids:
        raise GroundingError(
            f"the instruction {instruction!r} selects no surface of the known objects"
        )
    return TaskSpec(instruction, surface_ids, budget, tuple(notes))


def _parse_clause(
    clause: str,
    objects: Sequence[GroundingObject],
    landmarks: Mapping[str, Sequence[tuple[float, float]]],
    notes: list[str],
) -> tuple[set[str] | None, set[str], bool]:
    """Objects (None if the clause names none), part stems, and whether anything was recognised."""
    near = _find_phrases(clause, _NEAR)
    head = clause[: near[0][0]] if near else clause
    relation = clause[near[0][1] :] if near else ""
    objs, parts, hit = _references(head, objects, notes)
    if relation:
        ref_objs, _, ref_hit = _references(relation, objects, notes)
        points = [o.position_xy for o in objects if ref_objs and o.id in ref_objs]
        for word, kind in _LANDMARK_WORDS.items():
            if re.search(rf"\b{word}\b", relation):
                points.extend(landmarks.get(kind, ()))
                ref_hit = True
        if ref_hit:
            hit = True
            candidates = objs if objs is not None else {o.id for o in objects}
            pts = np.asarray(points, dtype=float).reshape(-1, 2)
            keep = set()
            for o in objects:
                if o.id in candidates and not (ref_objs and o.id in ref_objs) and len(pts):
                    if np.min(np.linalg.norm(pts - np.asarray(o.position_xy), axis=1)) <= NEAR_M:
                        keep.add(o.id)
            objs = keep
            notes.append(f"'near' kept {len(keep)} object(s) within {NEAR_M} m in '{clause}'")
    return objs, parts, hit


def _references(
    text: str, objects: Sequence[GroundingObject], notes: list[str]
) -> tuple[set[str] | None, set[str], bool]:
    objs: set[str] | None = None
    hit = False
    ids = set(_ID.findall(text))
    if ids:
        objs = set(ids)
        hit = True
        for oid in ids:
            text = re.sub(rf"\b{re.escape(oid)}\b", " ", text)
    for phrase_map in ({w: (c,) for c, ws in _CATEGORY_WORDS.items() for w in ws}, _GROUP_WORDS):
        for _, _, phrase in _find_phrases(text, list(phrase_map)):
            cats = phrase_map[phrase]
            members = {o.id for o in objects if o.category in cats}
            objs = (objs or set()) | members
            hit = True
            singular = not phrase.endswith("s") and phrase not in _GROUP_WORDS
            quantified = re.search(rf"\b(all|every|each|both)\b[\w ]*\b{re.escape(phrase)}\b", text)
            if singular and len(members) > 1 and not quantified:
                notes.append(f"'{phrase}' is ambiguous among {len(members)} objects: took all")
            text = re.sub(rf"\b{re.escape(phrase)}\b", " ", text)
    parts: set[str] = set()
    for _, _, word in _find_phrases(text, list(_PART_WORDS)):
        parts |= set(_PART_WORDS[word])
        hit = True
    return objs, parts, hit
