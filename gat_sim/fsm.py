"""The execution FSM: the paper's logic control model (Sec. II-A, "state transitions between
discrete states are event-driven").

The FSM holds the robot's discrete execution state and runs one subtask at a time. The executor
(or a test) drives it with :meth:`ExecutionFSM.submit` for each subtask of a task sequence and
:meth:`ExecutionFSM.fire` for what happens while the subtask runs (arrived, positioned, dose
reached, bystander entered, path blocked, ...). Every transition comes from the table
:data:`TRANSITIONS`; an event that the table does not list for the current state is a programming
error and raises.

On submission the FSM checks the runtime preconditions of the paper's logic constraints (Sec. II-A
1): the robot must have navigated to an object before disinfecting one of its surfaces, and the
lamp must be on; a subtask that breaks one is *rejected* (not executed) and a :class:`Violation`
is recorded with the rule name, its level and the step index. At :meth:`ExecutionFSM.finish` the
lamp must be off. Failures while a subtask runs (blocked path, object moved, IK failure) are
events that move the FSM to ``REPLANNING``, where the planner reacts by submitting the next
subtask; an exceeded time budget or a physics error is terminal (``FAILED``).

Rule ids and their levels are :mod:`gat_sim.rules`' (shared with the planner's logic level, so
that runtime and plan-time violations can be counted together):
``navigate_before_disinfect``, ``lamp_on_before_disinfect``, ``lamp_off_at_end``,
``lamp_off_while_navigating`` (recorded by the safety interlock, :mod:`gat_sim.safety`) and
``known_target`` (recorded by the executor: a subtask naming an object or surface the scene does
not have; rejected). The interlock adds one runtime-only rule, ``lamp_off_near_bystander``.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from enum import Enum
from typing import cast

from gat_sim.errors import InvalidArgumentError
from gat_sim.rules import Level, Rule, level_of
from gat_sim.tasks import Op, Subtask

__all__ = [
    "TRANSITIONS",
    "ExecEvent",
    "ExecState",
    "ExecutionFSM",
    "Transition",
    "Violation",
]

logger = logging.getLogger(__name__)


class ExecState(str, Enum):
    """Discrete execution states."""

    IDLE = "idle"
    NAVIGATING = "navigating"
    PERCEIVING = "perceiving"
    POSITIONING = "positioning"
    IRRADIATING = "irradiating"
    PAUSED_FOR_SAFETY = "paused_for_safety"
    REPLANNING = "replanning"
    DONE = "done"
    FAILED = "failed"


class ExecEvent(str, Enum):
    """Events that drive the FSM.

    Commands (from submitted subtasks): NAVIGATE, PERCEIVE, DISINFECT, LAMP (UVC_ON / UVC_OFF).
    Progress: ARRIVED, PERCEIVED, POSITIONED, NEXT_VIEWPOINT (a sweep moves to its next
    viewpoint), DOSE_REACHED (the surface got its dwell / dose). Safety: BYSTANDER_ENTERED,
    BYSTANDER_CLEARED. Failures: PATH_BLOCKED, OBJECT_MOVED, IK_FAILED (to REPLANNING),
    TIME_BUDGET_EXCEEDED, PHYSICS_ERROR, REPLAN_FAILED (to FAILED). REPLANNED leaves
    REPLANNING; SEQUENCE_DONE ends the episode.
    """

    NAVIGATE = "navigate"
    PERCEIVE = "perceive"
    DISINFECT = "disinfect"
    LAMP = "lamp"
    ARRIVED = "arrived"
    PERCEIVED = "perceived"
    POSITIONED = "positioned"
    NEXT_VIEWPOINT = "next_viewpoint"
    DOSE_REACHED = "dose_reached"
    BYSTANDER_ENTERED = "bystander_entered"
    BYSTANDER_CLEARED = "bystander_cleared"
    PATH_BLOCKED = "path_blocked"
    OBJECT_MOVED = "object_moved"
    IK_FAILED = "ik_failed"
    TIME_BUDGET_EXCEEDED = "time_budget_exceeded"
    PHYSICS_ERROR = "physics_error"
    REPLANNED = "replanned"
    REPLAN_FAILED = "replan_failed"
    SEQUENCE_DONE = "sequence_done"


@dataclass(frozen=True)
class Violation:
    """A rule broken during execution.

    Attributes:
        rule: The rule.
        level: The level it belongs to.
        step: Index of the subtask in the sequence (-1 when not tied to one).
        message: What happened.
        time_s: Simulation time of the violation in [s].
    """

    rule: Rule
    level: Level
    step: int
    message: str
    time_s: float = 0.0

    def to_json(self) -> dict[str, object]:
        return {
            "rule": self.rule.value,
            "level": self.level.value,
            "step": self.step,
            "message": self.message,
            "time_s": round(self.time_s, 6),
        }


@dataclass(frozen=True)
class Transition:
    """One recorded transition."""

    time_s: float
    source: ExecState
    event: ExecEvent
    target: ExecState
    step: int


S, E = ExecState, ExecEvent
_ACTIVE = (S.NAVIGATING, S.PERCEIVING, S.POSITIONING, S.IRRADIATING)
_RESUME = "resume"  # marker: PAUSED_FOR_SAFETY returns to the state it paused

#: The transition table: (state, event) -> next state. Events not listed for a state raise.
TRANSITIONS: dict[tuple[ExecState, ExecEvent], ExecState | str] = {
    (S.IDLE, E.NAVIGATE): S.NAVIGATING,
    (S.IDLE, E.PERCEIVE): S.PERCEIVING,
    (S.IDLE, E.DISINFECT): S.POSITIONING,
    (S.IDLE, E.LAMP): S.IDLE,
    (S.IDLE, E.SEQUENCE_DONE): S.DONE,
    (S.IDLE, E.BYSTANDER_ENTERED): S.IDLE,  # the interlock handles the lamp; nothing moves
    (S.IDLE, E.BYSTANDER_CLEARED): S.IDLE,
    (S.IDLE, E.OBJECT_MOVED): S.REPLANNING,
    (S.NAVIGATING, E.ARRIVED): S.IDLE,
    (S.NAVIGATING, E.PATH_BLOCKED): S.REPLANNING,
    (S.PERCEIVING, E.PERCEIVED): S.IDLE,
    (S.POSITIONING, E.POSITIONED): S.IRRADIATING,
    (S.POSITIONING, E.IK_FAILED): S.REPLANNING,
    (S.IRRADIATING, E.NEXT_VIEWPOINT): S.POSITIONING,
    (S.IRRADIATING, E.DOSE_REACHED): S.IDLE,
    (S.PAUSED_FOR_SAFETY, E.BYSTANDER_CLEARED): _RESUME,
    (S.PAUSED_FOR_SAFETY, E.BYSTANDER_ENTERED): S.PAUSED_FOR_SAFETY,
    (S.REPLANNING, E.REPLANNED): S.IDLE,
    (S.REPLANNING, E.REPLAN_FAILED): S.FAILED,
    (S.REPLANNING, E.BYSTANDER_ENTERED): S.REPLANNING,
    (S.REPLANNING, E.BYSTANDER_CLEARED): S.REPLANNING,
}
for _s in _ACTIVE:
    TRANSITIONS[(_s, E.BYSTANDER_ENTERED)] = S.PAUSED_FOR_SAFETY
    TRANSITIONS[(_s, E.BYSTANDER_CLEARED)] = _s
    TRANSITIONS[(_s, E.OBJECT_MOVED)] = S.REPLANNING
for _s in (*_ACTIVE, S.IDLE, S.PAUSED_FOR_SAFETY, S.REPLANNING):
    TRANSITIONS[(_s, E.TIME_BUDGET_EXCEEDED)] = S.FAILED
    TRANSITIONS[(_s, E.PHYSICS_ERROR)] = S.FAILED
for _e in (E.PATH_BLOCKED, E.OBJECT_MOVED, E.IK_FAILED):
    TRANSITIONS.setdefault((S.PAUSED_FOR_SAFETY, _e), S.REPLANNING)
del _s, _e

_COMMAND_OF = {
    Op.NAVIGATE: E.NAVIGATE,
    Op.PERCEIVE: E.PERCEIVE,
    Op.DISINFECT: E.DISINFECT,
    Op.UVC_ON: E.LAMP,
    Op.UVC_OFF: E.LAMP,
}


@dataclass
class ExecutionFSM:
    """The execution state machine of one episode.

    Attributes:
        state: The current state.
        lamp_on: Whether the plan has the lamp switched on (the interlock may still force the
            physical lamp off; see :mod:`gat_sim.safety`).
        at_object: The object the robot last navigated to (None after a NAVIGATE to a pose or
            before any).
        step: Index of the current (or last) subtask.
        current: The subtask being executed (None when idle).
        violations: Violations recorded so far.
        history: Transitions so far.
        time_s: Simulation time of the last event in [s].
    """

    state: ExecState = ExecState.IDLE
    lamp_on: bool = False
    at_object: str | None = None
    step: int = -1
    current: Subtask | None = None
    violations: list[Violation] = field(default_factory=list)
    history: list[Transition] = field(default_factory=list)
    time_s: float = 0.0
    _paused_from: ExecState | None = None

    # ------------------------------------------------------------------ events
    def fire(self, event: ExecEvent, time_s: float | None = None) -> ExecState:
        """Apply an event; returns the new state.

        Raises:
            InvalidArgumentError: the event is not valid in the current state (lists valid ones).
        """
        if time_s is not None:
            self.time_s = float(time_s)
        key = (self.state, event)
        if key not in TRANSITIONS:
            valid = sorted(e.value for (s, e) in TRANSITIONS if s is self.state)
            raise InvalidArgumentError(
                f"event {event.value!r} is not valid in state {self.state.value!r}; valid: {valid}"
            )
        target = TRANSITIONS[key]
        source = self.state
        if target == _RESUME:
            target = self._paused_from if self._paused_from is not None else ExecState.IDLE
            self._paused_from = None
        target = cast(ExecState, target)  # _RESUME was resolved above
        if target is ExecState.PAUSED_FOR_SAFETY and source is not ExecState.PAUSED_FOR_SAFETY:
            self._paused_from = source
        if target in (ExecState.IDLE, ExecState.REPLANNING, ExecState.FAILED, ExecState.DONE):
            self._on_subtask_end(source, event, target)
        self.state = target
        self.history.append(Transition(self.time_s, source, event, target, self.step))
        logger.debug("step %d: %s --%s--> %s", self.step, source.value, event.value, target.value)
        return target

    def _on_subtask_end(self, source: ExecState, event: ExecEvent, target: ExecState) -> None:
        sub = self.current
        if sub is None:
            return
        if target is ExecState.IDLE and event is ExecEvent.ARRIVED and sub.op is Op.NAVIGATE:
            self.at_object = sub.object_id
        if event in (ExecEvent.OBJECT_MOVED, ExecEvent.PATH_BLOCKED):
            # The robot is no longer known to stand at its object.
            self.at_object = None
        if target is not ExecState.PAUSED_FOR_SAFETY:
            self.current = None

    # ------------------------------------------------------------------ subtasks
    def record(self, rule: Rule, message: str, step: int | None = None) -> Violation:
        """Record a violation (used by the FSM and by the safety interlock); its level is the
        rule's (:data:`gat_sim.rules.RULE_LEVELS`)."""
        level = level_of(rule)
        v = Violation(rule, level, self.step if step is None else step, message, self.time_s)
        self.violations.append(v)
        logger.info("violation %s (%s) at step %d: %s", rule.value, level.value, v.step, message)
        return v

    def submit(self, subtask: Subtask, step: int, time_s: float | None = None) -> bool:
        """Begin a subtask. Returns False (and records the violation) if it is rejected.

        UVC_ON / UVC_OFF complete at once (the FSM stays IDLE). From REPLANNING, submitting the
        next subtask is the planner's reaction (fires REPLANNED first).

        Raises:
            InvalidArgumentError: another subtask is still running (one at a time), or the episode
                has ended.
        """
        if time_s is not None:
            self.time_s = float(time_s)
        if self.state is ExecState.REPLANNING:
            self.fire(ExecEvent.REPLANNED)
        if self.state is not ExecState.IDLE:
            running = self.current.op.value if self.current is not None else "none"
            raise InvalidArgumentError(
                f"cannot start step {step} ({subtask.op.value}) in state {self.state.value!r} "
                f"(running: {running}); one subtask at a time"
            )
        self.step = int(step)
        if subtask.op is Op.DISINFECT:
            obj = subtask.object_id
            if self.at_object != obj:
                where = self.at_object or "no object"
                self.record(
                    Rule.NAVIGATE_BEFORE_DISINFECT,
                    f"DISINFECT {subtask.target} before NAVIGATE to {obj} (robot is at {where})",
                )
                return False
            if not self.lamp_on:
                self.record(
                    Rule.LAMP_ON_BEFORE_DISINFECT,
                    f"DISINFECT {subtask.target} with the lamp off (UVC_ON missing)",
                )
                return False
        self.current = subtask
        if subtask.op is Op.NAVIGATE:
            self.at_object = None
        self.fire(_COMMAND_OF[subtask.op])
        if subtask.op in (Op.UVC_ON, Op.UVC_OFF):
            self.lamp_on = subtask.op is Op.UVC_ON
            self.current = None
        return True

    def finish(self, time_s: float | None = None) -> ExecState:
        """End of the sequence: checks the lamp is off (records a violation and forces it off)."""
        if time_s is not None:
            self.time_s = float(time_s)
        if self.state is ExecState.REPLANNING:
            self.fire(ExecEvent.REPLANNED)
        if self.lamp_on:
            self.record(Rule.LAMP_OFF_AT_END, "the lamp is still on at the end of the task")
            self.lamp_on = False
        if self.state is ExecState.IDLE:
            self.fire(ExecEvent.SEQUENCE_DONE)
        return self.state

    @property
    def terminal(self) -> bool:
        return self.state in (ExecState.DONE, ExecState.FAILED)
