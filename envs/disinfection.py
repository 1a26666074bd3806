"""``gat_sim/Disinfection-v0``: one action is one subtask of a UVC disinfection task sequence."""

from __future__ import annotations

import dataclasses
import logging
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Literal

import gymnasium as gym
import mujoco
import numpy as np
from gymnasium import spaces

from envs.actions import TARGET_SLOTS, ActionCodec, TargetTable, action_space
from envs.rendering import (
    DEFAULT_RENDER_SIZE,
    Marker,
    RenderCamera,
    SceneRenderer,
    check_render_args,
    update_poses,
)
from gat_sim.errors import (
    InvalidArgumentError,
    PhysicsError,
    SequenceFormatError,
    UnknownNameError,
    UnreachableError,
)
from gat_sim.executor import (
    ExecutionMode,
    Executor,
    ExecutorConfig,
    MapSource,
    SubtaskResult,
)
from gat_sim.fsm import ExecEvent, ExecState
from gat_sim.knowledge import KnowledgeView, Scenario, check_scenario, knowledge_from_prior
from gat_sim.pathogens import DEFAULT_PRESET, target_dose
from gat_sim.recording import dose_colors
from gat_sim.robot import LIMITS, RobotIndex, robot_xml_path
from gat_sim.room import default_room
from gat_sim.rules import REPORTED_LEVELS, RULE_LEVELS, SAFETY_RULES, EpisodeRule, Rule
from gat_sim.scene import Scene, sample_scene
from gat_sim.sensors import NATIVE_CAMERA_CONFIGS, CameraConfig, Cameras, Lidar, LidarConfig
from gat_sim.tasks import Op, Subtask, object_of

__all__ = ["DEFAULT_TIME_BUDGET_MIN", "DisinfectionEnv", "RewardConfig"]

log = logging.getLogger(__name__)

#: Default time budget [min]. The paper reports average task times of 37-63 min (Table I) and
#: no budget; one hour is used.
DEFAULT_TIME_BUDGET_MIN = 60.0
#: Longest time budget an episode accepts [min] (one day); observations are bounded by twice it.
MAX_TIME_BUDGET_MIN = 1440.0
#: Image size of observation cameras [px] (small: rendering is the expensive part of a step).
DEFAULT_CAMERA_SIZE = (64, 48)
#: Default LiDAR azimuth step [deg] (16 × 180 beams; the VLP-16 has 0.2°, see gat_sim.sensors).
DEFAULT_LIDAR_RESOLUTION_DEG = 2.0
_FSM_STATES = tuple(ExecState)
_DEPTH_CAMERA = "lamp_depth_camera"
#: Depth observations are clipped to the pmd flexx2's range (datasheet: 0.1-4 m; gat_sim.sensors).
_DEPTH_MAX_M = float(NATIVE_CAMERA_CONFIGS[_DEPTH_CAMERA].max_depth_m or 4.0)
_RESET_OPTIONS = (
    "scenario",
    "scene_seed",
    "n_objects",
    "n_bystanders",
    "prior_moved",
    "prior_added",
    "prior_removed",
    "n_events",
    "instruction",
    "surfaces",
    "time_budget_min",
    "planning_time_s",
)
#: FSM events reported in ``info["events"]`` (the others are progress within a subtask).
_REPORTED_EVENTS = {
    ExecEvent.BYSTANDER_ENTERED,
    ExecEvent.BYSTANDER_CLEARED,
    ExecEvent.PATH_BLOCKED,
    ExecEvent.OBJECT_MOVED,
    ExecEvent.IK_FAILED,
    ExecEvent.TIME_BUDGET_EXCEEDED,
    ExecEvent.PHYSICS_ERROR,
}
# Dose markers drawn over requested surfaces: half thickness [m] of the box, and the gap [m]
# between its underside and the surface, so the part does not show through it.
_SURFACE_MARKER_THICKNESS_M = 0.004
_SURFACE_MARKER_LIFT_M = 0.002


@dataclass(frozen=True)
class RewardConfig:
    """Weights of the reward terms (``info["reward_terms"]`` holds each weighted term).

    Attributes:
        dose_progress: Per requested surface, per unit of its area fraction newly at Φ_target.
        surface_done: Per requested surface that becomes disinfected.
        time_per_min: Penalty per minute of task time (execution plus planning) [1/min].
        violation: Penalty per rule violation.
        success: Bonus when the episode ends successfully.
    """

    dose_progress: float = 1.0
    surface_done: float = 1.0
    time_per_min: float = 0.05
    violation: float = 1.0
    success: float = 10.0

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
                raise InvalidArgumentError(
                    f"reward weight {f.name} must be finite and >= 0, got {v!r}"
                )


def _count(options: Mapping[str, Any], name: str, default: int) -> int:
    v = options.get(name, default)
    if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 0:
        raise InvalidArgumentError(f"options[{name!r}] must be a non-negative integer, got {v!r}")
    return int(v)


class DisinfectionEnv(gym.Env[dict[str, Any], dict[str, Any]]):
    """Execute a disinfection task sequence, one subtask per step, in a sampled room.

    ## Description

    Each reset samples a scene of the elderly-care training room (:func:`gat_sim.scene.sample_scene`:
    objects, their prior map, bystanders, moves during the episode) and builds the executor
    (:class:`gat_sim.executor.Executor`: navigation on the occupancy grid, ruckig trajectories,
    mink lamp IK, sweeps, the execution FSM and the safety interlock; UV dose with occlusion on
    surface patches). A step executes one subtask through the FSM and returns when it ends. The
    planner sees the :class:`gat_sim.knowledge.KnowledgeView` (``env.unwrapped.knowledge``, and
    ``info["knowledge"]`` at reset): the prior map and what it has perceived, never the true scene.

    Violations are counted by rule and by level (:mod:`gat_sim.rules`): the FSM's and the
    interlock's (``navigate_before_disinfect``, ``lamp_on_before_disinfect``, ``lamp_off_at_end``,
    ``lamp_off_near_bystander``, ``lamp_off_while_navigating``, ``time_budget``,
    ``known_target``) and the env's (``subtask_form``, ``each_surface_once``,
    ``dwell_meets_dose``, ``target_reachable``; the env also records ``known_target`` and
    ``time_budget``). A subtask the FSM rejects, or one whose target is unknown or
    malformed, is not executed and takes no time.

    Assumptions (the paper leaves them open; stated here, not hidden): PERCEIVE reveals the true
    pose of the named known object, whatever the distance (a ground-truth stand-in for the vision
    pipeline, which is a later issue), so objects added since the prior cannot be discovered; a
    NAVIGATE / PERCEIVE / DISINFECT of an object that was removed since the prior is refused as
    ``known_target`` at once (the robot is not sent to the empty spot) and the object is marked
    absent in the knowledge; planning time counts in the task time and the budget but does not
    advance the simulation clock (the room does not move while the planner thinks).

    ## Action Space

    ``Dict(op=Discrete(6), target=Discrete(256), dwell=Box(0, 1, (1,)), pose=Box(-1, 1, (3,)))``:
    see :mod:`envs.actions`. ``op`` 0-4 are NAVIGATE, PERCEIVE, UVC_ON, DISINFECT, UVC_OFF; 5 is
    END (the sequence is over). ``target`` is a slot of the episode's target table
    (``info["target_table"]`` at reset: slot k is ``table[k - 1]``, 0 is none).
    ``env.unwrapped.encode(subtask)`` turns a :class:`~gat_sim.tasks.Subtask` or its JSON object
    into an action (``encode(None)`` is END) and ``decode(action)`` back; ``step`` also accepts a
    ``Subtask`` or its JSON object directly and encodes it the same way.

    ## Observation Space

    ``Dict`` (bounded, float32 unless stated):

    - ``base_pose``: (3,) x [m], y [m] within the venue bounds, yaw [rad] in [-π, π];
    - ``base_velocity``: (3,) world-frame vx, vy [m/s] within ± the base speed limit, yaw rate
      [rad/s] within ± its limit (clipped);
    - ``arm_joints``: (3,) lift [m], shoulder [rad], wrist [rad] within their joint ranges;
    - ``lamp``: ``MultiBinary(2)``: [the plan has the lamp on, the lamp is physically on];
    - ``dose_fraction``: (256,) per target slot, the fraction of the surface's area at Φ_target
      (0 for objects, empty slots and untracked surfaces);
    - ``requested``: ``MultiBinary(256)``: the slots of requested surfaces;
    - ``time_min``: (2,) [task time so far (execution + planning), time budget] [min], within
      [0, 2880];
    - ``fsm_state``: ``Discrete(9)``: index into :class:`gat_sim.fsm.ExecState`;
    - ``lidar_m`` (when ``lidar``): (16, 360 / lidar_resolution_deg) ranges [m] in
      [0, 100], no return = 100;
    - ``image_<camera>`` (for each of ``cameras``): uint8 (h, w, 3) for the RGB cameras, float32
      (h, w) depth [m] in [0, 4] (no return = 4) for ``lamp_depth_camera``.

    ## Rewards

    Weighted terms (:class:`RewardConfig`) reported in ``info["reward_terms"]``, whose sum is
    exactly the reward: ``dose_progress`` (+ new area fraction at Φ_target, summed over the
    requested surfaces), ``surface_done`` (+ per requested surface newly disinfected), ``time``
    (- per minute of task time spent in the step, planning time included), ``violations``
    (- per rule violation recorded in the step), ``success`` (+ at a successful end).

    ## Starting State

    The robot at the ``home`` keyframe (in front of the training-room door, arm stowed, lamp
    off), the FSM idle, no dose, task time = ``planning_time_s`` of the options.

    ## Episode End

    Terminated when every requested surface that exists is disinfected and the lamp is off, when
    the FSM fails (physics error), or on END. Truncated when the task time reaches the budget
    (a ``time_budget`` violation) or after ``max_subtasks`` steps. At the end the FSM's
    end-of-task check runs (``lamp_off_at_end``) and ``info["metrics"]`` holds the episode's
    metrics: ``success`` (every requested existing surface at Φ_target, no safety violation, within
    the budget), ``task_time_min`` (execution + planning), ``execution_time_min``,
    ``planning_time_min``, ``rule_violation_count``, ``violations_by_rule``,
    ``violations_by_level``, ``violations`` (rule, level, step, message, time_s), ``surfaces``
    (id, requested, exists, dose_min_mj_per_cm2, dose_fraction, target_mj_per_cm2, disinfected),
    ``requested_missing``, ``subtasks``, ``fsm_state``.

    ## Arguments

    - ``mode`` ("kinematic" | "physics", default "kinematic"): how the robot follows its
      trajectories (:class:`gat_sim.executor.ExecutionMode`; the dose model is the same).
    - ``map_source`` ("true" | "prior" | "prior_and_lidar", default "true"): what the executor's
      navigation grid is built from (:class:`gat_sim.executor.MapSource`): the true objects, the
      prior map, or the prior map plus a LiDAR scan before every drive.
    - ``lidar`` (bool, default True), ``lidar_resolution_deg`` (float, default 2.0).
    - ``cameras`` (tuple of robot camera names, default ()), ``camera_size`` ((w, h), (64, 48)).
    - ``pathogen`` (preset name, default "sars_cov_2"): Φ_target (:mod:`gat_sim.pathogens`).
    - ``track_all_surfaces`` (bool, default False): integrate dose on every true surface, not
      only the requested ones (more rays per dose sample).
    - ``max_subtasks`` (int, default 500): truncation.
    - ``reward`` (:class:`RewardConfig`), ``executor`` (:class:`gat_sim.executor.ExecutorConfig`,
      overrides ``mode``; its Φ_target is replaced by the pathogen's).
    - ``render_mode`` (None | "rgb_array"), ``render_camera`` ("overview" | "top" | "lamp"),
      ``render_size`` ((w, h), default (320, 240)): frames with shadows off, requested surfaces
      drawn coloured by dose fraction (red none, green Φ_target).

    Reset options (all optional): ``scenario`` ("with_prior"; "no_prior" and "zero_shot" raise
    :class:`gat_sim.knowledge.ScenarioUnavailableError`: they need perception, a later issue),
    ``scene_seed`` (default drawn from ``np_random``), ``n_objects`` (1-20, default 10-16),
    dynamics ``n_bystanders`` (default 0), ``prior_moved``, ``prior_added``, ``prior_removed``
    (the prior map out of date), ``n_events`` (objects moving during the episode; all default
    0), ``instruction`` (plain text, stored and passed on: grounding is the planner's job),
    ``surfaces`` (requested surface ids, from the knowledge view; default every known surface;
    ``env.unwrapped.set_requested(ids)`` before the first step sets them after grounding),
    ``time_budget_min`` (default 60), ``planning_time_s`` (planning before the first step [s]).
    Planning during the episode is reported with ``env.unwrapped.add_planning_time(seconds)``
    (wall-clock of the planner, or an LLM's recorded latency); it counts in the task time and the
    budget but does not advance the simulation clock.

    ``info`` every step: ``step`` (steps taken so far), ``subtask`` (its JSON, None for END or an
    action that did not decode), ``accepted``, ``fsm_state``, ``fsm_events``, ``violations`` (this
    step: rule, level, step, message, time_s), ``violations_by_rule`` and ``violations_by_level``
    (so far, every rule / level present), ``rule_violation_count`` (so far), ``events`` (this step,
    each with ``kind``, ``source`` and ``time_s``: ``object_moved`` from the scene's schedule;
    ``bystander_entered`` / ``bystander_cleared``, ``path_blocked``, ``ik_failed``,
    ``object_moved`` (the target moved during its subtask), ``time_budget_exceeded``,
    ``physics_error`` from the FSM; ``object_missing`` from the env), ``dose_map`` (per requested
    or tracked surface: fraction at Φ_target, min dose [mJ/cm²], disinfected), ``subtask_result`` (start and
    end time, planned time, lamp-on time, paused time [s], final state, message),
    ``execution_time_s``, ``planning_time_s``, ``task_time_min``, ``reward_terms``; at reset
    also ``knowledge`` (the knowledge view as JSON), ``target_table``, ``requested``,
    ``instruction``, ``scenario``, ``scene_seed`` (for logs: a planner must read ``knowledge``
    only, since the seed regenerates the hidden scene); at the end ``metrics`` (whose
    ``requested_missing`` lists the requested surfaces of objects no longer in the room).

    ``info`` is the evaluator's view and holds ground truth (scene events with the new poses,
    doses); the planner's view is ``knowledge`` (plus what the robot itself observes: the FSM's
    events and the observation).

    Helpers on ``env.unwrapped``: ``encode`` / ``decode`` (subtask <-> action),
    ``planning_graph()`` (the spatial level's graph G from the robot to the requested objects'
    approach poses, on the believed map only), ``sweep_estimates()`` (per requested surface the
    planned sweep's irradiation and total time, on the believed room: the temporal level's
    inputs), ``knowledge`` ((:class:`gat_sim.knowledge.KnowledgeView`),
    ``set_requested(ids)``, ``add_planning_time(seconds)``, ``metrics()``; ``scene`` and
    ``executor`` are the hidden truth, for recording and tests, not for planners.

    ## Version History

    - v0: first version.
    """

    # Gymnasium declares metadata on Env as a plain class attribute; it is not mutated.
    metadata: dict[str, Any] = {"render_modes": ["rgb_array"], "render_fps": 4}  # noqa: RUF012

    def __init__(
        self,
        *,
        mode: Literal["kinematic", "physics"] = "kinematic",
        map_source: Literal["true", "prior", "prior_and_lidar"] = "true",
        lidar: bool = True,
        lidar_resolution_deg: float = DEFAULT_LIDAR_RESOLUTION_DEG,
        cameras: Sequence[str] = (),
        camera_size: tuple[int, int] = DEFAULT_CAMERA_SIZE,
        pathogen: str = DEFAULT_PRESET,
        track_all_surfaces: bool = False,
        max_subtasks: int = 500,
        reward: RewardConfig | None = None,
        executor: ExecutorConfig | None = None,
        render_mode: Literal["rgb_array"] | None = None,
        render_camera: RenderCamera = "overview",
        render_size: tuple[int, int] = DEFAULT_RENDER_SIZE,
    ) -> None:
        try:
            exec_mode = ExecutionMode(mode)
        except ValueError:
            raise InvalidArgumentError(
                f"mode must be one of {[m.value for m in ExecutionMode]}, got {mode!r}"
            ) from None
        try:
            source = MapSource(map_source)
        except ValueError:
            raise InvalidArgumentError(
                f"map_source must be one of {[m.value for m in MapSource]}, got {map_source!r}"
            ) from None
        self.target_mj_per_cm2 = target_dose(pathogen)
        base = (
            executor if executor is not None else ExecutorConfig(mode=exec_mode, map_source=source)
        )
        self._exec_config = dataclasses.replace(
            base,
            sweep=dataclasses.replace(base.sweep, target_mj_per_cm2=self.target_mj_per_cm2),
            dose=dataclasses.replace(base.dose, target_mj_per_cm2=self.target_mj_per_cm2),
        )
        if isinstance(max_subtasks, bool) or not isinstance(max_subtasks, int) or max_subtasks < 1:
            raise InvalidArgumentError(
                f"max_subtasks must be an integer >= 1, got {max_subtasks!r}"
            )
        self.max_subtasks = max_subtasks
        self.reward_config = reward if reward is not None else RewardConfig()
        self.track_all_surfaces = bool(track_all_surfaces)
        self._render_size = check_render_args(
            render_mode, render_camera, render_size, self.metadata["render_modes"]
        )
        self.render_mode = render_mode
        self.render_camera = render_camera

        self._lidar_config = (
            LidarConfig(horizontal_resolution_deg=float(lidar_resolution_deg)) if lidar else None
        )
        cams = tuple(cameras)
        valid_cams = ("top_camera", "lamp_rgb_camera", "lamp_depth_camera")
        for c in cams:
            if c not in valid_cams:
                raise UnknownNameError("camera", c, valid_cams)
        w, h = check_render_args(None, "overview", camera_size, ())
        self._camera_names = cams
        self._camera_configs = {
            c: CameraConfig(w, h, max_depth_m=NATIVE_CAMERA_CONFIGS[c].max_depth_m) for c in cams
        }

        # Spaces (fixed; the venue is the same in every scene).
        b = default_room().bounds
        self._bounds = b
        speed, yaw_rate = LIMITS.base_speed_mps, LIMITS.yaw_rate_radps
        # Joint ranges from the robot's MJCF (the same in every scene).
        jr = RobotIndex.from_model(mujoco.MjModel.from_xml_path(robot_xml_path())).joint_range[3:]
        obs: dict[str, spaces.Space[Any]] = {
            "base_pose": spaces.Box(
                np.array([b.xmin, b.ymin, -math.pi], dtype=np.float32),
                np.array([b.xmax, b.ymax, math.pi], dtype=np.float32),
                dtype=np.float32,
            ),
            "base_velocity": spaces.Box(
                np.array([-speed, -speed, -yaw_rate], dtype=np.float32),
                np.array([speed, speed, yaw_rate], dtype=np.float32),
                dtype=np.float32,
            ),
            "arm_joints": spaces.Box(
                jr[:, 0].astype(np.float32), jr[:, 1].astype(np.float32), dtype=np.float32
            ),
            "lamp": spaces.MultiBinary(2),
            "dose_fraction": spaces.Box(0.0, 1.0, shape=(TARGET_SLOTS,), dtype=np.float32),
            "requested": spaces.MultiBinary(TARGET_SLOTS),
            "time_min": spaces.Box(
                0.0, np.float32(2 * MAX_TIME_BUDGET_MIN), shape=(2,), dtype=np.float32
            ),
            "fsm_state": spaces.Discrete(len(_FSM_STATES)),
        }
        if self._lidar_config is not None:
            lc = self._lidar_config
            obs["lidar_m"] = spaces.Box(
                0.0,
                np.float32(lc.max_range_m),
                shape=(len(lc.elevations_deg), lc.azimuth_count),
                dtype=np.float32,
            )
        for c in cams:
            if c == _DEPTH_CAMERA:
                obs[f"image_{c}"] = spaces.Box(
                    0.0, np.float32(_DEPTH_MAX_M), shape=(h, w), dtype=np.float32
                )
            else:
                obs[f"image_{c}"] = spaces.Box(0, 255, shape=(h, w, 3), dtype=np.uint8)
        self.observation_space = spaces.Dict(obs)
        self._boxes: dict[str, spaces.Box] = {
            k: v for k, v in obs.items() if isinstance(v, spaces.Box)
        }
        self.action_space = action_space()

        # Episode state (set by reset).
        self.scene: Scene | None = None
        self.executor: Executor | None = None
        self.knowledge: KnowledgeView | None = None
        self.table: TargetTable | None = None
        self.codec: ActionCodec | None = None
        self.requested: tuple[str, ...] = ()
        self.instruction = ""
        self._renderer: SceneRenderer | None = None
        self._cameras: Cameras | None = None
        self._lidar: Lidar | None = None
        #: The returns of the LiDAR scan of the last observation in the world frame [m], (N, 3)
        #: (None without a LiDAR): what the recorder shows.
        self.last_lidar_world_m: np.ndarray | None = None
        self._ended = True
        self._tracked: tuple[str, ...] = ()
        self._believed: tuple[KnowledgeView, Executor] | None = None

    # ================================================================== reset
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, Any], dict[str, Any]]:
        super().reset(seed=seed)
        opts = dict(options or {})
        unknown = sorted(set(opts) - set(_RESET_OPTIONS))
        if unknown:
            raise InvalidArgumentError(
                f"unknown reset options {unknown}; valid: {list(_RESET_OPTIONS)}"
            )
        scenario = check_scenario(opts.get("scenario", Scenario.WITH_PRIOR))
        budget_min = opts.get("time_budget_min", DEFAULT_TIME_BUDGET_MIN)
        if not (
            isinstance(budget_min, (int, float))
            and not isinstance(budget_min, bool)
            and 0 < budget_min <= MAX_TIME_BUDGET_MIN
        ):
            raise InvalidArgumentError(
                f"options['time_budget_min'] must be in (0, {MAX_TIME_BUDGET_MIN}] min, "
                f"got {budget_min!r}"
            )
        planning_s = opts.get("planning_time_s", 0.0)
        _check_seconds("options['planning_time_s']", planning_s)
        scene_seed = opts.get("scene_seed")
        if scene_seed is None:
            scene_seed = int(self.np_random.integers(0, 2**31 - 1))
        n_objects = opts.get("n_objects")
        self.scene = scene = sample_scene(
            int(scene_seed),
            n_objects=n_objects,
            n_bystanders=_count(opts, "n_bystanders", 0),
            prior_moved=_count(opts, "prior_moved", 0),
            prior_added=_count(opts, "prior_added", 0),
            prior_removed=_count(opts, "prior_removed", 0),
            n_events=_count(opts, "n_events", 0),
            episode_s=60.0 * float(budget_min),
        )
        self.time_budget_s = 60.0 * float(budget_min)
        self.instruction = str(opts.get("instruction", ""))
        view = knowledge_from_prior(
            scene,
            scenario,
            instruction=self.instruction,
            time_budget_s=self.time_budget_s,
            target_mj_per_cm2=self.target_mj_per_cm2,
        )
        self.table = TargetTable.from_knowledge(view)
        self.codec = ActionCodec(self.table, self._bounds)
        self.knowledge = view
        self._true_surface_ids = {s.id for s in scene.surfaces()}
        self._step = 0
        self._planning_s = float(planning_s)
        self._violations: list[dict[str, Any]] = []
        self._fsm_seen = 0
        self._reported_events = 0
        self._finished = False
        self._ended = False
        self._failed = False
        # The LiDAR's noise seed is drawn once per episode (sensors are rebuilt with the executor).
        self._lidar_seed = int(self.np_random.integers(0, 2**63 - 1))
        self._set_requested(opts.get("surfaces"), rebuild=True)
        self._last_task_s = self._task_time_s()

        info = self._info(None, None, [], [], {})
        info.update(
            knowledge=view.to_json(),
            target_table=list(self.table.ids),
            requested=list(self.requested),
            instruction=self.instruction,
            scenario=scenario.value,
            scene_seed=int(scene_seed),
        )
        return self._obs(), info

    def _set_requested(self, surfaces: Sequence[str] | None, *, rebuild: bool) -> None:
        assert self.knowledge is not None and self.scene is not None
        known = self.knowledge.surface_ids()
        if surfaces is None:
            requested = tuple(known)
        else:
            if isinstance(surfaces, str):
                raise InvalidArgumentError("surfaces must be a list of surface ids, not a string")
            requested = tuple(dict.fromkeys(str(s) for s in surfaces))
            for s in requested:
                if s not in known:
                    raise UnknownNameError("known surface", s, known)
        self.requested = requested
        self.knowledge = dataclasses.replace(self.knowledge, requested=requested)
        self._requested_missing = tuple(s for s in requested if s not in self._true_surface_ids)
        self._requested_true = tuple(s for s in requested if s in self._true_surface_ids)
        if self.track_all_surfaces:
            tracked = tuple(s.id for s in self.scene.surfaces())
        else:
            tracked = self._requested_true
        if rebuild or tracked != self._tracked:
            self._tracked = tracked
            # The executor needs at least one surface to integrate; with nothing requested it
            # integrates one it does not report.
            integrated = tracked or (self.scene.surfaces()[0].id,)
            self.executor = Executor(self.scene, self._exec_config, surfaces_tracked=integrated)
            self.index = self.executor.index
            self._build_sensors()
        self._fraction = dict.fromkeys(tracked, 0.0)
        self._disinfected = dict.fromkeys(tracked, False)
        assert self.table is not None
        self._requested_mask = np.zeros(TARGET_SLOTS, dtype=np.int8)
        for s in requested:
            self._requested_mask[self.table.slot_of(s)] = 1

    def _build_sensors(self) -> None:
        """LiDAR, cameras and the renderer are bound to the executor's model."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        if self._cameras is not None:
            self._cameras.close()
        assert self.executor is not None
        model = self.executor.model
        self._cameras = Cameras(model, self._camera_configs) if self._camera_names else None
        self._lidar = None
        if self._lidar_config is not None:
            self._lidar = Lidar.from_names(model, config=self._lidar_config, rng=self._lidar_seed)

    def set_requested(self, surface_ids: Sequence[str]) -> None:
        """Set the requested surfaces after grounding the instruction (before the first step).

        Raises:
            InvalidArgumentError: a step was already taken.
            UnknownNameError: a surface not in the knowledge view (lists the known ones).
        """
        if self._ended or self.scene is None:
            raise InvalidArgumentError("call reset() before set_requested()")
        if self._step > 0:
            raise InvalidArgumentError("set_requested() is only allowed before the first step")
        self._set_requested(surface_ids, rebuild=False)

    def add_planning_time(self, seconds: float) -> None:
        """Count ``seconds`` [s] of planning (planner wall clock, LLM latency) in the task time."""
        _check_seconds("seconds", seconds)
        self._planning_s += float(seconds)

    def planning_graph(
        self, object_ids: Sequence[str] | None = None
    ) -> tuple[list[str], np.ndarray, dict[str, tuple[float, float, float]]]:
        """The graph G of the planner's spatial level, on the believed map only.

        Node 0 is the robot where it stands now, then the approach poses of ``object_ids``
        (default: the known, present objects with a requested surface), computed on the
        knowledge view's grid with the executor's stand-off and reach
        (:meth:`gat_sim.knowledge.KnowledgeView.distance_matrix`). The true scene is not used:
        a moved object's approach pose is where the planner believes it is.

        Returns:
            ``(names, distance matrix [m], approach poses by object id)``.
        """
        if self.knowledge is None or self.executor is None:
            raise InvalidArgumentError("call reset() first")
        view = self.knowledge
        if object_ids is None:
            present = {o.id for o in view.present_objects()}
            wanted = {object_of(s) for s in self.requested}
            object_ids = [o for o in view.object_ids if o in present and o in wanted]
        cfg = self._exec_config
        return view.distance_matrix(
            tuple(self.executor.robot_q()[:3]),
            list(object_ids),
            standoff_m=cfg.approach_standoff_m,
            reach_m=cfg.approach_reach_m,
            resolution_m=cfg.grid_resolution_m,
        )

    def sweep_estimates(
        self, surface_ids: Sequence[str] | None = None
    ) -> dict[str, dict[str, Any]]:
        """Planning-time estimates of each DISINFECT, on the believed room only.

        An executor is built on :meth:`gat_sim.knowledge.KnowledgeView.believed_scene` (the
        known objects at their believed poses, no people) and plans the sweep of each surface
        from its object's approach pose with the arm stowed
        (:meth:`gat_sim.executor.Executor.planned_sweep`): the temporal level's inputs, without
        any hidden truth. Rebuilt when the knowledge changes (a PERCEIVE).

        Args:
            surface_ids: Surfaces to estimate (default: the requested ones that are known and
                present).

        Returns:
            Per surface id: ``{"reachable": bool, "dwell_s": total irradiation time [s],
            "planned_time_s": the sweep's duration [s], "viewpoints": int, "standoff_m": [m],
            "message": why not, when unreachable}``.
        """
        if self.knowledge is None:
            raise InvalidArgumentError("call reset() first")
        view = self.knowledge
        known = set(view.surface_ids())
        ids = (
            [s for s in self.requested if s in known] if surface_ids is None else list(surface_ids)
        )
        for sid in ids:
            if sid not in known:
                raise UnknownNameError("known surface", sid, sorted(known))
        if self._believed is None or self._believed[0] is not view:
            scene = view.believed_scene()
            # Dose is not integrated there; the executor wants one surface to hold patches.
            one = (scene.surfaces()[0].id,)
            self._believed = (view, Executor(scene, self._exec_config, surfaces_tracked=one))
        ex = self._believed[1]
        out: dict[str, dict[str, Any]] = {}
        for sid in ids:
            try:
                plan = ex.planned_sweep(sid)
            except UnreachableError as err:
                out[sid] = {
                    "reachable": False,
                    "dwell_s": float("inf"),
                    "planned_time_s": float("inf"),
                    "viewpoints": 0,
                    "standoff_m": float("nan"),
                    "message": str(err),
                }
                continue
            out[sid] = {
                "reachable": True,
                "dwell_s": float(plan.irradiation_time_s),
                "planned_time_s": float(plan.planned_time_s),
                "viewpoints": len(plan.viewpoints),
                "standoff_m": float(plan.standoff_m),
                "message": "",
            }
        return out

    # ================================================================== encoding
    def encode(self, subtask: Subtask | Mapping[str, Any] | None) -> dict[str, Any]:
        """The action of a subtask (or its JSON object); None gives END. See :mod:`envs.actions`."""
        if self.codec is None:
            raise InvalidArgumentError("call reset() first: the target table is per episode")
        return self.codec.encode(subtask)

    def decode(self, action: Mapping[str, Any]) -> Subtask | None:
        """The subtask of an action (None for END). See :mod:`envs.actions`."""
        if self.codec is None:
            raise InvalidArgumentError("call reset() first: the target table is per episode")
        return self.codec.decode(action)

    # ================================================================== step
    def step(
        self, action: Mapping[str, Any] | Subtask
    ) -> tuple[dict[str, Any], float, bool, bool, dict[str, Any]]:
        if self._ended or self.executor is None:
            raise InvalidArgumentError("the episode has ended (or never began): call reset()")
        assert self.codec is not None and self.scene is not None
        if isinstance(action, Subtask) or (
            isinstance(action, Mapping) and isinstance(action.get("op"), str)
        ):
            action = self.codec.encode(action)
        ex = self.executor
        step = self._step
        n_viol = len(self._violations)
        events: list[dict[str, Any]] = []
        subtask: Subtask | None = None
        result: SubtaskResult | None = None
        end = False
        decoded = False
        try:
            subtask = self.codec.decode(action)
            decoded = True
        except UnknownNameError as err:
            self._record(Rule.KNOWN_TARGET.value, step, str(err))
        except SequenceFormatError as err:
            self._record(EpisodeRule.SUBTASK_FORM.value, step, str(err))
        truncated = False
        if decoded and subtask is None:
            end = True
        elif subtask is not None:
            if self._task_time_s() >= self.time_budget_s:
                truncated = True
            elif not self._exists(subtask):
                oid = str(subtask.object_id)
                self._record(
                    Rule.KNOWN_TARGET.value,
                    step,
                    f"{subtask.op.value} {subtask.target}: {oid} is not in the room (removed "
                    f"since the prior map was made)",
                )
                events.append(
                    {
                        "kind": "object_missing",
                        "source": "env",
                        "object_id": oid,
                        "time_s": ex.time_s,
                    }
                )
                if oid in self.knowledge.object_ids:  # type: ignore[union-attr]
                    self.knowledge = self.knowledge.perceived(oid, None, ex.time_s)  # type: ignore[union-attr]
            else:
                result, truncated = self._execute(subtask, step, events)
        self._step += 1

        # Scene events (objects moved) that came due.
        due = [e for e in self.scene.events if e.time_s <= ex.time_s]
        for e in due[self._reported_events :]:
            events.append({"kind": "object_moved", "source": "scene", **e.to_json()})
        self._reported_events = len(due)

        # Dose and termination.
        fractions = ex.dose.surface_dose_fraction() if self._tracked else {}
        disinfected = ex.dose.disinfected() if self._tracked else {}
        req = set(self._requested_true)
        progress = sum(max(0.0, min(fractions[s], 1.0) - min(self._fraction[s], 1.0)) for s in req)
        newly_done = sum(1 for s in req if disinfected[s] and not self._disinfected[s])
        self._fraction, self._disinfected = fractions, disinfected
        all_done = all(disinfected[s] for s in req)
        if ex.fsm.state is ExecState.FAILED and not truncated:
            self._failed = True
        if self._task_time_s() >= self.time_budget_s and not self._failed:
            truncated = True
        if truncated and not any(
            v["rule"] == Rule.TIME_BUDGET.value for v in self._violations[n_viol:]
        ):
            self._record(
                Rule.TIME_BUDGET.value,
                step,
                f"task time {self._task_time_s() / 60:.2f} min reached the budget "
                f"{self.time_budget_s / 60:.2f} min",
            )
        terminated = (
            end
            or self._failed
            or (all_done and not ex.fsm.lamp_on and ex.fsm.state is ExecState.IDLE)
        )
        if not terminated and not truncated and self._step >= self.max_subtasks:
            truncated = True
        if terminated or truncated:
            # End-of-sequence checks sit at position len(sequence), as in the planner's logic.
            self._finish(self._step - 1 if end else self._step)
        step_violations = self._violations[n_viol:]
        success = (terminated or truncated) and self._success()

        # Reward terms (their sum is the reward).
        rc = self.reward_config
        task_s = self._task_time_s()
        terms = {
            "dose_progress": rc.dose_progress * progress,
            "surface_done": rc.surface_done * newly_done,
            "time": 0.0 - rc.time_per_min * (task_s - self._last_task_s) / 60.0,
            "violations": 0.0 - rc.violation * len(step_violations),
            "success": rc.success if success else 0.0,
        }
        self._last_task_s = task_s
        reward = float(sum(terms.values()))
        info = self._info(subtask, result, events, step_violations, terms)
        info["accepted"] = bool(result.accepted) if result is not None else end
        if terminated or truncated:
            self._ended = True
            info["metrics"] = self.metrics()
        return self._obs(), reward, bool(terminated), bool(truncated), info

    def _exists(self, subtask: Subtask) -> bool:
        """Whether the subtask's object exists in the true scene now (poses aside)."""
        if subtask.target is None:
            return True
        assert self.scene is not None
        return subtask.object_id in self.scene.object_ids

    def _execute(
        self, subtask: Subtask, step: int, events: list[dict[str, Any]]
    ) -> tuple[SubtaskResult | None, bool]:
        ex = self.executor
        assert ex is not None and self.scene is not None
        if subtask.op is Op.DISINFECT and self._disinfected.get(str(subtask.target), False):
            self._record(
                EpisodeRule.EACH_SURFACE_ONCE.value,
                step,
                f"DISINFECT {subtask.target}: the surface was already disinfected",
            )
        remaining = self.time_budget_s - self._planning_s
        ex.config = dataclasses.replace(self._exec_config, time_budget_s=max(remaining, 1e-9))
        truncated = False
        n_hist = len(ex.fsm.history)
        try:
            result = ex.execute(subtask, step)
        except PhysicsError as err:
            events.append(
                {
                    "kind": ExecEvent.PHYSICS_ERROR.value,
                    "source": "fsm",
                    "time_s": ex.time_s,
                    "step": step,
                    "target": subtask.target,
                    "message": str(err),
                }
            )
            self._failed = True
            self._absorb_fsm_violations()
            return None, False
        self._absorb_fsm_violations()
        for tr in ex.fsm.history[n_hist:]:
            if tr.event in _REPORTED_EVENTS:
                failure = tr.event not in (ExecEvent.BYSTANDER_ENTERED, ExecEvent.BYSTANDER_CLEARED)
                events.append(
                    {
                        "kind": tr.event.value,
                        "source": "fsm",
                        "time_s": tr.time_s,
                        "step": step,
                        "target": subtask.target,
                        "message": result.message if failure else "",
                    }
                )
        for ev in result.events:
            if ev in (ExecEvent.PATH_BLOCKED, ExecEvent.IK_FAILED):
                self._record(
                    EpisodeRule.TARGET_REACHABLE.value,
                    step,
                    f"{subtask.op.value} {subtask.target or subtask.pose}: {result.message}",
                )
            if ev is ExecEvent.TIME_BUDGET_EXCEEDED:
                truncated = True
                self._record(Rule.TIME_BUDGET.value, step, result.message or "time budget exceeded")
        if subtask.op is Op.PERCEIVE and ExecEvent.PERCEIVED in result.events:
            oid = str(subtask.object_id)
            if self.knowledge is not None and oid in self.knowledge.object_ids:
                true = {o.id: o for o in self.scene.objects_at(ex.time_s)}.get(oid)
                self.knowledge = self.knowledge.perceived(oid, true, ex.time_s)
        if (
            subtask.op is Op.DISINFECT
            and ExecEvent.DOSE_REACHED in result.events
            and str(subtask.target) in self._fraction
        ):
            ex.dose.flush(ex.data)
            if not ex.dose.disinfected()[str(subtask.target)]:
                frac = ex.dose.surface_dose_fraction()[str(subtask.target)]
                self._record(
                    EpisodeRule.DWELL_MEETS_DOSE.value,
                    step,
                    f"DISINFECT {subtask.target} ended with {100 * frac:.1f} % of its area at "
                    f"{self.target_mj_per_cm2} mJ/cm²",
                )
        return result, truncated

    def _absorb_fsm_violations(self) -> None:
        """Copy the FSM's new violations (FSM and interlock rules) into the episode's list."""
        ex = self.executor
        assert ex is not None
        for v in ex.fsm.violations[self._fsm_seen :]:
            self._violations.append(v.to_json())
        self._fsm_seen = len(ex.fsm.violations)

    def _record(self, rule: str, step: int, message: str) -> None:
        ex = self.executor
        self._violations.append(
            {
                "rule": rule,
                "level": RULE_LEVELS[rule].value,
                "step": int(step),
                "message": message,
                "time_s": round(ex.time_s if ex is not None else 0.0, 6),
            }
        )
        log.info("violation %s at step %d: %s", rule, step, message)

    def _finish(self, position: int) -> None:
        """End of the task: the FSM's end checks (lamp off), recorded at ``position``."""
        if self._finished:
            return
        self._finished = True
        ex = self.executor
        assert ex is not None
        n = len(self._violations)
        if ex.fsm.state is not ExecState.FAILED:
            ex.finish()
        self._absorb_fsm_violations()
        for v in self._violations[n:]:
            v["step"] = int(position)

    # ================================================================== metrics
    def _task_time_s(self) -> float:
        ex = self.executor
        return (ex.time_s if ex is not None else 0.0) + self._planning_s

    def _counts(self) -> tuple[dict[str, int], dict[str, int]]:
        by_rule = dict.fromkeys(RULE_LEVELS, 0)
        by_level = {lv.value: 0 for lv in REPORTED_LEVELS}
        for v in self._violations:
            by_rule[v["rule"]] = by_rule.get(v["rule"], 0) + 1
            by_level[v["level"]] = by_level.get(v["level"], 0) + 1
        return by_rule, by_level

    def _success(self) -> bool:
        safe = not any(v["rule"] in SAFETY_RULES for v in self._violations)
        within = self._task_time_s() <= self.time_budget_s
        done = all(self._disinfected.get(s, False) for s in self._requested_true)
        return bool(done and safe and within and not self._failed)

    def metrics(self) -> dict[str, Any]:
        """The episode's metrics so far (see the class docstring; final in ``info`` at the end)."""
        ex = self.executor
        if ex is None:
            raise InvalidArgumentError("call reset() first")
        by_rule, by_level = self._counts()
        mins = ex.dose.surface_min_dose_mj_per_cm2() if self._tracked else {}
        surfaces = []
        for sid in dict.fromkeys((*self.requested, *self._tracked)):
            surfaces.append(
                {
                    "id": sid,
                    "requested": sid in self.requested,
                    "exists": sid in self._true_surface_ids,
                    "dose_min_mj_per_cm2": float(mins.get(sid, 0.0)),
                    "dose_fraction": float(self._fraction.get(sid, 0.0)),
                    "target_mj_per_cm2": float(self.target_mj_per_cm2),
                    "disinfected": bool(self._disinfected.get(sid, False)),
                }
            )
        return {
            "success": self._success() if self._ended or self._finished else False,
            "task_time_min": self._task_time_s() / 60.0,
            "execution_time_min": ex.time_s / 60.0,
            "planning_time_min": self._planning_s / 60.0,
            "time_budget_min": self.time_budget_s / 60.0,
            "rule_violation_count": len(self._violations),
            "violations_by_rule": by_rule,
            "violations_by_level": by_level,
            "violations": [dict(v) for v in self._violations],
            "surfaces": surfaces,
            "requested_missing": list(self._requested_missing),
            "subtasks": int(self._step),
            "fsm_state": ex.fsm.state.value,
        }

    # ================================================================== obs / info
    def _obs(self) -> dict[str, Any]:
        ex = self.executor
        assert ex is not None and self.table is not None
        space = self._boxes
        q = ex.robot_q()
        pose = np.array([q[0], q[1], math.remainder(q[2], 2 * math.pi)])
        vel = ex.data.qvel[ex.index.base_dof_adr]
        dose = np.zeros(TARGET_SLOTS, dtype=np.float32)
        for sid, frac in self._fraction.items():
            if sid in self.table.ids:
                dose[self.table.slot_of(sid)] = frac
        obs: dict[str, Any] = {
            "base_pose": _clip(pose, space["base_pose"]),
            "base_velocity": _clip(vel, space["base_velocity"]),
            "arm_joints": _clip(q[3:], space["arm_joints"]),
            "lamp": np.array([ex.fsm.lamp_on, ex.dose.lamp_on], dtype=np.int8),
            "dose_fraction": np.clip(dose, 0.0, 1.0),
            "requested": self._requested_mask.copy(),
            "time_min": _clip(
                np.array([self._task_time_s() / 60.0, self.time_budget_s / 60.0]),
                space["time_min"],
            ),
            "fsm_state": np.int64(_FSM_STATES.index(ex.fsm.state)),
        }
        if self._lidar is not None or self._cameras is not None:
            update_poses(ex.model, ex.data)
        if self._lidar is not None:
            scan = self._lidar.scan(ex.data)
            self.last_lidar_world_m = self._lidar.to_world(ex.data, scan.points_m)
            top = self._lidar.config.max_range_m
            obs["lidar_m"] = np.minimum(scan.ranges_m, top).astype(np.float32)
        if self._cameras is not None:
            for c in self._camera_names:
                if c == _DEPTH_CAMERA:
                    d = self._cameras.depth_m(ex.data, c)
                    obs[f"image_{c}"] = np.minimum(d, _DEPTH_MAX_M).astype(np.float32)
                else:
                    obs[f"image_{c}"] = self._cameras.rgb(ex.data, c).copy()
        return obs

    def _info(
        self,
        subtask: Subtask | None,
        result: SubtaskResult | None,
        events: list[dict[str, Any]],
        violations: list[dict[str, Any]],
        terms: dict[str, float],
    ) -> dict[str, Any]:
        ex = self.executor
        assert ex is not None
        by_rule, by_level = self._counts()
        mins = ex.dose.surface_min_dose_mj_per_cm2() if self._tracked else {}
        return {
            "step": int(self._step),
            "subtask": None if subtask is None else subtask.to_json(),
            "accepted": False,
            "fsm_state": ex.fsm.state.value,
            "fsm_events": [] if result is None else [e.value for e in result.events],
            "violations": [dict(v) for v in violations],
            "violations_by_rule": by_rule,
            "violations_by_level": by_level,
            "rule_violation_count": len(self._violations),
            "events": [dict(e) for e in events],
            "dose_map": {
                sid: {
                    "fraction": float(self._fraction.get(sid, 0.0)),
                    "min_mj_per_cm2": float(mins.get(sid, 0.0)),
                    "disinfected": bool(self._disinfected.get(sid, False)),
                }
                for sid in dict.fromkeys((*self.requested, *self._tracked))
            },
            "subtask_result": None
            if result is None
            else {
                "start_time_s": result.start_time_s,
                "end_time_s": result.end_time_s,
                "planned_time_s": result.planned_time_s,
                "lamp_on_s": result.lamp_on_s,
                "paused_s": result.paused_s,
                "state": result.state.value,
                "message": result.message,
            },
            "execution_time_s": ex.time_s,
            "planning_time_s": self._planning_s,
            "task_time_min": self._task_time_s() / 60.0,
            "reward_terms": dict(terms),
        }

    # ================================================================== render
    def render(self) -> np.ndarray | None:
        if self.render_mode is None:
            gym.logger.warn("render() called with render_mode=None; pass render_mode='rgb_array'")
            return None
        ex = self.executor
        if ex is None:
            raise InvalidArgumentError("call reset() before render()")
        if self._renderer is None:
            self._renderer = SceneRenderer(ex.model, self.render_camera, *self._render_size)
        markers = []
        assert self.scene is not None
        surfaces = {s.id: s for o in self.scene.objects_at(ex.time_s) for s in o.surfaces()}
        ids = [s for s in self.requested if s in surfaces]
        colors = dose_colors(np.array([self._fraction.get(s, 0.0) for s in ids])) / 255.0
        for sid, rgba in zip(ids, colors, strict=True):
            s = surfaces[sid]
            rot = np.column_stack([s.u_axis, s.v_axis, s.normal])
            pos = s.center + s.normal * (_SURFACE_MARKER_THICKNESS_M + _SURFACE_MARKER_LIFT_M)
            markers.append(
                Marker(
                    tuple(float(v) for v in pos),  # type: ignore[arg-type]
                    (s.half_u, s.half_v, _SURFACE_MARKER_THICKNESS_M),
                    tuple(float(v) for v in rgba),  # type: ignore[arg-type]
                    box=True,
                    rot=tuple(float(v) for v in rot.ravel()),
                )
            )
        update_poses(ex.model, ex.data)
        return self._renderer.render(ex.data, markers)

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        if self._cameras is not None:
            self._cameras.close()
            self._cameras = None


def _clip(values: np.ndarray, space: spaces.Box) -> np.ndarray:
    return np.clip(np.asarray(values, dtype=np.float32), space.low, space.high)


def _check_seconds(name: str, value: object) -> None:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise InvalidArgumentError(f"{name} must be a number of seconds >= 0, got {value!r}")
    if not (math.isfinite(value) and value >= 0):
        raise InvalidArgumentError(f"{name} must be a number of seconds >= 0, got {value!r}")
