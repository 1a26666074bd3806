"""Tests of gat_sim.safety: the bystander and motion interlock."""

import math

import numpy as np
import pytest

from gat_sim.fsm import ExecutionFSM, Rule
from gat_sim.safety import (
    DEFAULT_SAFETY_RADIUS_M,
    ExposureMeter,
    InterlockDecision,
    SafetyConfig,
    SafetyInterlock,
    exposure_limited_radius_m,
    reaction_time_s,
    time_to_limit_s,
)


def test_the_interlock_turns_the_lamp_off_when_a_bystander_enters_the_radius():
    fsm = ExecutionFSM(step=4)
    lock = SafetyInterlock(SafetyConfig(radius_m=2.0, hysteresis_m=0.1))
    far = lock.update((0, 0), np.array([[3.0, 0.0]]), plan_lamp_on=True, base_speed_m_s=0, fsm=fsm)
    assert far.lamp_allowed and not far.pause and far.nearest_m == pytest.approx(3.0)
    near = lock.update((0, 0), np.array([[1.9, 0.0]]), plan_lamp_on=True, base_speed_m_s=0, fsm=fsm)
    assert not near.lamp_allowed and near.pause and near.entered
    (v,) = fsm.violations
    assert v.rule is Rule.LAMP_OFF_NEAR_BYSTANDER and v.step == 4
    # Inside the hysteresis band the lamp stays off; no second violation for the same intrusion.
    band = lock.update(
        (0, 0), np.array([[2.05, 0.0]]), plan_lamp_on=True, base_speed_m_s=0, fsm=fsm
    )
    assert not band.lamp_allowed and len(fsm.violations) == 1
    gone = lock.update((0, 0), np.array([[2.2, 0.0]]), plan_lamp_on=True, base_speed_m_s=0, fsm=fsm)
    assert gone.lamp_allowed and gone.cleared and not gone.pause


def test_no_violation_when_the_plan_had_the_lamp_off_but_execution_still_pauses():
    fsm = ExecutionFSM()
    lock = SafetyInterlock()
    d = lock.update(
        (0, 0), np.array([[0.5, 0.5], [9, 9]]), plan_lamp_on=False, base_speed_m_s=0, fsm=fsm
    )
    assert d.pause and not d.lamp_allowed and fsm.violations == []


def test_the_lamp_is_off_while_the_base_moves_unless_allowed():
    fsm = ExecutionFSM(step=2)
    lock = SafetyInterlock()
    none = np.zeros((0, 2))
    for _ in range(3):
        d = lock.update((0, 0), none, plan_lamp_on=True, base_speed_m_s=0.3, fsm=fsm)
        assert not d.lamp_allowed and not d.pause
    assert [v.rule for v in fsm.violations] == [Rule.LAMP_OFF_WHILE_NAVIGATING]
    allowed = SafetyInterlock(SafetyConfig(allow_lamp_while_moving=True))
    assert allowed.update((0, 0), none, plan_lamp_on=True, base_speed_m_s=0.3).lamp_allowed


def test_the_default_radius_keeps_on_axis_exposure_below_the_limit_for_over_100_s():
    assert DEFAULT_SAFETY_RADIUS_M == 2.0
    # 11.2 mW/cm² at 0.1 m -> 0.028 mW/cm² at 2 m -> 3 mJ/cm² in 107 s.
    assert time_to_limit_s(2.0) == pytest.approx(3.0 / 0.028)
    assert exposure_limited_radius_m(time_to_limit_s(2.0)) == pytest.approx(2.0)
    assert exposure_limited_radius_m(8 * 3600) == pytest.approx(0.1 * math.sqrt(11.2 * 28800 / 3))


def test_the_reaction_time_is_one_control_step():
    assert reaction_time_s(0.05) == pytest.approx(0.05)
    with pytest.raises(Exception, match="control_dt_s"):
        reaction_time_s(0.0)


def test_the_exposure_meter_allows_the_reaction_time_and_counts_every_lit_second_after_it():
    meter = ExposureMeter(radius_m=2.0, reaction_s=0.05)
    meter.update(0.05, lamp_was_on=True, nearest_m=3.0)  # nobody inside
    meter.update(0.05, lamp_was_on=True, nearest_m=1.5)  # entered during the step: reaction
    assert meter.exposure_s == 0.0
    meter.update(0.05, lamp_was_on=True, nearest_m=1.4)  # still lit a step later: exposure
    meter.update(0.05, lamp_was_on=True, nearest_m=1.3)
    assert meter.exposure_s == pytest.approx(0.10)
    meter.update(0.05, lamp_was_on=False, nearest_m=1.3)  # off: the intrusion's run ends
    meter.update(0.05, lamp_was_on=True, nearest_m=1.3)  # lit again: a new reaction allowance
    assert meter.exposure_s == pytest.approx(0.10)
    with pytest.raises(Exception, match="radius_m"):
        ExposureMeter(radius_m=0.0, reaction_s=0.05)


class _BrokenInterlock(SafetyInterlock):
    """An interlock that never switches the lamp off (to show the meter does not trust it)."""

    def update(self, lamp_xy, bystanders_xy, *, plan_lamp_on, base_speed_m_s, fsm=None):
        d = super().update(
            lamp_xy, bystanders_xy, plan_lamp_on=plan_lamp_on, base_speed_m_s=0.0, fsm=None
        )
        return InterlockDecision(True, False, d.nearest_m, False, False)


@pytest.mark.slow
def test_lamp_exposure_is_zero_with_the_interlock_and_positive_without_it():
    import dataclasses

    from gat_sim.bystanders import Bystander
    from gat_sim.executor import Executor, ExecutorConfig
    from gat_sim.scene import sample_scene
    from gat_sim.tasks import Op, Subtask

    scene = sample_scene(0, n_objects=12, n_bystanders=0)
    walker = Bystander("person_0", ((5.5, 2.1), (9.5, 2.1)), 1.0, 0.0)
    crowded = dataclasses.replace(scene, bystanders=(walker,))
    plan = [
        Subtask(Op.NAVIGATE, target="chair_00"),
        Subtask(Op.UVC_ON),
        Subtask(Op.DISINFECT, target="chair_00/back"),
        Subtask(Op.UVC_OFF),
    ]
    exposures = []
    for broken in (False, True):
        ex = Executor(crowded, ExecutorConfig(), surfaces_tracked=("chair_00/back",))
        if broken:
            ex.control.interlock = _BrokenInterlock(ex.config.safety)
        ex.run(plan)
        exposures.append(ex.control.exposure.exposure_s)
    assert exposures[0] == 0.0
    assert exposures[1] > 1.0
