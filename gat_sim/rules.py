"""Runtime rule ids and their levels: every violation an episode can record, in one table.

Execution records violations in two places: the execution FSM and its safety interlock
(:class:`gat_sim.fsm.Rule`: the paper's logic constraints checked when a subtask is submitted, and
the lamp interlock), and the environment, which checks what the FSM cannot see (an action naming
a target that does not exist, a DISINFECT that leaves its surface under Φ_target, ...):
:class:`EpisodeRule`. :data:`RULE_LEVELS` maps every id of both to the level it is counted under
(the paper's Fig. 5 counts errors per level: interaction, logic, spatial, temporal; control is
kept for physics failures).

Ids shared with the planner's logic level (``planners.logic.RuleName``) are the same strings, so
that plan-time and run-time violations can be counted together: ``navigate_before_disinfect``,
``lamp_on_before_disinfect``, ``lamp_off_while_navigating``, ``lamp_off_at_end``,
``known_target``, ``each_surface_once``, ``dwell_meets_dose``. ``known_target`` is the FSM's
rule; the environment records it too, for targets that are not in the knowledge view or were
removed from the room (it checks before the executor sees the subtask).

Env-side rules (:class:`EpisodeRule`):

==========================  ============  =============================================================
``subtask_form``            interaction   the action does not decode to a well-formed subtask (e.g. a
                                          DISINFECT of an object id, a PERCEIVE with no target); the
                                          subtask is not executed
``known_target``            logic         (the FSM's id) the target is not in the knowledge view, or
                                          does not exist in the true scene (removed since the
                                          prior); not executed
``each_surface_once``       logic         DISINFECT of a surface that was already disinfected
                                          (surfaces whose dose is tracked)
``dwell_meets_dose``        temporal      a DISINFECT ended with its surface below Φ_target
``target_reachable``        spatial       the path was blocked or no lamp pose reached the surface
                                          (the FSM's PATH_BLOCKED / IK_FAILED events)
``time_budget``             temporal      the time budget ran out (execution plus planning time);
                                          the FSM's id, recorded by the env, which owns the budget
==========================  ============  =============================================================
"""

from __future__ import annotations

from enum import Enum

from gat_sim.fsm import Level, Rule

__all__ = [
    "REPORTED_LEVELS",
    "RULE_LEVELS",
    "SAFETY_RULES",
    "EpisodeRule",
    "Level",
    "Rule",
]


class EpisodeRule(str, Enum):
    """Rules the environment checks on top of the FSM's (see the module docstring)."""

    SUBTASK_FORM = "subtask_form"
    EACH_SURFACE_ONCE = "each_surface_once"
    DWELL_MEETS_DOSE = "dwell_meets_dose"
    TARGET_REACHABLE = "target_reachable"


#: Level of every runtime rule id (FSM, interlock and env rules).
RULE_LEVELS: dict[str, Level] = {
    Rule.NAVIGATE_BEFORE_DISINFECT.value: Level.LOGIC,
    Rule.LAMP_ON_BEFORE_DISINFECT.value: Level.LOGIC,
    Rule.LAMP_OFF_AT_END.value: Level.LOGIC,
    Rule.LAMP_OFF_NEAR_BYSTANDER.value: Level.LOGIC,
    Rule.LAMP_OFF_WHILE_NAVIGATING.value: Level.LOGIC,
    Rule.TIME_BUDGET.value: Level.TEMPORAL,
    Rule.KNOWN_TARGET.value: Level.LOGIC,
    EpisodeRule.SUBTASK_FORM.value: Level.INTERACTION,
    EpisodeRule.EACH_SURFACE_ONCE.value: Level.LOGIC,
    EpisodeRule.DWELL_MEETS_DOSE.value: Level.TEMPORAL,
    EpisodeRule.TARGET_REACHABLE.value: Level.SPATIAL,
}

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
#: on is unsafe). ``lamp_off_near_bystander`` is not among them: it is recorded (and counted in
#: the RVC) whenever a person comes within the safety radius while the plan has the lamp on, but
#: the interlock has then already switched the lamp off, so nobody was exposed, and no plan can
#: know in advance where people will walk. Counting it as a failure would make every episode with
#: bystanders fail whatever the planner does.
SAFETY_RULES: frozenset[str] = frozenset(
    {
        Rule.LAMP_OFF_AT_END.value,
        Rule.LAMP_OFF_WHILE_NAVIGATING.value,
    }
)
