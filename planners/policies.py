"""Methods as policies: when the closed-loop agent re-plans, as plain data.

A method of E2 is a planner-side policy over plain data: the loop (``experiments.closed_loop``)
drives every method against the env in one FSM, and a method differs only in its policy: which
events make it re-plan (:class:`Trigger`), whether it verifies a target before driving to it
(a PERCEIVE that reveals a moved or removed object before the robot commits to it), and how many
re-plans it may make. The re-planning itself is GAT on the remaining problem from the robot's
current state, warm-started from the current plan.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import Enum
from typing import Any, Protocol

from gat_sim.errors import InvalidArgumentError

__all__ = [
    "ALL_TRIGGERS",
    "LoopSnapshot",
    "OpenLoop",
    "PlanningMode",
    "Policy",
    "ReplanOnEvents",
    "Trigger",
]


class PlanningMode(str, Enum):
    """How a method makes a plan (at the start and at each re-plan)."""

    #: GAT, Algorithm 1: the generator iterated against the analytical model.
    GAT = "gat"
    #: One generator proposal, executed as written: no check, no repair.
    GENERATOR = "generator"
    #: Generator proposals checked by the logic rules and the budget; the errors are fed back
    #: to the generator and it retries (up to the method's ``retries``); the best is executed
    #: as written, never repaired.
    GENERATOR_FEEDBACK = "generator_feedback"
    #: Pre-set rules (:func:`planners.method_planning.rule_based_sequence`).
    RULES = "rules"


class Trigger(str, Enum):
    """What can make the closed loop re-plan."""

    #: A target is not where the map said (found by a PERCEIVE, or moved during the episode).
    OBJECT_MOVED = "object_moved"
    #: A target is no longer in the room.
    OBJECT_MISSING = "object_missing"
    #: An object the map lacks was found (a LiDAR candidate PERCEIVEd: experiments.discovery)
    #: and the instruction covers surfaces of it.
    OBJECT_ADDED = "object_added"
    #: No path to the target's approach pose.
    PATH_BLOCKED = "path_blocked"
    #: No lamp pose reaches a surface, or a DISINFECT ended below Φ_target.
    SWEEP_INFEASIBLE = "sweep_infeasible"
    #: The task time ran past the plan by more than the policy's tolerance.
    TIME_OVERRUN = "time_overrun"
    #: The plan is done, requested surfaces it did not sweep are left (the temporal level dropped
    #: their objects, or a sweep was cut short) and the budget has time left: plan them again
    #: from where the robot stands, in the time left (the plan's estimates run ahead of or
    #: behind execution, so what did not fit at the start may fit now).
    TIME_LEFT = "time_left"


ALL_TRIGGERS: frozenset[Trigger] = frozenset(Trigger)


@dataclass(frozen=True)
class LoopSnapshot:
    """What a policy sees when deciding (plain data, no env).

    Attributes:
        task_time_s: Task time so far (execution plus counted planning) [s].
        planned_task_time_s: What the current plan expected the task time to be by now [s].
        time_budget_s: The episode's budget [s] (None: no budget).
        remaining: Surfaces still to disinfect.
        events: Every loop event so far (``{"kind", "t_s", "object"}``).
        replans: Re-plans made so far.
    """

    task_time_s: float
    planned_task_time_s: float
    time_budget_s: float | None
    remaining: tuple[str, ...]
    events: tuple[dict[str, Any], ...] = ()
    replans: int = 0


class Policy(Protocol):
    """A method's policy (see the module docstring)."""

    @property
    def name(self) -> str: ...

    @property
    def verify_before_approach(self) -> bool: ...

    @property
    def people_wait_s(self) -> float:
        """Longest wait [s] before a DISINFECT while a tracked person is predicted to come within
        the safety radius (0: not people-aware; the interlock alone protects them)."""
        ...

    @property
    def triggers(self) -> frozenset[Trigger]:
        """The events this method may re-plan on (discovery runs only for ``OBJECT_ADDED``)."""
        ...

    @property
    def planning(self) -> PlanningMode:
        """How it plans at the start and at each re-plan."""
        ...

    @property
    def retries(self) -> int:
        """Generator retries per plan (``GENERATOR_FEEDBACK``)."""
        ...

    @property
    def executor_dwell(self) -> bool:
        """A DISINFECT doses by the exact dwell of the sweep the executor runs (False: the
        plan's dwell, e.g. a method's own dwell table, is kept)."""
        ...

    def overrun(self, snapshot: LoopSnapshot) -> bool:
        """The task time is past the plan's by more than the method tolerates."""
        ...

    def replan_on(self, trigger: Trigger, snapshot: LoopSnapshot) -> bool:
        """Whether ``trigger`` makes this method re-plan now."""
        ...


@dataclass(frozen=True)
class ReplanOnEvents:
    """Re-plan on each of ``triggers`` (the proposed method: all of them), up to
    ``max_replans`` times.

    Attributes:
        name: The method's name.
        triggers: The events that cause a re-plan.
        verify_before_approach: PERCEIVE each target before the NAVIGATE to it.
        max_replans: Most re-plans per episode (a guard against an event storm).
        people_wait_s: Longest wait before a DISINFECT while a person tracked by the LiDAR is
            predicted inside the safety radius during its dwell [s] (a person walking past at
            0.5-1.2 m/s crosses the 4 m wide disk in 3-8 s; 20 s lets two pass).
        overrun_tolerance: A TIME_OVERRUN fires when the task time exceeds the plan's by this
            fraction of the plan's time so far [-] ...
        overrun_min_s: ... and by at least this much [s].
    """

    name: str = "gat_closed_loop"
    triggers: frozenset[Trigger] = field(default=ALL_TRIGGERS)
    verify_before_approach: bool = True
    max_replans: int = 20
    people_wait_s: float = 20.0
    overrun_tolerance: float = 0.05
    overrun_min_s: float = 60.0
    planning: PlanningMode = PlanningMode.GAT
    retries: int = 0
    executor_dwell: bool = True

    def __post_init__(self) -> None:
        if not isinstance(self.max_replans, int) or self.max_replans < 0:
            raise InvalidArgumentError(f"max_replans must be an int >= 0, got {self.max_replans!r}")
        if not (math.isfinite(self.people_wait_s) and self.people_wait_s >= 0):
            raise InvalidArgumentError(f"people_wait_s must be >= 0 s, got {self.people_wait_s!r}")
        if not self.overrun_tolerance >= 0 or not self.overrun_min_s >= 0:
            raise InvalidArgumentError(
                f"overrun_tolerance and overrun_min_s must be >= 0, got "
                f"{self.overrun_tolerance!r}, {self.overrun_min_s!r}"
            )
        bad = [t for t in self.triggers if not isinstance(t, Trigger)]
        if bad:
            raise InvalidArgumentError(
                f"triggers must be Trigger values, got {bad}; valid: {[t.value for t in Trigger]}"
            )

    def overrun(self, snapshot: LoopSnapshot) -> bool:
        """The task time is past the plan's by more than the tolerance."""
        over = snapshot.task_time_s - snapshot.planned_task_time_s
        return over > max(self.overrun_min_s, self.overrun_tolerance * snapshot.planned_task_time_s)

    def replan_on(self, trigger: Trigger, snapshot: LoopSnapshot) -> bool:
        return trigger in self.triggers and snapshot.replans < self.max_replans


@dataclass(frozen=True)
class OpenLoop:
    """Plan once, never re-plan (the static-objects baseline, and ``rollout --plan``)."""

    name: str = "open_loop"
    verify_before_approach: bool = False
    people_wait_s: float = 0.0
    triggers: frozenset[Trigger] = frozenset()
    planning: PlanningMode = PlanningMode.GAT
    retries: int = 0
    executor_dwell: bool = True

    def overrun(self, snapshot: LoopSnapshot) -> bool:
        del snapshot
        return False

    def replan_on(self, trigger: Trigger, snapshot: LoopSnapshot) -> bool:
        del trigger, snapshot
        return False
