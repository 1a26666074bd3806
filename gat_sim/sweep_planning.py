"""An executor's sweep planning: the sweep of a surface from a robot configuration.

:class:`SweepPlanner` is the part of :class:`gat_sim.executor.Executor` that plans sweeps, not
the part that runs them: :meth:`SweepPlanner.plan` (a surface from a configuration, the
geometry cached per surface and configuration until an object moves and shared with the
episode's other executors through a :class:`~gat_sim.sweep_store.SweepStore`),
:meth:`SweepPlanner.planned` (the temporal level's estimate: from the object's approach pose,
arm stowed, or from another approach pose with the drives there and back) and
:meth:`SweepPlanner.alternative` (the nearby approach poses a DISINFECT tries when no sweep works
from where it is). It reads the executor's world (surfaces where they are now, grid, IK, limits,
configuration) and never moves the robot.
"""

from __future__ import annotations

import dataclasses
import time
from typing import TYPE_CHECKING

import numpy as np

from gat_sim.approach import approach_candidates
from gat_sim.errors import UnreachableError
from gat_sim.navigation import Path2D, plan_path, starting_at
from gat_sim.robot import BASE, STOWED_ARM
from gat_sim.surfaces import SemanticSurface
from gat_sim.sweep import SweepGeometry, SweepPlan, sweep_geometry
from gat_sim.sweep_store import SweepStore, configuration_key
from gat_sim.tasks import object_of
from gat_sim.trajectory import base_trajectory

if TYPE_CHECKING:
    from gat_sim.executor import Executor

__all__ = ["ALTERNATIVE_POSES", "LOCAL_MOVE_MAX_M", "SweepPlanner"]

#: Longest drive [m] a DISINFECT makes on its own to reach a better approach pose of its surface.
LOCAL_MOVE_MAX_M = 3.0
#: How many other approach poses of a surface a DISINFECT tries when none works from where it is.
ALTERNATIVE_POSES = 3


class SweepPlanner:
    """The sweep planning of one executor (module docstring).

    Args:
        executor: The executor whose world the sweeps are planned in.
        store: Sweep geometries shared with the episode's other executors.
    """

    def __init__(self, executor: Executor, store: SweepStore) -> None:
        self._ex = executor
        self.store = store
        self._cache: dict[tuple[object, ...], SweepGeometry | str] = {}
        #: Per surface id, the surface a sweep is planned on when none of the surface itself is
        #: feasible: a perceived surface's measured extent without the coverage margin
        #: (:mod:`gat_sim.perception.instances`; ``envs.perceived`` fills it). The margin covers
        #: the measurement's error where the arm can reach; where it cannot, the measured plane
        #: is still swept.
        self.fallback: dict[str, SemanticSurface] = {}
        #: Wall-clock time spent planning sweeps (IK, moves) [s], for benchmarks.
        self.planning_wall_s = 0.0

    def clear(self) -> None:
        """Forget the cached sweeps (an object moved)."""
        self._cache.clear()

    def plan(
        self,
        surface_id: str,
        qpos: np.ndarray | None = None,
        *,
        total_dwell_s: float | None = None,
    ) -> SweepPlan:
        """The sweep of a surface from ``qpos`` (default: now); raises UnreachableError.

        The sweep's geometry (:class:`~gat_sim.sweep.SweepGeometry`) and failures are cached per
        surface and robot configuration until an object moves, then timed with the dwell asked
        for; a geometry another executor of the episode planned is reused when it is collision
        free here (:mod:`gat_sim.sweep_store`). So the estimate and the execution plan it once.
        When no sweep of the surface is feasible and it has a :attr:`fallback`, the sweep is
        the fallback's.
        """
        ex = self._ex
        surfaces = ex.current_surfaces()
        surface = next((s for s in surfaces if s.id == surface_id), None)
        if surface is None:
            valid = sorted(s.id for s in surfaces)
            raise UnreachableError(f"unknown surface {surface_id!r}; surfaces: {valid}")
        q = ex.data.qpos.copy() if qpos is None else np.asarray(qpos, dtype=float)
        key = (surface_id, configuration_key(q[ex.index.qpos_adr]))
        cached = self._cache.get(key)
        if isinstance(cached, SweepGeometry):
            return cached.timed(total_dwell_s)
        if isinstance(cached, str):
            raise UnreachableError(cached)
        started = time.perf_counter()
        ex.ik.sync_mocap(ex.data)
        fallback = self.fallback.get(surface_id)
        try:
            try:
                geometry = self._geometry(surface, q)
            except UnreachableError:
                if fallback is None:
                    raise
                geometry = self._geometry(fallback, q)
        except UnreachableError as err:
            self._cache[key] = str(err)
            raise
        finally:
            self.planning_wall_s += time.perf_counter() - started
        self._cache[key] = geometry
        return geometry.timed(total_dwell_s)

    def _geometry(self, surface: SemanticSurface, q: np.ndarray) -> SweepGeometry:
        """The sweep geometry of ``surface`` from ``q``: another executor's (the store) when it
        is collision free here, else planned; raises UnreachableError."""
        ex = self._ex
        cfg = ex.config
        shared = SweepStore.key(surface, cfg.sweep, cfg.criterion, q[ex.index.qpos_adr])
        geometry = self.store.find(shared, ex.ik, q, cfg.sweep.collision_check_dt_s)
        if geometry is None:
            geometry = sweep_geometry(
                ex.ik,
                q,
                surface,
                cfg.sweep,
                cfg.criterion,
                base_limits=ex.base_limits,
                arm_limits=ex.arm_limits,
                candidate_cache=self.store.candidates,
            )
            self.store.add(shared, ex.ik, geometry)
        return geometry

    def planned(self, surface_id: str, *, total_dwell_s: float | None = None) -> SweepPlan:
        """The sweep of a surface from its object's approach pose, arm stowed: what the
        planner's temporal level uses (``planned_time_s``). Raises UnreachableError.

        When no sweep works from the object's approach pose, a DISINFECT drives a short way to
        another approach pose of the surface, sweeps from there (:meth:`gat_sim.executor.Executor._sweep_elsewhere`) and
        drives back; the plan returned is then that drive (lamp shuttered, arm stowed), the sweep
        from there and the drive back (the two drives' time in
        :attr:`~gat_sim.sweep.SweepPlan.reposition_s`), so ``planned_time_s`` is what the
        DISINFECT takes and it ends where it began. (Its yaw at the start may differ from
        the approach pose's by whole turns; it is an estimate, the execution re-plans.)
        """
        ex = self._ex
        pose = ex.approach_pose_of(object_of(surface_id))
        q = ex.data.qpos.copy()
        q[ex.index.qpos_adr] = [*pose, *STOWED_ARM]
        try:
            return self.plan(surface_id, q, total_dwell_s=total_dwell_s)
        except UnreachableError:
            found = self.alternative(surface_id, np.asarray(pose, dtype=float), q)
            if found is None:
                raise
        _, path, plan = found
        start = plan.trajectory.position(0.0)
        drive = base_trajectory(path.waypoints, float(pose[2]), float(start[2]), ex.base_limits)
        turns = float(start[2] - drive.final[2])
        if abs(turns) > 1e-6:  # whole turns: start the estimate that many turns off
            drive = base_trajectory(
                path.waypoints, float(pose[2]) + turns, float(start[2]), ex.base_limits
            )
        lead = drive.extended(np.asarray(STOWED_ARM))
        # ... and back to the approach pose at the end, as the DISINFECT does.
        end = plan.trajectory.final
        back_xy = starting_at(end[:2], plan_path(ex.grid, end[BASE], pose).waypoints)
        back = base_trajectory(back_xy, float(end[2]), float(pose[2]), ex.base_limits).extended(
            np.asarray(STOWED_ARM)
        )
        t0 = lead.duration_s
        return dataclasses.replace(
            plan,
            trajectory=lead.then(plan.trajectory).then(back),
            lamp_intervals_s=tuple((a + t0, b + t0) for a, b in plan.lamp_intervals_s),
            reposition_s=t0 + back.duration_s,
        )

    def alternative(
        self,
        surface_id: str,
        base_pose: np.ndarray,
        qpos: np.ndarray,
        dwell_s: float | None = None,
    ) -> tuple[tuple[float, float, float], Path2D, SweepPlan] | None:
        """Another approach pose of the surface (the first :data:`ALTERNATIVE_POSES`, nearest
        the base pose (x, y, yaw) first, within a path of :data:`LOCAL_MOVE_MAX_M`) from which
        a sweep works: (pose, grid path to it, plan from it, arm stowed), or None. ``qpos``
        gives the non-robot DOFs."""
        ex = self._ex
        surface = next((s for s in ex.current_surfaces() if s.id == surface_id), None)
        if surface is None:
            return None
        poses = approach_candidates(
            ex.grid,
            surface,
            ex.config.approach_standoff_m,
            reach_m=ex.config.approach_reach_m,
            prefer_xy=(base_pose[0], base_pose[1]),
        )
        for pose in poses[:ALTERNATIVE_POSES]:
            q = np.asarray(qpos, dtype=float).copy()
            q[ex.index.qpos_adr] = [*pose, *STOWED_ARM]
            try:
                path = plan_path(ex.grid, base_pose[BASE], pose)
                plan = self.plan(surface_id, q, total_dwell_s=dwell_s)
            except UnreachableError:
                continue
            if path.length_m > LOCAL_MOVE_MAX_M:
                continue
            return pose, path, plan
        return None
