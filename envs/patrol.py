"""``gat_sim/Patrol-v0``: waypoint patrolling in the public area (the paper's experiment E1)."""

from __future__ import annotations

import math
from typing import Any, Literal

import gymnasium as gym
import mujoco
import numpy as np
from gymnasium import spaces

from envs.rendering import (
    DEFAULT_RENDER_SIZE,
    Marker,
    RenderCamera,
    SceneRenderer,
    check_render_args,
    update_poses,
)
from gat_sim.errors import InvalidArgumentError
from gat_sim.navigation import OccupancyGrid, room_grid
from gat_sim.patrol import (
    DEFAULT_GRID_RESOLUTION_M,
    DEFAULT_MIN_SPACING_M,
    GeodesicPaths,
    geodesic_paths,
    max_patrol_waypoints,
    sample_patrol_waypoints,
)
from gat_sim.robot import HOME_ARM, LIMITS, RobotIndex, base_limits_of
from gat_sim.room import default_room
from gat_sim.scene import ROBOT_START, PriorMap, Scene, reset_data
from gat_sim.trajectory import base_trajectory
from gat_sim.validation import check_int, check_real

__all__ = ["PatrolEnv", "venue_scene"]

_WAYPOINT_MARKER_RADIUS_M = 0.08
_VISITED_RGBA = (0.1, 0.8, 0.2, 1.0)
_TODO_RGBA = (0.9, 0.15, 0.1, 1.0)


def venue_scene(seed: int = 0) -> Scene:
    """The venue with the robot and no furniture or people (the public area is free of objects
    in every sampled scene; the training room is left empty here)."""
    return Scene(
        seed=seed,
        room=default_room(),
        objects=(),
        robot_start=ROBOT_START,
        bystanders=(),
        prior=PriorMap(objects=()),
        events=(),
        history_days=1,
    )


def _check_distinct(waypoints: np.ndarray) -> None:
    """Refuse given waypoints of which two are the same point (one stop, not two)."""
    _, first, inverse = np.unique(waypoints, axis=0, return_index=True, return_inverse=True)
    inverse = inverse.reshape(-1)
    for k, group in enumerate(inverse):
        if first[group] != k:
            x, y = (float(v) for v in waypoints[k])
            raise InvalidArgumentError(
                f"options['waypoints'] must be distinct points: waypoints {int(first[group])} "
                f"and {k} are both at ({x:g}, {y:g}) m"
            )


class PatrolEnv(gym.Env[dict[str, Any], np.int64]):
    """Visit every patrol waypoint of the public area along geodesic paths.

    ## Description

    The paper's E1 (Sec. III-B): in the public area of an elderly-care center (here the corridor
    and the lounge of :func:`gat_sim.room.default_room`), the robot must visit ``n_waypoints``
    waypoints (51 and 125 in the paper; any N here); there is no time constraint and every
    waypoint is reachable. The metric is the total path length. Each reset samples new waypoints
    (:func:`gat_sim.patrol.sample_patrol_waypoints`, from ``np_random``) at least
    ``min_spacing_m`` apart on free cells of the occupancy grid, or takes them from
    ``options["waypoints"]``; the robot starts at waypoint ``start_index`` (default 0), which
    counts as visited.

    One action moves the base to a waypoint along the smoothed shortest path on the grid
    (:func:`gat_sim.patrol.geodesic_paths`: 8-connected Dijkstra, line-of-sight shortcutting; the
    same lengths as :func:`gat_sim.navigation.distance_matrix`). Motion is **kinematic**: the
    base is placed at the goal (MuJoCo ``qpos``) and the simulated time advances by the duration
    of the jerk-limited ruckig trajectory along the path (:func:`gat_sim.trajectory.base_trajectory`
    with the robot's limits); no physics is stepped, because patrolling has no contact or dose to
    simulate and the path length, the metric, does not depend on tracking.

    ## Action Space

    ``Discrete(n_waypoints)``: the index of the waypoint to go to. Going to the current waypoint
    is allowed (zero length); revisits are allowed and counted in ``info["revisits"]``.

    ## Observation Space

    ``Dict``:

    - ``position_m``: ``Box(2,)`` float32, the base position [m] (within the venue bounds);
    - ``current``: ``Discrete(n_waypoints)``, the waypoint the robot stands at;
    - ``visited``: ``MultiBinary(n_waypoints)``, waypoints visited so far;
    - ``waypoints_m``: ``Box(n_waypoints, 2)`` float32, the waypoint positions [m];
    - ``distances_m``: ``Box(n_waypoints,)`` float32, geodesic distances [m] from the current
      waypoint to every waypoint (a row of the distance matrix); bounded by the length of a grid
      path through every cell of the venue's grid.

    ## Rewards

    ``-path_length_m`` of the step: minus the length [m] of the path driven. The sum over an
    episode is minus the total path length (the E1 metric). ``info["reward_terms"]`` holds
    ``{"path_length": reward}`` (one term, summing exactly to the reward).

    ## Starting State

    The base at waypoint ``start_index`` with the ``home`` arm pose, waypoint ``start_index``
    visited, nothing travelled.

    ## Episode End

    Terminated when every waypoint has been visited and, if ``return_to_start`` (default True:
    a closed tour, as in E1's tour lengths), the robot is back at the start waypoint. Truncated
    after ``max_steps`` actions (default ``4 · n_waypoints``). A step after the end raises
    :class:`~gat_sim.errors.InvalidArgumentError` (call ``reset()``): the metrics stay those of
    the episode that ended.

    ## Arguments

    - ``n_waypoints`` (int, default 51): N, at least 2 and at most what the sampler can place
      (:func:`gat_sim.patrol.max_patrol_waypoints`).
    - ``min_spacing_m`` (float >= 0, default 0.30): minimum distance between sampled
      waypoints [m].
    - ``return_to_start`` (bool, default True): the tour is closed.
    - ``max_steps`` (int >= 1 | None): truncation; default ``4 · n_waypoints``.
    - ``grid_resolution_m`` (float > 0, default 0.05): occupancy grid cell [m].
    - ``render_mode`` (None | "rgb_array"), ``render_camera`` ("overview" | "top" | "lamp"),
      ``render_size`` ((width, height) [px], default (320, 240)): rendering, shadows off;
      waypoints are drawn as spheres, green once visited, red before.

    A bad argument raises :class:`~gat_sim.errors.InvalidArgumentError` naming it and what is
    allowed.

    Reset options: ``waypoints`` ((N, 2) array [m], used instead of sampling; must be distinct,
    free and connected), ``start_index`` (int).

    ``info`` (every step): ``path_length_m`` (this step), ``total_path_length_m``,
    ``sim_time_s`` (simulated time of the drives so far [s]), ``order`` (waypoint indices in
    visiting order, the start first), ``visited_count``, ``revisits``, ``reward_terms``; at reset
    also ``distance_matrix_m`` ((N, N) [m]) and ``waypoints_m``; when the episode ends,
    ``metrics`` = ``{"path_length_m", "sim_time_s", "order", "revisits", "complete"}``.
    ``env.unwrapped.geodesic`` holds the paths and matrix of the episode.

    ## Version History

    - v0: first version. Since then, without a change to observations or rewards: bad
      arguments, duplicate ``waypoints`` and a step after the end raise
      :class:`~gat_sim.errors.InvalidArgumentError`.
    """

    # Gymnasium declares metadata on Env as a plain class attribute; it is not mutated.
    metadata: dict[str, Any] = {"render_modes": ["rgb_array"], "render_fps": 4}  # noqa: RUF012

    def __init__(
        self,
        n_waypoints: int = 51,
        *,
        min_spacing_m: float = DEFAULT_MIN_SPACING_M,
        return_to_start: bool = True,
        max_steps: int | None = None,
        grid_resolution_m: float = DEFAULT_GRID_RESOLUTION_M,
        render_mode: Literal["rgb_array"] | None = None,
        render_camera: RenderCamera = "overview",
        render_size: tuple[int, int] = DEFAULT_RENDER_SIZE,
    ) -> None:
        if isinstance(n_waypoints, bool) or not isinstance(n_waypoints, (int, np.integer)):
            raise InvalidArgumentError(f"n_waypoints must be an integer >= 2, got {n_waypoints!r}")
        if n_waypoints < 2:
            raise InvalidArgumentError(f"n_waypoints must be an integer >= 2, got {n_waypoints!r}")
        check_real("min_spacing_m", min_spacing_m, 0.0)
        check_real("grid_resolution_m", grid_resolution_m, 0.0, lo_open=True)
        if not isinstance(return_to_start, (bool, np.bool_)):
            raise InvalidArgumentError(
                f"return_to_start must be True or False, got {return_to_start!r}"
            )
        check_int("max_steps", max_steps, 1, or_none=True)
        limit = max_patrol_waypoints(float(min_spacing_m))
        if limit is not None and n_waypoints > limit:
            raise InvalidArgumentError(
                f"n_waypoints {n_waypoints} exceeds {limit}, the most the sampler can place "
                f"{float(min_spacing_m):g} m apart in the venue's public area (random packing: "
                "gat_sim.patrol.max_patrol_waypoints); ask for fewer or a smaller min_spacing_m"
            )
        self.n_waypoints = n = int(n_waypoints)
        self.min_spacing_m = float(min_spacing_m)
        self.return_to_start = bool(return_to_start)
        self.max_steps = 4 * n if max_steps is None else int(max_steps)
        self._render_size = check_render_args(
            render_mode, render_camera, render_size, self.metadata["render_modes"]
        )
        self.render_mode = render_mode
        self.render_camera = render_camera

        self.scene = venue_scene()
        self.room = self.scene.room
        self.grid: OccupancyGrid = room_grid(self.room, resolution_m=grid_resolution_m)
        self.model = self.scene.compile()
        self.data = mujoco.MjData(self.model)
        reset_data(self.model, self.data)
        self.index = RobotIndex.from_model(self.model)
        self._base_limits = base_limits_of(LIMITS)

        b = self.room.bounds
        lo = np.array([b.xmin, b.ymin], dtype=np.float32)
        hi = np.array([b.xmax, b.ymax], dtype=np.float32)
        nx, ny = self.grid.shape
        #: Upper bound of any geodesic distance [m]: a shortest grid path never visits a cell twice.
        self.max_distance_m = float(nx * ny * self.grid.resolution_m * math.sqrt(2.0))
        self.observation_space = spaces.Dict(
            {
                "position_m": spaces.Box(lo, hi, dtype=np.float32),
                "current": spaces.Discrete(n),
                "visited": spaces.MultiBinary(n),
                "waypoints_m": spaces.Box(
                    np.tile(lo, (n, 1)), np.tile(hi, (n, 1)), dtype=np.float32
                ),
                "distances_m": spaces.Box(
                    0.0, np.float32(self.max_distance_m), shape=(n,), dtype=np.float32
                ),
            }
        )
        self.action_space = spaces.Discrete(n)

        self.geodesic: GeodesicPaths | None = None
        self._current = 0
        self._start = 0
        self._yaw = 0.0
        self._visited = np.zeros(n, dtype=np.int8)
        self._order: list[int] = []
        self._total_m = 0.0
        self._time_s = 0.0
        self._steps = 0
        self._revisits = 0
        self._ended = False
        self._renderer: SceneRenderer | None = None

    # ------------------------------------------------------------------ gym API
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, Any], dict[str, Any]]:
        super().reset(seed=seed)
        options = dict(options or {})
        unknown = set(options) - {"waypoints", "start_index"}
        if unknown:
            raise InvalidArgumentError(
                f"unknown reset options {sorted(unknown)}; valid: ['start_index', 'waypoints']"
            )
        n = self.n_waypoints
        if options.get("waypoints") is not None:
            try:
                wp = np.asarray(options["waypoints"], dtype=float)
            except (TypeError, ValueError):
                raise InvalidArgumentError(
                    f"options['waypoints'] must be ({n}, 2) numbers [m], "
                    f"got {options['waypoints']!r}"
                ) from None
            if wp.shape != (n, 2):
                raise InvalidArgumentError(
                    f"options['waypoints'] must have shape ({n}, 2), got {wp.shape}"
                )
            _check_distinct(wp)
        else:
            wp = sample_patrol_waypoints(
                self.room, n, self.np_random, self.grid, min_spacing_m=self.min_spacing_m
            )
        self.geodesic = geodesic_paths(self.grid, wp)
        start = options.get("start_index", 0)
        if (
            isinstance(start, bool)
            or not isinstance(start, (int, np.integer))
            or not 0 <= start < n
        ):
            raise InvalidArgumentError(f"start_index must be an integer in [0, {n}), got {start!r}")
        self._start = self._current = int(start)
        self._yaw = 0.0
        self._visited = np.zeros(n, dtype=np.int8)
        self._visited[self._current] = 1
        self._order = [self._current]
        self._total_m = 0.0
        self._time_s = 0.0
        self._steps = 0
        self._revisits = 0
        self._ended = False
        reset_data(self.model, self.data)
        self._place_robot()
        info = self._info(0.0)
        info["waypoints_m"] = np.array(self.geodesic.waypoints, copy=True)
        info["distance_matrix_m"] = np.array(self.geodesic.matrix_m, copy=True)
        return self._obs(), info

    def step(
        self, action: int | np.integer
    ) -> tuple[dict[str, Any], float, bool, bool, dict[str, Any]]:
        if self.geodesic is None or self._ended:
            raise InvalidArgumentError("the episode has ended (or never began): call reset()")
        if not self.action_space.contains(action):
            raise InvalidArgumentError(
                f"action must be a waypoint index in [0, {self.n_waypoints}), got {action!r}"
            )
        goal = int(action)
        path = self.geodesic.path(self._current, goal)
        length = float(self.geodesic.matrix_m[self._current, goal])
        if goal != self._current:
            seg = np.diff(path, axis=0)
            last = seg[-1]
            goal_yaw = math.atan2(float(last[1]), float(last[0]))
            traj = base_trajectory(path, self._yaw, goal_yaw, self._base_limits)
            self._time_s += traj.duration_s
            self._yaw = math.remainder(goal_yaw, 2 * math.pi)
        closing = self.return_to_start and goal == self._start and bool(self._visited.all())
        if self._visited[goal] and not closing:
            self._revisits += 1
        self._visited[goal] = 1
        self._current = goal
        self._order.append(goal)
        self._total_m += length
        self._steps += 1
        self._place_robot()
        reward = -length
        all_visited = bool(self._visited.all())
        terminated = all_visited and (not self.return_to_start or goal == self._start)
        truncated = not terminated and self._steps >= self.max_steps
        info = self._info(length)
        info["reward_terms"] = {"path_length": reward}
        if terminated or truncated:
            self._ended = True
            info["metrics"] = self.metrics()
        return self._obs(), reward, terminated, truncated, info

    def render(self) -> np.ndarray | None:
        if self.render_mode is None:
            gym.logger.warn("render() called with render_mode=None; pass render_mode='rgb_array'")
            return None
        if self._renderer is None:
            self._renderer = SceneRenderer(self.model, self.render_camera, *self._render_size)
        markers = []
        if self.geodesic is not None:
            for k, (x, y) in enumerate(self.geodesic.waypoints):
                rgba = _VISITED_RGBA if self._visited[k] else _TODO_RGBA
                r = _WAYPOINT_MARKER_RADIUS_M
                markers.append(Marker((float(x), float(y), r), (r, r, r), rgba))
        return self._renderer.render(self.data, markers)

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    # ------------------------------------------------------------------ helpers
    def metrics(self) -> dict[str, Any]:
        """Episode metrics: path length [m] (E1's metric), simulated drive time [s], order."""
        return {
            "path_length_m": float(self._total_m),
            "sim_time_s": float(self._time_s),
            "order": list(self._order),
            "revisits": int(self._revisits),
            "complete": bool(
                self._visited.all() and (not self.return_to_start or self._current == self._start)
            ),
        }

    def _place_robot(self) -> None:
        assert self.geodesic is not None
        x, y = self.geodesic.waypoints[self._current]
        q = self.data.qpos
        adr = self.index.qpos_adr
        q[adr[0]], q[adr[1]], q[adr[2]] = x, y, self._yaw
        for k, joint in enumerate(("lift_joint", "shoulder_joint", "wrist_joint")):
            q[adr[3 + k]] = HOME_ARM[joint]
        update_poses(self.model, self.data)

    def _obs(self) -> dict[str, Any]:
        assert self.geodesic is not None
        return {
            "position_m": np.asarray(self.geodesic.waypoints[self._current], dtype=np.float32),
            "current": np.int64(self._current),
            "visited": self._visited.copy(),
            "waypoints_m": np.asarray(self.geodesic.waypoints, dtype=np.float32),
            "distances_m": np.minimum(
                self.geodesic.matrix_m[self._current], self.max_distance_m
            ).astype(np.float32),
        }

    def _info(self, length: float) -> dict[str, Any]:
        return {
            "path_length_m": float(length),
            "total_path_length_m": float(self._total_m),
            "sim_time_s": float(self._time_s),
            "order": list(self._order),
            "visited_count": int(self._visited.sum()),
            "revisits": int(self._revisits),
            "reward_terms": {"path_length": -float(length)},
        }
