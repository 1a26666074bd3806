"""One action = one subtask: the Gymnasium encoding of the task vocabulary and its inverse.

The action space of ``gat_sim/Disinfection-v0`` is a ``Dict``:

- ``op``: ``Discrete(6)``: 0 NAVIGATE, 1 PERCEIVE, 2 UVC_ON, 3 DISINFECT, 4 UVC_OFF
  (:data:`OPS`, the order of :class:`gat_sim.tasks.Op`), and 5 END: the task sequence is over
  (the env runs the end-of-task checks, such as the lamp being off, and terminates);
- ``target``: ``Discrete(TARGET_SLOTS)``: a slot of the episode's :class:`TargetTable`, 0 for
  none (UVC_ON, UVC_OFF, END, and NAVIGATE to an explicit pose);
- ``dwell``: ``Box(0, 1, (1,))`` float32: DISINFECT's ``dwell_s`` as a fraction of
  :data:`MAX_DWELL_S`; 0 leaves the dwell to the executor (the dose model's analytic dwell);
- ``pose``: ``Box(-1, 1, (3,))`` float32: a NAVIGATE goal (x, y, yaw) normalised to the venue's
  bounds and [-π, π], used when ``target`` is 0.

Fields an op does not use are ignored. The table lists the known objects (knowledge view, sorted
by id), each followed by its surfaces: it is fixed for an episode and given in ``info`` at reset.
:class:`ActionCodec` turns a :class:`~gat_sim.tasks.Subtask` (or its JSON object) into an action
and back. The Boxes are float32 (Gymnasium's convention): a dwell and a pose survive the round
trip to float32's resolution, :data:`ACTION_RESOLUTION` relative to :data:`MAX_DWELL_S` and to
the venue's half extent (about 0.2 ms and 0.5 µm); ``DisinfectionEnv.step`` executes a
:class:`~gat_sim.tasks.Subtask` given directly at full precision.

An action that is not of the space's form (a missing or an unknown key, a ``dwell`` or ``pose``
of the wrong shape or outside its ``Box``, a value that is not a finite number; nothing is
clipped) is refused with :class:`~gat_sim.errors.InvalidArgumentError` naming the field, the bad
value and the valid ones; an action of the right form that names no subtask (an ``op`` or
``target`` integer outside its ``Discrete`` range, an empty slot, DISINFECT of an object) raises
:class:`UnknownNameError` or :class:`SequenceFormatError`, which the env counts as rule
violations (``known_target``, ``subtask_form``).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, cast

import numpy as np
from gymnasium import spaces

from gat_sim.errors import InvalidArgumentError, SequenceFormatError, UnknownNameError
from gat_sim.footprints import Rect
from gat_sim.knowledge import PERCEPTION_SCENARIOS, ROOM_TARGET, KnowledgeView
from gat_sim.tasks import SURFACE_SEPARATOR, Op, Subtask

__all__ = [
    "ACTION_RESOLUTION",
    "END_OP",
    "MAX_DWELL_S",
    "OPS",
    "TARGET_SLOTS",
    "ActionCodec",
    "TargetTable",
    "action_space",
]

#: Ops by action index; index ``len(OPS)`` is END.
OPS: tuple[Op, ...] = (Op.NAVIGATE, Op.PERCEIVE, Op.UVC_ON, Op.DISINFECT, Op.UVC_OFF)
END_OP = len(OPS)
#: Target slots, slot 0 meaning none. A knowledge view holds at most 20 true objects plus 8
#: removed ones (``gat_sim.scene``: MAX_OBJECTS, prior_removed <= 8), each with at most 6
#: surfaces (the catalog's recumbent bike): 1 + 28 · 7 = 197 slots; 256 leaves headroom.
TARGET_SLOTS = 256
#: Largest dwell an action can carry [s] (1 h: far above any one surface's need).
MAX_DWELL_S = 3600.0
#: Resolution of the float32 ``dwell`` and ``pose`` entries, relative to their full scale
#: (float32's unit roundoff, 2^-24).
ACTION_RESOLUTION = float(np.finfo(np.float32).eps) / 2
#: The shape of each Box entry of an action.
_BOX_SHAPES = {"dwell": (1,), "pose": (3,)}


@dataclass(frozen=True)
class TargetTable:
    """The ids an action's ``target`` slot refers to: slot ``k`` (1-based) is ``ids[k - 1]``."""

    ids: tuple[str, ...]

    def __post_init__(self) -> None:
        if len(self.ids) > TARGET_SLOTS - 1:
            raise InvalidArgumentError(
                f"{len(self.ids)} targets exceed the {TARGET_SLOTS - 1} action slots"
            )
        if len(set(self.ids)) != len(self.ids):
            repeated = sorted({i for i in self.ids if self.ids.count(i) > 1})
            raise InvalidArgumentError(f"target ids must be unique, repeated: {repeated}")

    @classmethod
    def from_knowledge(cls, view: KnowledgeView) -> TargetTable:
        """Every known object (by id), each followed by its surfaces; in the perception
        scenarios first the room (``PERCEIVE room``) and the candidate regions (the table grows
        as perception adds objects: :mod:`envs.perceived`)."""
        ids: list[str] = []
        if view.scenario in PERCEPTION_SCENARIOS:
            ids += [ROOM_TARGET, *view.region_ids]
        for o in view.objects:
            ids.append(o.id)
            ids.extend(s.id for s in o.instance.surfaces())
        return cls(tuple(ids))

    def slot_of(self, target_id: str) -> int:
        """The slot of ``target_id``; :class:`UnknownNameError` lists the table otherwise."""
        try:
            return self.ids.index(target_id) + 1
        except ValueError:
            raise UnknownNameError("target", target_id, self.ids) from None

    def id_of(self, slot: int) -> str | None:
        """The id in ``slot`` (None for slot 0); :class:`UnknownNameError` for an empty slot."""
        slot = int(slot)
        if slot == 0:
            return None
        if not 1 <= slot <= len(self.ids):
            raise UnknownNameError("target slot", slot, [f"1..{len(self.ids)} (0 = none)"])
        return self.ids[slot - 1]

    def surface_slots(self) -> np.ndarray:
        """Slots holding surface ids, shape (k,)."""
        return np.array(
            [k + 1 for k, t in enumerate(self.ids) if SURFACE_SEPARATOR in t], dtype=np.int64
        )


def action_space() -> spaces.Dict:
    """The action space (see the module docstring)."""
    return spaces.Dict(
        {
            "op": spaces.Discrete(len(OPS) + 1),
            "target": spaces.Discrete(TARGET_SLOTS),
            "dwell": spaces.Box(0.0, 1.0, shape=_BOX_SHAPES["dwell"], dtype=np.float32),
            "pose": spaces.Box(-1.0, 1.0, shape=_BOX_SHAPES["pose"], dtype=np.float32),
        }
    )


#: The action space, whose keys and Box bounds :func:`_check_action` judges actions by.
_SPACE = action_space()


class ActionCodec:
    """Subtask <-> action for one episode's target table and venue bounds.

    Args:
        table: The episode's target table.
        bounds: The venue's bounds [m] (for the pose normalisation).
    """

    def __init__(self, table: TargetTable, bounds: Rect) -> None:
        self.table = table
        self.bounds = bounds

    # ---- poses
    def _pose_to_unit(self, pose: Sequence[float]) -> np.ndarray:
        x, y, yaw = (float(v) for v in pose)
        b = self.bounds
        if not (b.xmin <= x <= b.xmax and b.ymin <= y <= b.ymax):
            raise InvalidArgumentError(
                f"pose ({x:.3f}, {y:.3f}) m is outside the venue "
                f"[{b.xmin}, {b.xmax}] x [{b.ymin}, {b.ymax}] m"
            )
        yaw = math.remainder(yaw, 2 * math.pi)
        return (
            np.array(
                [
                    2 * (x - b.xmin) / (b.xmax - b.xmin) - 1,
                    2 * (y - b.ymin) / (b.ymax - b.ymin) - 1,
                    yaw / math.pi,
                ]
            )
            .clip(-1.0, 1.0)
            .astype(np.float32)
        )

    def _unit_to_pose(self, u: np.ndarray) -> tuple[float, float, float]:
        b = self.bounds
        return (
            float(b.xmin + (u[0] + 1) / 2 * (b.xmax - b.xmin)),
            float(b.ymin + (u[1] + 1) / 2 * (b.ymax - b.ymin)),
            float(u[2] * math.pi),
        )

    # ---- encode / decode
    def encode(self, subtask: Subtask | Mapping[str, Any] | None) -> dict[str, Any]:
        """The action of a subtask (a :class:`Subtask` or its JSON object); None gives END.

        Raises:
            SequenceFormatError: malformed JSON subtask.
            UnknownNameError: the target is not in the table (lists the table).
            InvalidArgumentError: dwell above :data:`MAX_DWELL_S`, pose outside the venue.
        """
        action = {
            "op": np.int64(END_OP),
            "target": np.int64(0),
            "dwell": np.zeros(_BOX_SHAPES["dwell"], dtype=np.float32),
            "pose": np.zeros(_BOX_SHAPES["pose"], dtype=np.float32),
        }
        if subtask is None:
            return action
        sub = subtask if isinstance(subtask, Subtask) else Subtask.from_json(subtask)
        action["op"] = np.int64(OPS.index(sub.op))
        if sub.target is not None:
            action["target"] = np.int64(self.table.slot_of(sub.target))
        if sub.pose is not None:
            action["pose"] = self._pose_to_unit(sub.pose)
        if sub.dwell_s is not None:
            if sub.dwell_s > MAX_DWELL_S:
                raise InvalidArgumentError(
                    f"dwell_s {sub.dwell_s} s exceeds the action's maximum {MAX_DWELL_S} s"
                )
            action["dwell"] = np.array([sub.dwell_s / MAX_DWELL_S], dtype=np.float32)
        return action

    def subtask_of(self, action: Mapping[str, Any] | Subtask) -> Subtask | None:
        """The subtask an env step executes for ``action`` (None for END).

        An action of the action space's form is decoded (:meth:`decode`). A subtask (or its
        JSON object) is judged as its action would be (encoded, then decoded) and executed as
        given, at full precision, its pose's yaw wrapped to [-pi, pi].

        Raises:
            InvalidArgumentError: an action not of the action space's form.
            UnknownNameError: an unknown target (rule ``known_target``).
            SequenceFormatError: what does not make a subtask (rule ``subtask_form``): also a
                subtask the action space cannot carry (a pose outside the venue, a long dwell).
        """
        if not (
            isinstance(action, Subtask)
            or (isinstance(action, Mapping) and isinstance(action.get("op"), str))
        ):
            return self.decode(action)
        given = action if isinstance(action, Subtask) else Subtask.from_json(action)
        try:
            encoded = self.encode(given)
        except InvalidArgumentError as err:
            raise SequenceFormatError(str(err)) from None
        self.decode(encoded)
        if given.pose is not None:
            x, y, yaw = given.pose
            given = dataclasses.replace(given, pose=(x, y, math.remainder(yaw, 2 * math.pi)))
        return given

    def decode(self, action: Mapping[str, Any]) -> Subtask | None:
        """The subtask of an action (None for END).

        Raises:
            InvalidArgumentError: the action is not of the action space's form (see the module
                docstring), e.g. a ``pose`` of shape (7,), a ``dwell`` outside ``Box(0, 1)``, an
                unknown key.
            UnknownNameError: the target slot is empty (rule ``known_target``).
            SequenceFormatError: the op and target do not make a subtask (rule
                ``subtask_form``), e.g. DISINFECT of an object, PERCEIVE with no target.
        """
        op_index, slot, dwell, pose = _check_action(action)
        if op_index == END_OP:
            return None
        if not 0 <= op_index < END_OP:
            raise SequenceFormatError(f"op index must be in [0, {END_OP}], got {op_index}")
        op = OPS[op_index]
        if op in (Op.UVC_ON, Op.UVC_OFF):
            return Subtask(op)
        target = self.table.id_of(slot)
        if op is Op.NAVIGATE:
            if target is None:
                return Subtask(op, pose=self._unit_to_pose(pose))
            return Subtask(op, target=target)
        if target is None:
            raise SequenceFormatError(f"{op.value} needs a target (slot 0 is none)")
        if op is Op.PERCEIVE:
            return Subtask(op, target=target)
        if SURFACE_SEPARATOR not in target:
            raise SequenceFormatError(
                f"DISINFECT target must be a surface 'object/part', slot {slot} is {target!r}"
            )
        dwell_s = dwell * MAX_DWELL_S
        return Subtask(op, target=target, dwell_s=dwell_s if dwell_s > 0 else None)


def _check_action(action: object) -> tuple[int, int, float, np.ndarray]:
    """``(op index, target slot, dwell fraction, unit pose (3,))`` of an action of the space's form.

    ``op`` and ``target`` are any integers here (out of their ``Discrete`` range they make no
    subtask: :meth:`ActionCodec.decode` says so); ``dwell`` and ``pose`` must lie in their
    ``Box``, judged on the values as given (a float64 entry is not rounded to float32 first).

    Raises:
        InvalidArgumentError: not a mapping with exactly the keys op, target, dwell and pose; op
            or target not an integer; dwell or pose of the wrong shape, not finite numbers, or
            outside the action space's Box.
    """
    form = "an action is a dict with op, target (integers), dwell (1,) and pose (3,)"
    if not isinstance(action, Mapping):
        raise InvalidArgumentError(f"{form}; got {action!r}")
    missing = [k for k in ("op", "target", *_BOX_SHAPES) if k not in action]
    if missing:
        raise InvalidArgumentError(f"{form}; {action!r} lacks {missing}")
    unknown = [k for k in action if k not in _SPACE.spaces]
    if unknown:
        raise InvalidArgumentError(
            f"{form}; unknown key(s) {unknown} in {action!r}; valid: {sorted(_SPACE.spaces)}"
        )
    ints = []
    for key in ("op", "target"):
        try:
            v = np.asarray(action[key])
        except (TypeError, ValueError):  # a ragged nesting numpy cannot make an array of
            raise InvalidArgumentError(
                f"action[{key!r}] must be an integer, got {action[key]!r}"
            ) from None
        if v.shape != () or v.dtype.kind not in "iu":
            raise InvalidArgumentError(f"action[{key!r}] must be an integer, got {action[key]!r}")
        ints.append(int(v))
    boxes = []
    for key, shape in _BOX_SHAPES.items():
        try:
            v = np.asarray(action[key], dtype=float)
        except (TypeError, ValueError):
            raise InvalidArgumentError(
                f"action[{key!r}] must be {shape[0]} number(s), got {action[key]!r}"
            ) from None
        if v.shape != shape:
            raise InvalidArgumentError(
                f"action[{key!r}] must have shape {shape}, got shape {v.shape}: {action[key]!r}"
            )
        if not np.all(np.isfinite(v)):
            raise InvalidArgumentError(f"action[{key!r}] must be finite, got {action[key]!r}")
        box = cast(spaces.Box, _SPACE[key])
        if np.any(v < box.low) or np.any(v > box.high):
            raise InvalidArgumentError(
                f"action[{key!r}] must lie in the action space's {box}, got {action[key]!r}"
            )
        boxes.append(v)
    return ints[0], ints[1], float(boxes[0][0]), boxes[1]
