"""Where the robot and the people went: the driven path, people's tracks and the planned route.

:class:`Tracks` samples, on simulated time, the base's and the people's positions of an executor
as it runs (an observer: no cost when not attached); :func:`planned_route` draws the route a plan
implies on the executor's map. The recorder (:mod:`gat_sim.recording`) and the overview picture
(``experiments/overview.py``) both use them; neither needs a viewer.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from typing import TYPE_CHECKING

import mujoco
import numpy as np

from gat_sim.errors import InvalidArgumentError, UnreachableError
from gat_sim.navigation import plan_path
from gat_sim.tasks import Op, Subtask

if TYPE_CHECKING:
    from gat_sim.executor import Executor

__all__ = ["BASE_BODY", "Tracks", "planned_route"]

logger = logging.getLogger(__name__)

#: Base body of the robot (``assets/mjcf/robot/robot.xml``).
BASE_BODY = "base"


def planned_route(executor: Executor, sequence: Sequence[Subtask]) -> list[np.ndarray]:
    """The route a plan implies: one grid path (n, 2) [m] per NAVIGATE, from the robot's pose now
    to each NAVIGATE goal in turn (the object's approach pose, or the given pose), on the
    executor's map now. A goal without a path is skipped (logged); the next leg starts from it."""
    legs: list[np.ndarray] = []
    pose = tuple(float(v) for v in executor.robot_q()[:3])
    for sub in sequence:
        if sub.op is not Op.NAVIGATE:
            continue
        try:
            goal = (
                sub.pose if sub.pose is not None else executor.approach_pose_of(str(sub.object_id))
            )
            legs.append(plan_path(executor.grid, pose, goal).waypoints)
        except UnreachableError as err:
            logger.info("planned route: no path to %s: %s", sub.target or sub.pose, err)
            continue
        pose = tuple(float(v) for v in goal)
    return legs


class Tracks:
    """Where the robot's base and the people were, sampled every ``period_s`` of simulated time.

    Args:
        model: The compiled scene.
        people: Body names of the people (mocap bodies ``person_<k>``).
        period_s: Sampling period on simulated time [s].
    """

    def __init__(
        self, model: mujoco.MjModel, people: Sequence[str] = (), *, period_s: float = 0.5
    ) -> None:
        if period_s <= 0:
            raise InvalidArgumentError(f"period_s must be > 0 s, got {period_s}")
        self.period_s = float(period_s)
        self.people = tuple(people)
        self._base = model.body(BASE_BODY).id
        # People are mocap bodies: read mocap_pos, current even while the kinematics are not
        # recomputed (the executor skips them during static holds).
        self._people = np.array([model.body_mocapid[model.body(p).id] for p in self.people], int)
        self._last = -np.inf
        self.times_s: list[float] = []
        self._base_xy: list[np.ndarray] = []
        self._people_xy: list[np.ndarray] = []

    def sample(self, data: mujoco.MjData, *, force: bool = False) -> bool:
        """Record the positions now, at most once per period (``force``: now anyway)."""
        t = float(data.time)
        if not force and t - self._last < self.period_s:
            return False
        self._last = t
        self.times_s.append(t)
        self._base_xy.append(data.xpos[self._base, :2].copy())
        self._people_xy.append(data.mocap_pos[self._people, :2].copy())
        return True

    def attach(self, executor: Executor) -> None:
        """Sample after every step of an executor (registers an observer)."""
        self.sample(executor.data, force=True)

        def observe(ex: Executor) -> None:
            self.sample(ex.data)

        executor.observers.append(observe)

    @property
    def base_xy(self) -> np.ndarray:
        """Base positions, shape (n, 2) [m]."""
        return np.array(self._base_xy).reshape(-1, 2)

    def person_xy(self, k: int) -> np.ndarray:
        """Positions of the k-th person, shape (n, 2) [m]."""
        return np.array([p[k] for p in self._people_xy]).reshape(-1, 2)
