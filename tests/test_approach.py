"""Tests of gat_sim.approach's travel times: the duration of the drive the executor makes."""

import math

import numpy as np
import pytest

from gat_sim.approach import leg_time_s
from gat_sim.robot import base_limits_of
from gat_sim.trajectory import BaseLimits


def test_a_straight_leg_takes_the_jerk_limited_rest_to_rest_time():
    lim = base_limits_of()
    length_m = 2.0
    # Time-optimal rest to rest that reaches the speed limit: L/v + v/a + a/j.
    expected = (
        length_m / lim.max_speed_m_s
        + lim.max_speed_m_s / lim.max_accel_m_s2
        + lim.max_accel_m_s2 / lim.max_jerk_m_s3
    )
    assert length_m / lim.max_speed_m_s < expected  # the phases G / speed left out
    assert leg_time_s(np.array([[0.0, 0.0], [length_m, 0.0]]), 0.0, 0.0) == pytest.approx(
        expected, rel=1e-9
    )


def test_a_turn_on_the_spot_takes_the_yaw_profiles_time_and_a_long_leg_hides_it():
    lim = base_limits_of()
    turn = math.pi / 2
    expected = (
        turn / lim.max_yaw_rate_rad_s
        + lim.max_yaw_rate_rad_s / lim.max_yaw_accel_rad_s2
        + lim.max_yaw_accel_rad_s2 / lim.max_yaw_jerk_rad_s3
    )
    spot = np.array([[1.0, 1.0], [1.0, 1.0]])
    assert leg_time_s(spot, 0.0, turn) == pytest.approx(expected, rel=1e-9)
    line = np.array([[0.0, 0.0], [2.0, 0.0]])
    assert leg_time_s(line, 0.0, turn) == pytest.approx(leg_time_s(line, 0.0, 0.0), rel=1e-9)


def test_a_leg_takes_as_long_both_ways_and_slower_limits_take_longer():
    path = np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 1.5], [3.0, 2.5]])
    there = leg_time_s(path, 0.3, -2.0)
    assert leg_time_s(path[::-1], -2.0, 0.3) == pytest.approx(there, rel=1e-9)
    slow = BaseLimits(max_speed_m_s=0.25)
    assert leg_time_s(path, 0.3, -2.0, slow) > there
