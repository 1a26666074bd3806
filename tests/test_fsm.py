"""Tests of gat_sim.fsm: the execution state machine."""

import pytest

from gat_sim.errors import InvalidArgumentError
from gat_sim.fsm import TRANSITIONS, ExecEvent, ExecState, ExecutionFSM
from gat_sim.rules import Level, Rule
from gat_sim.tasks import Op, Subtask

NAV = Subtask(Op.NAVIGATE, target="chair_03")
ON, OFF = Subtask(Op.UVC_ON), Subtask(Op.UVC_OFF)
DIS = Subtask(Op.DISINFECT, target="chair_03/back")


def test_the_fsm_rejects_disinfect_before_navigate_with_a_recorded_violation():
    fsm = ExecutionFSM()
    assert fsm.submit(ON, 0)
    assert not fsm.submit(DIS, 1)
    assert fsm.state is ExecState.IDLE
    (v,) = fsm.violations
    assert (v.rule, v.level, v.step) == (Rule.NAVIGATE_BEFORE_DISINFECT, Level.LOGIC, 1)
    assert "chair_03" in v.message


def test_disinfect_at_another_object_or_with_the_lamp_off_is_rejected():
    fsm = ExecutionFSM()
    fsm.submit(Subtask(Op.NAVIGATE, target="table_01"), 0)
    fsm.fire(ExecEvent.ARRIVED)
    fsm.submit(ON, 1)
    assert not fsm.submit(DIS, 2)
    assert fsm.violations[-1].rule is Rule.NAVIGATE_BEFORE_DISINFECT
    fsm.submit(OFF, 3)
    fsm.submit(NAV, 4)
    fsm.fire(ExecEvent.ARRIVED)
    assert not fsm.submit(DIS, 5)
    assert fsm.violations[-1].rule is Rule.LAMP_ON_BEFORE_DISINFECT
    assert fsm.violations[-1].step == 5


def test_a_full_subtask_cycle_passes_through_the_expected_states():
    fsm = ExecutionFSM()
    fsm.submit(NAV, 0)
    assert fsm.state is ExecState.NAVIGATING
    fsm.fire(ExecEvent.ARRIVED)
    assert fsm.at_object == "chair_03"
    fsm.submit(ON, 1)
    assert fsm.lamp_on and fsm.state is ExecState.IDLE
    assert fsm.submit(DIS, 2)
    assert fsm.state is ExecState.POSITIONING
    fsm.fire(ExecEvent.POSITIONED)
    fsm.fire(ExecEvent.NEXT_VIEWPOINT)
    fsm.fire(ExecEvent.POSITIONED)
    fsm.fire(ExecEvent.DOSE_REACHED)
    fsm.submit(OFF, 3)
    assert fsm.finish() is ExecState.DONE
    assert fsm.violations == []
    states = [t.target for t in fsm.history]
    assert states == [
        ExecState.NAVIGATING,
        ExecState.IDLE,
        ExecState.IDLE,
        ExecState.POSITIONING,
        ExecState.IRRADIATING,
        ExecState.POSITIONING,
        ExecState.IRRADIATING,
        ExecState.IDLE,
        ExecState.IDLE,
        ExecState.DONE,
    ]


def test_a_bystander_pauses_and_execution_resumes_in_the_same_state():
    fsm = ExecutionFSM()
    fsm.submit(NAV, 0)
    fsm.fire(ExecEvent.ARRIVED)
    fsm.submit(ON, 1)
    fsm.submit(DIS, 2)
    fsm.fire(ExecEvent.POSITIONED)
    assert fsm.fire(ExecEvent.BYSTANDER_ENTERED) is ExecState.PAUSED_FOR_SAFETY
    assert fsm.fire(ExecEvent.BYSTANDER_CLEARED) is ExecState.IRRADIATING
    assert fsm.current == DIS


def test_failures_become_replanning_events_and_the_next_subtask_is_the_reaction():
    fsm = ExecutionFSM()
    fsm.submit(NAV, 0)
    assert fsm.fire(ExecEvent.PATH_BLOCKED) is ExecState.REPLANNING
    assert fsm.at_object is None
    assert fsm.submit(Subtask(Op.NAVIGATE, target="table_01"), 1)
    assert [t.event for t in fsm.history][-2:] == [ExecEvent.REPLANNED, ExecEvent.NAVIGATE]
    fsm.fire(ExecEvent.ARRIVED)
    fsm.submit(ON, 2)
    fsm.submit(Subtask(Op.DISINFECT, target="table_01/top"), 3)
    assert fsm.fire(ExecEvent.IK_FAILED) is ExecState.REPLANNING
    assert fsm.fire(ExecEvent.TIME_BUDGET_EXCEEDED) is ExecState.FAILED
    assert fsm.terminal


def test_one_subtask_at_a_time_and_invalid_events_are_refused_with_the_valid_ones():
    fsm = ExecutionFSM()
    fsm.submit(NAV, 0)
    with pytest.raises(InvalidArgumentError, match="one subtask at a time"):
        fsm.submit(ON, 1)
    with pytest.raises(InvalidArgumentError, match="arrived"):
        fsm.fire(ExecEvent.DOSE_REACHED)


def test_the_lamp_left_on_at_the_end_is_a_violation_and_every_state_can_fail():
    fsm = ExecutionFSM()
    fsm.submit(ON, 0)
    assert fsm.finish(time_s=12.0) is ExecState.DONE
    assert fsm.violations[-1].rule is Rule.LAMP_OFF_AT_END and not fsm.lamp_on
    assert fsm.violations[-1].time_s == 12.0
    for state in ExecState:
        if state not in (ExecState.DONE, ExecState.FAILED):
            assert TRANSITIONS[(state, ExecEvent.PHYSICS_ERROR)] is ExecState.FAILED
