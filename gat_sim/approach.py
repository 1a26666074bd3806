"""Where the base stands to irradiate a surface, and the planner's graph G between those poses.

An *approach pose* is a free base pose in front of a surface, facing it (:func:`approach_pose`);
an object's approach pose (:func:`object_approach_pose`) is the NAVIGATE goal of the executor and
a node of the planner's graph G. :func:`planning_graph` is the one builder of G: node 0 the robot,
then the approach poses of the objects, with geodesic lengths on an occupancy grid
(:func:`gat_sim.navigation.distance_matrix`), and the time the base takes to drive each of them
(:func:`leg_time_s`: the jerk-limited trajectory the executor drives, turn to the next pose's yaw
included). The knowledge view builds it on the believed map
(:meth:`gat_sim.knowledge.KnowledgeView.planning_graph`, what the env gives the planner), the
executor on the true room (:meth:`gat_sim.executor.Executor.planning_graph`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import NamedTuple

import numpy as np

from gat_sim.errors import InvalidArgumentError, UnreachableError
from gat_sim.navigation import OccupancyGrid, geodesic_legs
from gat_sim.robot import base_limits_of
from gat_sim.surfaces import SemanticSurface
from gat_sim.trajectory import BaseLimits, base_trajectory

__all__ = [
    "ROBOT_NODE",
    "SIDEWAYS_MIN_NORMAL_XY",
    "PlanningGraph",
    "approach_candidates",
    "approach_pose",
    "leg_time_s",
    "object_approach_pose",
    "planning_graph",
]

#: A surface whose outward normal has a horizontal part longer than this (tilted over ~12° from
#: horizontal) faces sideways: it is approached along its normal, not from a preferred side.
SIDEWAYS_MIN_NORMAL_XY = 0.2
# Approach directions farther than this from a sideways normal are not tried: the lamp could not
# face the surface from there [deg].
_MAX_APPROACH_ANGLE_DEG = 60.0
#: Name of node 0 of G, the robot where it stands.
ROBOT_NODE = "robot"

Pose = tuple[float, float, float]


def approach_candidates(
    grid: OccupancyGrid,
    surface: SemanticSurface,
    standoff_m: float,
    *,
    reach_m: float = 0.0,
    prefer_xy: Sequence[float] | None = None,
    n_directions: int = 24,
    max_extra_m: float = 0.6,
    step_m: float = 0.05,
) -> list[tuple[float, float, float]]:
    """Every free base pose in front of a surface, facing it, best first (one per direction).

    The base stands on the surface's outward side at horizontal distance
    ``standoff_m * |n_h| + reach_m`` from the surface center (``n_h`` the horizontal part of the
    outward normal; ``reach_m`` the horizontal distance from the base center to the lamp when the
    arm points forward), with yaw such that the base's +x axis (the arm's plane) points at the
    surface center. Directions are ranked by their angle to the outward normal (for a horizontal
    surface, whose normal has no horizontal part, to the direction of ``prefer_xy``, e.g. the
    robot or the room center); in each direction the nearest free distance is taken, growing by
    ``step_m`` up to ``max_extra_m``. Directions more than 60° from a non-vertical normal are not
    tried (the lamp could not face the surface).

    Args:
        grid: The occupancy grid.
        surface: The surface to irradiate.
        standoff_m: Lamp-to-surface distance along the normal in [m].
        reach_m: Horizontal distance from the base center to the lamp face in [m].
        prefer_xy: Preferred side for horizontal surfaces (world xy in [m]); default +x.
        n_directions: Number of candidate directions around the surface.
        max_extra_m: How much farther than nominal the base may stand [m].
        step_m: Distance increment [m].

    Returns:
        (x [m], y [m], yaw [rad]) poses, possibly empty.
    """
    if not (math.isfinite(standoff_m) and standoff_m > 0):
        raise InvalidArgumentError(f"standoff_m must be > 0 m, got {standoff_m}")
    if n_directions < 1:
        raise InvalidArgumentError(f"n_directions must be >= 1, got {n_directions}")
    c_xy = np.asarray(surface.center[:2], dtype=float)
    n_h = np.asarray(surface.normal[:2], dtype=float)
    horiz = float(np.linalg.norm(n_h))
    if horiz > SIDEWAYS_MIN_NORMAL_XY:
        pref = n_h / horiz
        max_angle = math.radians(_MAX_APPROACH_ANGLE_DEG)
    else:
        p = np.asarray(prefer_xy[:2], dtype=float) - c_xy if prefer_xy is not None else None
        if p is not None and np.linalg.norm(p) > 1e-9:
            pref = p / np.linalg.norm(p)
        else:
            pref = np.array([1.0, 0.0])
        max_angle = math.pi
    base_angle = math.atan2(pref[1], pref[0])
    offsets = [
        (2 * math.pi * k / n_directions + math.pi) % (2 * math.pi) - math.pi
        for k in range(n_directions)
    ]
    offsets = sorted((o for o in offsets if abs(o) <= max_angle + 1e-9), key=abs)
    nominal = standoff_m * horiz + reach_m
    out = []
    for off in offsets:
        a = base_angle + off
        direction = np.array([math.cos(a), math.sin(a)])
        for extra in np.arange(0.0, max_extra_m + 1e-9, step_m):
            xy = c_xy + (nominal + extra) * direction
            if grid.is_free(xy):
                yaw = math.atan2(-direction[1], -direction[0])
                out.append((float(xy[0]), float(xy[1]), float(yaw)))
                break
    return out


def approach_pose(
    grid: OccupancyGrid,
    surface: SemanticSurface,
    standoff_m: float,
    *,
    reach_m: float = 0.0,
    prefer_xy: Sequence[float] | None = None,
    n_directions: int = 24,
    max_extra_m: float = 0.6,
    step_m: float = 0.05,
) -> tuple[float, float, float]:
    """The best free base pose in front of a surface, facing it (see :func:`approach_candidates`).

    Returns:
        (x [m], y [m], yaw [rad]).

    Raises:
        UnreachableError: no candidate pose is free; the message names the surface.
    """
    poses = approach_candidates(
        grid,
        surface,
        standoff_m,
        reach_m=reach_m,
        prefer_xy=prefer_xy,
        n_directions=n_directions,
        max_extra_m=max_extra_m,
        step_m=step_m,
    )
    if not poses:
        nominal = standoff_m * float(np.linalg.norm(surface.normal[:2])) + reach_m
        raise UnreachableError(
            f"no free approach pose for surface {surface.id}: tried {n_directions} directions at "
            f"{nominal:.2f}-{nominal + max_extra_m:.2f} m from its center"
        )
    return poses[0]


def object_approach_pose(
    grid: OccupancyGrid,
    surfaces: Sequence[SemanticSurface],
    standoff_m: float,
    *,
    reach_m: float = 0.0,
    prefer_xy: Sequence[float] | None = None,
) -> tuple[float, float, float]:
    """The approach pose of an object (the NAVIGATE goal, a node of the distance matrix).

    The object's reference surface is its largest surface with a horizontal normal (a chair's
    back: the robot stands on the seat side) or, when it has none, its largest surface (a table
    top, a shelf), approached from the ``prefer_xy`` side. Sweeps of the other surfaces start from
    this pose and move the base locally (:mod:`gat_sim.sweep`).

    Raises:
        InvalidArgumentError: no surfaces.
        UnreachableError: no free pose in front of the reference surface.
    """
    if not surfaces:
        raise InvalidArgumentError("an object needs at least one surface for an approach pose")
    vertical = [s for s in surfaces if float(np.linalg.norm(s.normal[:2])) > SIDEWAYS_MIN_NORMAL_XY]
    ref = max(vertical or list(surfaces), key=lambda s: s.area_m2)
    return approach_pose(grid, ref, standoff_m, reach_m=reach_m, prefer_xy=prefer_xy)


class PlanningGraph(NamedTuple):
    """The graph G of the planner's spatial level.

    Attributes:
        names: Node names: :data:`ROBOT_NODE`, then the object ids.
        distance_m: (n + 1, n + 1) geodesic lengths [m] (``inf`` where no path exists).
        poses: Approach pose (x [m], y [m], yaw [rad]) of each object id.
        travel_time_s: (n + 1, n + 1) durations [s] of driving each leg (:func:`leg_time_s`,
            symmetric, zero diagonal; ``inf`` where no path exists): the temporal level's travel
            times.
    """

    names: list[str]
    distance_m: np.ndarray
    poses: dict[str, Pose]
    travel_time_s: np.ndarray


def leg_time_s(
    path_xy: np.ndarray, start_yaw: float, goal_yaw: float, limits: BaseLimits | None = None
) -> float:
    """Duration [s] of the base trajectory the executor drives along a path
    (:func:`gat_sim.trajectory.base_trajectory`: rest to rest on every straight piece, the turn
    from ``start_yaw`` to ``goal_yaw`` [rad] shared among them), with the robot's limits
    (default :func:`gat_sim.robot.base_limits_of`, the executor's). The arm is not moved: a
    NAVIGATE of a plan starts with the arm stowed (at the start, and after every DISINFECT, which
    ends folded), so the executor's fold before a drive takes no time there.

    The duration is the same in both directions (the reversed path with the reversed turn is the
    same set of rest-to-rest problems).
    """
    limits = base_limits_of() if limits is None else limits
    return base_trajectory(path_xy, start_yaw, goal_yaw, limits).duration_s


def planning_graph(
    grid: OccupancyGrid,
    start: Sequence[float],
    surfaces_of: Mapping[str, Sequence[SemanticSurface]],
    *,
    standoff_m: float,
    reach_m: float,
    prefer_xy: Sequence[float] | None = None,
    base_limits: BaseLimits | None = None,
) -> PlanningGraph:
    """G from the robot at ``start`` (x, y[, yaw]) to the approach poses of the objects in
    ``surfaces_of`` (object id -> its surfaces), in that order, on ``grid``.

    Args:
        grid: The occupancy grid (the believed map, or the true room).
        start: The robot's pose [m, m(, rad)]; without a yaw, the first leg's turn is not timed.
        surfaces_of: The objects and their surfaces.
        standoff_m: Stand-off used to place approach poses [m].
        reach_m: Horizontal distance from the base center to the lamp, arm forward [m].
        prefer_xy: Side from which objects with only horizontal surfaces are approached (the
            robot's start position, so that the poses do not depend on the query order).
        base_limits: The base's limits for the travel times (default: the robot's,
            :func:`gat_sim.robot.base_limits_of`).

    Raises:
        UnreachableError: an object has no free approach pose (named).
    """
    poses = {
        oid: object_approach_pose(grid, surfaces, standoff_m, reach_m=reach_m, prefer_xy=prefer_xy)
        for oid, surfaces in surfaces_of.items()
    }
    names = [ROBOT_NODE, *surfaces_of]
    nodes = [tuple(float(v) for v in start), *poses.values()]
    distance, legs = geodesic_legs(grid, nodes, names=names)
    times = np.where(np.isfinite(distance), 0.0, np.inf)
    for (i, j), path in legs.items():  # i < j: node j is an approach pose, with a yaw
        goal_yaw = float(nodes[j][2])
        start_yaw = float(nodes[i][2]) if len(nodes[i]) > 2 else goal_yaw
        times[i, j] = times[j, i] = leg_time_s(path, start_yaw, goal_yaw, base_limits)
    return PlanningGraph(names, distance, poses, times)
