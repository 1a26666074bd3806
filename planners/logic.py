"""The logic level of the analytical model: declarative rules, verification and repair.

A task sequence is replayed on a small symbolic state (where the robot is, whether the lamp is on,
what was visited, perceived and disinfected). The *effects* of the operations on that state are
fixed (:func:`_apply`):

- ``NAVIGATE(obj)``: the robot is at ``obj`` (a NAVIGATE to a pose or an unknown target leaves it
  at no target); ``obj`` is visited.
- ``PERCEIVE(obj)``: ``obj`` is perceived (its surfaces become known).
- ``UVC_ON`` / ``UVC_OFF``: the lamp is on / off.
- ``DISINFECT(obj/part)``: the surface's count goes up by one.

Each :class:`LogicRule` adds a *precondition* checked before a step and, for some, a condition on the
final state. :func:`verify` returns every failure as a :class:`Violation` (rule, level, position,
message); the counts per rule are the logic penalty ∇L_logic of Algorithm 1. :func:`repair` turns
any sequence into one with no violation, keeping every requested target and, as far as possible,
the input's order of objects and of surfaces within an object (so that the generator's and the
spatial level's orders matter).

Rules (the paper's logic constraints (i) spatial reachability and (ii) lamp safety, plus the
issue's bookkeeping rules; the ids and their level are :mod:`gat_sim.rules`' :data:`PLAN_RULES`):

========================================  =========================================================
``known_target``                          NAVIGATE/PERCEIVE/DISINFECT only existing targets
                                          (requested surfaces; NAVIGATE to a bare pose is not a
                                          target of the problem)
``navigate_before_disinfect``             the robot is at the object (last NAVIGATE) to disinfect it
``lamp_on_before_disinfect``              the lamp is on when a DISINFECT starts
``lamp_off_while_navigating``             the lamp is off when a NAVIGATE starts (configurable)
``lamp_off_at_end``                       the lamp is off after the last step
``each_surface_once``                     each requested surface is disinfected exactly once
                                          (duplicates at their position, missing ones at the end)
``visit_each_target_once``                each target is navigated to exactly once
``perceive_before_disinfect_unknown``     an object not in the prior is perceived before any of
                                          its surfaces is disinfected
``dwell_meets_dose``                      a DISINFECT's dwell_s, when given, is at least the dose
                                          model's dwell
========================================  =========================================================

A step whose target does not exist is reported once (``known_target``) and otherwise skipped.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field

import numpy as np

from gat_sim.errors import InvalidArgumentError
from gat_sim.rules import Level, Rule, level_of
from gat_sim.tasks import Op, Subtask, object_of
from planners.problem import PlanningProblem

__all__ = [
    "RULES",
    "LogicConfig",
    "LogicRule",
    "Violation",
    "count_by_rule",
    "object_order",
    "order_nodes",
    "remove_objects",
    "reorder_objects",
    "repair",
    "sequence_for_order",
    "sequence_nodes",
    "sequence_path_length_m",
    "verify",
]

# Relative tolerance on dwell comparisons, so that a dwell serialized to JSON and read back is
# not a violation.
_DWELL_RTOL = 1e-9


@dataclass(frozen=True)
class LogicConfig:
    """Options of the logic level.

    Attributes:
        allow_lamp_on_while_navigating: Lift ``lamp_off_while_navigating`` (a facility may allow
            irradiating while driving in an empty room). Off by default: the paper requires the
            lamp off to protect bystanders.
    """

    allow_lamp_on_while_navigating: bool = False


@dataclass(frozen=True)
class Violation:
    """One rule failure.

    Attributes:
        rule: The rule's name (a :class:`gat_sim.rules.Rule` value).
        level: The level that found it.
        position: Index of the offending step; ``len(sequence)`` for end-of-sequence conditions;
            None when the violation concerns the sequence as a whole (temporal).
        message: What is wrong, naming the target.
    """

    rule: str
    level: Level
    position: int | None
    message: str


@dataclass
class _State:
    at: str | None = None
    lamp_on: bool = False
    visits: Counter[str] = field(default_factory=Counter)
    perceived: set[str] = field(default_factory=set)
    disinfected: Counter[str] = field(default_factory=Counter)


def _exists(step: Subtask, problem: PlanningProblem) -> bool:
    if step.op is Op.DISINFECT:
        return problem.has_surface(str(step.target))
    if step.op in (Op.NAVIGATE, Op.PERCEIVE):
        return step.target is not None and problem.has_target(step.target)
    return True


def _apply(step: Subtask, state: _State, problem: PlanningProblem) -> None:
    """The effects of one step on the symbolic state."""
    op = step.op
    if op is Op.NAVIGATE:
        if _exists(step, problem):
            state.at = step.target
            state.visits[str(step.target)] += 1
        else:
            state.at = None
    elif op is Op.PERCEIVE and _exists(step, problem):
        state.perceived.add(str(step.target))
    elif op is Op.UVC_ON:
        state.lamp_on = True
    elif op is Op.UVC_OFF:
        state.lamp_on = False
    elif op is Op.DISINFECT and _exists(step, problem):
        state.disinfected[str(step.target)] += 1


StepCheck = Callable[[Subtask, _State, PlanningProblem, LogicConfig], "str | None"]
EndCheck = Callable[[_State, PlanningProblem, LogicConfig], "list[str]"]


@dataclass(frozen=True)
class LogicRule:
    """A declarative rule.

    Attributes:
        name: Its id (one of :data:`gat_sim.rules.PLAN_RULES`).
        description: One sentence for people and for the LLM generator's prompt.
        precondition: Checked before each step (on existing targets); returns a message when the
            step breaks the rule, else None.
        final: Checked on the state after the last step; returns one message per failure.
    """

    name: Rule
    description: str
    precondition: StepCheck | None = None
    final: EndCheck | None = None


def _nav_before_disinfect(step, state, problem, config):
    if step.op is Op.DISINFECT and state.at != object_of(step.target):
        where = "nowhere" if state.at is None else f"at {state.at!r}"
        return f"DISINFECT {step.target!r} while the robot is {where}; NAVIGATE to it first"
    return None


def _lamp_on_before_disinfect(step, state, problem, config):
    if step.op is Op.DISINFECT and not state.lamp_on:
        return f"DISINFECT {step.target!r} with the lamp off; UVC_ON first"
    return None


def _lamp_off_while_navigating(step, state, problem, config):
    if step.op is Op.NAVIGATE and state.lamp_on and not config.allow_lamp_on_while_navigating:
        return f"NAVIGATE to {step.target or step.pose!r} with the lamp on; UVC_OFF first"
    return None


def _lamp_off_at_end(state, problem, config):
    return ["the lamp is still on at the end; add UVC_OFF"] if state.lamp_on else []


def _surface_once_step(step, state, problem, config):
    if step.op is Op.DISINFECT and state.disinfected[str(step.target)] >= 1:
        return f"surface {step.target!r} is disinfected again"
    return None


def _surface_once_end(state, problem, config):
    return [
        f"requested surface {s.surface_id!r} is never disinfected"
        for t in problem.targets
        for s in t.surfaces
        if state.disinfected[s.surface_id] == 0
    ]


def _visit_once_step(step, state, problem, config):
    if step.op is Op.NAVIGATE and step.target is not None and state.visits[step.target] >= 1:
        return f"target {step.target!r} is navigated to again"
    return None


def _visit_once_end(state, problem, config):
    return [
        f"target {oid!r} is never visited" for oid in problem.target_ids if not state.visits[oid]
    ]


def _perceive_unknown(step, state, problem, config):
    if step.op is Op.DISINFECT:
        oid = object_of(str(step.target))
        if not problem.target(oid).known and oid not in state.perceived:
            return f"{oid!r} is not in the prior map; PERCEIVE it before DISINFECT {step.target!r}"
    return None


def _dwell_meets_dose(step, state, problem, config):
    if step.op is Op.DISINFECT and step.dwell_s is not None:
        need = problem.surface(str(step.target)).dwell_s
        if step.dwell_s < need * (1 - _DWELL_RTOL):
            return (
                f"DISINFECT {step.target!r} for {step.dwell_s:.3g} s < {need:.3g} s the dose needs"
            )
    return None


RULES: tuple[LogicRule, ...] = (
    LogicRule(
        Rule.KNOWN_TARGET,
        "Only targets of the task exist: navigate to, perceive and "
        "disinfect only the listed objects and requested surfaces.",
    ),
    LogicRule(
        Rule.NAVIGATE_BEFORE_DISINFECT,
        "NAVIGATE to an object before disinfecting its "
        "surfaces; the robot is at the object of its last NAVIGATE.",
        _nav_before_disinfect,
    ),
    LogicRule(
        Rule.LAMP_ON_BEFORE_DISINFECT, "UVC_ON before any DISINFECT.", _lamp_on_before_disinfect
    ),
    LogicRule(
        Rule.LAMP_OFF_WHILE_NAVIGATING,
        "UVC_OFF before every NAVIGATE (the lamp is off while the robot drives).",
        _lamp_off_while_navigating,
    ),
    LogicRule(
        Rule.LAMP_OFF_AT_END, "The lamp is off at the end of the task.", None, _lamp_off_at_end
    ),
    LogicRule(
        Rule.EACH_SURFACE_ONCE,
        "DISINFECT each requested surface exactly once.",
        _surface_once_step,
        _surface_once_end,
    ),
    LogicRule(
        Rule.VISIT_EACH_TARGET_ONCE,
        "NAVIGATE to each target exactly once.",
        _visit_once_step,
        _visit_once_end,
    ),
    LogicRule(
        Rule.PERCEIVE_BEFORE_DISINFECT_UNKNOWN,
        "PERCEIVE an object that is not in the prior map before disinfecting any of its surfaces.",
        _perceive_unknown,
    ),
    LogicRule(
        Rule.DWELL_MEETS_DOSE,
        "A DISINFECT's dwell_s is at least the dwell the dose model requires.",
        _dwell_meets_dose,
    ),
)


def verify(
    sequence: Sequence[Subtask], problem: PlanningProblem, config: LogicConfig | None = None
) -> list[Violation]:
    """Every logic violation of a sequence, in order of position."""
    config = config or LogicConfig()
    state = _State()
    out: list[Violation] = []
    for pos, step in enumerate(sequence):
        if not _exists(step, problem):
            what = step.target if step.target is not None else f"pose {step.pose}"
            kind = "surface" if step.op is Op.DISINFECT else "target"
            out.append(
                Violation(
                    Rule.KNOWN_TARGET.value,
                    level_of(Rule.KNOWN_TARGET),
                    pos,
                    f"{step.op.value} {what!r}: not a requested {kind}",
                )
            )
        else:
            for rule in RULES:
                if rule.precondition is not None:
                    msg = rule.precondition(step, state, problem, config)
                    if msg is not None:
                        out.append(Violation(rule.name.value, level_of(rule.name), pos, msg))
        _apply(step, state, problem)
    end = len(sequence)
    for rule in RULES:
        if rule.final is not None:
            out.extend(
                Violation(rule.name.value, level_of(rule.name), end, m)
                for m in rule.final(state, problem, config)
            )
    return out


def count_by_rule(violations: Iterable[Violation]) -> dict[str, int]:
    """Violation counts per logic rule (every rule present, zeros included)."""
    counts = {r.name.value: 0 for r in RULES}
    for v in violations:
        counts[v.rule] = counts.get(v.rule, 0) + 1
    return counts


def object_order(sequence: Sequence[Subtask], problem: PlanningProblem) -> list[str]:
    """The targets in the order the sequence first refers to them (unknown targets skipped)."""
    seen: dict[str, None] = {}
    for step in sequence:
        if step.target is None:
            continue
        oid = object_of(step.target)
        if oid not in seen and problem.has_target(oid):
            seen[oid] = None
    return list(seen)


def _cheapest_insertion(
    order: list[str], missing: list[str], problem: PlanningProblem
) -> list[str]:
    """Insert each missing target where it lengthens the path least (keeps the others' order)."""
    dist = problem.distance_m
    nodes = order_nodes(order, problem)
    ids = [None, *order]
    for oid in missing:
        m = problem.node_of(oid)
        a = np.asarray(nodes, dtype=int)
        b = np.append(a[1:], 0) if problem.closed else a[1:]
        cost = dist[a[: len(b)], m] + dist[m, b] - dist[a[: len(b)], b]
        if not problem.closed:
            cost = np.append(cost, dist[a[-1], m])  # appending at the end of an open path
        k = int(np.argmin(cost)) + 1
        nodes.insert(k, m)
        ids.insert(k, oid)
    return [i for i in ids[1:] if i is not None]


def sequence_for_order(
    problem: PlanningProblem,
    order: Sequence[str],
    surface_order: dict[str, list[str]] | None = None,
    dwell_s: dict[str, float] | None = None,
) -> list[Subtask]:
    """The canonical valid sequence visiting the targets in ``order``.

    Per object: NAVIGATE, PERCEIVE (only if not in the prior), UVC_ON, DISINFECT each requested
    surface (in ``surface_order`` where given), UVC_OFF. Patrol waypoints get a NAVIGATE only.
    The dwell of a surface is ``dwell_s[surface]`` when given and at least the dose model's,
    else the dose model's.
    """
    surface_order = surface_order or {}
    dwell_s = dwell_s or {}
    out: list[Subtask] = []
    for oid in order:
        target = problem.target(oid)
        out.append(Subtask(Op.NAVIGATE, target=oid))
        if not target.surfaces:
            continue
        if not target.known:
            out.append(Subtask(Op.PERCEIVE, target=oid))
        out.append(Subtask(Op.UVC_ON))
        requested = target.surface_ids
        first = [s for s in surface_order.get(oid, []) if s in requested]
        ordered = list(dict.fromkeys(first)) + [s for s in requested if s not in first]
        for sid in ordered:
            need = problem.surface(sid).dwell_s
            given = dwell_s.get(sid)
            dwell = given if given is not None and given >= need * (1 - _DWELL_RTOL) else need
            out.append(Subtask(Op.DISINFECT, target=sid, dwell_s=dwell))
        out.append(Subtask(Op.UVC_OFF))
    return out


def repair(
    sequence: Sequence[Subtask],
    problem: PlanningProblem,
    config: LogicConfig | None = None,
    *,
    insert_missing: bool = True,
) -> list[Subtask]:
    """A sequence with no logic violation that keeps every requested target.

    The objects keep the order in which the input first refers to them; unknown targets are
    removed; targets the input forgot are inserted where they lengthen the path least
    (``insert_missing``; appended at the end otherwise). Within an object the surfaces keep the
    input's order. Lamp steps, perception and dwell times are rebuilt canonically
    (:func:`sequence_for_order`).
    """
    del config  # the canonical form satisfies the rules under any LogicConfig
    order = object_order(sequence, problem)
    present = set(order)
    missing = [oid for oid in problem.target_ids if oid not in present]
    if missing:
        order = _cheapest_insertion(order, missing, problem) if insert_missing else order + missing
    surface_order: dict[str, list[str]] = {}
    dwell: dict[str, float] = {}
    for step in sequence:
        if step.op is Op.DISINFECT and problem.has_surface(str(step.target)):
            sid = str(step.target)
            surface_order.setdefault(object_of(sid), []).append(sid)
            if step.dwell_s is not None and sid not in dwell:
                dwell[sid] = step.dwell_s
    return sequence_for_order(problem, order, surface_order, dwell)


def _blocks(sequence: Sequence[Subtask]) -> list[tuple[str | None, list[Subtask]]]:
    """Split a sequence into blocks that each begin with a NAVIGATE."""
    blocks: list[tuple[str | None, list[Subtask]]] = []
    for step in sequence:
        if step.op is Op.NAVIGATE or not blocks:
            blocks.append((step.target if step.op is Op.NAVIGATE else None, []))
        blocks[-1][1].append(step)
    return blocks


def reorder_objects(sequence: Sequence[Subtask], order: Sequence[str]) -> list[Subtask]:
    """Put the per-object blocks of a repaired sequence in a new object order.

    Each block is a NAVIGATE and the steps up to the next NAVIGATE. ``order`` must be a
    permutation of the sequence's NAVIGATE targets (a repaired sequence visits each once).
    """
    blocks = {oid: steps for oid, steps in _blocks(sequence) if oid is not None}
    if sorted(blocks) != sorted(order) or len(order) != len(set(order)):
        raise InvalidArgumentError(
            f"order {list(order)} is not a permutation of the sequence's targets {sorted(blocks)}"
        )
    return [step for oid in order for step in blocks[oid]]


def remove_objects(sequence: Sequence[Subtask], object_ids: Iterable[str]) -> list[Subtask]:
    """The sequence without any step that refers to the given objects."""
    drop = set(object_ids)
    return [s for s in sequence if s.target is None or object_of(s.target) not in drop]


def sequence_nodes(sequence: Sequence[Subtask], problem: PlanningProblem) -> list[int]:
    """The node order a sequence drives on ``G``: the start, then each NAVIGATE to an existing
    target (others cannot be measured on ``G`` and are skipped)."""
    nodes = [0]
    for step in sequence:
        if step.op is Op.NAVIGATE and step.target is not None and problem.has_target(step.target):
            nodes.append(problem.node_of(step.target))
    return nodes


def sequence_path_length_m(sequence: Sequence[Subtask], problem: PlanningProblem) -> float:
    """Travel length in [m] of a sequence: along ``G`` through :func:`sequence_nodes`, back to
    the start when the problem is closed."""
    return problem.path_length_m(sequence_nodes(sequence, problem))


def order_nodes(order: Sequence[str], problem: PlanningProblem) -> list[int]:
    """Node indices ``[0, ...]`` of an object order."""
    return [0, *[problem.node_of(o) for o in order]]
