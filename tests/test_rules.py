"""Tests of gat_sim.rules: the one rule vocabulary, its levels, and its users agree with it."""

import pytest

from gat_sim.errors import UnknownNameError
from gat_sim.rules import PLAN_RULES, RULE_LEVELS, SAFETY_RULES, Level, Rule, level_of
from planners.logic import RULES as LOGIC_RULES


def test_every_rule_has_exactly_one_level():
    assert set(RULE_LEVELS) == {r.value for r in Rule}
    for r in Rule:
        assert isinstance(level_of(r), Level)
        assert level_of(r.value) is level_of(r)


def test_the_levels_are_the_papers():
    assert level_of(Rule.NAVIGATE_BEFORE_DISINFECT) is Level.LOGIC
    assert level_of(Rule.LAMP_ON_BEFORE_DISINFECT) is Level.LOGIC
    assert level_of(Rule.TIME_BUDGET) is Level.TEMPORAL
    assert level_of(Rule.DWELL_MEETS_DOSE) is Level.TEMPORAL
    assert level_of(Rule.SUBTASK_FORM) is Level.INTERACTION
    assert level_of(Rule.TARGET_REACHABLE) is Level.SPATIAL


def test_an_unknown_rule_id_is_an_error_listing_the_valid_ones():
    with pytest.raises(UnknownNameError, match=r"unknown rule 'be_nice'; valid: .*known_target"):
        level_of("be_nice")


def test_the_planners_logic_level_checks_the_plan_rules_in_their_order():
    assert [r.name for r in LOGIC_RULES] == list(PLAN_RULES)


def test_safety_rules_are_the_plan_faults_of_the_lamp():
    # The interlock's forced switch-off near a person is recorded but is no plan fault.
    assert {"lamp_off_at_end", "lamp_off_while_navigating"} == SAFETY_RULES
    assert Rule.LAMP_OFF_NEAR_BYSTANDER.value not in SAFETY_RULES
