"""Text handling of the grounding: normalising, numbers and the time budget, refusals, and clauses.

An instruction is split into clauses at "and", "but", "plus", ",", ";", "." and "then". A clause
is an *exclusion* when it holds an exclusion marker (:data:`EXCLUSION_MARKERS`: "except",
"apart from", "not", "leave ... alone", "without", "don't", ...). A clause without a marker
continues the previous clause's kind ("everything except the chairs and the tables" leaves out
both) unless it starts a new request: it holds a verb of disinfecting (:data:`POSITIVE_VERBS`), or
follows "then", ";" or ".". So "apart from the racks, disinfect all training devices" and
"disinfect the chairs, do not touch the tables, and clean the racks" read as a person would.

A number is read whole (:data:`NUMBER`: its sign, decimals, exponent; ``nan`` and ``inf`` too), so
that a number the grounding cannot use is refused rather than read in part ("-3" as 3, "1.5" as 5)
or passed over: :func:`find_bad_number` names the first one that is no valid time budget
(:data:`BUDGET_RULE`), distance (:data:`DISTANCE_RULE`) or count (:data:`COUNT_RULE`).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

from gat_sim.budget import MAX_TIME_BUDGET_S, SECONDS_PER_MINUTE
from planners.grounding.vocabulary import (
    EXCLUSION_MARKERS,
    POSITIVE_VERBS,
    REFUSED_WORDS,
    phrase_pattern,
)

__all__ = [
    "BUDGET_RULE",
    "COUNT_RULE",
    "DISTANCE_RULE",
    "LENGTH_UNIT",
    "NUMBER",
    "TIME_UNIT",
    "UNIT_M",
    "RawClause",
    "budget_is_valid",
    "count_is_valid",
    "distance_is_valid",
    "find_bad_number",
    "find_refused",
    "normalise",
    "split_budget",
    "split_clauses",
]

#: A number as written (a regex): sign, decimals, exponent, ``nan``, ``inf``, not inside a word
#: or an id (``chair_03``).
NUMBER = r"(?<![\w.])[-+]?(?:(?:\d+(?:\.\d+)?|\.\d+)(?:e[-+]?\d+)?|nan\b|inf(?:inity)?\b)"
#: The time units of a budget (a regex) and their length [s], by the prefix the unit starts with.
TIME_UNIT = r"h|hours?|hrs?|min|mins|minutes?|s|sec|secs|seconds?"
_UNIT_S = {"h": 3600.0, "hr": 3600.0, "min": 60.0, "s": 1.0, "sec": 1.0}
#: The length units of a distance and their length [m].
UNIT_M = {"m": 1.0, "metre": 1.0, "meter": 1.0, "metres": 1.0, "meters": 1.0, "cm": 0.01}
#: The length units (a regex, longest first).
LENGTH_UNIT = "|".join(sorted(UNIT_M, key=len, reverse=True))
#: What a time budget, a distance and a count must be (the end of the refusals' messages).
BUDGET_RULE = (
    "a budget must be a positive, finite time of at most "
    f"{MAX_TIME_BUDGET_S / SECONDS_PER_MINUTE:g} min"
)
DISTANCE_RULE = "a distance must be a finite length >= 0"
COUNT_RULE = "a count must be a whole number of at least 1"

_REFUSED = phrase_pattern(REFUSED_WORDS)
_MARKER = phrase_pattern(EXCLUSION_MARKERS)
_VERB = phrase_pattern(POSITIVE_VERBS)
_BUDGET = re.compile(
    r"\b(?:with a budget of|a budget of|budget of|you have|take at most|within|in under|in|"
    r"under|less than|no more than|not more than|at most|max(?:imum)?(?: of)?)\s+"
    rf"({NUMBER})\s*({TIME_UNIT})\b"
    rf"|({NUMBER})[\s-]*({TIME_UNIT})\s+budget\b"
)
#: A number and the unit after it, if any: a time (group 2), a length (group 3) or none.
_QUANTITY = re.compile(rf"({NUMBER})(?:[\s-]*({TIME_UNIT})\b|\s*({LENGTH_UNIT})\b)?")
_SPLIT = re.compile(r"\band then\b|\bthen\b|\band\b|\bbut\b|\bplus\b|,|;|(?<!\d)\.(?!\d)")
_RESETS = {"then", "and then", ";", "."}
_NARROWING = re.compile(r"(?:only|just|also|too|as well)\b")


def normalise(text: str) -> str:
    """Lower case, one space between words, ’ as ', hyphens between letters as spaces."""
    text = text.lower().replace("\u2019", "'").replace("\u2018", "'")
    text = re.sub(r"(?<=[a-z])-(?=[a-z])", " ", text)
    return " ".join(text.split())


def find_refused(text: str) -> str | None:
    """The first refused word or phrase in normalised text (:data:`REFUSED_WORDS`), or None."""
    m = _REFUSED.search(text)
    return m.group(0) if m else None


def split_budget(text: str) -> tuple[str, float | None, str | None]:
    """(Text without the budget phrase, budget [s] or None, the phrase as written or None).

    The budget is not checked here beyond parsing (a negative, NaN or huge number is read as
    written); see :func:`budget_is_valid`.
    """
    m = _BUDGET.search(text)
    if not m:
        return text, None, None
    number, unit = (m.group(1), m.group(2)) if m.group(1) else (m.group(3), m.group(4))
    return text[: m.start()] + " " + text[m.end() :], _seconds(number, unit), m.group(0)


def _seconds(number: str, unit: str) -> float:
    key = next(k for k in ("min", "sec", "hr", "h", "s") if unit.startswith(k))
    return float(number) * _UNIT_S[key]


def budget_is_valid(budget_s: float) -> bool:
    """A budget is a positive, finite time of at most :data:`gat_sim.budget.MAX_TIME_BUDGET_S`
    (the bound the command line's ``--time-budget`` and the env's ``time_budget_min`` have)."""
    return math.isfinite(budget_s) and 0 < budget_s <= MAX_TIME_BUDGET_S


def distance_is_valid(distance_m: float) -> bool:
    """A distance is a finite length >= 0."""
    return math.isfinite(distance_m) and distance_m >= 0


def count_is_valid(count: float) -> bool:
    """A count is a whole number of at least 1."""
    return math.isfinite(count) and count >= 1 and count == int(count)


def find_bad_number(text: str) -> tuple[str, str, str] | None:
    """The first number of normalised text that the grounding cannot use, or None.

    A number followed by a time unit is a time budget, one followed by a length unit a distance,
    any other a count (of objects; also the digit of an attribute, "5 shelf"). Returns ``(what
    it is: "a time budget" | "a distance" | "a count", the number and its unit as written, the
    rule it breaks: BUDGET_RULE | DISTANCE_RULE | COUNT_RULE)``.
    """
    for m in _QUANTITY.finditer(text):
        number, time_unit, length_unit = m.groups()
        phrase = m.group(0).strip()
        if time_unit is not None:
            if not budget_is_valid(_seconds(number, time_unit)):
                return "a time budget", phrase, BUDGET_RULE
        elif length_unit is not None:
            if not distance_is_valid(float(number) * UNIT_M[length_unit]):
                return "a distance", phrase, DISTANCE_RULE
        elif not count_is_valid(float(number)):
            return "a count", phrase, COUNT_RULE
    return None


@dataclass
class RawClause:
    """One clause: its text without the exclusion marker, whether it excludes, and the marker."""

    text: str
    excluded: bool
    marker: str | None


def split_clauses(text: str, protect: re.Pattern[str]) -> list[RawClause]:
    """Clauses of normalised text (see the module docstring).

    Args:
        text: Normalised instruction, budget removed.
        protect: Phrases whose words are not markers ("without armrests" is an attribute);
            they are kept as written.
    """
    pieces: list[tuple[str, str]] = []
    start, sep = 0, ""
    for m in _SPLIT.finditer(text):
        pieces.append((sep, text[start : m.start()]))
        start, sep = m.end(), m.group(0)
    pieces.append((sep, text[start:]))
    clauses: list[RawClause] = []
    previous = False
    for sep, piece in pieces:
        piece = piece.strip()
        if not piece:
            if sep in _RESETS:
                previous = False
            continue
        masked = protect.sub(lambda m: "#" * len(m.group(0)), piece)
        marker = _MARKER.search(masked)
        head = piece[: marker.start()].strip() if marker else piece
        if head and not marker and sep == "but" and not _VERB.search(masked):
            # "everything but the chairs" leaves them out; "but only their backs" narrows.
            if not _NARROWING.match(piece):
                clauses.append(RawClause(piece, True, "but"))
                previous = True
                continue
        if head:
            # Text before a marker ("disinfect everything" of "... except the chairs") keeps the
            # kind a clause without a marker has.
            excluded = previous and sep not in _RESETS and not _VERB.search(masked)
            clauses.append(RawClause(head, excluded, None))
            previous = excluded
        if marker:
            body = " ".join(piece[marker.end() :].split())
            clauses.append(RawClause(body, True, marker.group(0)))
            previous = True
    return clauses
