"""``gat_sim/Disinfection-v0``: one action is one subtask of a UVC disinfection task sequence.

The env is the Gymnasium face of the executor; the parts it is made of live beside it:
:mod:`envs.actions` (subtask <-> action), :mod:`envs.episode` (the state a reset creates),
:mod:`envs.ledger` (violations, dose bookkeeping, task time, metrics), :mod:`envs.rewards`
(the reward terms), :mod:`envs.observations` (the observation space and the observation) and
:mod:`envs.planner_inputs` (the planning graph and sweep estimates on the believed room).
"""

from __future__ import annotations

import dataclasses
import logging
from collections.abc import Callable, Mapping, Sequence
from typing import Any, Literal

import gymnasium as gym
import numpy as np

from envs import planner_inputs
from envs.actions import ActionCodec, TargetTable, action_space
from envs.episode import Episode
from envs.execution import execute, scene_events
from envs.info import episode_info
from envs.ledger import EpisodeLedger, RequestedSurfaces
from envs.observations import (
    build_sensors,
    camera_configs,
    observation_space,
    observe,
)
from envs.options import (
    DEFAULT_TIME_BUDGET_MIN,
    MAX_TIME_BUDGET_MIN,
    MOVE_EVENT_SPAN_FRACTION,
    ResetOptions,
    check_seconds,
)
from envs.perceived import attach_perception
from envs.rendering import (
    DEFAULT_RENDER_SIZE,
    RenderCamera,
    SceneRenderer,
    check_render_args,
    dose_markers,
    update_poses,
)
from envs.rewards import RewardConfig, step_reward
from envs.termination import step_end
from gat_sim.approach import PlanningGraph
from gat_sim.budget import SECONDS_PER_MINUTE
from gat_sim.catalog_zero_shot import with_zero_shot_objects
from gat_sim.errors import (
    InvalidArgumentError,
    SequenceFormatError,
    UnknownNameError,
)
from gat_sim.executor import (
    ExecutionMode,
    Executor,
    ExecutorConfig,
    MapSource,
)
from gat_sim.knowledge import PERCEPTION_SCENARIOS, KnowledgeView, Scenario, knowledge_from_prior
from gat_sim.pathogens import DEFAULT_PRESET, DoseCriterion
from gat_sim.perception.perceiver import PerceiverConfig
from gat_sim.robot import CAMERA_NAMES, RobotIndex
from gat_sim.room import default_room
from gat_sim.rules import Rule
from gat_sim.scene import Scene, sample_scene
from gat_sim.sensors import DEFAULT_AZIMUTH_STEP_DEG, LidarConfig
from gat_sim.sweep import DEFAULT_DWELL_ALLOCATION, DwellAllocationName, SweepConfig
from gat_sim.tasks import Subtask

__all__ = ["DEFAULT_TIME_BUDGET_MIN", "MAX_TIME_BUDGET_MIN", "DisinfectionEnv", "RewardConfig"]

log = logging.getLogger(__name__)

#: Image size of observation cameras [px] (small: rendering is the expensive part of a step).
DEFAULT_CAMERA_SIZE = (64, 48)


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

    Assumptions (the paper leaves them open; stated here, not hidden): in ``with_prior``, PERCEIVE
    reveals the true pose of the named known object, whatever the distance (a ground-truth
    stand-in; the vision system runs in the other two scenarios), and of a candidate region an
    object added since the prior (:mod:`envs.discovered`); a
    PERCEIVE of an object that was removed since the prior finds it gone (``object_missing``, the
    object marked absent in the knowledge, no violation); a NAVIGATE / DISINFECT of one is
    refused as ``known_target`` at once (the robot is not sent to the empty spot) and the object
    is marked absent; planning time counts in the task time and the budget but does not
    advance the simulation clock (the room does not move while the planner thinks).

    ## Action Space

    ``Dict(op=Discrete(6), target=Discrete(256), dwell=Box(0, 1, (1,), float32),
    pose=Box(-1, 1, (3,), float32))``: see :mod:`envs.actions`. ``op`` 0-4 are NAVIGATE,
    PERCEIVE, UVC_ON, DISINFECT, UVC_OFF; 5 is END (the sequence is over). ``target`` is a slot
    of the episode's target table (``info["target_table"]``: slot k is ``table[k - 1]``, 0 is
    none). ``env.unwrapped.encode(subtask)`` turns a :class:`~gat_sim.tasks.Subtask` or its JSON
    object into an action (``encode(None)`` is END) and ``decode(action)`` back. ``step`` also
    accepts a ``Subtask`` or its JSON object directly: it is judged as its action would be and
    executed as given, with its float64 dwell and pose (an action carries them to float32's
    resolution, :data:`envs.actions.ACTION_RESOLUTION`). An action not of the space's form (a
    ``pose`` of shape (7,), a missing or unknown key, a NaN, a ``dwell`` or ``pose`` outside its
    ``Box``: nothing is clipped) raises :class:`~gat_sim.errors.InvalidArgumentError` and takes
    no step; an ``op`` or ``target`` outside its ``Discrete`` range is a step that records a
    ``subtask_form`` or ``known_target`` violation.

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
    (a ``time_budget`` violation) or after ``max_subtasks`` steps
    (:func:`envs.termination.step_end`). At the end the FSM's end-of-task check runs
    (``lamp_off_at_end``) and ``info["metrics"]`` holds the episode's metrics: ``success`` (every requested existing surface at Φ_target, no safety violation, within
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
    - ``dwell_allocation`` ("uniform" | "optimal", default "uniform"): how a sweep shares its
      dwell among its viewpoints (:attr:`gat_sim.sweep.SweepConfig.dwell_allocation`).
    - ``reward`` (:class:`RewardConfig`), ``executor`` (:class:`gat_sim.executor.ExecutorConfig`,
      overrides ``mode``, ``map_source`` and ``dwell_allocation``; its Φ_target is replaced by
      the pathogen's).
    - ``render_mode`` (None | "rgb_array"), ``render_camera`` ("overview" | "top" | "lamp"),
      ``render_size`` ((w, h), default (320, 240)): frames with shadows off, requested surfaces
      drawn coloured by dose fraction (red none, green Φ_target).
    - ``perceiver`` (:class:`gat_sim.perception.PerceiverConfig`, default None: its defaults):
      the vision system of the ``no_prior`` and ``zero_shot`` scenarios (image size, noise and
      detector error models, exploration, next-best views).

    Reset options (all optional): ``scenario`` ("with_prior", "no_prior" or "zero_shot"; in the
    last two the knowledge view starts with the room and no object, and ``PERCEIVE room`` then
    ``PERCEIVE region_kk`` fill it from the vision system: :mod:`envs.perceived`; "zero_shot"
    places a walker and a bedside cabinet, categories the catalog has no template for;
    ``surfaces`` there are the evaluator's true surface ids, never shown to the planner),
    ``scene_seed`` (a non-negative integer; a float such as 1.7 is refused, not truncated;
    default drawn from ``np_random``), ``n_objects`` (1-20, default 10-16),
    dynamics ``n_bystanders`` (default 0), ``prior_moved``, ``prior_added``, ``prior_removed``
    (the prior map out of date), ``n_events`` (objects moving during the episode, at times
    drawn over the expected task span, :data:`envs.options.MOVE_EVENT_SPAN_FRACTION` of the
    budget; all default 0), ``instruction`` (plain text, stored and passed on: grounding is the
    planner's job; a string with a word in it, or "" or None for no instruction, the default),
    ``surfaces`` (requested surface ids, from the knowledge view, at least one; default every
    known surface; ``env.unwrapped.set_requested(ids)`` before the first step sets them after
    grounding),
    ``time_budget_min`` (default 60), ``planning_time_s`` (planning before the first step [s]);
    a bad value raises :class:`gat_sim.errors.InvalidArgumentError` naming it
    (:class:`envs.options.ResetOptions`).
    Planning during the episode is reported with ``env.unwrapped.add_planning_time(seconds)``
    (wall-clock of the planner, or an LLM's recorded latency); it counts in the task time and the
    budget but does not advance the simulation clock.

    ``info``: see :mod:`envs.info` (the evaluator's view, with ground truth; the planner's view
    is ``knowledge``).

    Helpers on ``env.unwrapped``: ``encode`` / ``decode`` (subtask <-> action),
    ``planning_graph()`` (the spatial level's graph G from the robot to the requested objects'
    approach poses, with each leg's travel time, on the believed map only), ``sweep_estimates()`` (per requested surface the
    planned sweep's irradiation and total time, on the believed room: the temporal level's
    inputs), ``knowledge`` ((:class:`gat_sim.knowledge.KnowledgeView`),
    ``set_requested(ids)``, ``add_planning_time(seconds)``, ``metrics()``; ``scene`` and
    ``executor`` are the hidden truth, for recording and tests, not for planners.

    ## Version History

    - v0: first version. Since then, without a change to observations or rewards (so the id
      stands): ``info`` has one schema at reset and at every step (:mod:`envs.info`), the
      action's ``Box``es are float32, and malformed actions and reset options raise
      :class:`gat_sim.errors.InvalidArgumentError` (also a ``dwell`` or ``pose`` outside its
      ``Box``, which was clipped into it before, an unknown action key, which was ignored, and
      an empty ``surfaces``, which was a request met before the first step); the ``no_prior``
      and ``zero_shot`` scenarios run (perception through PERCEIVE; the target table grows as
      objects are perceived).
    """

    # Gymnasium declares metadata on Env as a plain class attribute; it is not mutated.
    metadata: dict[str, Any] = {"render_modes": ["rgb_array"], "render_fps": 4}  # noqa: RUF012

    def __init__(
        self,
        *,
        mode: Literal["kinematic", "physics"] = "kinematic",
        map_source: Literal["true", "prior", "prior_and_lidar"] = "true",
        lidar: bool = True,
        lidar_resolution_deg: float = DEFAULT_AZIMUTH_STEP_DEG,
        cameras: Sequence[str] = (),
        camera_size: tuple[int, int] = DEFAULT_CAMERA_SIZE,
        pathogen: str = DEFAULT_PRESET,
        dwell_allocation: DwellAllocationName = DEFAULT_DWELL_ALLOCATION,
        track_all_surfaces: bool = False,
        max_subtasks: int = 500,
        reward: RewardConfig | None = None,
        executor: ExecutorConfig | None = None,
        render_mode: Literal["rgb_array"] | None = None,
        render_camera: RenderCamera = "overview",
        render_size: tuple[int, int] = DEFAULT_RENDER_SIZE,
        perceiver: PerceiverConfig | None = None,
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
        #: When a surface counts as disinfected: the one value the executor plans and judges by
        #: and the knowledge view tells the planner.
        self.criterion = DoseCriterion.for_pathogen(pathogen)
        sweep = SweepConfig(dwell_allocation=dwell_allocation)
        own = ExecutorConfig(mode=exec_mode, map_source=source, sweep=sweep)
        base = executor if executor is not None else own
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
        # One LiDAR per episode, the executor's: the observation reads its scans.
        self._exec_config = dataclasses.replace(
            base, criterion=self.criterion, lidar=self._lidar_config or base.lidar
        )
        cams = tuple(cameras)
        for c in cams:
            if c not in CAMERA_NAMES:
                raise UnknownNameError("camera", c, CAMERA_NAMES)
        size = check_render_args(None, "overview", camera_size, (), size_name="camera_size")
        self._camera_names = cams
        self._camera_configs = camera_configs(cams, size)
        # The spaces are fixed: the venue and the robot are the same in every scene.
        self._bounds = default_room().bounds
        self._observation_dict = observation_space(self._lidar_config, cams, size)
        self.observation_space = self._observation_dict
        self.action_space = action_space()

        self._episode: Episode | None = None
        self._renderer: SceneRenderer | None = None
        #: The vision system's settings in ``no_prior`` / ``zero_shot`` (None: the defaults).
        self.perceiver_config = perceiver

    # ================================================================== episode state
    @property
    def episode(self) -> Episode:
        """The current episode's state (hidden truth included: for recording and tests)."""
        if self._episode is None:
            raise InvalidArgumentError("call reset() first")
        return self._episode

    @property
    def scene(self) -> Scene | None:
        """The true scene (hidden from planners; None before the first reset)."""
        return None if self._episode is None else self._episode.scene

    @property
    def executor(self) -> Executor | None:
        """The executor on the true scene (hidden from planners; None before the first reset)."""
        return None if self._episode is None else self._episode.executor

    @property
    def last_lidar_world_m(self) -> np.ndarray | None:
        """The returns of the LiDAR scan of the last observation in the world frame [m], (N, 3)
        (None without a LiDAR or an episode): what the recorder shows."""
        return None if self._episode is None else self._episode.last_lidar_world_m

    @property
    def index(self) -> RobotIndex | None:
        """The robot's index in the executor's model (None before the first reset)."""
        return None if self._episode is None else self._episode.executor.index

    @property
    def knowledge(self) -> KnowledgeView | None:
        """The planner's view: the prior map and what was perceived (None before reset)."""
        return None if self._episode is None else self._episode.knowledge

    @property
    def table(self) -> TargetTable | None:
        """The episode's target table (None before the first reset)."""
        return None if self._episode is None else self._episode.table

    @property
    def codec(self) -> ActionCodec | None:
        """Subtask <-> action for the episode's target table (None before the first reset)."""
        return None if self._episode is None else self._episode.codec

    @property
    def requested(self) -> tuple[str, ...]:
        """The requested surface ids (empty before the first reset)."""
        return () if self._episode is None else self._episode.requested

    @property
    def instruction(self) -> str:
        """The instruction text of the reset options."""
        return "" if self._episode is None else self._episode.instruction

    @property
    def time_budget_s(self) -> float:
        """The episode's time budget [s]."""
        return self.episode.ledger.time_budget_s

    # ================================================================== reset
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, Any], dict[str, Any]]:
        super().reset(seed=seed)
        if self._episode is not None:
            self._episode.close()
            self._episode = None
        opts = ResetOptions.parse(options)
        scene_seed = opts.scene_seed
        if scene_seed is None:
            scene_seed = int(self.np_random.integers(0, 2**31 - 1))
        time_budget_s = SECONDS_PER_MINUTE * opts.time_budget_min
        scene = sample_scene(
            int(scene_seed),
            n_objects=opts.n_objects,
            n_bystanders=opts.n_bystanders,
            prior_moved=opts.prior_moved,
            prior_added=opts.prior_added,
            prior_removed=opts.prior_removed,
            n_events=opts.n_events,
            episode_s=MOVE_EVENT_SPAN_FRACTION * time_budget_s,  # the expected task span
        )
        if opts.scenario is Scenario.ZERO_SHOT:
            scene = with_zero_shot_objects(scene)
        instruction = opts.instruction
        prior_view = knowledge_from_prior(
            scene,
            opts.scenario,
            instruction=instruction,
            time_budget_s=time_budget_s,
            criterion=self.criterion,
        )
        table = TargetTable.from_knowledge(prior_view)
        request = self._select(opts.surfaces, prior_view, scene, table)
        ledger = EpisodeLedger(
            request,
            true_surface_ids=frozenset(s.id for s in scene.surfaces()),
            target_mj_per_cm2=self.criterion.target_mj_per_cm2,
            time_budget_s=time_budget_s,
            planning_s=opts.planning_time_s,
        )
        ep = Episode(
            scene=scene,
            scenario=opts.scenario,
            scene_seed=int(scene_seed),
            instruction=instruction,
            knowledge=prior_view
            if opts.scenario in PERCEPTION_SCENARIOS
            else dataclasses.replace(prior_view, requested=request.visible(table)),
            table=table,
            codec=ActionCodec(table, self._bounds),
            executor=self._build_executor(scene, request.tracked),
            ledger=ledger,
        )
        self._bind_sensors(ep)
        attach_perception(ep, self.perceiver_config)
        ep.last_task_s = ep.task_time_s()
        self._episode = ep

        return self._get_obs(ep), episode_info(ep)

    def _select(
        self,
        surfaces: Sequence[str] | None,
        view: KnowledgeView,
        scene: Scene,
        table: TargetTable,
    ) -> RequestedSurfaces:
        return RequestedSurfaces.select(
            surfaces, knowledge=view, scene=scene, table=table, track_all=self.track_all_surfaces
        )

    def _build_executor(self, scene: Scene, tracked: tuple[str, ...]) -> Executor:
        # The executor needs at least one surface to integrate; with nothing requested it
        # integrates one it does not report.
        integrated = tracked or (scene.surfaces()[0].id,)
        return Executor(scene, self._exec_config, surfaces_tracked=integrated)

    def _bind_sensors(self, ep: Episode) -> None:
        """LiDAR, cameras and the renderer are bound to the executor's model."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        build_sensors(ep, self._lidar_config, self._camera_configs)

    def set_requested(self, surface_ids: Sequence[str]) -> None:
        """Set the requested surfaces after grounding the instruction (before the first step).

        Raises:
            InvalidArgumentError: no episode is running, or a step was already taken.
            UnknownNameError: a surface not in the knowledge view (lists the known ones).
        """
        ep = self._episode
        if ep is None or ep.ended:
            raise InvalidArgumentError("call reset() before set_requested()")
        if ep.steps > 0:
            raise InvalidArgumentError("set_requested() is only allowed before the first step")
        request = self._select(surface_ids, ep.knowledge, ep.scene, ep.table)
        if ep.scenario not in PERCEPTION_SCENARIOS:  # there the request is the evaluator's
            ep.knowledge = dataclasses.replace(ep.knowledge, requested=request.visible(ep.table))
        if request.tracked != ep.ledger.request.tracked:
            ep.executor = self._build_executor(ep.scene, request.tracked)
            self._bind_sensors(ep)
            attach_perception(ep, self.perceiver_config)
        ep.ledger.track(request)

    def set_perception_interest(self, wanted: Callable[[str], bool] | None) -> None:
        """Tell the perception which objects the agent needs the surfaces of: ``wanted(label)``
        for a category label the detector reports; a region whose object it does not want is
        left after a glance (:meth:`gat_sim.perception.perceiver.Perceiver.perceive_region`).
        None (the default): every region is perceived in full. Outside ``no_prior`` and
        ``zero_shot`` there is nothing to perceive and it has no effect.

        Raises:
            InvalidArgumentError: no episode is running.
        """
        ep = self._episode
        if ep is None or ep.ended:
            raise InvalidArgumentError("call reset() before set_perception_interest()")
        ep.perception_interest = wanted
        if ep.perception is not None:
            ep.perception.wanted = wanted

    def add_planning_time(self, seconds: float) -> None:
        """Count ``seconds`` [s] of planning (planner wall clock, LLM latency) in the task time."""
        check_seconds("seconds", seconds)
        self.episode.ledger.planning_s += float(seconds)

    def planning_graph(self, object_ids: Sequence[str] | None = None) -> PlanningGraph:
        """The graph G of the planner's spatial level, on the believed map only.

        Node 0 is the robot where it stands now, then the approach poses of ``object_ids``
        (default: the known, present objects with a requested surface): see
        :func:`envs.planner_inputs.planning_graph`. The true scene is not used: a moved
        object's approach pose is where the planner believes it is.

        Returns:
            ``(names, distance matrix [m], approach poses by object id)``.
        """
        return planner_inputs.planning_graph(self.episode, self._exec_config, object_ids)

    def sweep_estimates(
        self, surface_ids: Sequence[str] | None = None
    ) -> dict[str, dict[str, Any]]:
        """Planning-time estimates of each DISINFECT, on the believed room only.

        See :func:`envs.planner_inputs.sweep_estimates` (the temporal level's inputs, without
        any hidden truth; default: the requested surfaces that are known). Each reachable
        estimate's dwell becomes its surface's dwell basis (``Episode.dwell_basis_s``): the
        plan made on it means that sweep's dose.
        """
        ep = self.episode
        out = planner_inputs.sweep_estimates(ep, self._exec_config, surface_ids)
        ep.dwell_basis_s.update(
            (sid, float(est["dwell_s"])) for sid, est in out.items() if est["reachable"]
        )
        return out

    def set_dwell_basis(self, dwell_basis_s: Mapping[str, float]) -> None:
        """Adopt the lamp-on times [s] a plan's dwells were made on (a plan file's
        ``dwell_basis_s``, written by ``gat-sim plan``), per surface id, before executing that
        plan. Surfaces the plan does not disinfect are never read.

        Raises:
            InvalidArgumentError: no episode is running, or a time is not finite and > 0.
        """
        ep = self._episode
        if ep is None or ep.ended:
            raise InvalidArgumentError("call reset() before set_dwell_basis()")
        basis: dict[str, float] = {}
        for sid, seconds in dwell_basis_s.items():
            check_seconds(f"dwell basis of {sid}", seconds)
            if not seconds > 0:
                raise InvalidArgumentError(f"dwell basis of {sid} must be > 0 s, got {seconds!r}")
            basis[str(sid)] = float(seconds)
        ep.dwell_basis_s.update(basis)

    # ================================================================== encoding
    def encode(self, subtask: Subtask | Mapping[str, Any] | None) -> dict[str, Any]:
        """The action of a subtask (or its JSON object); None gives END. See :mod:`envs.actions`."""
        if self._episode is None:
            raise InvalidArgumentError("call reset() first: the target table is per episode")
        return self._episode.codec.encode(subtask)

    def decode(self, action: Mapping[str, Any]) -> Subtask | None:
        """The subtask of an action (None for END). See :mod:`envs.actions`."""
        if self._episode is None:
            raise InvalidArgumentError("call reset() first: the target table is per episode")
        return self._episode.codec.decode(action)

    # ================================================================== step
    def step(
        self, action: Mapping[str, Any] | Subtask
    ) -> tuple[dict[str, Any], float, bool, bool, dict[str, Any]]:
        ep = self._episode
        if ep is None or ep.ended:
            raise InvalidArgumentError("the episode has ended (or never began): call reset()")
        step, n_viol = ep.steps, len(ep.ledger.violations)
        events: list[dict[str, Any]] = []
        # Decode.
        subtask, decoded = self._decode(ep, action, step)
        end = decoded and subtask is None
        # Execute.
        result, truncated = (
            (None, False) if subtask is None else execute(ep, self._exec_config, subtask, events)
        )
        ep.steps += 1
        # Ledger: scene events that came due, the dose.
        events.extend(scene_events(ep))
        dose = ep.ledger.update_dose(ep.executor)
        # Termination (and the end-of-task checks, whose violations count in this step).
        terminated, truncated = step_end(ep, step, n_viol, end, truncated, dose, self.max_subtasks)
        # Reward terms.
        reward, reward_info = step_reward(
            self.reward_config, ep, dose, n_viol, terminated or truncated
        )
        accepted = bool(result.accepted) if result is not None else end
        info = episode_info(
            ep,
            subtask=subtask,
            result=result,
            events=events,
            violations=ep.ledger.violations[n_viol:],
            terms=reward_info,
            accepted=accepted,
        )
        if terminated or truncated:
            ep.ended = True
            info["metrics"] = self.metrics()
        return self._get_obs(ep), reward, terminated, truncated, info

    def _decode(
        self, ep: Episode, action: Mapping[str, Any] | Subtask, step: int
    ) -> tuple[Subtask | None, bool]:
        """The action's subtask (None for END or a refused action) and whether it decoded
        (:meth:`envs.actions.ActionCodec.subtask_of`). What does not make a subtask is recorded:
        an unknown target as ``known_target``, anything else as ``subtask_form``. An action that
        is not of the action space's form raises."""
        try:
            return ep.codec.subtask_of(action), True
        except UnknownNameError as err:
            ep.ledger.record(Rule.KNOWN_TARGET.value, step, str(err), ep.executor.time_s)
        except SequenceFormatError as err:
            ep.ledger.record(Rule.SUBTASK_FORM.value, step, str(err), ep.executor.time_s)
        return None, False

    # ================================================================== metrics / obs / info
    def metrics(self) -> dict[str, Any]:
        """The episode's metrics so far (see the class docstring; final in ``info`` at the end)."""
        ep = self.episode
        return ep.ledger.metrics(
            ep.executor, subtasks=ep.steps, final=ep.ended or ep.ledger.finished
        )

    def _get_obs(self, ep: Episode) -> dict[str, Any]:
        return observe(self._observation_dict, ep, self._camera_names)

    # ================================================================== render
    def render(self) -> np.ndarray | None:
        if self.render_mode is None:
            gym.logger.warn("render() called with render_mode=None; pass render_mode='rgb_array'")
            return None
        if self._episode is None:
            raise InvalidArgumentError("call reset() before render()")
        ep = self._episode
        ex = ep.executor
        if self._renderer is None:
            self._renderer = SceneRenderer(ex.model, self.render_camera, *self._render_size)
        markers = dose_markers(ep)
        update_poses(ex.model, ex.data)
        return self._renderer.render(ex.data, markers)

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        if self._episode is not None:
            self._episode.close()
