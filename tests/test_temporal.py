import pytest

from gat_sim.tasks import Op
from planners.logic import object_order, repair, verify
from planners.problem import PlanningProblem, SurfaceTask, TargetObject
from planners.temporal import TemporalConfig, enforce_time_budget, sequence_time, usage_posterior


def _obj(oid, x, history, dwell=30.0, known=True):
    return TargetObject(
        oid,
        (x, 0.0, 0.0),
        (SurfaceTask(f"{oid}/seat", dwell, 5.0),),
        known=known,
        usage_history=history,
    )


def _problem(budget=None):
    objs = [
        _obj("often", 1.0, (5, 6, 4)),
        _obj("rare", 2.0, (0, 0, 1)),
        _obj("never", 3.0, (0, 0, 0)),
        _obj("new", 4.0, (), known=False),
    ]
    return PlanningProblem.euclidean(
        objs,
        base_speed_m_per_s=0.5,
        perception_time_s=5.0,
        lamp_switch_time_s=1.0,
        time_budget_s=budget,
    )


def _identity_replan(calls):
    def replan(seq, problem, i):
        calls.append((problem.target_ids, i))
        return list(seq)

    return replan


def test_total_time_is_travel_plus_arm_plus_dwell_plus_perception_plus_lamp():
    p = _problem()
    seq = repair([], p)
    t = sequence_time(seq, p)
    assert t.path_length_m == pytest.approx(4.0)
    assert t.travel_s == pytest.approx(8.0)
    assert t.arm_s == pytest.approx(20.0)
    assert t.dwell_s == pytest.approx(120.0)
    assert t.perception_s == pytest.approx(5.0)
    assert t.lamp_s == pytest.approx(8.0)
    assert t.total_s == pytest.approx(161.0)


def test_a_sequence_within_budget_is_returned_unchanged_without_penalty():
    p = _problem(budget=200.0)
    seq = repair([], p)
    calls = []
    res = enforce_time_budget(seq, p, _identity_replan(calls))
    assert res.sequence == seq and res.gradient_s == 0.0 and res.dropped == () and calls == []


def test_over_budget_replans_first_then_drops_the_least_used_objects_in_order():
    p = _problem(budget=100.0)
    seq = repair([], p)
    calls = []
    res = enforce_time_budget(
        seq, p, _identity_replan(calls), TemporalConfig(max_spatial_replans=2)
    )
    assert res.gradient_s == pytest.approx(61.0)
    # two re-plans of all four targets, then one after each drop
    assert calls[:2] == [(p.target_ids, 0), (p.target_ids, 1)]
    # P(use tomorrow): "never" (0 uses in 3 days) 0.20 < "rare" (1 use in 3 days) 0.36 < "new"
    # (no history: the prior alone) 0.50 < "often"; two drops are enough.
    assert [d.object_id for d in res.dropped] == ["never", "rare"]
    assert res.feasible and res.time.total_s <= 100.0
    assert verify(res.sequence, res.problem) == []
    assert object_order(res.sequence, res.problem) == ["often", "new"]
    assert "least likely used" in res.dropped[0].reason


def test_the_posterior_predictive_ranks_usage():
    cfg = TemporalConfig()
    p_often, rate_often = usage_posterior(_obj("a", 0, (5, 6, 4)), cfg)
    p_never, rate_never = usage_posterior(_obj("b", 0, (0, 0, 0)), cfg)
    assert rate_often == pytest.approx(16 / 4) and rate_never == pytest.approx(1 / 4)
    assert p_never == pytest.approx(1 - (4 / 5) ** 1)
    assert p_often > p_never


def test_equal_histories_drop_the_target_that_saves_most_time():
    objs = [_obj("short", 1.0, (1,), dwell=10.0), _obj("long", 2.0, (1,), dwell=50.0)]
    p = PlanningProblem.euclidean(objs, time_budget_s=50.0)
    res = enforce_time_budget(
        repair([], p), p, _identity_replan([]), TemporalConfig(max_spatial_replans=0)
    )
    assert [d.object_id for d in res.dropped] == ["long"]
    assert [s.target for s in res.sequence if s.op is Op.DISINFECT] == ["short/seat"]


def test_travel_is_the_problems_leg_times_when_it_has_them():
    import dataclasses

    import numpy as np

    p = _problem()
    n = p.n_targets + 1
    # Legs of 3 s between neighbours: a drive of 4 legs (start -> 1 -> 2 -> 3 -> 4) is 12 s.
    idx = np.arange(n)
    travel = 3.0 * np.abs(idx[:, None] - idx[None, :])
    timed = dataclasses.replace(p, travel_time_s=travel)
    seq = repair([], timed)
    t = sequence_time(seq, timed)
    assert t.path_length_m == pytest.approx(4.0)
    assert t.travel_s == pytest.approx(12.0)
    assert t.total_s == pytest.approx(sequence_time(seq, p).total_s - 8.0 + 12.0)
