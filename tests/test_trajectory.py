"""Tests of gat_sim.trajectory: ruckig base and joint trajectories within their limits."""

import math

import numpy as np
import pytest

from gat_sim.errors import InvalidArgumentError
from gat_sim.trajectory import (
    BaseLimits,
    JointLimits,
    base_trajectory,
    hold,
    joint_trajectory,
    linear_move,
)

LIMITS = BaseLimits(0.6, 0.4, 0.8, 1.0, 1.2, 2.5)
ARM = JointLimits(
    (0.2, 1.0, 1.5), (0.4, 2.0, 3.0), (1.0, 6.0, 8.0), (0.0, -1.6, -2.0), (0.8, 1.6, 2.0)
)
TOL = 1e-6


def derivatives(traj, n=4001):
    t = np.linspace(0.0, traj.duration_s, n)
    p, v, a = traj.sample_many(t)
    jerk = np.diff(a, axis=0) / np.diff(t)[:, None]
    return t, p, v, a, jerk


def test_base_trajectory_follows_the_polyline_and_ends_at_rest_at_the_goal():
    pts = np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 1.5]])
    traj = base_trajectory(pts, 0.0, 3.0, LIMITS)
    assert traj.segment_count == 2
    assert np.allclose(traj.final, [2.0, 1.5, 3.0])
    _, p, _, _, _ = derivatives(traj)
    # Every sample lies on one of the two straight pieces.
    on_first = (np.abs(p[:, 1]) < 1e-9) & (p[:, 0] <= 2 + 1e-9)
    on_second = (np.abs(p[:, 0] - 2) < 1e-9) & (p[:, 1] >= -1e-9)
    assert np.all(on_first | on_second)
    for t_end in traj.segment_end_times_s:
        assert np.allclose(traj.sample(t_end)[1], 0.0, atol=1e-9)


def test_base_trajectory_respects_speed_acceleration_and_jerk_limits():
    pts = np.array([[0.0, 0.0], [3.0, 2.0], [3.5, -1.0]])
    traj = base_trajectory(pts, 0.5, -2.5, LIMITS)
    _, _, v, a, jerk = derivatives(traj)
    assert np.linalg.norm(v[:, :2], axis=1).max() <= LIMITS.max_speed_m_s + TOL
    assert np.linalg.norm(a[:, :2], axis=1).max() <= LIMITS.max_accel_m_s2 + TOL
    assert np.abs(v[:, 2]).max() <= LIMITS.max_yaw_rate_rad_s + TOL
    assert np.abs(a[:, 2]).max() <= LIMITS.max_yaw_accel_rad_s2 + TOL
    # Finite-difference jerk: within the limit up to the sampling error at profile switches.
    assert np.percentile(np.linalg.norm(jerk[:, :2], axis=1), 99) <= LIMITS.max_jerk_m_s3 * 1.01
    # The speed limit is reached on the long piece (time optimal, not just slow).
    assert np.linalg.norm(v[:, :2], axis=1).max() == pytest.approx(LIMITS.max_speed_m_s, rel=1e-6)


def test_base_turns_the_short_way_and_in_place_when_the_path_is_a_point():
    traj = base_trajectory(np.array([[1.0, 1.0]]), 3.0, -3.0, LIMITS)
    end = traj.final
    assert end[:2] == pytest.approx([1.0, 1.0])
    assert end[2] - 3.0 == pytest.approx(2 * math.pi - 6.0)


def test_joint_trajectory_reaches_each_configuration_within_limits():
    qs = [[0.1, 0.0, 0.0], [0.7, 1.2, -1.5], [0.3, -0.5, 0.4]]
    traj = joint_trajectory(qs, ARM)
    assert traj.segment_count == 2
    assert np.allclose(traj.sample(traj.segment_end_times_s[0])[0], qs[1])
    assert np.allclose(traj.final, qs[2])
    _, p, v, a, _ = derivatives(traj)
    assert np.all(np.abs(v) <= np.asarray(ARM.max_velocity) + TOL)
    assert np.all(np.abs(a) <= np.asarray(ARM.max_acceleration) + TOL)
    assert np.all(p >= np.asarray(ARM.lower) - TOL) and np.all(p <= np.asarray(ARM.upper) + TOL)
    # Time synchronised: the lift (slowest) sets the first move's duration.
    one = joint_trajectory(qs[:2], ARM)
    lift_only = joint_trajectory([qs[0], [0.7, 0.0, 0.0]], ARM)
    assert one.duration_s == pytest.approx(lift_only.duration_s, rel=1e-6)


def test_joint_configurations_outside_the_limits_are_refused_by_name():
    named = JointLimits(
        ARM.max_velocity,
        ARM.max_acceleration,
        ARM.max_jerk,
        ARM.lower,
        ARM.upper,
        ("lift_joint", "shoulder_joint", "wrist_joint"),
    )
    with pytest.raises(InvalidArgumentError, match="shoulder_joint"):
        joint_trajectory([[0.1, 0.0, 0.0], [0.1, 2.0, 0.0]], named)
    with pytest.raises(InvalidArgumentError, match="entries"):
        JointLimits((1.0, 1.0), (1.0,), (1.0, 1.0))
    with pytest.raises(InvalidArgumentError):
        BaseLimits(max_speed_m_s=0.0)


def test_a_hold_stays_put_and_chains_with_a_move():
    q = [0.2, 0.3, -0.1]
    traj = hold(q, 2.0).then(joint_trajectory([q, [0.4, 0.3, -0.1]], ARM))
    assert traj.sample(1.0)[0] == pytest.approx(q)
    assert traj.sample(1.0)[1] == pytest.approx([0, 0, 0])
    assert traj.duration_s > 2.0
    assert traj.final == pytest.approx([0.4, 0.3, -0.1])
    with pytest.raises(InvalidArgumentError, match="gap"):
        hold(q, 1.0).then(hold([0, 0, 0], 1.0))


def test_a_linear_move_keeps_every_coordinate_in_proportion_and_within_its_limits():
    q0, q1 = np.array([0.0, 0.0, 1.0]), np.array([3.0, 4.0, 0.5])
    vmax, amax, jmax = (0.5, 0.5, 0.2), (1.0, 1.0, 0.3), (2.0, 2.0, 1.0)
    move = linear_move(q0, q1, vmax, amax, jmax, norm_groups=((0, 1),))
    _, p, v, a, _ = derivatives(move)
    s = (p - q0) / (q1 - q0)
    assert np.allclose(s, s[:, :1], atol=1e-9)
    assert np.linalg.norm(v[:, :2], axis=1).max() == pytest.approx(0.5, rel=1e-6)  # the norm binds
    assert np.abs(v[:, 2]).max() <= 0.2 + TOL and np.abs(a[:, 2]).max() <= 0.3 + TOL
    assert np.allclose(move.final, q1)
    assert linear_move(q0, q0, vmax, amax, jmax).duration_s == 0.0


def test_path_poses_are_the_base_trajectorys_corners():
    from gat_sim.trajectory import base_trajectory, path_poses

    pts = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 0.0], [1.0, 3.0]])  # a repeated corner
    poses = path_poses(pts, 0.2, 1.4)
    assert poses.shape == (3, 3)
    np.testing.assert_array_equal(poses[:, :2], pts[[0, 1, 3]])
    np.testing.assert_allclose(poses[:, 2], [0.2, 0.2 + 1.2 * 0.25, 1.4])  # 1 m of 4 m, then 3 m
    traj = base_trajectory(pts, 0.2, 1.4)
    ends = [traj.sample(t)[0] for t in traj.segment_end_times_s]
    np.testing.assert_allclose(np.array(ends), poses[1:], atol=1e-9)


def test_position_and_velocity_alone_are_samples_first_two_bit_for_bit():
    """The control loop's cheaper reads give what sample gives, in holds, moves and at the
    joins, and clamp alike outside [0, duration]."""
    q = [0.1, 0.2, 0.0]
    traj = hold(q, 1.0).then(joint_trajectory([q, [0.4, 0.3, -0.1], q], ARM))
    ends = traj.segment_end_times_s
    times = [-1.0, 0.0, 0.5, *ends, *np.linspace(0.0, traj.duration_s, 97), traj.duration_s + 1]
    for t in times:
        p, v, _ = traj.sample(t)
        p2, v2 = traj.position_velocity(t)
        assert np.array_equal(p2, p) and np.array_equal(v2, v)
        assert np.array_equal(traj.position(t), p)
