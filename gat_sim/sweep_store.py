"""Sweep planning shared by the executors of one episode.

An episode has one executor on the true room and, for the planner's temporal level, executors on
the room as the knowledge view believes it (:func:`envs.planner_inputs.sweep_estimates`), rebuilt
whenever the knowledge changes. Each used to plan every sweep itself, so a sweep was planned
once for the estimate and again for its execution. A :class:`SweepStore` lets them share:

- the ranked viewpoint candidates (:func:`gat_sim.sweep_candidates.viewpoint_candidates`), a pure function of
  the surface's exact geometry, the sweep config and the dose criterion: shared as they are;
- the sweep geometries (:class:`gat_sim.sweep.SweepGeometry`), keyed by the surface's exact
  geometry (so only where the believed pose of its object is the true one), the config, the
  criterion and the robot's configuration rounded to 0.1 mm / 0.1 mrad (the executor's own cache
  key). A geometry planned in one room is reused in another only after its moves pass that
  room's own collision checks (:func:`gat_sim.sweep.geometry_collides`: every sample of every
  move, the viewpoints included, as the planner checks its own); otherwise the room plans its own
  and adds it. Failures are not shared: an obstacle of the believed room may be gone.

A geometry reused from the estimate starts where the estimate started (the object's approach
pose), which is within the key's rounding of where the executing robot stands.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from gat_sim.ik import LampIK
from gat_sim.pathogens import DoseCriterion
from gat_sim.surfaces import SemanticSurface
from gat_sim.sweep import SweepConfig, SweepGeometry, geometry_collides, surface_key

__all__ = ["Q_KEY_DECIMALS", "SweepStore", "configuration_key"]

#: Decimals the robot configuration is rounded to in sweep cache keys (0.1 mm, 0.1 mrad).
Q_KEY_DECIMALS = 4


def configuration_key(q_robot: np.ndarray) -> tuple[float, ...]:
    """The robot joints (x, y, yaw, lift, shoulder, wrist) as a cache key: the yaw wrapped (the
    same heading, whatever its turns) and all rounded to :data:`Q_KEY_DECIMALS`."""
    q = np.asarray(q_robot, dtype=float).copy()
    q[2] = math.remainder(q[2], 2 * math.pi)
    return tuple(np.round(q, Q_KEY_DECIMALS).tolist())


class SweepStore:
    """Viewpoint candidates and sweep geometries shared by executors (see the module docstring).

    Attributes:
        candidates: The candidate cache :func:`gat_sim.sweep.sweep_geometry` fills.
        reused: How many geometries :meth:`find` handed to another room (for benchmarks).
    """

    def __init__(self) -> None:
        self.candidates: dict = {}
        self.reused = 0
        self._geometries: dict[tuple[Any, ...], list[tuple[int, SweepGeometry]]] = {}

    @staticmethod
    def key(
        surface: SemanticSurface,
        config: SweepConfig,
        criterion: DoseCriterion,
        q_robot: np.ndarray,
    ) -> tuple[Any, ...]:
        """The store's key of a sweep of ``surface`` from the robot joints ``q_robot``."""
        return (surface_key(surface), config, criterion, configuration_key(q_robot))

    def find(
        self, key: tuple[Any, ...], ik: LampIK, qpos: np.ndarray, dt_s: float
    ) -> SweepGeometry | None:
        """A geometry stored under ``key`` by another room whose moves are collision free in
        the room of ``ik`` (its mocap poses current) with the other DOFs of ``qpos``, sampled
        every ``dt_s`` [s]; None when there is none."""
        for owner, geometry in self._geometries.get(key, ()):
            if owner == id(ik):
                continue  # that room's own cache has it (or it was planned there)
            if not geometry_collides(ik, qpos, geometry, dt_s):
                self.reused += 1
                return geometry
        return None

    def add(self, key: tuple[Any, ...], ik: LampIK, geometry: SweepGeometry) -> None:
        """Store a geometry planned in the room of ``ik``."""
        self._geometries.setdefault(key, []).append((id(ik), geometry))
