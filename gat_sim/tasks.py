"""The task vocabulary shared by the planners and the environments.

A task sequence is a list of :class:`Subtask`. Its JSON form, which is also what an LLM generator
must produce, is a list of objects such as::

    [{"op": "NAVIGATE", "target": "chair_03"},
     {"op": "UVC_ON"},
     {"op": "DISINFECT", "target": "chair_03/back", "dwell_s": 12.5},
     {"op": "UVC_OFF"}]

Parsing checks the *form* of each subtask (known op, the fields that op takes, a dwell that is a
number in (0, :data:`gat_sim.budget.MAX_TIME_BUDGET_S`] s: a longer dwell fits no time budget).
Whether a target exists in the scene, and whether the order is sensible, is the logic level's
business (``planners.logic``), so that a bad plan is reported as rule violations rather than
refused outright.
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from enum import Enum
from typing import Any

from gat_sim.budget import MAX_TIME_BUDGET_S
from gat_sim.errors import SequenceFormatError

__all__ = [
    "Op",
    "Subtask",
    "object_of",
    "parse_sequence",
    "sequence_from_json",
    "sequence_to_json",
]

SURFACE_SEPARATOR = "/"


class Op(str, Enum):
    """Subtask operations.

    NAVIGATE: drive the base to an object's approach pose, a waypoint, or an explicit pose.
    PERCEIVE: observe an object or region with the cameras and LiDAR to (re)estimate it.
    UVC_ON / UVC_OFF: switch the lamp.
    DISINFECT: irradiate one semantic surface (``object_id/part``) for ``dwell_s`` seconds.
    """

    NAVIGATE = "NAVIGATE"
    PERCEIVE = "PERCEIVE"
    UVC_ON = "UVC_ON"
    DISINFECT = "DISINFECT"
    UVC_OFF = "UVC_OFF"


_VALID_OPS = tuple(op.value for op in Op)
_FIELDS = {
    Op.NAVIGATE: {"op", "target", "pose"},
    Op.PERCEIVE: {"op", "target"},
    Op.UVC_ON: {"op"},
    Op.DISINFECT: {"op", "target", "dwell_s"},
    Op.UVC_OFF: {"op"},
}


def object_of(target: str) -> str:
    """The object id of a surface id (``"chair_03/back" -> "chair_03"``); objects map to themselves."""
    return target.split(SURFACE_SEPARATOR, 1)[0]


@dataclass(frozen=True)
class Subtask:
    """One step of a task sequence.

    Attributes:
        op: The operation.
        target: Object id (NAVIGATE, PERCEIVE), surface id ``object/part`` (DISINFECT), or waypoint
            id (NAVIGATE in patrols). None for UVC_ON and UVC_OFF, and for NAVIGATE to a pose.
        dwell_s: Planned irradiation time in [s], in (0, :data:`~gat_sim.budget.MAX_TIME_BUDGET_S`]
            (the longest budget any input may give, so a longer dwell could never be done); a
            bool is refused. DISINFECT only; None lets the executor use the analytic dwell time
            of the dose model.
        pose: Explicit navigation goal (x [m], y [m], yaw [rad]) in the world frame (NAVIGATE only,
            instead of a target).
    """

    op: Op
    target: str | None = None
    dwell_s: float | None = None
    pose: tuple[float, float, float] | None = None

    def __post_init__(self) -> None:
        op = self.op
        if not isinstance(op, Op):
            raise SequenceFormatError(
                f"op must be an Op, got {op!r}; valid: {', '.join(_VALID_OPS)}"
            )
        if op in (Op.UVC_ON, Op.UVC_OFF):
            if self.target is not None or self.dwell_s is not None or self.pose is not None:
                raise SequenceFormatError(f"{op.value} takes no target, dwell_s or pose")
        if op is Op.NAVIGATE and (self.target is None) == (self.pose is None):
            raise SequenceFormatError("NAVIGATE takes exactly one of target and pose")
        if op in (Op.PERCEIVE, Op.DISINFECT) and not self.target:
            raise SequenceFormatError(f"{op.value} needs a non-empty target")
        if self.target is not None and (not isinstance(self.target, str) or not self.target):
            raise SequenceFormatError(f"target must be a non-empty string, got {self.target!r}")
        if op is Op.DISINFECT and SURFACE_SEPARATOR not in str(self.target):
            raise SequenceFormatError(
                f"DISINFECT target must be a surface id 'object/part', got {self.target!r}"
            )
        if self.dwell_s is not None:
            if op is not Op.DISINFECT:
                raise SequenceFormatError(f"dwell_s is only for DISINFECT, not {op.value}")
            if isinstance(self.dwell_s, bool) or not isinstance(self.dwell_s, (int, float)):
                raise SequenceFormatError(f"dwell_s must be a number, got {self.dwell_s!r}")
            if not math.isfinite(self.dwell_s) or self.dwell_s <= 0:
                raise SequenceFormatError(f"dwell_s must be finite and > 0 s, got {self.dwell_s!r}")
            if self.dwell_s > MAX_TIME_BUDGET_S:
                raise SequenceFormatError(
                    f"dwell_s must be at most {MAX_TIME_BUDGET_S:g} s, the longest time budget "
                    f"(a longer dwell fits no plan), got {self.dwell_s!r}"
                )
        if self.pose is not None:
            if op is not Op.NAVIGATE:
                raise SequenceFormatError(f"pose is only for NAVIGATE, not {op.value}")
            if len(self.pose) != 3 or not all(
                isinstance(v, (int, float)) and math.isfinite(v) for v in self.pose
            ):
                raise SequenceFormatError(f"pose must be three finite numbers, got {self.pose!r}")
            object.__setattr__(self, "pose", tuple(float(v) for v in self.pose))

    @property
    def object_id(self) -> str | None:
        """The object this subtask concerns (the object of a surface), or None."""
        return None if self.target is None else object_of(self.target)

    def to_json(self) -> dict[str, Any]:
        """The JSON object of this subtask (only the fields that are set)."""
        out: dict[str, Any] = {"op": self.op.value}
        if self.target is not None:
            out["target"] = self.target
        if self.dwell_s is not None:
            out["dwell_s"] = float(self.dwell_s)
        if self.pose is not None:
            out["pose"] = list(self.pose)
        return out

    @classmethod
    def from_json(cls, data: object, *, position: int | None = None) -> Subtask:
        """Parse one JSON object. Raises SequenceFormatError naming the position and field."""
        where = "" if position is None else f"subtask {position}: "
        if not isinstance(data, Mapping):
            raise SequenceFormatError(f"{where}expected an object, got {type(data).__name__}")
        raw_op = data.get("op")
        if not isinstance(raw_op, str) or raw_op.upper() not in _VALID_OPS:
            raise SequenceFormatError(
                f"{where}unknown op {raw_op!r}; valid: {', '.join(_VALID_OPS)}"
            )
        op = Op(raw_op.upper())
        extra = set(data) - _FIELDS[op]
        if extra:
            raise SequenceFormatError(
                f"{where}{op.value} does not take {sorted(extra)}; it takes {sorted(_FIELDS[op])}"
            )
        pose = data.get("pose")
        if pose is not None and not isinstance(pose, (list, tuple)):
            raise SequenceFormatError(f"{where}pose must be a list [x, y, yaw], got {pose!r}")
        try:
            return cls(
                op=op,
                target=data.get("target"),
                dwell_s=data.get("dwell_s"),
                pose=None if pose is None else tuple(pose),
            )
        except SequenceFormatError as err:
            raise SequenceFormatError(f"{where}{err}") from None


def sequence_to_json(sequence: Iterable[Subtask]) -> list[dict[str, Any]]:
    """The JSON list of a task sequence."""
    return [s.to_json() for s in sequence]


def sequence_from_json(data: object) -> list[Subtask]:
    """Parse a decoded JSON task sequence.

    Accepts a list of subtask objects, or an object with a ``"sequence"`` list (the output of
    ``gat-sim plan``, or an LLM that wrapped its answer).
    """
    if isinstance(data, Mapping):
        if "sequence" not in data:
            raise SequenceFormatError(
                f"expected a list of subtasks or an object with 'sequence'; got keys {sorted(data)}"
            )
        data = data["sequence"]
    if not isinstance(data, Sequence) or isinstance(data, (str, bytes)):
        raise SequenceFormatError(f"expected a list of subtasks, got {type(data).__name__}")
    return [Subtask.from_json(item, position=i) for i, item in enumerate(data)]


def parse_sequence(text: str) -> list[Subtask]:
    """Parse a task sequence from JSON text (a file, an LLM reply).

    Raises:
        SequenceFormatError: the text is not valid JSON or not a valid sequence; the message says
            where.
    """
    try:
        data = json.loads(text)
    except json.JSONDecodeError as err:
        raise SequenceFormatError(f"not valid JSON: {err}") from None
    return sequence_from_json(data)
