"""Text handling of the grounding: normalising, the time budget, refusals, and clauses.

An instruction is split into clauses at "and", "but", "plus", ",", ";", "." and "then". A clause
is an *exclusion* when it holds an exclusion marker (:data:`EXCLUSION_MARKERS`: "except",
"apart from", "not", "leave ... alone", "without", "don't", ...). A clause without a marker
continues the previous clause's kind ("everything except the chairs and the tables" leaves out
both) unless it starts a new request: it holds a verb of disinfecting (:data:`POSITIVE_VERBS`), or
follows "then", ";" or ".". So "apart from the racks, disinfect all training devices" and
"disinfect the chairs, do not touch the tables, and clean the racks" read as a person would.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

from planners.grounding.vocabulary import (
    EXCLUSION_MARKERS,
    POSITIVE_VERBS,
    REFUSED_WORDS,
    phrase_pattern,
)

__all__ = ["RawClause", "find_refused", "normalise", "split_budget", "split_clauses"]

_REFUSED = phrase_pattern(REFUSED_WORDS)
_MARKER = phrase_pattern(EXCLUSION_MARKERS)
_VERB = phrase_pattern(POSITIVE_VERBS)
_BUDGET = re.compile(
    r"\b(?:with a budget of|a budget of|budget of|you have|take at most|within|in under|in|"
    r"under|less than|no more than|not more than|at most|max(?:imum)?(?: of)?)\s+"
    r"(\d+(?:\.\d+)?)\s*(h|hours?|hrs?|min|mins|minutes?|s|sec|secs|seconds?)\b"
    r"|\b(\d+(?:\.\d+)?)[\s-]*(h|hours?|hrs?|min|mins|minutes?|s|sec|secs|seconds?)\s+budget\b"
)
_UNIT_S = {"h": 3600.0, "hr": 3600.0, "min": 60.0, "s": 1.0, "sec": 1.0}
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

    The budget is not checked here beyond parsing; see :func:`check_budget_s`.
    """
    m = _BUDGET.search(text)
    if not m:
        return text, None, None
    number, unit = (m.group(1), m.group(2)) if m.group(1) else (m.group(3), m.group(4))
    key = next(k for k in ("min", "sec", "hr", "h", "s") if unit.startswith(k))
    budget = float(number) * _UNIT_S[key]
    return text[: m.start()] + " " + text[m.end() :], budget, m.group(0)


def budget_is_valid(budget_s: float) -> bool:
    """A budget is a positive, finite time."""
    return math.isfinite(budget_s) and budget_s > 0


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
