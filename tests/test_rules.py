"""Tests of gat_sim.rules: every runtime rule has a level; shared ids are the planner's."""

from gat_sim.fsm import Level, Rule
from gat_sim.rules import RULE_LEVELS, SAFETY_RULES, EpisodeRule


def test_every_fsm_and_env_rule_has_a_level():
    for r in (*Rule, *EpisodeRule):
        assert isinstance(RULE_LEVELS[r.value], Level)


def test_the_fsm_levels_agree_with_the_table():
    assert RULE_LEVELS["navigate_before_disinfect"] is Level.LOGIC
    assert RULE_LEVELS["lamp_on_before_disinfect"] is Level.LOGIC
    assert RULE_LEVELS["time_budget"] is Level.TEMPORAL
    assert RULE_LEVELS["subtask_form"] is Level.INTERACTION
    assert RULE_LEVELS["target_reachable"] is Level.SPATIAL


def test_ids_shared_with_the_planners_logic_level_are_its_strings():
    # planners.logic.RuleName (branch gat) uses these ids; envs must not import planners.
    shared = {
        "navigate_before_disinfect",
        "lamp_on_before_disinfect",
        "lamp_off_at_end",
        "lamp_off_while_navigating",
        "known_target",
        "each_surface_once",
        "dwell_meets_dose",
    }
    assert shared <= set(RULE_LEVELS)
    # The env adds only rules the FSM does not have.
    assert not {r.value for r in EpisodeRule} & {r.value for r in Rule}


def test_safety_rules_are_the_plan_faults_of_the_lamp():
    # The interlock's forced switch-off near a person is recorded but is no plan fault.
    assert {"lamp_off_at_end", "lamp_off_while_navigating"} == SAFETY_RULES
    assert RULE_LEVELS["lamp_off_near_bystander"] is not None
