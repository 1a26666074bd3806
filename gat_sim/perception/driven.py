"""The vision system run by the executor's PERCEIVE: every scan and view is driven to and held.

:class:`DrivenPerception` is an :attr:`gat_sim.executor.Executor.perceive_hook`. It takes two
PERCEIVE targets (the others fall through to the executor's hold):

- ``PERCEIVE room`` (:data:`gat_sim.knowledge.ROOM_TARGET`): the room's exploration
  (:meth:`~gat_sim.perception.perceiver.Perceiver.explore`). The robot drives (path planning and
  the base trajectory of a NAVIGATE, lamp off) to each pose of the exploration grid, in a
  serpentine order, and holds still for one LiDAR scan (``perceive_s`` of the executor's config,
  one revolution plus the pipeline's time); a pose it cannot reach, or one next to an obstacle
  already seen, is skipped. The candidate regions are :attr:`DrivenPerception.regions`.
- ``PERCEIVE region_<kk>``: next-best views around the region
  (:meth:`~gat_sim.perception.perceiver.Perceiver.perceive_region`). For each view the robot
  folds the arm's shoulder and wrist, lowers the lift to
  :data:`gat_sim.robot.TRAVEL_LIFT_MAX_M` if it is higher, drives to the view's base pose (unless
  the base stands there already, within :data:`SAME_BASE_M` and :data:`SAME_YAW`: then the arm
  moves alone), raises the arm to the
  view's joints (a collision-checked joint move, :func:`gat_sim.sweep.safe_move`) and holds still for the capture
  (``perceive_s`` again: a depth frame and an RGB frame with the detector). A view it cannot
  reach or whose arm move collides is not captured (the next-best view is chosen without it).
  **The arm moves on the way**: when nobody is within the interlock's radius of the path's
  first and last legs, the drive to a view is one chain of rest-to-rest moves along the planned
  path (:func:`gat_sim.sweep.chain_move`, collision-checked as the arm's moves are) in which the
  arm folds while the base drives the first leg, stays folded on the legs between, and rises to
  the view's joints on the last (a one-leg path: it goes there directly), instead of folding
  with the base standing, driving, and raising with the base standing: those two arm moves were
  half of perceiving's time (no-prior seeds 0 and 1: 484 of 921 s and 463 of 925 s, about 10 of
  a view's 17 s). A chain that collides, or near people, falls back to the stand-still moves.
  Counted in :attr:`DrivenPerception.arm_on_the_way`.

So perceiving costs simulated time as any motion does (the time budget counts it, bystanders
pause it, the recorder sees it), in both execution modes; the capture renders from where the
robot really is. Wall time of rendering, detection, fusion and fitting is kept in
:attr:`DrivenPerception.wall_s` (reported, not simulated).

Results: :meth:`DrivenPerception.objects` fits the planes of every confirmed track
(:meth:`~gat_sim.perception.perceiver.Perceiver.results`), once per change of the tracks.
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable, Mapping
from typing import TYPE_CHECKING

import numpy as np

from gat_sim.control import ControlAbort
from gat_sim.execution_config import SubtaskResult
from gat_sim.fsm import ExecEvent
from gat_sim.knowledge import REGION_PREFIX, ROOM_TARGET
from gat_sim.perception.perceiver import PerceivedObject, Perceiver, PerceiverConfig
from gat_sim.perception.viewpoints import Region
from gat_sim.robot import ARM, BASE, YAW
from gat_sim.sweep import chain_move, safe_move
from gat_sim.tasks import Op, Subtask
from gat_sim.trajectory import PiecewiseTrajectory, hold, path_poses

if TYPE_CHECKING:
    from gat_sim.executor import Executor

__all__ = ["DrivenPerception"]

log = logging.getLogger(__name__)

#: A view's base pose within this of the base's [m] and [rad] is where the base stands: no
#: drive (1 cm and 1 degree; views of one region differ by a ring position, 0.4 m or more,
#: or by their arm joints alone).
SAME_BASE_M = 0.01
SAME_YAW = math.radians(1.0)


class DrivenPerception:
    """The perception of one episode, driven by the executor (see the module docstring).

    Args:
        executor: The episode's executor (its model, data, LiDAR and motion).
        labels: True category name per object id (the detector's simulated truth).
        config: The pipeline's settings.
        wanted: Whether the agent needs the surfaces of an object of a category label: a
            region whose object it does not want is left after a glance
            (:meth:`~gat_sim.perception.perceiver.Perceiver.perceive_region`); None: every
            region is perceived in full.
    """

    def __init__(
        self,
        executor: Executor,
        labels: Mapping[str, str],
        config: PerceiverConfig | None = None,
        wanted: Callable[[str], bool] | None = None,
    ) -> None:
        self.executor = executor
        self.wanted = wanted
        self.perceiver = Perceiver(
            executor.model, executor.scene.room, labels, executor.scene.seed, config
        )
        #: Candidate regions of the room's exploration (empty before it).
        self.regions: list[Region] = []
        #: Captures taken, LiDAR scans taken, views that could not be reached.
        self.views = 0
        self.scans = 0
        self.skipped = 0
        #: Views reached with the arm moving on the way (module docstring).
        self.arm_on_the_way = 0
        #: Simulated time spent perceiving [s] (motion and holds of PERCEIVE room / region).
        self.time_s = 0.0
        #: Wall time of the vision pipeline and its motions [s].
        self.wall_s = 0.0
        self._results: list[PerceivedObject] | None = None

    # ---------------------------------------------------------------- the hook
    def __call__(self, ex: Executor, sub: Subtask, result: SubtaskResult) -> bool:
        """Run ``sub`` if it is a PERCEIVE of the room or of a region; False otherwise."""
        target = str(sub.target)
        if sub.op is not Op.PERCEIVE:
            return False
        if target == ROOM_TARGET:
            self._timed(ex, result, lambda: self._explore(ex, result))
            return True
        if target.startswith(REGION_PREFIX) and target[len(REGION_PREFIX) :].isdigit():
            k = int(target[len(REGION_PREFIX) :])
            if k >= len(self.regions):
                return False  # not a region of this exploration: the executor's hold
            self._timed(ex, result, lambda: self._perceive(ex, self.regions[k], result))
            return True
        return False

    def _timed(self, ex: Executor, result: SubtaskResult, run: Callable[[], None]) -> None:
        del result
        t0, w0 = ex.time_s, time.perf_counter()
        try:
            run()
        finally:
            self.time_s += ex.time_s - t0
            self.wall_s += time.perf_counter() - w0
            self._results = None

    def _explore(self, ex: Executor, result: SubtaskResult) -> None:
        def move(pose: tuple[float, ...]) -> bool:
            if not self._drive(ex, pose, result):
                return False
            self._hold(ex, result)
            self.scans += 1
            return True

        self.regions = self.perceiver.explore(ex.data, ex.lidar, move, ex._person_geom)

    def _perceive(self, ex: Executor, region: Region, result: SubtaskResult) -> None:
        def move(q: tuple[float, ...]) -> bool:
            target = np.asarray(q, dtype=float)
            # A view from where the base stands already (another lift or pitch of the last
            # one) needs only the arm's move: folding the arm to drive nowhere is skipped.
            here = ex.robot_q()[BASE]
            there = target[BASE]
            yaw_err = abs(math.remainder(float(there[2] - here[2]), math.tau))
            stays = float(np.hypot(*(there[:2] - here[:2]))) <= SAME_BASE_M and yaw_err <= SAME_YAW
            on_the_way = None if stays else self._drive_moving_arm(ex, target)
            if on_the_way is not None:
                self.arm_on_the_way += 1
                motion = on_the_way
            else:
                if not stays and not self._drive(ex, tuple(there), result, keep_lift=True):
                    return False
                now = ex.robot_q()
                arm = safe_move(
                    ex.ik,
                    ex.data.qpos.copy(),
                    now,
                    np.concatenate([now[BASE], target[ARM]]),
                    ex.base_limits,
                    ex.arm_limits,
                    ex.config.sweep.collision_check_dt_s,
                )
                if arm is None:
                    self.skipped += 1
                    return False
                motion = arm
            result.planned_time_s += motion.duration_s
            ex._follow(motion, result=result)
            self._hold(ex, result)
            self.views += 1
            return True

        self.perceiver.perceive_region(ex.data, region, move, self.wanted)

    def _drive_moving_arm(self, ex: Executor, target: np.ndarray) -> PiecewiseTrajectory | None:
        """The drive to the view's joints ``target`` with the arm moving on its first and last
        legs (module docstring), or None where people are near those legs, no path is found or
        the chain collides."""
        now = ex.robot_q()
        try:
            path = ex.path_to((float(target[0]), float(target[1]), float(target[2])), "view")
        except ControlAbort:
            return None
        poses = path_poses(path.waypoints, float(now[YAW]), float(target[YAW]))
        if len(poses) < 2:
            return None
        people = ex.control.bystanders_xy(ex.time_s)
        radius = ex.config.safety.radius_m
        for a, b in ((poses[0, :2], poses[1, :2]), (poses[-2, :2], poses[-1, :2])):
            if len(people) and _segment_distance_m(people, a, b) <= radius:
                return None
        travel = ex.travel_arm(keep_lift=True)
        waypoints = [np.concatenate([pose, travel]) for pose in poses[1:-1]]
        waypoints.append(np.asarray(target, dtype=float))
        return chain_move(
            ex.ik,
            ex.data.qpos.copy(),
            now,
            waypoints,
            ex.base_limits,
            ex.arm_limits,
            ex.config.sweep.collision_check_dt_s,
        )

    def _drive(
        self,
        ex: Executor,
        pose: tuple[float, ...],
        result: SubtaskResult,
        *,
        keep_lift: bool = False,
    ) -> bool:
        goal = (float(pose[0]), float(pose[1]), float(pose[2]))
        try:
            ex._drive(goal, f"view {np.round(goal, 2).tolist()}", result, keep_lift=keep_lift)
        except ControlAbort as abort:
            if abort.event is not ExecEvent.PATH_BLOCKED:
                raise
            self.skipped += 1
            log.debug("perception pose %s skipped: %s", goal, abort)
            return False
        return True

    def _hold(self, ex: Executor, result: SubtaskResult) -> None:
        traj = hold(ex.robot_q(), ex.config.perceive_s)
        result.planned_time_s += traj.duration_s
        ex._follow(traj, result=result)

    # ---------------------------------------------------------------- results
    def objects(self) -> list[PerceivedObject]:
        """The perceived objects so far (planes fitted once per change of the tracks)."""
        if self._results is None:
            w0 = time.perf_counter()
            self._results = self.perceiver.results()
            self.wall_s += time.perf_counter() - w0
        return list(self._results)

    @property
    def fitted(self) -> bool:
        """Whether the planes of the tracks as they are now are fitted: :meth:`objects` then
        returns them as they are, drawing no random numbers (a recorder may ask without changing
        the run)."""
        return self._results is not None

    def clouds(self) -> dict[str, np.ndarray]:
        """The fused cloud [m] (world frame, (N, 3)) of every perceived object, by its id: the
        points its planes were fitted to."""
        ids = {o.track: o.id for o in self.objects()}
        fusion = self.perceiver.config.fusion
        return {
            ids[t.index]: t.fused(fusion).points_m
            for t in self.perceiver.tracks.confirmed()
            if t.index in ids
        }

    def close(self) -> None:
        self.perceiver.close()


def _segment_distance_m(points: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    """The least distance [m] from ``points`` (n, 2) to the segment a-b."""
    ab = b - a
    length2 = float(ab @ ab)
    t = np.zeros(len(points)) if length2 == 0 else np.clip((points - a) @ ab / length2, 0, 1)
    return float(np.min(np.hypot(*(points - (a + t[:, None] * ab)).T)))
