import numpy as np
import pytest

from gat_sim.rules import Rule
from gat_sim.tasks import Op, Subtask
from planners.analytical_model import AnalyticalModel
from planners.generators.train import random_problem
from planners.logic import verify
from planners.problem import PlanningProblem, ProblemKind


def test_the_am_repairs_and_shortens_a_bad_candidate_and_reports_its_violations():
    p = random_problem(np.random.default_rng(3), ProblemKind.DISINFECTION, n_targets=8)
    am = AnalyticalModel(p)
    bad = [Subtask(Op.DISINFECT, target=p.targets[0].surfaces[0].surface_id), Subtask(Op.UVC_ON)]
    res = am.evaluate(bad, seed=0)
    assert verify(res.sequence, p) == []
    assert res.logic_by_rule[Rule.NAVIGATE_BEFORE_DISINFECT.value] == 1
    assert res.logic_by_rule[Rule.LAMP_ON_BEFORE_DISINFECT.value] == 1
    assert res.logic_by_rule[Rule.LAMP_OFF_AT_END.value] == 1
    assert res.logic_gradient == len(res.violations) >= 3
    assert res.path_length_m <= am.l_approx + 1e-9
    assert res.path_length_m <= res.candidate_length_m + 1e-9
    assert res.temporal_gradient_s == 0.0 and res.dropped == ()


def test_the_am_keeps_its_best_sequence_across_calls():
    p = PlanningProblem.patrol(np.random.default_rng(0).uniform(0, 10, (20, 2)))
    am = AnalyticalModel(p)
    first = am.evaluate([], seed=0).path_length_m
    lengths = [am.evaluate([], seed=k).path_length_m for k in range(1, 4)]
    assert all(b <= a + 1e-9 for a, b in zip([first, *lengths], lengths, strict=False))
    assert am.best_length_m == pytest.approx(lengths[-1])


def test_the_am_drops_targets_over_budget_and_moves_to_the_reduced_problem():
    p = random_problem(
        np.random.default_rng(5), ProblemKind.DISINFECTION, n_targets=6, time_budget_s=120.0
    )
    am = AnalyticalModel(p)
    res = am.evaluate([], seed=0)
    assert res.temporal_gradient_s > 0
    assert res.dropped and res.time.total_s <= 120.0
    assert am.problem is res.problem and res.problem.n_targets == p.n_targets - len(res.dropped)
    assert verify(res.sequence, res.problem) == []
