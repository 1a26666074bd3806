"""What a piece of an instruction refers to: object ids, categories, variant nouns and
attributes (from the catalog's variants), generic nouns, counts, parts, landmarks and pronouns.
See :mod:`planners.interaction` for the grammar these make up."""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

from planners.grounding.errors import GroundingError
from planners.grounding.text import (
    COUNT_RULE,
    LENGTH_UNIT,
    NUMBER,
    TIME_UNIT,
    count_is_valid,
    normalise,
)
from planners.grounding.vocabulary import (
    ADJECTIVES,
    CATEGORY_WORDS,
    COUNT_WORDS,
    EVERYTHING,
    EXCLUSION_MARKERS,
    GENERIC_NOUNS,
    GROUP_WORDS,
    LANDMARK_WORDS,
    NOUN_VARIANTS,
    PART_WORDS,
    PRONOUNS,
    phrase_pattern,
)

if TYPE_CHECKING:
    from planners.interaction import GroundingObject

__all__ = ["ID", "Ref", "named_categories", "references"]

#: An object id: ``chair_03``, ``hand_trainer_00``.
ID = re.compile(r"\b[a-z]+(?:_[a-z]+)*_\d+\b")
#: A count before a word ("the two chairs") or at the end ("the two nearest"); "one" only
#: before a word ("the round one" is a noun). A number is read whole (sign and decimals: "-2"
#: and "1.5" are refused, not read as 2 and 5); one followed by a unit is a distance or a time,
#: not a count.
_COUNT = re.compile(
    r"\b(one)\s+(?=[a-z])|(?:\b("
    + "|".join(sorted(set(COUNT_WORDS) - {"one"}, key=len, reverse=True))
    + rf")|({NUMBER})(?![\s-]*(?:{TIME_UNIT}|{LENGTH_UNIT})\b))(?:\s+(?=[a-z])|\s*$)"
)
_QUANTIFIED = re.compile(r"\b(?:all|every|each|both|any)\b")
_EVERYTHING_RE = phrase_pattern(EVERYTHING)
_CATEGORY_MAP = {w: (c,) for c, ws in CATEGORY_WORDS.items() for w in ws} | GROUP_WORDS
_CATEGORY_RE = phrase_pattern(list(_CATEGORY_MAP))
_NOUN_VARIANT_RE = phrase_pattern(list(NOUN_VARIANTS))
_ADJECTIVE_RE = phrase_pattern(list(ADJECTIVES))
_GENERIC_RE = phrase_pattern(GENERIC_NOUNS)
_PART_RE = phrase_pattern(list(PART_WORDS))
_LANDMARK_RE = phrase_pattern(list(LANDMARK_WORDS))
_PRONOUN_RE = phrase_pattern(PRONOUNS)
_EXCLUSION_RE = phrase_pattern(EXCLUSION_MARKERS)


@dataclass
class Ref:
    """What a piece of text refers to."""

    objects: list[str] | None = None  # None: names no object
    parts: set[str] = field(default_factory=set)
    points: list[tuple[float, float]] = field(default_factory=list)  # landmarks named
    hit: bool = False
    singular: bool = False
    quantified: bool = False
    count: int | None = None


def references(
    text: str,
    objects: Sequence[GroundingObject],
    landmarks: Mapping[str, Sequence[tuple[float, float]]],
    previous: list[str] | None = None,
    ellipsis: list[str] | None = None,
) -> Ref:
    """Objects (in the order of ``objects``), parts and landmarks named in ``text``.

    Args:
        text: Normalised text of a clause or of a relation's reference.
        objects: The known objects.
        landmarks: Reference points by kind (``door``, ``window``) [m].
        previous: The objects "it"/"them" stand for (None: pronouns are not read).
        ellipsis: The objects a noun left out stands for ("the one nearest the door", "the two
            nearest the window" after a clause naming objects); None: not read.

    Raises:
        GroundingError: an attribute of another category than the nouns it qualifies; a number
            where a count is read that is no whole number >= 1 ("the -2 chairs").
    """
    ref = Ref()
    named: set[str] = set()
    ids = set(ID.findall(text))
    if ids:
        named |= ids
        ref.hit = True
        text = ID.sub(" ", text)
    ref.quantified = bool(_QUANTIFIED.search(text))
    nouns: list[tuple[str, frozenset[str] | None, bool]] = []  # (category, variants, singular)
    for m in _NOUN_VARIANT_RE.finditer(text):
        noun_cat, noun_variants = NOUN_VARIANTS[_key(m.group(0))]
        nouns.append((noun_cat, noun_variants, not m.group(0).endswith("s")))
    text = _NOUN_VARIANT_RE.sub(" ", text)
    adjectives = [ADJECTIVES[_key(m.group(0))] for m in _ADJECTIVE_RE.finditer(text)]
    text = _ADJECTIVE_RE.sub(" ", text)
    # After the attributes: the number of "the 5 shelf rack" or "with five shelves" is no count.
    if counted := _COUNT.search(text):
        ref.count = _count(counted.group(1) or counted.group(2) or counted.group(3), text)
        text = text[: counted.start()] + " " + text[counted.end() :]
    for m in _CATEGORY_RE.finditer(text):
        phrase = _key(m.group(0))
        singular = not phrase.endswith("s") and phrase not in GROUP_WORDS
        nouns.extend((c, None, singular) for c in _CATEGORY_MAP[phrase])
    text = _CATEGORY_RE.sub(" ", text)
    generic = _GENERIC_RE.search(text)
    elided = ellipsis is not None and not nouns and not adjectives and not ids
    if elided and (ref.count is not None or (generic and generic.group(0) in ("one", "ones"))):
        # "the tables but the one nearest the door", "the chairs except the two nearest ...":
        # the noun left out is that of the clause before.
        ref.hit = True
        ref.singular = ref.count is None and generic is not None and generic.group(0) == "one"
        ref.objects = list(ellipsis or ())
        generic = None
    elif generic:
        singular = generic.group(0) in ("object", "item", "thing", "one")
        cats = {c for adj in adjectives for c in adj} or {o.category for o in objects}
        nouns.extend((c, None, singular) for c in sorted(cats))
    elif adjectives and not nouns:
        nouns.extend((c, None, True) for c in sorted({c for adj in adjectives for c in adj}))
    if _EVERYTHING_RE.search(text) or re.search(r"\ball\b", text):
        ref.hit = True  # "everything", "disinfect all except the chairs"
    for adj in adjectives:
        if nouns and not any(c in adj for c, _, _ in nouns):
            described = ", ".join(f"{c} ({', '.join(sorted(v))})" for c, v in adj.items())
            raise GroundingError(
                f"{text.strip()!r}: the attribute describes {described}, not "
                f"{', '.join(sorted({c for c, _, _ in nouns}))}"
            )
    for cat, variants, singular in nouns:
        ref.hit = True
        ref.singular = ref.singular or singular
        for o in objects:
            if o.category != cat or (variants is not None and o.variant not in variants):
                continue
            if any(cat in adj and o.variant not in adj[cat] for adj in adjectives):
                continue
            named.add(o.id)
    if nouns or ids:
        ref.objects = [o.id for o in objects if o.id in named]
    for m in _PART_RE.finditer(text):
        ref.parts |= set(PART_WORDS[_key(m.group(0))])
        ref.hit = True
    for m in _LANDMARK_RE.finditer(text):
        ref.points.extend(landmarks.get(LANDMARK_WORDS[m.group(0)], ()))
        ref.hit = True
    if previous is not None and ref.objects is None and not ref.points:
        if _PRONOUN_RE.search(text):
            ref.objects = list(previous)
            ref.hit = True
    return ref


def named_categories(text: str) -> frozenset[str] | None:
    """The known categories an instruction can select objects of, read from its words alone, or
    None when it may select any: it names no category (“the seats”, “the most used objects”),
    an object by id, everything, or excludes something (“all except the chairs”).

    A category word, a group word (“training devices”), a variant noun (“recumbent bikes”) or
    an attribute (“round”) names its categories. An object of another known category is then
    never among the targets, whatever the instruction's relations and counts select: an agent
    that has not perceived the room yet can leave such objects unmeasured. A category the
    vocabulary has no word for (a detector's open-vocabulary label) is not read here.

    Args:
        text: The instruction (normalised here).
    """
    text = normalise(text)
    if ID.search(text) or _EVERYTHING_RE.search(text) or _EXCLUSION_RE.search(text):
        return None
    found: set[str] = set()
    for m in _NOUN_VARIANT_RE.finditer(text):
        found.add(NOUN_VARIANTS[_key(m.group(0))][0])
    text = _NOUN_VARIANT_RE.sub(" ", text)
    for m in _ADJECTIVE_RE.finditer(text):
        found |= set(ADJECTIVES[_key(m.group(0))])
    text = _ADJECTIVE_RE.sub(" ", text)
    for m in _CATEGORY_RE.finditer(text):
        found |= set(_CATEGORY_MAP[_key(m.group(0))])
    text = _CATEGORY_RE.sub(" ", text)
    if not found or _GENERIC_RE.search(text):
        return None
    return frozenset(found)


def _count(word: str, text: str) -> int:
    """The count a count word or a number stands for.

    Raises:
        GroundingError: a number that is no count (:data:`planners.grounding.text.COUNT_RULE`).
    """
    if word in COUNT_WORDS:
        return COUNT_WORDS[word]
    value = float(word)
    if not count_is_valid(value):
        raise GroundingError(f"{text.strip()!r} gives a count of {word!r}; {COUNT_RULE}")
    return int(value)


def _key(phrase: str) -> str:
    """A matched phrase as its vocabulary key (one space between words, no ’)."""
    return " ".join(phrase.replace("\u2019", "'").split())
