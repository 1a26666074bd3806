"""The E2 instruction set: ``[{"id", "text"}]`` in a JSON file, by default the one shipped in
``experiments/data/e2_instructions.json`` (fifteen instructions, as in the paper's E2: parts,
budgets, relations, counts and exclusions over chairs, training devices, racks and tables)."""

from __future__ import annotations

import json
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

from gat_sim.errors import InvalidArgumentError

__all__ = ["DEFAULT_INSTRUCTIONS", "Instruction", "load_instructions"]

#: The shipped instruction set (package data of ``experiments``).
DEFAULT_INSTRUCTIONS = "e2_instructions.json"


@dataclass(frozen=True)
class Instruction:
    """One instruction of a set: a unique id and the text given to the grounding."""

    id: str
    text: str


def load_instructions(path: str | Path | None = None) -> tuple[Instruction, ...]:
    """The instructions of a JSON file (None: the shipped set).

    Raises:
        InvalidArgumentError: the file cannot be read, is not a list of ``{"id", "text"}`` with
            non-empty strings, or repeats an id.
    """
    where = str(path) if path is not None else f"experiments/data/{DEFAULT_INSTRUCTIONS}"
    try:
        if path is None:
            raw = (
                resources.files("experiments")
                .joinpath("data", DEFAULT_INSTRUCTIONS)
                .read_text(encoding="utf-8")
            )
        else:
            raw = Path(path).read_text(encoding="utf-8")
        data = json.loads(raw)
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as err:
        raise InvalidArgumentError(f"cannot read instructions {where}: {err}") from None
    if not isinstance(data, list) or not data:
        raise InvalidArgumentError(f"instructions {where}: expected a non-empty JSON list")
    out: list[Instruction] = []
    for i, item in enumerate(data):
        if (
            not isinstance(item, dict)
            or set(item) != {"id", "text"}
            or not all(isinstance(item[k], str) and item[k].strip() for k in ("id", "text"))
        ):
            raise InvalidArgumentError(
                f"instructions {where}: item {i} must be {{'id': str, 'text': str}} with "
                f"non-empty strings, got {item!r}"
            )
        out.append(Instruction(item["id"], item["text"]))
    ids = [x.id for x in out]
    if len(set(ids)) != len(ids):
        dup = sorted({x for x in ids if ids.count(x) > 1})
        raise InvalidArgumentError(f"instructions {where}: repeated ids {dup}")
    return tuple(out)
