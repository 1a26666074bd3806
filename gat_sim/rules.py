"""The rule vocabulary: the paper's levels and every rule id with its level, in one table.

One owner for the ids that violations are counted by, at plan time and at run time, so that the
two can be counted together (the paper's Fig. 5 counts errors per level: interaction, logic,
spatial, temporal; control is kept for physics failures):

- the planner's logic level (``planners.logic``) checks :data:`PLAN_RULES` on a task sequence;
- the execution FSM (:mod:`gat_sim.fsm`), the executor and the safety interlock
  (:mod:`gat_sim.safety`) record run-time violations;
- the environment records what the FSM cannot see (an action that does not decode, a DISINFECT
  that leaves its surface under Φ_target, ...).

A violation's level is always :data:`RULE_LEVELS` of its rule, never given apart from it.

==================================  ============  ==================================================
``known_target``                    logic         the target is not in the knowledge view / the
                                                  problem, or no longer in the room; not executed
``navigate_before_disinfect``       logic         DISINFECT of a surface of an object the robot is
                                                  not at
``lamp_on_before_disinfect``        logic         DISINFECT with the lamp off
``lamp_off_while_navigating``       logic         NAVIGATE with the lamp on (the interlock
                                                  switches it off)
``lamp_off_at_end``                 logic         the lamp is still on at the end
``each_surface_once``               logic         a surface disinfected twice (a DISINFECT of one
                                                  its own earlier DISINFECT brought to Φ_target),
                                                  or a requested one never
``visit_each_target_once``          logic         an object navigated to twice, or never (plan
                                                  time)
``perceive_before_disinfect_unknown`` logic       a surface of an unknown object disinfected
                                                  before PERCEIVE (plan time)
``lamp_off_near_bystander``         logic         the interlock switched the lamp off for a person
                                                  within the safety radius (run time; a safety
                                                  stop, counted apart, not in the RVC)
``subtask_form``                    interaction   the action does not decode to a well-formed
                                                  subtask; not executed (run time)
``target_reachable``                spatial       the path was blocked or no lamp pose reached the
                                                  surface (run time)
``dwell_meets_dose``                temporal      a dwell shorter than the dose needs (plan time),
                                                  a DISINFECT that ended below Φ_target (run time)
``time_budget``                     temporal      the time budget ran out (execution plus planning)
==================================  ============  ==================================================
"""

from __future__ import annotations

from enum import Enum

from gat_sim.errors import UnknownNameError

__all__ = [
    "INTERLOCK_STOP_RULES",
    "PLAN_RULES",
    "REPORTED_LEVELS",
    "RULE_LEVELS",
    "SAFETY_RULES",
    "Level",
    "Rule",
    "level_of",
]


class Level(str, Enum):
    """The paper's five levels (Sec. II-B); violations are counted per level (Fig. 5)."""

    INTERACTION = "interaction"
    LOGIC = "logic"
    SPATIAL = "spatial"
    TEMPORAL = "temporal"
    CONTROL = "control"


class Rule(str, Enum):
    """Every rule id (see the module docstring for what each means and where it is checked)."""

    KNOWN_TARGET = "known_target"
    NAVIGATE_BEFORE_DISINFECT = "navigate_before_disinfect"
    LAMP_ON_BEFORE_DISINFECT = "lamp_on_before_disinfect"
    LAMP_OFF_WHILE_NAVIGATING = "lamp_off_while_navigating"
    LAMP_OFF_AT_END = "lamp_off_at_end"
    EACH_SURFACE_ONCE = "each_surface_once"
    VISIT_EACH_TARGET_ONCE = "visit_each_target_once"
    PERCEIVE_BEFORE_DISINFECT_UNKNOWN = "perceive_before_disinfect_unknown"
    DWELL_MEETS_DOSE = "dwell_meets_dose"
    LAMP_OFF_NEAR_BYSTANDER = "lamp_off_near_bystander"
    SUBTASK_FORM = "subtask_form"
    TARGET_REACHABLE = "target_reachable"
    TIME_BUDGET = "time_budget"


#: Level of every rule id, keyed by the id string (as violations are recorded and serialized;
#: a ``str`` enum member hashes by its name, not its value, so the keys are the values).
RULE_LEVELS: dict[str, Level] = {
    Rule.KNOWN_TARGET.value: Level.LOGIC,
    Rule.NAVIGATE_BEFORE_DISINFECT.value: Level.LOGIC,
    Rule.LAMP_ON_BEFORE_DISINFECT.value: Level.LOGIC,
    Rule.LAMP_OFF_WHILE_NAVIGATING.value: Level.LOGIC,
    Rule.LAMP_OFF_AT_END.value: Level.LOGIC,
    Rule.EACH_SURFACE_ONCE.value: Level.LOGIC,
    Rule.VISIT_EACH_TARGET_ONCE.value: Level.LOGIC,
    Rule.PERCEIVE_BEFORE_DISINFECT_UNKNOWN.value: Level.LOGIC,
    Rule.LAMP_OFF_NEAR_BYSTANDER.value: Level.LOGIC,
    Rule.SUBTASK_FORM.value: Level.INTERACTION,
    Rule.TARGET_REACHABLE.value: Level.SPATIAL,
    Rule.DWELL_MEETS_DOSE.value: Level.TEMPORAL,
    Rule.TIME_BUDGET.value: Level.TEMPORAL,
}

#: The rules the planner's logic level verifies and repairs on a task sequence, in the order it
#: checks them.
PLAN_RULES: tuple[Rule, ...] = (
    Rule.KNOWN_TARGET,
    Rule.NAVIGATE_BEFORE_DISINFECT,
    Rule.LAMP_ON_BEFORE_DISINFECT,
    Rule.LAMP_OFF_WHILE_NAVIGATING,
    Rule.LAMP_OFF_AT_END,
    Rule.EACH_SURFACE_ONCE,
    Rule.VISIT_EACH_TARGET_ONCE,
    Rule.PERCEIVE_BEFORE_DISINFECT_UNKNOWN,
    Rule.DWELL_MEETS_DOSE,
)

#: The levels violations are reported under, in order (all five of the paper's Sec. II-B).
REPORTED_LEVELS: tuple[Level, ...] = (
    Level.INTERACTION,
    Level.LOGIC,
    Level.SPATIAL,
    Level.TEMPORAL,
    Level.CONTROL,
)

#: Lamp-safety rules: an episode with any of them broken is not a success (the paper's SR counts a
#: task done "autonomously" and safely; a plan that leaves the lamp on at the end or drives with it
#: on is unsafe).
SAFETY_RULES: frozenset[str] = frozenset(
    {
        Rule.LAMP_OFF_AT_END.value,
        Rule.LAMP_OFF_WHILE_NAVIGATING.value,
    }
)

#: Interlock stops: ``lamp_off_near_bystander`` is recorded whenever a person comes within the
#: safety radius while the plan has the lamp on, but the interlock has then already switched the
#: lamp off (nobody is exposed: ``lamp_exposure_s`` measures that) and no plan can know in advance
#: where people will walk. They are the episode's ``safety_stops``, counted apart from the rule
#: violations (not in the RVC, not a failure).
INTERLOCK_STOP_RULES: frozenset[str] = frozenset({Rule.LAMP_OFF_NEAR_BYSTANDER.value})


def level_of(rule: Rule | str) -> Level:
    """The level of ``rule`` (a :class:`Rule` or its id string).

    Raises:
        UnknownNameError: not a rule id; the message lists the valid ones.
    """
    try:
        return RULE_LEVELS[Rule(rule).value]
    except ValueError:
        raise UnknownNameError("rule", str(rule), [r.value for r in Rule]) from None
