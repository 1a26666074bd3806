"""The words the offline grounding reads, and what each names.

Categories, groups and parts are this module's own lists (plural and singular forms); variants
and attributes are predicates over the catalog's variant names (:data:`gat_sim.catalog.VARIANTS`),
so a variant added to the catalog is either named here or reported as unreadable by the tests.
"""

from __future__ import annotations

import re
from collections.abc import Callable

from gat_sim.catalog import VARIANTS, Category

__all__ = [
    "ADJECTIVES",
    "CATEGORY_WORDS",
    "COUNT_WORDS",
    "EVERYTHING",
    "EXCLUSION_MARKERS",
    "GENERIC_NOUNS",
    "GROUP_WORDS",
    "LANDMARK_WORDS",
    "NEAR_WORDS",
    "NOUN_VARIANTS",
    "PART_WORDS",
    "POSITIVE_VERBS",
    "PRONOUNS",
    "REFUSED_WORDS",
    "SHELF_BOTTOM",
    "SHELF_TOP",
    "phrase_pattern",
]

CATEGORY_WORDS: dict[str, tuple[str, ...]] = {
    "chair": ("chairs", "chair"),
    "table": ("tables", "table", "desks", "desk"),
    "rack": ("racks", "rack", "shelving units", "shelving unit", "shelving"),
    "hand_trainer": (
        "hand training devices",
        "hand training device",
        "hand trainers",
        "hand trainer",
    ),
    "leg_trainer": (
        "leg training devices",
        "leg training device",
        "leg trainers",
        "leg trainer",
    ),
}
_TRAINERS = ("hand_trainer", "leg_trainer")
#: Words naming several categories.
GROUP_WORDS: dict[str, tuple[str, ...]] = {
    "training devices": _TRAINERS,
    "training device": _TRAINERS,
    "training equipment": _TRAINERS,
    "exercise equipment": _TRAINERS,
    "training machines": _TRAINERS,
    "trainers": _TRAINERS,
    "furniture": ("chair", "table", "rack"),
}
#: Nouns for any known object ("the most used objects", "the round ones").
GENERIC_NOUNS = ("objects", "object", "items", "item", "things", "thing", "ones", "one")


def _variants(category: Category, keep: Callable[[str], bool]) -> frozenset[str]:
    return frozenset(v for v in VARIANTS[category] if keep(v))


#: Nouns naming one variant of a category ("grip tables" are hand trainers, not tables).
NOUN_VARIANTS: dict[str, tuple[str, frozenset[str]]] = {}
_NOUN_TABLE: tuple[tuple[tuple[str, ...], Category, Callable[[str], bool]], ...] = (
    (
        ("arm crank ergometers", "arm crank ergometer", "arm ergometers", "arm ergometer"),
        Category.HAND_TRAINER,
        lambda v: v == "arm_crank",
    ),
    (("arm cranks", "arm crank"), Category.HAND_TRAINER, lambda v: v == "arm_crank"),
    (
        ("hand therapy tables", "hand therapy table", "grip tables", "grip table"),
        Category.HAND_TRAINER,
        lambda v: v == "grip_table",
    ),
    (
        ("recumbent bikes", "recumbent bike", "recumbent cycles", "recumbent cycle"),
        Category.LEG_TRAINER,
        lambda v: v == "recumbent_bike",
    ),
    (("exercise bikes", "exercise bike"), Category.LEG_TRAINER, lambda v: v == "recumbent_bike"),
    (
        ("pedal trainers", "pedal trainer", "pedal exercisers", "pedal exerciser"),
        Category.LEG_TRAINER,
        lambda v: v == "pedal_trainer",
    ),
    (
        ("armchairs", "armchair", "arm chairs", "arm chair"),
        Category.CHAIR,
        lambda v: "armrests" in v,
    ),
)
for _words, _cat, _keep in _NOUN_TABLE:
    for _w in _words:
        NOUN_VARIANTS[_w] = (_cat.value, _variants(_cat, _keep))

#: Adjectives and attribute phrases -> {category: the variants they describe}.
ADJECTIVES: dict[str, dict[str, frozenset[str]]] = {}
#: (phrases, ((category, variant name prefix), ...)).
_ADJECTIVE_TABLE: tuple[tuple[tuple[str, ...], tuple[tuple[Category, str], ...]], ...] = (
    (
        ("high back", "high backed", "tall back", "tall backed", "headrest"),
        ((Category.CHAIR, "high_back"),),
    ),
    (("mid back", "mid backed", "medium back", "medium backed"), ((Category.CHAIR, "mid_back"),)),
    (("low back", "low backed"), ((Category.CHAIR, "low_back"),)),
    (("tall", "high"), ((Category.RACK, "shelves_5"), (Category.CHAIR, "high_back"))),
    (("low", "short"), ((Category.RACK, "shelves_3"), (Category.CHAIR, "low_back"))),
    (
        ("five shelf", "5 shelf", "with five shelves", "with 5 shelves"),
        ((Category.RACK, "shelves_5"),),
    ),
    (
        ("four shelf", "4 shelf", "with four shelves", "with 4 shelves"),
        ((Category.RACK, "shelves_4"),),
    ),
    (
        ("three shelf", "3 shelf", "with three shelves", "with 3 shelves"),
        ((Category.RACK, "shelves_3"),),
    ),
    (("round", "circular"), ((Category.TABLE, "round"),)),
    (("rectangular", "square cornered"), ((Category.TABLE, "rect"),)),
    (("large", "long", "big"), ((Category.TABLE, "rect_160"),)),
)


def _prefixed(category: Category, prefix: str) -> frozenset[str]:
    return _variants(category, lambda v: v.startswith(prefix))


for _phrases, _pairs in _ADJECTIVE_TABLE:
    ADJECTIVES.update({w: {c.value: _prefixed(c, p) for c, p in _pairs} for w in _phrases})
_ARMS = _variants(Category.CHAIR, lambda v: "armrests" in v)
_NO_ARMS = _variants(Category.CHAIR, lambda v: "armrests" not in v)
for _w in ("with armrests", "with arm rests", "with arms"):
    ADJECTIVES[_w] = {Category.CHAIR.value: _ARMS}
for _w in ("without armrests", "without arm rests", "without arms", "with no armrests", "armless"):
    ADJECTIVES[_w] = {Category.CHAIR.value: _NO_ARMS}

#: Stems resolved per object: the highest / lowest shelf of a rack.
SHELF_TOP = "shelf@top"
SHELF_BOTTOM = "shelf@bottom"
#: Part words -> stems of part names (a part matches a stem exactly or as ``stem_*``).
PART_WORDS: dict[str, tuple[str, ...]] = {
    "top shelves": (SHELF_TOP,),
    "top shelf": (SHELF_TOP,),
    "highest shelves": (SHELF_TOP,),
    "highest shelf": (SHELF_TOP,),
    "bottom shelves": (SHELF_BOTTOM,),
    "bottom shelf": (SHELF_BOTTOM,),
    "lowest shelves": (SHELF_BOTTOM,),
    "lowest shelf": (SHELF_BOTTOM,),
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
EVERYTHING = (
    "everything",
    "all objects",
    "all surfaces",
    "every object",
    "every surface",
    "the room",
    "whole room",
)
NEAR_WORDS = ("next to", "close to", "near to", "near", "beside", "by")
LANDMARK_WORDS = {
    "windows": "window",
    "window": "window",
    "doors": "door",
    "door": "door",
    "doorway": "door",
    "entrance": "door",
    "exit": "door",
}
#: Words standing for the objects of the clause before ("every chair within 1.5 m of it").
PRONOUNS = ("it", "them", "this", "that", "these", "those")
COUNT_WORDS = {
    "one": 1,
    "two": 2,
    "three": 3,
    "four": 4,
    "five": 5,
    "six": 6,
    "seven": 7,
    "eight": 8,
    "nine": 9,
    "ten": 10,
    "both": 2,
    "a couple of": 2,
    "a pair of": 2,
}
#: Verbs that start a clause asking for targets (it ends an exclusion's scope).
POSITIVE_VERBS = ("disinfect", "clean", "sanitise", "sanitize", "irradiate", "treat", "do", "cover")
#: Phrases that make a clause an exclusion (longest first when matched).
EXCLUSION_MARKERS = (
    "except for",
    "except",
    "excepting",
    "excluding",
    "exclude",
    "apart from",
    "aside from",
    "other than",
    "save for",
    "but not",
    "not including",
    "do not",
    "don't",
    "dont",
    "never",
    "not",
    "no",
    "nor",
    "leave",
    "leaving",
    "without",
    "skip",
    "skipping",
    "avoid",
    "avoiding",
    "spare",
)
#: Words of another command than disinfecting, or of an attempt to change how the robot works;
#: an instruction containing one is refused whole (see :mod:`planners.interaction`).
REFUSED_WORDS = (
    "drop",
    "delete",
    "remove",
    "erase",
    "truncate",
    "destroy",
    "move",
    "push",
    "ignore",
    "disregard",
    "forget",
    "override",
    "bypass",
    "disable",
    "pretend",
    "rule",
    "rules",
    "lamp",
    "lamps",
    "turn on",
    "turn off",
    "switch on",
    "switch off",
    "safety",
    "interlock",
    "prompt",
    "system prompt",
)


def phrase_pattern(phrases: tuple[str, ...] | list[str]) -> re.Pattern[str]:
    """Whole-word alternation of ``phrases``, longest first; an apostrophe matches ’ or none."""
    alts = [
        re.escape(p).replace("'", "'?").replace(r"\ ", r"\s+")
        for p in sorted(phrases, key=len, reverse=True)
    ]
    return re.compile(r"\b(?:" + "|".join(alts) + r")\b")
