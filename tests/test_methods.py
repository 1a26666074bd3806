"""Tests of planners.methods and planners.method_planning: what each E2 method decides and how
it plans."""

import numpy as np
import pytest

from gat_sim.errors import InvalidArgumentError, UnknownNameError
from gat_sim.rules import Rule
from gat_sim.tasks import Op, Subtask
from planners.gat import GATConfig
from planners.generators.base import Feedback
from planners.generators.nn import NNGenerator
from planners.logic import count_by_rule, sequence_for_order, verify
from planners.method_planning import (
    RULE_DWELL_S,
    category_of,
    feedback_plan,
    generator_plan,
    plan_problem,
    rule_based_sequence,
)
from planners.methods import METHOD_NAMES, METHODS, Method, method_policy
from planners.policies import LoopSnapshot, PlanningMode, Trigger
from planners.problem import PlanningProblem, SurfaceTask, TargetObject


def snap(task_s=100.0, planned_s=100.0, replans=0) -> LoopSnapshot:
    return LoopSnapshot(task_s, planned_s, 3600.0, ("chair_00/seat",), (), replans)


# --------------------------------------------------------------------------- the policies


def test_the_five_methods_are_table_ones_in_its_order():
    assert METHOD_NAMES == ("llm_stat", "llm_dyn", "embodiment", "rule_based", "gat")
    assert [METHODS[m].planning for m in METHOD_NAMES] == [
        PlanningMode.GENERATOR,
        PlanningMode.GENERATOR,
        PlanningMode.GENERATOR_FEEDBACK,
        PlanningMode.RULES,
        PlanningMode.GAT,
    ]


@pytest.mark.parametrize("name", ["llm_stat", "rule_based"])
def test_the_static_methods_never_replan_nor_look_first(name):
    m = method_policy(name)
    assert not any(m.replan_on(t, snap()) for t in Trigger)
    assert not m.overrun(snap(task_s=10_000.0, planned_s=100.0))
    assert not m.verify_before_approach and m.people_wait_s == 0.0


def test_llm_dyn_replans_on_observed_changes_only():
    m = method_policy("llm_dyn")
    for t in (Trigger.OBJECT_MOVED, Trigger.OBJECT_MISSING, Trigger.OBJECT_ADDED):
        assert m.replan_on(t, snap())
    assert m.replan_on(Trigger.PATH_BLOCKED, snap())
    assert not m.replan_on(Trigger.SWEEP_INFEASIBLE, snap())
    assert not m.replan_on(Trigger.TIME_OVERRUN, snap())
    assert not m.overrun(snap(task_s=10_000.0, planned_s=100.0))  # it never asks
    assert m.verify_before_approach


def test_embodiment_replans_on_execution_failures_and_overruns_with_retries():
    m = method_policy("embodiment")
    assert all(m.replan_on(t, snap()) for t in Trigger)
    assert m.overrun(snap(task_s=2110.0, planned_s=2000.0))
    assert not m.overrun(snap(task_s=2090.0, planned_s=2000.0))  # under 5 % of the plan
    assert m.retries > 0 and m.people_wait_s == 0.0


def test_gat_replans_on_everything_and_waits_for_people_up_to_its_limit():
    m = method_policy("gat")
    assert m.planning is PlanningMode.GAT and m.people_wait_s > 0 and m.verify_before_approach
    assert all(m.replan_on(t, snap()) for t in Trigger)
    assert not m.replan_on(Trigger.OBJECT_MOVED, snap(replans=m.max_replans))


def test_only_the_rule_based_method_keeps_its_own_dwell():
    assert [m for m in METHOD_NAMES if not METHODS[m].executor_dwell] == ["rule_based"]


def test_an_unknown_method_lists_the_five():
    with pytest.raises(UnknownNameError, match="llm_stat, llm_dyn, embodiment, rule_based, gat"):
        method_policy("llm_static")


def test_bad_methods_are_refused_with_the_value():
    with pytest.raises(InvalidArgumentError, match="retries must be an int >= 0, got -1"):
        Method("x", PlanningMode.GENERATOR, retries=-1)
    with pytest.raises(InvalidArgumentError, match="valid: \\['gat', 'generator'"):
        Method("x", "gat")  # type: ignore[arg-type]
    with pytest.raises(InvalidArgumentError, match="triggers must be Trigger"):
        Method("x", PlanningMode.GAT, triggers=frozenset({"object_moved"}))  # type: ignore[arg-type]


# --------------------------------------------------------------------------- the planning


def _problem(budget_s=None) -> PlanningProblem:
    """Robot at the origin; a table at 1 m, a chair at 4 m, a rack at 2 m, a chair at 6 m."""
    xs = {"table_00": 1.0, "chair_00": 4.0, "rack_00": 2.0, "chair_01": 6.0}
    parts = {"table": ["top"], "chair": ["seat", "back"], "rack": ["shelf_0"]}
    targets = tuple(
        TargetObject(
            oid,
            (x, 0.0, 0.0),
            tuple(SurfaceTask(f"{oid}/{p}", 30.0, 2.0) for p in parts[category_of(oid)]),
        )
        for oid, x in xs.items()
    )
    pos = np.array([0.0, *xs.values()])
    return PlanningProblem(targets, np.abs(pos[:, None] - pos[None, :]), time_budget_s=budget_s)


def test_rule_based_goes_by_category_then_nearest_with_the_table_dwell():
    p = _problem()
    seq = rule_based_sequence(p)
    navs = [s.target for s in seq if s.op is Op.NAVIGATE]
    # chairs first (the nearer, chair_00, first), then the table, then the rack.
    assert navs == ["chair_00", "chair_01", "table_00", "rack_00"]
    dwell = {s.target: s.dwell_s for s in seq if s.op is Op.DISINFECT}
    assert dwell["chair_00/seat"] == RULE_DWELL_S["chair"]
    assert dwell["table_00/top"] == RULE_DWELL_S["table"]
    # Well formed: the only rule it can break is the dose (a table shorter than the need).
    by_rule = count_by_rule(verify(seq, p))
    short = sum(1 for s in seq if s.op is Op.DISINFECT and s.dwell_s < 30.0)
    assert by_rule[Rule.DWELL_MEETS_DOSE.value] == short
    assert sum(by_rule.values()) == short


def test_rule_based_ignores_the_budget_and_never_drops_a_target():
    p = _problem(budget_s=1.0)
    res = plan_problem(PlanningMode.RULES, p, NNGenerator.pretrained())
    assert {s.target for s in res.sequence if s.op is Op.NAVIGATE} == set(p.target_ids)
    assert res.dropped == () and res.history == [] and res.generator_calls == 0


class _Scripted:
    """A generator that proposes the given sequences in turn and records its feedback."""

    name = "scripted"

    def __init__(self, *proposals):
        self.proposals = list(proposals)
        self.seen: list[Feedback] = []

    def propose(self, problem, feedback, rng):
        self.seen.append(feedback)
        return list(self.proposals[min(len(self.seen) - 1, len(self.proposals) - 1)])

    def learn(self, problem, target):
        return None


def _broken(p):
    """A valid plan with the lamp left on at the end and chair_01 forgotten."""
    seq = sequence_for_order(p, ["table_00", "rack_00", "chair_00"])
    return seq[:-1]


def test_the_generator_alone_is_executed_as_written():
    p = _problem()
    bad = _broken(p)
    gen = _Scripted(bad)
    res = generator_plan(p, gen, seed=3)
    assert res.sequence == bad  # not repaired
    assert res.generator_calls == 1 and res.history == []
    # It was shown S_0 (every target once), as GAT's first iteration is.
    shown = {s.target for s in gen.seen[0].best_sequence if s.op is Op.NAVIGATE}
    assert shown == set(p.target_ids)


def test_embodiment_feeds_the_errors_back_and_keeps_the_corrected_plan():
    p = _problem()
    good = sequence_for_order(p, list(p.target_ids))
    gen = _Scripted(_broken(p), good)
    res = feedback_plan(p, gen, retries=3, seed=0)
    assert res.sequence == good and res.generator_calls == 2
    fed = gen.seen[1]
    assert fed.iteration == 1 and list(fed.last_sequence) == _broken(p)
    rules = {v.rule for v in fed.last_violations}
    assert Rule.LAMP_OFF_AT_END.value in rules and Rule.EACH_SURFACE_ONCE.value in rules
    assert fed.gradients["logic"] == len(fed.last_violations)


def test_embodiment_without_a_fix_keeps_its_least_wrong_plan_unrepaired():
    p = _problem()
    worse = _broken(p)[:-3]  # also drops chair_00's surfaces
    gen = _Scripted(worse, _broken(p), worse)
    res = feedback_plan(p, gen, retries=2, seed=0)
    assert res.sequence == _broken(p) and res.generator_calls == 3
    with pytest.raises(InvalidArgumentError, match="retries must be an int >= 0"):
        feedback_plan(p, gen, retries=-1)


def test_embodiment_counts_a_planned_overrun_as_an_error():
    p = _problem(budget_s=60.0)  # 6 surfaces x 30 s dwell alone exceed it
    good = sequence_for_order(p, list(p.target_ids))
    gen = _Scripted(good)
    res = feedback_plan(p, gen, retries=2, seed=0)
    assert res.generator_calls == 3  # never within the budget: every retry used
    assert gen.seen[1].gradients["temporal"] > 0


@pytest.mark.slow
def test_the_dispatch_runs_gat_for_gat():
    p = _problem()
    res = plan_problem(PlanningMode.GAT, p, NNGenerator.pretrained(), GATConfig(k_max=1))
    assert 1 <= len(res.history) <= 2 and verify(res.sequence, p) == []


def test_a_category_is_the_id_without_its_number():
    assert category_of("hand_trainer_01") == "hand_trainer"
    assert category_of("chair_03") == "chair"
    assert category_of("walker") == "walker"
    assert Subtask(Op.UVC_ON).target is None
