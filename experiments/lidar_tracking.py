"""The agent's LiDAR tracker: people (for people-aware scheduling) and static obstacles off the
believed map (for discovery), from the episode's one LiDAR at :data:`TRACK_PERIOD_S`."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import mujoco

from envs.disinfection import DisinfectionEnv
from gat_sim.errors import PlanningError
from gat_sim.executor import Executor
from gat_sim.knowledge import KnowledgeView
from gat_sim.people_tracking import PeopleTracker

__all__ = ["TRACK_PERIOD_S", "Tracking", "attach_tracker"]

#: Simulated time between the tracker's LiDAR scans [s] (4 Hz; the LiDAR turns at 10 Hz): a
#: person at 1.2 m/s walks 0.3 m between scans.
TRACK_PERIOD_S = 0.25


@dataclass
class Tracking:
    """A tracker and the executor observer that feeds it (remove it when the loop ends)."""

    tracker: PeopleTracker
    observer: Callable[[Executor], None]


def attach_tracker(u: DisinfectionEnv, ex: Executor) -> Tracking:
    """A people tracker on the believed map, fed by LiDAR scans at :data:`TRACK_PERIOD_S`
    through an executor observer (so it sees people during every motion and hold), from the
    episode's one LiDAR, :attr:`gat_sim.executor.Executor.lidar`."""
    view = u.knowledge
    if view is None:
        raise PlanningError("reset the environment before running the loop")
    tracker = PeopleTracker(view.grid(ex.config.grid_resolution_m))
    lidar = ex.lidar  # the episode's one LiDAR (its noise stream is the scene's)
    last = [-math.inf]
    mapped = [_map_key(view)]

    def observe(e: Executor) -> None:
        if e.time_s - last[0] < TRACK_PERIOD_S:
            return
        last[0] = e.time_s
        if u.knowledge is not None and _map_key(u.knowledge) != mapped[0]:
            # A PERCEIVE moved an object in the believed map: its returns are the map now.
            mapped[0] = _map_key(u.knowledge)
            tracker.static_map = u.knowledge.grid(e.config.grid_resolution_m)
        mujoco.mj_kinematics(e.model, e.data)  # people's bodies follow their mocap
        scan = lidar.scan(e.data)
        tracker.update(lidar.to_world(e.data, scan.points_m), e.time_s)

    ex.observers.append(observe)
    return Tracking(tracker, observe)


def _map_key(view: KnowledgeView) -> tuple[tuple[str, float, float, float], ...]:
    """What the believed map's obstacles depend on: the present objects and their poses."""
    return tuple((o.id, o.pose.x, o.pose.y, o.pose.yaw) for o in view.present_objects())
