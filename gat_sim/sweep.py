"""Sweeps: the viewpoints, dwell times and robot trajectory that disinfect one surface.

A sweep is stop-and-go: the robot moves (lamp shuttered) to a viewpoint, holds it with the lamp on
for the dwell, moves to the next, and at the end returns the base to where the sweep began (a free
cell of the navigation grid) with the arm folded to its stowed pose, so the next NAVIGATE starts
free, with the arm inside the base footprint. The lamp is shuttered during every move
because the base moves in most of them (the interlock's "no lamp while the base moves" rule); this
costs the irradiation during arm-only moves, which is a small share of a dwell-dominated sweep.

Choosing the viewpoints (:mod:`gat_sim.sweep_candidates`). For each stand-off in
:attr:`SweepConfig.standoffs_m` and each grid of ``nu × nv`` viewpoints (1 to
:attr:`SweepConfig.max_grid` along each surface axis; the dose helper's
:func:`~gat_sim.dwell.viewpoints_over_surface`, lamp axis along ``-normal`` at every viewpoint),
the dose model (:mod:`gat_sim.dwell`, the same lamp and patch model as the simulation) gives the
dwells so that *every* patch reaches Φ_target: one dwell for all the viewpoints, the paper's
rule (default), or each viewpoint its own, the least total
(:attr:`SweepConfig.dwell_allocation`). The same grids are also tried with the lamp tilted by
each of :attr:`SweepConfig.tilts_deg` away from the normal, leaning toward the robot's side of
the surface (:func:`~gat_sim.sweep_candidates.tilt_directions`): a lamp pointing straight down
does not fit between rack shelves, a tilted one reaches in from the open front. The dwell of a
tilted grid is the lamp model's at those poses (Lambert cosine and beam profile), so it is
longer and such grids rank after the untilted ones of the same size. Candidates are ranked by
the estimated time ``dwell + (n + 1) · move_estimate_s``
(:func:`~gat_sim.sweep_candidates.ranked_candidates`) and the first one whose viewpoints all
pass the IK (:class:`~gat_sim.ik.LampIK`: 1 cm, 2°, limits, no collision) and whose moves are
collision free is planned exactly with ruckig (a viewpoint given no dwell is left out); its
duration is :attr:`SweepPlan.planned_time_s`, the number the planner's temporal level uses.
When no candidate works from where the robot stands, the executor tries other approach poses of
the surface (:meth:`gat_sim.sweep_planning.SweepPlanner.planned`, :attr:`SweepPlan.reposition_s`).

Dwell margin: the executed dwell is the analytic one times ``1 + dwell_margin`` (default 2 %),
which covers the trapezoid sampling of the dose integrator at a switch and the physics mode's
tracking error of a few millimetres; it is a stated safety factor, not a fudge of the dose.

Moves: every move is one rest-to-rest ruckig problem on the straight line in joint space (exact
phase synchronisation, so the base drives straight), with the planar speed, acceleration and jerk
of the base bounded as norms. A move is sampled every ``collision_check_dt_s`` and checked with
``mj_collision``; if the direct move collides, "arm first, then base", "base first, then arm" and
backing out along the heading are tried (:func:`safe_move`).
"""

from __future__ import annotations

import logging
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Literal, get_args

import numpy as np
from numpy.typing import ArrayLike

from gat_sim.errors import InvalidArgumentError, UnreachableError
from gat_sim.ik import LampIK
from gat_sim.lamp import LampModel
from gat_sim.patches import DEFAULT_PATCH_SPACING_M
from gat_sim.pathogens import DoseCriterion
from gat_sim.robot import ARM, ARM_JOINTS, BASE, BASE_XY, STOWED_ARM, YAW, robot_joint_limits
from gat_sim.surfaces import SemanticSurface
from gat_sim.sweep_candidates import (
    SweepCandidate,
    ranked_candidates,
    tilt_directions,
    viewpoint_candidates,
)
from gat_sim.trajectory import (
    BaseLimits,
    JointLimits,
    PiecewiseTrajectory,
    hold,
    linear_move,
    wrap_angle,
)

__all__ = [
    "DEFAULT_DWELL_ALLOCATION",
    "DWELL_ALLOCATIONS",
    "MAX_TILT_DEG",
    "DwellAllocationName",
    "SweepConfig",
    "SweepGeometry",
    "SweepPlan",
    "SweepViewpoint",
    "chain_move",
    "geometry_collides",
    "plan_sweep",
    "robot_move",
    "safe_move",
    "surface_key",
    "sweep_geometry",
]

logger = logging.getLogger(__name__)

#: Largest tilt [deg] a :class:`SweepConfig` accepts (Lambert cosine there: cos 75° ≈ 0.26, a
#: dwell about 4x the one on the normal).
MAX_TILT_DEG = 75.0
#: How the dwell of a grid is shared among its viewpoints (:attr:`SweepConfig.dwell_allocation`).
DwellAllocationName = Literal["uniform", "optimal"]
DWELL_ALLOCATIONS: tuple[str, ...] = get_args(DwellAllocationName)
#: The default allocation: the paper's one dwell per sweep (:attr:`SweepConfig.dwell_allocation`).
DEFAULT_DWELL_ALLOCATION: DwellAllocationName = "uniform"


def robot_move(
    q_from: ArrayLike, q_to: ArrayLike, base: BaseLimits, arm: JointLimits
) -> PiecewiseTrajectory:
    """One rest-to-rest move of the six robot joints (x, y, yaw, lift, shoulder, wrist).

    A straight line in joint space (:func:`~gat_sim.trajectory.linear_move`), so the base
    drives straight, with the planar speed, acceleration and jerk bounded as norms by the base
    limits. The yaw turns the short way.
    """
    q0 = np.asarray(q_from, dtype=float)
    q1 = np.asarray(q_to, dtype=float).copy()
    q1[YAW] = q0[YAW] + float(wrap_angle(q1[YAW] - q0[YAW]))
    for k, name in enumerate(ARM_JOINTS):
        lo = -math.inf if arm.lower is None else arm.lower[k]
        hi = math.inf if arm.upper is None else arm.upper[k]
        for q in (q0, q1):
            value = q[ARM][k]
            if not (lo - 1e-6 <= value <= hi + 1e-6):
                raise InvalidArgumentError(f"{name} = {value:.4f} outside [{lo:.4f}, {hi:.4f}]")
    return linear_move(
        q0,
        q1,
        (base.max_speed_m_s, base.max_speed_m_s, base.max_yaw_rate_rad_s, *arm.max_velocity),
        (
            base.max_accel_m_s2,
            base.max_accel_m_s2,
            base.max_yaw_accel_rad_s2,
            *arm.max_acceleration,
        ),
        (base.max_jerk_m_s3, base.max_jerk_m_s3, base.max_yaw_jerk_rad_s3, *arm.max_jerk),
        norm_groups=((0, 1),),
    )


@dataclass(frozen=True)
class SweepConfig:
    """How sweeps are planned.

    Attributes:
        standoffs_m: Lamp-to-surface distances tried along the normal [m]. 0.10 m is the lamp's
            rated distance (:mod:`gat_sim.lamp`) and what fits between rack shelves 0.33-0.35 m
            apart (:mod:`gat_sim.catalog`; the lamp house is 0.18 m deep); beyond ~0.4 m the 1/r² law makes dwells long.
        max_grid: Largest number of viewpoints along each surface axis.
        patch_spacing_m: Patch spacing [m] (the dose integrator's).
        dwell_margin: Relative extra dwell (see the module docstring).
        move_estimate_s: Time per move used only to rank candidates [s].
        collision_check_dt_s: Sampling period of the collision check of moves [s].
        max_candidates: How many of the best-ranked candidates of each tilt and tilt direction
            are tried before giving up.
        tilts_deg: Angles between the lamp axis and ``-normal`` tried [deg] (0: on the normal).
            A tilted viewpoint (:func:`~gat_sim.dwell.viewpoints_over_surface`) leans the lamp
            toward the robot's side of the surface, so the lamp house fits where a lamp pointing
            straight down does not (rack shelves 0.33-0.35 m apart, under a table's overhang)
            and the arm reaches less far; its dwell is the lamp model's at the real pose
            (longer). 55° keeps the lamp house's lower edge above a shelf at the 0.15 m
            stand-off (the house is 0.12 m thick: 0.15·cos 55° − 0.06·sin 55° ≈ 0.037 m).
            At most :data:`MAX_TILT_DEG`.
        lamp: Lamp model (default: the paper's lamp).
        dwell_allocation: ``"uniform"`` (default): every viewpoint holds the same dwell, the
            paper's t = Φ_target / E_eff applied per viewpoint
            (:func:`~gat_sim.dwell.analytic_dwell`); ``"optimal"``: each viewpoint holds its
            own dwell, the least total with every patch at Φ_target
            (:func:`~gat_sim.dwell.optimal_dwells`, a linear program; a criterion with an area
            fraction below 1 keeps the uniform one). The optimal one is shorter on true
            geometry (the demo: 31.4 -> 29.4 min, every surface at Φ_target) but leaves no
            slack: on measured planes, whose extents are off by centimetres and whose tilted
            views the free-space model does not see shaded, the uniform dwell's surplus inside
            the surface is what still doses the true one (README, "Dwell allocation"), so it
            stays the default.
    """

    standoffs_m: tuple[float, ...] = (0.1, 0.15, 0.2, 0.3)
    max_grid: int = 3
    patch_spacing_m: float = DEFAULT_PATCH_SPACING_M
    dwell_margin: float = 0.02
    move_estimate_s: float = 3.0
    collision_check_dt_s: float = 0.1
    max_candidates: int = 12
    tilts_deg: tuple[float, ...] = (0.0, 35.0, 55.0)
    lamp: LampModel = field(default_factory=LampModel)
    dwell_allocation: DwellAllocationName = DEFAULT_DWELL_ALLOCATION

    def __post_init__(self) -> None:
        if not self.standoffs_m or not all(s > 0 and math.isfinite(s) for s in self.standoffs_m):
            raise InvalidArgumentError(f"standoffs_m must be positive, got {self.standoffs_m}")
        if self.max_grid < 1:
            raise InvalidArgumentError(f"max_grid must be >= 1, got {self.max_grid}")
        if not (0 <= self.dwell_margin < 1):
            raise InvalidArgumentError(f"dwell_margin must be in [0, 1), got {self.dwell_margin}")
        if self.dwell_allocation not in DWELL_ALLOCATIONS:
            raise InvalidArgumentError(
                f"dwell_allocation must be one of {DWELL_ALLOCATIONS}, got {self.dwell_allocation!r}"
            )
        if not self.tilts_deg or not all(
            math.isfinite(t) and 0.0 <= t <= MAX_TILT_DEG for t in self.tilts_deg
        ):
            raise InvalidArgumentError(
                f"tilts_deg must be a non-empty tuple of angles in [0, {MAX_TILT_DEG:g}] deg, "
                f"got {self.tilts_deg}"
            )


@dataclass(frozen=True)
class SweepViewpoint:
    """One viewpoint of a sweep.

    Attributes:
        lamp_position: Target lamp position [m], world frame.
        lamp_axis: Target optical axis (unit), world frame.
        q: Robot joints there (x, y, yaw, lift, shoulder, wrist).
        dwell_s: Time with the lamp on [s].
    """

    lamp_position: np.ndarray
    lamp_axis: np.ndarray
    q: np.ndarray
    dwell_s: float


@dataclass(frozen=True, eq=False)
class SweepPlan:
    """The plan of one DISINFECT.

    Attributes:
        surface_id: The surface.
        standoff_m: Stand-off used [m].
        grid: (nu, nv) viewpoint grid.
        viewpoints: The viewpoints, in order.
        trajectory: Robot joints (6-DOF) over the whole sweep, from the start configuration to
            the stowed end.
        lamp_intervals_s: (start, end) times [s] of the sweep during which the lamp is on.
        analytic_dwells_s: Each viewpoint's dwell of the dose model, before the margin [s].
        target_mj_per_cm2: Φ_target [mJ/cm²].
        tilt_deg: Angle between the lamp axis and the surface's ``-normal`` [deg] (0: on the
            normal; see :attr:`SweepConfig.tilts_deg`).
        reposition_s: Time [s] of ``trajectory`` spent driving the base (lamp shuttered, arm
            stowed) to another approach pose of the surface at the start and back at the end,
            when the sweep does not work from where it was asked
            (:meth:`gat_sim.sweep_planning.SweepPlanner.planned`); 0 for a sweep planned where it
            starts.
    """

    surface_id: str
    standoff_m: float
    grid: tuple[int, int]
    viewpoints: tuple[SweepViewpoint, ...]
    trajectory: PiecewiseTrajectory
    lamp_intervals_s: tuple[tuple[float, float], ...]
    analytic_dwells_s: tuple[float, ...]
    target_mj_per_cm2: float
    tilt_deg: float = 0.0
    reposition_s: float = 0.0

    @property
    def planned_time_s(self) -> float:
        """Total time of the sweep [s] (moves + dwells + stow): the temporal level's number."""
        return self.trajectory.duration_s

    @property
    def irradiation_time_s(self) -> float:
        """Time with the lamp on [s]."""
        return float(sum(b - a for a, b in self.lamp_intervals_s))

    @property
    def q_end(self) -> np.ndarray:
        return self.trajectory.final

    def lamp_on_at(self, t_s: float) -> bool:
        """Whether the plan has the lamp on at sweep time ``t_s`` [s]."""
        return any(a <= t_s < b for a, b in self.lamp_intervals_s)


@dataclass(frozen=True, eq=False)
class SweepGeometry:
    """A sweep without its dwells: the viewpoints and the moves between them.

    Attributes:
        surface_id: The surface.
        standoff_m: Stand-off used [m].
        grid: (nu, nv) viewpoint grid.
        viewpoints: Per viewpoint, in order: (lamp position [m], lamp axis, robot joints).
        moves: The move to each viewpoint, then the move back to the start with the arm stowed
            (one more than the viewpoints); each starts where the one before ends.
        analytic_dwells_s: Each viewpoint's dwell of the dose model, before the margin [s].
        target_mj_per_cm2: Φ_target [mJ/cm²].
        dwell_margin: The config's relative extra dwell (:attr:`SweepConfig.dwell_margin`).
        tilt_deg: As :attr:`SweepPlan.tilt_deg` [deg].
    """

    surface_id: str
    standoff_m: float
    grid: tuple[int, int]
    viewpoints: tuple[tuple[np.ndarray, np.ndarray, np.ndarray], ...]
    moves: tuple[PiecewiseTrajectory, ...]
    analytic_dwells_s: tuple[float, ...]
    target_mj_per_cm2: float
    dwell_margin: float
    tilt_deg: float

    def __post_init__(self) -> None:
        if not self.viewpoints or len(self.moves) != len(self.viewpoints) + 1:
            raise InvalidArgumentError(
                f"{self.surface_id}: a sweep needs >= 1 viewpoint and one move more than "
                f"viewpoints, got {len(self.viewpoints)} viewpoints and {len(self.moves)} moves"
            )
        if (
            len(self.analytic_dwells_s) != len(self.viewpoints)
            or not sum(self.analytic_dwells_s) > 0
        ):
            raise InvalidArgumentError(
                f"{self.surface_id}: need one dwell per viewpoint, summing to > 0 s, got "
                f"{self.analytic_dwells_s} for {len(self.viewpoints)} viewpoints"
            )

    def timed(self, total_dwell_s: float | None = None) -> SweepPlan:
        """The sweep with its holds: each viewpoint's analytic dwell times ``1 + dwell_margin``,
        or ``total_dwell_s`` [s] shared among the viewpoints in proportion to their analytic
        dwells."""
        analytic = self.analytic_dwells_s
        dwells = [d * (1.0 + self.dwell_margin) for d in analytic]
        if total_dwell_s is not None and len(set(analytic)) == 1:
            dwells = [total_dwell_s / len(analytic)] * len(analytic)  # an even split, exactly
        elif total_dwell_s is not None:
            dwells = [total_dwell_s * d / sum(analytic) for d in analytic]
        traj: PiecewiseTrajectory | None = None
        intervals: list[tuple[float, float]] = []
        viewpoints: list[SweepViewpoint] = []
        for (pos, axis, q), move, dwell in zip(
            self.viewpoints, self.moves[:-1], dwells, strict=True
        ):
            traj = move if traj is None else traj.then(move)
            t_on = traj.duration_s
            traj = traj.then(hold(move.final, dwell))
            intervals.append((t_on, traj.duration_s))
            viewpoints.append(SweepViewpoint(pos, axis, q, dwell))
        assert traj is not None  # __post_init__: at least one viewpoint
        return SweepPlan(
            self.surface_id,
            self.standoff_m,
            self.grid,
            tuple(viewpoints),
            traj.then(self.moves[-1]),
            tuple(intervals),
            self.analytic_dwells_s,
            self.target_mj_per_cm2,
            self.tilt_deg,
        )


def surface_key(surface: SemanticSurface) -> tuple:
    """A surface's exact geometry as a cache key (bit for bit: a moved object's surface is
    another key)."""
    return (
        surface.id,
        surface.shape,
        surface.half_u,
        surface.half_v,
        surface.center.tobytes(),
        surface.normal.tobytes(),
        surface.u_axis.tobytes(),
    )


def geometry_collides(ik: LampIK, qpos: np.ndarray, geometry: SweepGeometry, dt: float) -> bool:
    """Whether a sweep's geometry collides in the room of ``ik`` (as :func:`safe_move` checks a
    move: sampled every ``dt`` [s], the ends included, so the viewpoints too); ``qpos`` gives
    the other DOFs."""
    return any(_move_collides(ik, qpos, move, dt) for move in geometry.moves)


def _move_collides(ik: LampIK, qpos: np.ndarray, traj: PiecewiseTrajectory, dt: float) -> bool:
    adr = ik.index.qpos_adr
    q = qpos.copy()
    n = max(2, math.ceil(traj.duration_s / dt) + 1)
    for t in np.linspace(0.0, traj.duration_s, n):
        q[adr] = traj.position(t)
        if ik.collides(q):
            return True
    return False


def safe_move(
    ik: LampIK,
    qpos: np.ndarray,
    q_from: np.ndarray,
    q_to: np.ndarray,
    base: BaseLimits,
    arm: JointLimits,
    dt: float,
    retreats_m: tuple[float, ...] = (0.3, 0.5),
) -> PiecewiseTrajectory | None:
    """A collision-free move from ``q_from`` to ``q_to`` (robot joints), or None.

    Tried in order: the direct move; arm first, then base; base first, then arm; and, for a
    cramped spot (between rack shelves), backing the base off by each of ``retreats_m`` [m] along
    its heading with the arm as it is, folding the arm there, then the rest (leaving), or the same
    in reverse (entering: unfold outside, then slide in along the heading). Each is sampled every
    ``dt`` [s] and checked with ``mj_collision``.
    """
    q_from = np.asarray(q_from, dtype=float)
    q_to = np.asarray(q_to, dtype=float)
    plans: list[list[np.ndarray]] = [
        [q_to],
        [np.concatenate([q_from[BASE], q_to[ARM]]), q_to],
        [np.concatenate([q_to[BASE], q_from[ARM]]), q_to],
    ]
    for retreat in retreats_m:
        for q_ref in (q_from, q_to):
            heading = np.array([math.cos(q_ref[2]), math.sin(q_ref[2])])
            back = q_ref.copy()
            back[BASE_XY] -= retreat * heading
            folded = np.concatenate([back[BASE], STOWED_ARM])
            if q_ref is q_from:
                plans.append([back, folded, np.concatenate([q_to[BASE], STOWED_ARM]), q_to])
            else:
                plans.append([np.concatenate([q_from[BASE], STOWED_ARM]), folded, back, q_to])
    for waypoints in plans:
        traj = chain_move(ik, qpos, q_from, waypoints, base, arm, dt)
        if traj is not None:
            return traj
    return None


def chain_move(
    ik: LampIK,
    qpos: np.ndarray,
    q_from: np.ndarray,
    waypoints: Sequence[np.ndarray],
    base: BaseLimits,
    arm: JointLimits,
    dt: float,
) -> PiecewiseTrajectory | None:
    """Rest-to-rest :func:`robot_move` legs from ``q_from`` through ``waypoints`` (robot
    joints), or None when the chain collides (sampled every ``dt`` [s], ``mj_collision``)."""
    traj: PiecewiseTrajectory | None = None
    q = np.asarray(q_from, dtype=float)
    for w in waypoints:
        if np.allclose(w, q, atol=1e-9):
            continue
        leg = robot_move(q, w, base, arm)
        traj = leg if traj is None else traj.then(leg)
        q = leg.final
    if traj is None:
        return hold(q_from, 0.0)
    return None if _move_collides(ik, qpos, traj, dt) else traj


def plan_sweep(
    ik: LampIK,
    qpos: np.ndarray,
    surface: SemanticSurface,
    config: SweepConfig | None = None,
    criterion: DoseCriterion | None = None,
    *,
    base_limits: BaseLimits | None = None,
    arm_limits: JointLimits | None = None,
    total_dwell_s: float | None = None,
    candidate_cache: dict | None = None,
) -> SweepPlan:
    """Plan the sweep of one surface from the configuration ``qpos``: its geometry
    (:func:`sweep_geometry`) timed with the analytic dwell or ``total_dwell_s``
    (:meth:`SweepGeometry.timed`).

    Args:
        ik: The lamp IK of the scene's model.
        qpos: Full ``qpos`` now (the robot at its approach pose, usually stowed).
        surface: The surface.
        config: Sweep settings.
        criterion: Φ_target and the area fraction the dwell must achieve (default: the default
            pathogen preset, all of the area).
        base_limits: Base limits (default: the robot's).
        arm_limits: Arm limits (default: the robot's, ranges from the model).
        total_dwell_s: Impose the total dwell [s] (split evenly over the viewpoints) instead of
            the analytic one, e.g. the ``dwell_s`` a plan gave; the viewpoints are still chosen
            by the analytic model.
        candidate_cache: See :func:`sweep_geometry`.

    Raises:
        UnreachableError: no candidate's viewpoints can all be reached without collision; the
            message names the surface and the last IK failure.
    """
    geometry = sweep_geometry(
        ik,
        qpos,
        surface,
        config,
        criterion,
        base_limits=base_limits,
        arm_limits=arm_limits,
        candidate_cache=candidate_cache,
    )
    return geometry.timed(total_dwell_s)


def sweep_geometry(
    ik: LampIK,
    qpos: np.ndarray,
    surface: SemanticSurface,
    config: SweepConfig | None = None,
    criterion: DoseCriterion | None = None,
    *,
    base_limits: BaseLimits | None = None,
    arm_limits: JointLimits | None = None,
    candidate_cache: dict | None = None,
) -> SweepGeometry:
    """The viewpoints and moves of the sweep of one surface from ``qpos``, without the dwells.

    The choice of the viewpoints, the IK and the collision checks of the moves do not depend on
    the dwell, so one geometry serves every dwell a plan asks for (:meth:`SweepGeometry.timed`).

    Args:
        ik, qpos, surface, config, criterion, base_limits, arm_limits: As :func:`plan_sweep`.
        candidate_cache: A dict the caller keeps to reuse :func:`viewpoint_candidates` across
            calls (keyed by the surface's exact geometry, the tilt, the config and the
            criterion, so one dict may serve several scenes and configs).

    Raises:
        UnreachableError: As :func:`plan_sweep`.
    """
    cfg = config or SweepConfig()
    default_base, default_arm = robot_joint_limits(ik.index.joint_range)
    base = base_limits or default_base
    arm = arm_limits or default_arm
    crit = criterion if criterion is not None else DoseCriterion()
    key_of_surface = (*surface_key(surface), cfg, crit)
    adr = ik.index.qpos_adr
    qpos = np.asarray(qpos, dtype=float)
    q_start = qpos[adr].copy()
    base_xy = q_start[BASE_XY] + ik.base_origin_xy
    groups: list[list[SweepCandidate]] = []
    for tilt in cfg.tilts_deg:
        directions: list[np.ndarray | None] = (
            [None] if tilt == 0 else list(tilt_directions(surface, base_xy))
        )
        for direction in directions:
            tag = None if direction is None else tuple(np.round(direction, 6))
            cache_key = (*key_of_surface, float(tilt), tag)
            if candidate_cache is not None and cache_key in candidate_cache:
                found = candidate_cache[cache_key]
            else:
                found = viewpoint_candidates(
                    surface, cfg, crit, tilt_deg=float(tilt), tilt_toward=direction
                )
                if candidate_cache is not None:
                    candidate_cache[cache_key] = found
            groups.append(found)
    last_error = "no candidate viewpoints light the surface"
    failed: dict[tuple[float, ...], str] = {}
    # At equal estimates the smaller tilt (its group listed first) is tried first.
    for candidate in ranked_candidates(groups, cfg.max_candidates):
        dwells = candidate.allocation().dwells_s
        held = [
            (vp, float(d))
            for vp, d in _serpentine(
                list(zip(candidate.viewpoints, dwells, strict=True)), candidate.grid
            )
            if d > 0
        ]
        work = qpos.copy()
        solutions: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
        try:
            for (pos, axis), _ in held:
                key = tuple(np.round(np.concatenate([pos, axis]), 4))
                if key in failed:
                    # The same viewpoint failed in a cheaper candidate (its seeds do not depend
                    # on the previous viewpoint except for the heading of horizontal surfaces).
                    raise UnreachableError(failed[key])
                try:
                    sol = ik.solve(work, pos, axis, name=surface.id)
                except UnreachableError as err:
                    failed[key] = str(err)
                    raise
                work[adr] = sol.q
                solutions.append((np.asarray(pos), np.asarray(axis), sol.q))
        except UnreachableError as err:
            last_error = str(err)
            continue
        moves = _moves(ik, qpos, q_start, [q for _, _, q in solutions], base, arm, cfg)
        if moves is None:
            last_error = f"no collision-free move between the viewpoints of {surface.id}"
            continue
        first_axis = candidate.viewpoints[0][1]
        tilt_deg = math.degrees(
            math.acos(float(np.clip(-(first_axis @ surface.normal), -1.0, 1.0)))
        )
        logger.debug(
            "%s: standoff %.2f m, grid %s, tilt %.0f deg, analytic dwell %.1f s in all",
            surface.id,
            candidate.standoff_m,
            candidate.grid,
            tilt_deg,
            sum(d for _, d in held),
        )
        return SweepGeometry(
            surface.id,
            candidate.standoff_m,
            candidate.grid,
            tuple(solutions),
            moves,
            tuple(d for _, d in held),
            crit.target_mj_per_cm2,
            cfg.dwell_margin,
            tilt_deg,
        )
    raise UnreachableError(f"no sweep of {surface.id} is feasible: {last_error}")


def _serpentine(vps: list, grid: tuple[int, int]) -> list:
    """Order a row-major grid of viewpoints as a serpentine (boustrophedon): shorter moves."""
    nu, nv = grid
    out = []
    for i in range(nu):
        row = vps[i * nv : (i + 1) * nv]
        out.extend(row if i % 2 == 0 else row[::-1])
    return out


def _moves(
    ik: LampIK,
    qpos: np.ndarray,
    q_start: np.ndarray,
    targets: list[np.ndarray],
    base: BaseLimits,
    arm: JointLimits,
    cfg: SweepConfig,
) -> tuple[PiecewiseTrajectory, ...] | None:
    """The collision-free moves from ``q_start`` to each viewpoint configuration in turn and
    from the last back to where the sweep began (a free cell of the navigation grid) with the
    arm stowed, or None. Each move starts at the exact end of the one before (a hold there
    does not change it), so the moves do not depend on the dwells."""
    dt = cfg.collision_check_dt_s
    if not targets:
        return None
    moves: list[PiecewiseTrajectory] = []
    q = q_start.copy()
    for vp_q in targets:
        target = vp_q.copy()
        target[YAW] = q[YAW] + float(wrap_angle(target[YAW] - q[YAW]))
        move = safe_move(ik, qpos, q, target, base, arm, dt)
        if move is None:
            return None
        moves.append(move)
        q = move.final
    stow = np.concatenate([q_start[BASE], STOWED_ARM])
    stow[YAW] = q[YAW] + float(wrap_angle(stow[YAW] - q[YAW]))
    move = safe_move(ik, qpos, q, stow, base, arm, dt)
    if move is None:
        return None
    moves.append(move)
    return tuple(moves)
