"""Jerk-limited, time-optimal trajectories with ruckig, for the base and for the arm.

Every segment is one offline point-to-point ruckig problem (``Ruckig(dofs)``, ``InputParameter``,
``Trajectory``) from rest to rest: ruckig's intermediate waypoints are never used (the free build
sends them to a cloud service). A path is driven as a chain of such segments.

Base: each straight piece of a smoothed path is one 2-DOF problem in (arc length s, yaw): the base
moves exactly on the straight line (so it stays in the collision-free corridor the planner
checked) with its *speed* |v| bounded by the linear limit, whatever the direction, while the yaw
turns from its value at the piece's start to its value at the piece's end (the total turn is shared
among the pieces in proportion to their length), time-synchronised so both finish together.
Stopping at every corner is not globally time optimal, but it is exact on the path; smoothed paths
have few corners (typically 1-3 pieces in a room).

Arm: one N-DOF problem per move between joint configurations, time-synchronised, within the
joints' velocity, acceleration and jerk limits; endpoints must lie within the position limits, and
the profile's position extrema are checked against them (rest-to-rest profiles do not overshoot).

The limits are data (:class:`BaseLimits`, :class:`JointLimits`); the defaults of
:data:`DEFAULT_BASE_LIMITS` are assumptions for an indoor holonomic base (the paper gives no
numbers): 0.5 m/s, 0.5 m/s², 1 m/s³ linear and 1 rad/s, 1.5 rad/s², 3 rad/s³ in yaw, within the
usual range of omnidirectional service bases (for instance the Clearpath Ridgeback's 1.1 m/s
maximum; we stay at walking-beside-people speed indoors).
"""

from __future__ import annotations

import bisect
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike
from ruckig import InputParameter, Result, Ruckig, Synchronization, Trajectory

from gat_sim.errors import InvalidArgumentError, PlanningError

__all__ = [
    "DEFAULT_BASE_LIMITS",
    "BaseLimits",
    "JointLimits",
    "PiecewiseTrajectory",
    "base_trajectory",
    "hold",
    "joint_trajectory",
    "linear_move",
    "path_poses",
    "wrap_angle",
]

_LIMIT_TOL = 1e-6


def wrap_angle(a: float | np.ndarray) -> float | np.ndarray:
    """Wrap an angle to [-π, π) [rad]."""
    if isinstance(a, np.ndarray):
        return (a + np.pi) % (2 * np.pi) - np.pi
    return (float(a) + math.pi) % (2 * math.pi) - math.pi


def _positive(name: str, values: Sequence[float]) -> tuple[float, ...]:
    out = tuple(float(v) for v in values)
    if not out or not all(math.isfinite(v) and v > 0 for v in out):
        raise InvalidArgumentError(f"{name} must be finite and > 0, got {values!r}")
    return out


@dataclass(frozen=True)
class BaseLimits:
    """Kinematic limits of the holonomic base.

    Attributes:
        max_speed_m_s: Linear speed limit |v| in [m/s].
        max_accel_m_s2: Linear acceleration limit along the path in [m/s²].
        max_jerk_m_s3: Linear jerk limit along the path in [m/s³].
        max_yaw_rate_rad_s: Yaw rate limit in [rad/s].
        max_yaw_accel_rad_s2: Yaw acceleration limit in [rad/s²].
        max_yaw_jerk_rad_s3: Yaw jerk limit in [rad/s³].
    """

    max_speed_m_s: float = 0.5
    max_accel_m_s2: float = 0.5
    max_jerk_m_s3: float = 1.0
    max_yaw_rate_rad_s: float = 1.0
    max_yaw_accel_rad_s2: float = 1.5
    max_yaw_jerk_rad_s3: float = 3.0

    def __post_init__(self) -> None:
        for name in self.__dataclass_fields__:
            _positive(name, [getattr(self, name)])


DEFAULT_BASE_LIMITS = BaseLimits()


@dataclass(frozen=True)
class JointLimits:
    """Kinematic limits of a set of joints (the arm), one entry per joint.

    Attributes:
        max_velocity: Per joint in [m/s] or [rad/s].
        max_acceleration: Per joint in [m/s²] or [rad/s²].
        max_jerk: Per joint in [m/s³] or [rad/s³].
        lower: Lower position limits [m] or [rad] (None: unlimited).
        upper: Upper position limits [m] or [rad] (None: unlimited).
        names: Joint names, for messages.
    """

    max_velocity: tuple[float, ...]
    max_acceleration: tuple[float, ...]
    max_jerk: tuple[float, ...]
    lower: tuple[float, ...] | None = None
    upper: tuple[float, ...] | None = None
    names: tuple[str, ...] | None = None

    def __post_init__(self) -> None:
        n = len(self.max_velocity)
        for name in ("max_velocity", "max_acceleration", "max_jerk"):
            values = _positive(name, getattr(self, name))
            if len(values) != n:
                raise InvalidArgumentError(f"{name} has {len(values)} entries, expected {n}")
            object.__setattr__(self, name, values)
        for name in ("lower", "upper", "names"):
            value = getattr(self, name)
            if value is not None and len(value) != n:
                raise InvalidArgumentError(f"{name} has {len(value)} entries, expected {n}")
            if value is not None:
                object.__setattr__(self, name, tuple(value))
        if self.lower is not None and self.upper is not None:
            if any(lo >= hi for lo, hi in zip(self.lower, self.upper, strict=True)):
                raise InvalidArgumentError(f"lower {self.lower} must be < upper {self.upper}")

    @property
    def dofs(self) -> int:
        return len(self.max_velocity)

    def check_within(self, q: np.ndarray, what: str) -> None:
        """Raise InvalidArgumentError if ``q`` lies outside the position limits."""
        names = self.names or tuple(f"joint {k}" for k in range(self.dofs))
        for k in range(self.dofs):
            lo = -math.inf if self.lower is None else self.lower[k]
            hi = math.inf if self.upper is None else self.upper[k]
            if not (lo - _LIMIT_TOL <= q[k] <= hi + _LIMIT_TOL):
                raise InvalidArgumentError(
                    f"{what}: {names[k]} = {q[k]:.4f} is outside its limits [{lo:.4f}, {hi:.4f}]"
                )


@dataclass(frozen=True)
class _Segment:
    """q(t) = offset + matrix @ r(t - t0), r from a ruckig trajectory (or constant 0: a hold)."""

    t0: float
    duration: float
    traj: Trajectory | None
    offset: np.ndarray
    matrix: np.ndarray


class PiecewiseTrajectory:
    """A chain of rest-to-rest ruckig segments (and holds), sampled at any time.

    Attributes:
        dofs: Number of output coordinates (3 for the base: x [m], y [m], yaw [rad]).
        duration_s: Total duration in [s].
    """

    def __init__(self, dofs: int, segments: Sequence[_Segment]) -> None:
        if not segments:
            raise InvalidArgumentError("a trajectory needs at least one segment")
        self.dofs = dofs
        self._segments = list(segments)
        self._starts = [s.t0 for s in self._segments]
        last = self._segments[-1]
        self.duration_s = float(last.t0 + last.duration)

    @property
    def segment_count(self) -> int:
        return len(self._segments)

    @property
    def segment_end_times_s(self) -> list[float]:
        """End time [s] of each segment (the times the robot is at rest at a waypoint)."""
        return [s.t0 + s.duration for s in self._segments]

    def sample(self, t_s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Position, velocity and acceleration at time ``t_s`` [s] (clamped to [0, duration])."""
        seg, tau = self._locate(t_s)
        if seg.traj is None:
            return seg.offset.copy(), np.zeros(self.dofs), np.zeros(self.dofs)
        p, v, a = seg.traj.at_time(tau)
        m = seg.matrix
        return seg.offset + m @ np.asarray(p), m @ np.asarray(v), m @ np.asarray(a)

    def position_velocity(self, t_s: float) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`sample`'s position and velocity, without the acceleration (the control loop
        asks for them at every step; the same values bit for bit)."""
        seg, tau = self._locate(t_s)
        if seg.traj is None:
            return seg.offset.copy(), np.zeros(self.dofs)
        p, v, _ = seg.traj.at_time(tau)
        m = seg.matrix
        return seg.offset + m @ np.asarray(p), m @ np.asarray(v)

    def position(self, t_s: float) -> np.ndarray:
        """:meth:`sample`'s position alone."""
        seg, tau = self._locate(t_s)
        if seg.traj is None:
            return seg.offset.copy()
        return seg.offset + seg.matrix @ np.asarray(seg.traj.at_time(tau)[0])

    def _locate(self, t_s: float) -> tuple[_Segment, float]:
        """The segment running at ``t_s`` [s] (clamped to [0, duration]) and the time into it."""
        k, t = self._index(t_s)
        seg = self._segments[k]
        return seg, min(max(t - seg.t0, 0.0), seg.duration)

    def _index(self, t_s: float) -> tuple[int, float]:
        """The number of the segment running at ``t_s`` [s], and ``t_s`` clamped to
        [0, duration]."""
        t = min(max(float(t_s), 0.0), self.duration_s)
        return max(0, bisect.bisect_right(self._starts, t) - 1), t

    def sample_many(self, times_s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Positions, velocities, accelerations at each time, arrays of shape (len(times), dofs)."""
        out = [self.sample(t) for t in np.asarray(times_s, dtype=float)]
        return (
            np.asarray([o[0] for o in out]).reshape(-1, self.dofs),
            np.asarray([o[1] for o in out]).reshape(-1, self.dofs),
            np.asarray([o[2] for o in out]).reshape(-1, self.dofs),
        )

    def segment_at(self, t_s: float) -> tuple[float, float, bool]:
        """(start [s], end [s], is_hold) of the segment running at time ``t_s``."""
        k, t = self._index(t_s)
        seg = self._segments[k]
        if t >= seg.t0 + seg.duration and k + 1 < len(self._segments):
            seg = self._segments[k + 1]
        return seg.t0, seg.t0 + seg.duration, seg.traj is None

    def extended(self, constant: np.ndarray) -> PiecewiseTrajectory:
        """This trajectory with extra output coordinates held at ``constant`` (appended)."""
        extra = np.asarray(constant, dtype=float).reshape(-1)
        k = len(extra)
        segments = []
        for s in self._segments:
            m = np.vstack([s.matrix, np.zeros((k, s.matrix.shape[1]))])
            segments.append(
                _Segment(s.t0, s.duration, s.traj, np.concatenate([s.offset, extra]), m)
            )
        return PiecewiseTrajectory(self.dofs + k, segments)

    @property
    def final(self) -> np.ndarray:
        """The final position."""
        return self.position(self.duration_s)

    def then(self, other: PiecewiseTrajectory) -> PiecewiseTrajectory:
        """This trajectory followed by ``other`` (which must start where this one ends)."""
        if other.dofs != self.dofs:
            raise InvalidArgumentError(
                f"cannot chain {self.dofs} and {other.dofs} DOF trajectories"
            )
        gap = float(np.max(np.abs(other.position(0.0) - self.final)))
        if gap > 1e-6:
            raise InvalidArgumentError(f"trajectories do not meet: gap {gap:.3g}")
        shifted = [
            _Segment(s.t0 + self.duration_s, s.duration, s.traj, s.offset, s.matrix)
            for s in other._segments
        ]
        return PiecewiseTrajectory(self.dofs, self._segments + shifted)


def _solve(
    start: Sequence[float],
    target: Sequence[float],
    vmax: Sequence[float],
    amax: Sequence[float],
    jmax: Sequence[float],
) -> Trajectory:
    dofs = len(start)
    otg = Ruckig(dofs)
    inp = InputParameter(dofs)
    inp.current_position = list(map(float, start))
    inp.current_velocity = [0.0] * dofs
    inp.current_acceleration = [0.0] * dofs
    inp.target_position = list(map(float, target))
    inp.target_velocity = [0.0] * dofs
    inp.target_acceleration = [0.0] * dofs
    inp.max_velocity = list(map(float, vmax))
    inp.max_acceleration = list(map(float, amax))
    inp.max_jerk = list(map(float, jmax))
    inp.synchronization = Synchronization.Time
    traj = Trajectory(dofs)
    result = otg.calculate(inp, traj)
    if result not in (Result.Working, Result.Finished):
        raise PlanningError(f"ruckig failed ({result}) from {list(start)} to {list(target)}")
    return traj


def hold(q: ArrayLike, duration_s: float) -> PiecewiseTrajectory:
    """Stay at ``q`` for ``duration_s`` [s] (a dwell)."""
    if not (math.isfinite(duration_s) and duration_s >= 0):
        raise InvalidArgumentError(f"duration_s must be >= 0 s, got {duration_s}")
    q = np.asarray(q, dtype=float)
    return PiecewiseTrajectory(len(q), [_Segment(0.0, float(duration_s), None, q, np.eye(len(q)))])


def base_trajectory(
    waypoints_xy: np.ndarray,
    start_yaw: float,
    goal_yaw: float,
    limits: BaseLimits = DEFAULT_BASE_LIMITS,
) -> PiecewiseTrajectory:
    """The base trajectory (x [m], y [m], yaw [rad]) along a polyline, at rest at each corner.

    Args:
        waypoints_xy: (n, 2) path in [m] (e.g. ``Path2D.waypoints``), n >= 1.
        start_yaw: Yaw at the start [rad].
        goal_yaw: Yaw at the goal [rad]; the base turns the short way (|Δyaw| <= π).
        limits: The base's limits.

    Returns:
        A 3-DOF trajectory; its yaw output is continuous (not wrapped).
    """
    pts, lengths, turns, yaws = _legs(waypoints_xy, start_yaw, goal_yaw)
    vmax = (limits.max_speed_m_s, limits.max_yaw_rate_rad_s)
    amax = (limits.max_accel_m_s2, limits.max_yaw_accel_rad_s2)
    jmax = (limits.max_jerk_m_s3, limits.max_yaw_jerk_rad_s3)
    segments: list[_Segment] = []
    if len(lengths) == 0:
        traj = _solve((0.0, 0.0), (0.0, float(wrap_angle(goal_yaw - start_yaw))), vmax, amax, jmax)
        m = np.array([[0.0, 0.0], [0.0, 0.0], [0.0, 1.0]])
        segments.append(_Segment(0.0, traj.duration, traj, np.array([*pts[0], yaws[0]]), m))
        return PiecewiseTrajectory(3, segments)
    t0 = 0.0
    for k, (length, dyaw) in enumerate(zip(lengths, turns, strict=True)):
        direction = (pts[k + 1] - pts[k]) / length
        traj = _solve((0.0, 0.0), (float(length), dyaw), vmax, amax, jmax)
        m = np.array([[direction[0], 0.0], [direction[1], 0.0], [0.0, 1.0]])
        segments.append(_Segment(t0, traj.duration, traj, np.array([*pts[k], yaws[k]]), m))
        t0 += traj.duration
    return PiecewiseTrajectory(3, segments)


def path_poses(waypoints_xy: ArrayLike, start_yaw: float, goal_yaw: float) -> np.ndarray:
    """The poses (x [m], y [m], yaw [rad]) at a polyline's corners, shape (m, 3), as
    :func:`base_trajectory` passes them: repeated points dropped, the yaw turning the short way
    from ``start_yaw`` to ``goal_yaw`` in proportion to the length driven (not wrapped)."""
    pts, _, _, yaws = _legs(waypoints_xy, start_yaw, goal_yaw)
    return np.column_stack([pts, yaws])


def _legs(
    waypoints_xy: ArrayLike, start_yaw: float, goal_yaw: float
) -> tuple[np.ndarray, np.ndarray, list[float], list[float]]:
    """A polyline's corners without repeats (m, 2), its legs' lengths [m], each leg's turn [rad]
    and the yaw at each corner [rad] (:func:`base_trajectory`'s rule)."""
    pts = np.asarray(waypoints_xy, dtype=float)
    if pts.ndim != 2 or pts.shape[1] != 2 or len(pts) < 1 or not np.all(np.isfinite(pts)):
        raise InvalidArgumentError(f"waypoints_xy must be a finite (n, 2) array, got {pts.shape}")
    if not (math.isfinite(start_yaw) and math.isfinite(goal_yaw)):
        raise InvalidArgumentError(f"yaws must be finite, got {start_yaw}, {goal_yaw}")
    dyaw_total = float(wrap_angle(goal_yaw - start_yaw))
    lengths = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    keep = np.concatenate([[True], lengths > 1e-9])
    pts = pts[keep]
    lengths = lengths[lengths > 1e-9]
    total = float(lengths.sum())
    turns = [dyaw_total * float(length) / total for length in lengths]
    yaws = [float(start_yaw)]
    for dyaw in turns:
        yaws.append(yaws[-1] + dyaw)
    return pts, lengths, turns, yaws


def linear_move(
    q_from: ArrayLike,
    q_to: ArrayLike,
    max_velocity: Sequence[float],
    max_acceleration: Sequence[float],
    max_jerk: Sequence[float],
    *,
    norm_groups: Sequence[Sequence[int]] = (),
) -> PiecewiseTrajectory:
    """The time-optimal rest-to-rest move along the straight line from ``q_from`` to ``q_to``.

    One 1-DOF ruckig problem on the path parameter s in [0, 1], q(t) = q_from + s(t)·Δq, with the
    tightest of the per-coordinate limits divided by |Δq_k|, so every coordinate stays within its
    limits and all of them move in proportion (exact phase synchronisation). Coordinates in one
    of ``norm_groups`` (e.g. the base's x and y) share a limit on the *norm* of their velocity,
    acceleration and jerk (the group's first coordinate's limit).
    """
    q0 = np.asarray(q_from, dtype=float)
    q1 = np.asarray(q_to, dtype=float)
    n = len(q0)
    if q1.shape != (n,) or not (np.all(np.isfinite(q0)) and np.all(np.isfinite(q1))):
        raise InvalidArgumentError(
            f"q_from and q_to must be finite and of equal size, got {q0}, {q1}"
        )
    delta = q1 - q0
    limits = [
        _positive(name, v)
        for name, v in (
            ("max_velocity", max_velocity),
            ("max_acceleration", max_acceleration),
            ("max_jerk", max_jerk),
        )
    ]
    if any(len(lim) != n for lim in limits):
        raise InvalidArgumentError(f"limits must have {n} entries each")
    spans = np.abs(delta)
    grouped = set()
    groups = []
    for g in norm_groups:
        idx = [int(i) for i in g]
        grouped.update(idx)
        groups.append((idx[0], float(np.linalg.norm(delta[idx]))))
    items = [(k, float(spans[k])) for k in range(n) if k not in grouped] + groups
    bounds = []
    for lim in limits:
        ratios = [lim[k] / span for k, span in items if span > 1e-12]
        bounds.append(min(ratios) if ratios else 1.0)
    if not any(span > 1e-12 for _, span in items):
        return hold(q0, 0.0)
    traj = _solve((0.0,), (1.0,), (bounds[0],), (bounds[1],), (bounds[2],))
    return PiecewiseTrajectory(n, [_Segment(0.0, traj.duration, traj, q0, delta.reshape(n, 1))])


def joint_trajectory(
    waypoints: Sequence[Sequence[float]], limits: JointLimits
) -> PiecewiseTrajectory:
    """Rest-to-rest moves through joint configurations, one ruckig problem per move.

    Args:
        waypoints: (n, dofs) joint configurations in [m] / [rad], n >= 1.
        limits: The joints' limits.

    Raises:
        InvalidArgumentError: a configuration is outside the position limits or has the wrong size.
    """
    qs = np.asarray(waypoints, dtype=float)
    if qs.ndim != 2 or qs.shape[1] != limits.dofs or len(qs) < 1 or not np.all(np.isfinite(qs)):
        raise InvalidArgumentError(
            f"waypoints must be a finite (n, {limits.dofs}) array, got shape {qs.shape}"
        )
    for k, q in enumerate(qs):
        limits.check_within(q, f"waypoint {k}")
    eye = np.eye(limits.dofs)
    if len(qs) == 1:
        return hold(qs[0], 0.0)
    segments: list[_Segment] = []
    t0 = 0.0
    for k in range(len(qs) - 1):
        traj = _solve(
            qs[k], qs[k + 1], limits.max_velocity, limits.max_acceleration, limits.max_jerk
        )
        for d, ext in enumerate(traj.position_extrema):
            probe = qs[k].copy()
            for value in (ext.min, ext.max):
                probe[d] = value
                limits.check_within(probe, f"move {k} extremum")
        segments.append(_Segment(t0, traj.duration, traj, np.zeros(limits.dofs), eye))
        t0 += traj.duration
    return PiecewiseTrajectory(limits.dofs, segments)
