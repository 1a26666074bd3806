"""The five E2 methods as closed-loop policies: when each re-plans, and how it plans.

Every method runs through the one agent (``experiments.closed_loop.run_closed_loop``) on the
same world, generator and seeds; a method is only this plain data (Table I of the paper,
Sec. III-C):

==============  ===========================  ======================  =======================
method          how it plans (:class:`        re-plans on             verifies a target
                PlanningMode`)                                       before driving to it
==============  ===========================  ======================  =======================
``llm_stat``    the generator once, on the   never                   no
                prior map (no AM)
``llm_dyn``     the generator alone (no AM)  observed changes:       yes
                                             moved, missing, added
                                             objects, blocked paths
``embodiment``  the generator, its logic     every event, execution  yes
                and budget errors fed back,  failures and overruns
                retried (no AM repair)       included
``rule_based``  fixed rules: category order, never                   no
                nearest first, fixed dwell
                table
``gat``         GAT (generator + AM)         every event             yes, and waits for
                                                                     tracked people
==============  ===========================  ======================  =======================

``llm_*`` and ``embodiment`` use the suite's generator (``--generator nn|llm``); without the AM
their plans can break rules, which the env counts by level. The planning itself is in
:mod:`planners.method_planning`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from gat_sim.errors import InvalidArgumentError, UnknownNameError
from planners.policies import ALL_TRIGGERS, LoopSnapshot, PlanningMode, ReplanOnEvents, Trigger

__all__ = [
    "FEEDBACK_RETRIES",
    "METHODS",
    "METHOD_NAMES",
    "Method",
    "method_policy",
]


#: Retries of the embodiment baseline's feedback loop: the generator is called at most
#: 1 + FEEDBACK_RETRIES times per plan (the embodied assistant of [22] re-prompts on failure a
#: few times; 3 is our choice, stated).
FEEDBACK_RETRIES = 3

#: The events a dynamic-environment method reacts to (what it can observe change in the room).
CHANGE_TRIGGERS: frozenset[Trigger] = frozenset(
    {Trigger.OBJECT_MOVED, Trigger.OBJECT_MISSING, Trigger.OBJECT_ADDED, Trigger.PATH_BLOCKED}
)

_REPLAN_DEFAULTS = ReplanOnEvents()


@dataclass(frozen=True)
class Method:
    """An E2 method: a :class:`planners.policies.Policy` that also says how it plans.

    Attributes:
        name: The method's name (a key of :data:`METHODS`).
        planning: How it plans (:class:`PlanningMode`).
        triggers: Events that make it re-plan (empty: never).
        verify_before_approach: PERCEIVE each target before the NAVIGATE to it.
        people_wait_s: Longest wait before a DISINFECT for a tracked person [s] (0: none).
        max_replans: Most re-plans per episode.
        retries: Feedback retries per plan (``GENERATOR_FEEDBACK`` only).
        executor_dwell: The executor doses each DISINFECT by the dwell of the sweep it runs
            (True); False keeps the plan's dwell (the rule-based table), under-dosing where the
            table is short.
        overrun_tolerance, overrun_min_s: When TIME_OVERRUN fires (as
            :class:`planners.policies.ReplanOnEvents`, whose defaults these are).
    """

    name: str
    planning: PlanningMode
    triggers: frozenset[Trigger] = frozenset()
    verify_before_approach: bool = False
    people_wait_s: float = 0.0
    max_replans: int = _REPLAN_DEFAULTS.max_replans
    retries: int = 0
    executor_dwell: bool = True
    overrun_tolerance: float = _REPLAN_DEFAULTS.overrun_tolerance
    overrun_min_s: float = _REPLAN_DEFAULTS.overrun_min_s
    description: str = field(default="", compare=False)

    def __post_init__(self) -> None:
        if not isinstance(self.planning, PlanningMode):
            raise InvalidArgumentError(
                f"planning must be a PlanningMode, got {self.planning!r}; valid: "
                f"{[m.value for m in PlanningMode]}"
            )
        bad = [t for t in self.triggers if not isinstance(t, Trigger)]
        if bad:
            raise InvalidArgumentError(
                f"triggers must be Trigger values, got {bad}; valid: {[t.value for t in Trigger]}"
            )
        for name in ("max_replans", "retries"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 0:
                raise InvalidArgumentError(f"{name} must be an int >= 0, got {v!r}")
        if not (math.isfinite(self.people_wait_s) and self.people_wait_s >= 0):
            raise InvalidArgumentError(f"people_wait_s must be >= 0 s, got {self.people_wait_s!r}")

    def overrun(self, snapshot: LoopSnapshot) -> bool:
        """The task time is past the plan's by more than the tolerance (only a method that
        re-plans on TIME_OVERRUN asks)."""
        if Trigger.TIME_OVERRUN not in self.triggers:
            return False
        over = snapshot.task_time_s - snapshot.planned_task_time_s
        return over > max(self.overrun_min_s, self.overrun_tolerance * snapshot.planned_task_time_s)

    def replan_on(self, trigger: Trigger, snapshot: LoopSnapshot) -> bool:
        return trigger in self.triggers and snapshot.replans < self.max_replans


#: The five methods, in Table I's order.
METHODS: dict[str, Method] = {
    m.name: m
    for m in (
        Method(
            "llm_stat",
            PlanningMode.GENERATOR,
            description="the generator plans once on the prior map (static objects), no AM",
        ),
        Method(
            "llm_dyn",
            PlanningMode.GENERATOR,
            triggers=CHANGE_TRIGGERS,
            verify_before_approach=True,
            description="the generator plans and re-plans on observed changes, no AM",
        ),
        Method(
            "embodiment",
            PlanningMode.GENERATOR_FEEDBACK,
            triggers=ALL_TRIGGERS,
            verify_before_approach=True,
            retries=FEEDBACK_RETRIES,
            description="the generator with multi-level execution feedback and retries, no AM",
        ),
        Method(
            "rule_based",
            PlanningMode.RULES,
            executor_dwell=False,
            description="fixed category order, nearest first, fixed dwell table, no re-planning",
        ),
        Method(
            "gat",
            PlanningMode.GAT,
            triggers=ALL_TRIGGERS,
            verify_before_approach=True,
            people_wait_s=_REPLAN_DEFAULTS.people_wait_s,
            description="GAT with the closed loop",
        ),
    )
}
#: Method names in Table I's order.
METHOD_NAMES: tuple[str, ...] = tuple(METHODS)


def method_policy(name: str) -> Method:
    """The method called ``name``.

    Raises:
        UnknownNameError: no such method; the message lists :data:`METHOD_NAMES`.
    """
    try:
        return METHODS[name]
    except KeyError:
        raise UnknownNameError("method", name, list(METHOD_NAMES)) from None
