"""Tests of planners.policies: when a method re-plans."""

import pytest

from gat_sim.errors import InvalidArgumentError
from planners.policies import LoopSnapshot, OpenLoop, ReplanOnEvents, Trigger


def snap(task_s=100.0, planned_s=100.0, replans=0) -> LoopSnapshot:
    return LoopSnapshot(task_s, planned_s, 3600.0, ("chair_00/seat",), (), replans)


def test_the_closed_loop_replans_on_its_triggers_up_to_its_limit():
    policy = ReplanOnEvents(triggers=frozenset({Trigger.OBJECT_MISSING}), max_replans=2)
    assert policy.replan_on(Trigger.OBJECT_MISSING, snap())
    assert not policy.replan_on(Trigger.PATH_BLOCKED, snap())
    assert not policy.replan_on(Trigger.OBJECT_MISSING, snap(replans=2))
    assert all(ReplanOnEvents().replan_on(t, snap()) for t in Trigger)


def test_an_overrun_needs_both_the_relative_and_the_absolute_margin():
    policy = ReplanOnEvents(overrun_tolerance=0.05, overrun_min_s=60.0)
    assert not policy.overrun(snap(task_s=1050.0, planned_s=1000.0))  # 50 s: under 60 s
    assert not policy.overrun(snap(task_s=2090.0, planned_s=2000.0))  # 90 s: under 5 % (100 s)
    assert policy.overrun(snap(task_s=2110.0, planned_s=2000.0))


def test_the_open_loop_never_replans_and_does_not_look_at_people():
    assert not any(OpenLoop().replan_on(t, snap()) for t in Trigger)
    assert OpenLoop().people_wait_s == 0.0 and not OpenLoop().verify_before_approach


def test_bad_policies_are_refused_with_the_value():
    with pytest.raises(InvalidArgumentError, match="max_replans must be an int >= 0, got -1"):
        ReplanOnEvents(max_replans=-1)
    with pytest.raises(InvalidArgumentError, match="people_wait_s"):
        ReplanOnEvents(people_wait_s=float("nan"))
    with pytest.raises(InvalidArgumentError, match="valid:"):
        ReplanOnEvents(triggers=frozenset({"object_moved"}))  # type: ignore[arg-type]
