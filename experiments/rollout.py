"""One recorded rollout on ``gat_sim/Disinfection-v0``: the engine of ``demo`` and ``rollout``.

:func:`run_rollout` resets the environment on a scene seed, gets a plan (from GAT, or from a plan
file), executes it subtask by subtask with a Rerun recorder attached to the executor, and writes
``summary.json``, ``overview.png`` (the run from above, :mod:`experiments.overview`) and
``rollout.rrd`` (unless recording is off) to the output folder. The summary is written even when
the episode fails; a crash in the middle leaves the recording readable up to that point (the
recorder streams to the file; body poses and paths go out in batches of a few thousand rows).

Before anything runs, the plan is checked whole: an empty plan, a plan that requests no known
surface, a subtask anywhere in it that cannot be an action (a dwell above the action's
maximum), or a plan file made on another scene (:data:`experiments.plan_files.PLAN_SCENE_KEYS`: its recorded seed,
scenario, pathogen or prior-map changes differ from the rollout's) is a one-line error, and the
output folder is left as it was. Once the plan is accepted,
the previous run's ``summary.json`` and ``overview.png`` (and, with recording off, its
``rollout.rrd``) are removed
before the new recording starts, and the new summary is written atomically, so a folder never
holds one run's summary beside another's recording. Why an empty plan is an error rather than
``success: False``: success is defined over the requested surfaces, and a plan with no subtasks
requests none, so either answer would be vacuous; refusing it says so at once.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import logging
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal, cast

import gymnasium as gym
import mujoco

from envs.disinfection import DEFAULT_TIME_BUDGET_MIN, DisinfectionEnv
from envs.perceived import perception_report
from experiments.agent import check_plan, episode_summary, plan_episode, run_plan
from experiments.arguments import (
    MAX_TIME_BUDGET_MINUTES,
    add_pathogen_argument,
    add_progress_argument,
    add_scenario_argument,
    bounded_int,
    finite_positive_float,
    non_negative_int,
    pathogen_criterion,
    pathogen_env_kwargs,
    time_budget_minutes,
)
from experiments.closed_loop import LoopRun, end_reason, on_measured_objects, run_closed_loop
from experiments.overview import write_overview
from experiments.perception_stage import perceive_and_plan, requested_true_surfaces
from experiments.plan_files import check_plan_scene, load_plan, requested_by_plan
from experiments.results import check_output_dir, output_dir, remove_stale, write_json_atomic
from gat_sim.errors import InvalidArgumentError, SequenceFormatError
from gat_sim.executor import ExecutionMode
from gat_sim.knowledge import PERCEPTION_SCENARIOS, Scenario
from gat_sim.pathogens import DEFAULT_PRESET
from gat_sim.scene import MAX_BYSTANDERS, MAX_MOVE_EVENTS, MAX_PRIOR_REMOVED
from gat_sim.sensors import CameraConfig, Cameras, Lidar
from gat_sim.sweep import DEFAULT_DWELL_ALLOCATION, DWELL_ALLOCATIONS, DwellAllocationName
from gat_sim.tasks import Subtask, sequence_to_json
from gat_sim.tracks import Tracks, planned_route
from planners.generators.registry import GENERATOR_NAMES, GeneratorName
from planners.policies import OpenLoop, ReplanOnEvents

if TYPE_CHECKING:  # imported when recording (rerun takes about 1 s to import)
    from gat_sim.recording import RolloutRecorder

__all__ = [
    "DEMO_DYNAMICS",
    "STATIC_ROOM",
    "RolloutOptions",
    "add_rollout_arguments",
    "add_scene_dynamics_arguments",
    "run_rollout",
]

log = logging.getLogger(__name__)

#: Recorded camera and its image size [px] (a 16:9 frame of the 1920x1080 top camera).
RECORDED_CAMERA = "top_camera"
RECORDED_CAMERA_SIZE = (320, 180)
#: Least simulated time between two recorded camera frames [s] (frames are taken when a
#: subtask begins, :func:`gat_sim.recording_observer.attach_recorder`).
DEFAULT_IMAGE_PERIOD_S = 10.0


@dataclass(frozen=True)
class RolloutOptions:
    """What one rollout runs.

    Attributes:
        seed: Scene seed (``gat-sim scene --seed``) and planner seed.
        out: Output folder.
        instruction: What to disinfect (grounded by the interaction level).
        mode: ``kinematic`` or ``physics`` execution.
        bystanders: People walking in the room.
        record: Write ``rollout.rrd``.
        image_period_s: Least simulated time between recorded camera frames [s].
        time_budget_min: The task's time budget [min].
        k_max: GAT's K_max (None: the default).
        generator: ``nn`` (the pretrained numpy network) or ``llm`` (an OpenAI-compatible
            endpoint configured by ``GAT_SIM_LLM_*`` environment variables).
        progress: Show progress bars.
        recording: Where to write the recording (default ``out/rollout.rrd``).
        pathogen: Pathogen preset (:mod:`gat_sim.pathogens`) giving Φ_target.
        dwell_allocation: How a sweep shares its dwell among its viewpoints
            (:attr:`gat_sim.sweep.SweepConfig.dwell_allocation`).
        prior_moved: Objects the prior map has at an old pose.
        prior_added: Objects in the room the prior map lacks.
        prior_removed: Objects in the prior map no longer in the room.
        move_events: Objects that move during the episode.
        replan: Run the closed loop (re-plan on events; :mod:`experiments.closed_loop`); False
            executes the first plan open loop.
        scenario: What the planner knows (:class:`gat_sim.knowledge.Scenario`); in ``no_prior``
            and ``zero_shot`` the agent perceives first (:mod:`experiments.perception_stage`)
            and the room is static (no prior to be out of date, no moves during the episode).
    """

    seed: int
    out: Path
    instruction: str | None
    mode: Literal["kinematic", "physics"] = "kinematic"
    bystanders: int = 2
    record: bool = True
    image_period_s: float = DEFAULT_IMAGE_PERIOD_S
    time_budget_min: float = DEFAULT_TIME_BUDGET_MIN
    k_max: int | None = None
    generator: GeneratorName = "nn"
    progress: bool = True
    recording: Path | None = None
    pathogen: str = DEFAULT_PRESET
    dwell_allocation: DwellAllocationName = DEFAULT_DWELL_ALLOCATION
    prior_moved: int = 0
    prior_added: int = 0
    prior_removed: int = 0
    move_events: int = 0
    replan: bool = True
    scenario: str = "with_prior"

    @classmethod
    def from_args(cls, args: argparse.Namespace) -> RolloutOptions:
        return cls(
            seed=args.seed,
            out=args.out,
            instruction=args.instruction,
            mode=args.mode,
            bystanders=args.bystanders,
            record=not args.no_record,
            image_period_s=args.image_period,
            time_budget_min=args.time_budget,
            k_max=args.k_max,
            generator=args.generator,
            progress=not args.no_progress,
            pathogen=args.pathogen,
            dwell_allocation=args.dwell_allocation,
            prior_moved=args.prior_moved,
            prior_added=args.prior_added,
            prior_removed=args.prior_removed,
            move_events=args.move_events,
            replan=not args.open_loop,
            scenario=args.scenario,
        )


#: The demo's dynamic room (issue 12): the prior map out of date (2 objects moved, 1 added, 1
#: removed since it was made) and 1 object moved during the episode; ``rollout`` and ``plan``
#: default to a static room (the plan's prior is the truth).
DEMO_DYNAMICS = {"prior_moved": 2, "prior_added": 1, "prior_removed": 1, "move_events": 1}
STATIC_ROOM = dict.fromkeys(DEMO_DYNAMICS, 0)


def add_scene_dynamics_arguments(
    parser: argparse.ArgumentParser, defaults: dict[str, int] | None = None
) -> None:
    """``--prior-moved N --prior-added N --prior-removed N --move-events N`` (default
    :data:`STATIC_ROOM`; the demo passes :data:`DEMO_DYNAMICS`)."""
    d = STATIC_ROOM if defaults is None else defaults
    for name, what, kind in (
        ("prior_moved", "objects the prior map has at an old pose", non_negative_int),
        ("prior_added", "objects in the room that the prior map lacks", non_negative_int),
        (
            "prior_removed",
            f"objects in the prior map that are no longer in the room, 0-{MAX_PRIOR_REMOVED}",
            bounded_int(0, MAX_PRIOR_REMOVED),
        ),
        (
            "move_events",
            f"objects that move during the episode, 0-{MAX_MOVE_EVENTS}",
            bounded_int(0, MAX_MOVE_EVENTS),
        ),
    ):
        parser.add_argument(
            "--" + name.replace("_", "-"),
            type=kind,
            default=d[name],
            metavar="N",
            help=f"{what} (default {d[name]})",
        )


def add_rollout_arguments(
    parser: argparse.ArgumentParser, dynamics: dict[str, int] | None = None
) -> None:
    """Arguments shared by ``demo`` and ``rollout`` (``dynamics``: the scene-dynamics
    defaults, see :func:`add_scene_dynamics_arguments`)."""
    add_scene_dynamics_arguments(parser, dynamics)
    add_scenario_argument(parser)
    parser.add_argument(
        "--open-loop",
        action="store_true",
        help="execute the first plan without re-planning (default: the closed loop)",
    )
    parser.add_argument(
        "--mode",
        choices=[m.value for m in ExecutionMode],
        default="kinematic",
        help="kinematic (exact trajectories, fast) or physics (actuators, mj_step)",
    )
    parser.add_argument(
        "--bystanders",
        type=bounded_int(0, MAX_BYSTANDERS),
        default=RolloutOptions.bystanders,
        help=f"people walking in the room, 0-{MAX_BYSTANDERS}",
    )
    parser.add_argument(
        "--time-budget",
        type=time_budget_minutes,
        default=DEFAULT_TIME_BUDGET_MIN,
        help=f"time budget [min], at most {MAX_TIME_BUDGET_MINUTES:g}",
    )
    add_pathogen_argument(parser)
    parser.add_argument(
        "--dwell-allocation",
        choices=DWELL_ALLOCATIONS,
        default=RolloutOptions.dwell_allocation,
        help="uniform: one dwell at every viewpoint of a sweep (the paper's rule); optimal: "
        "each viewpoint its own, the least total (a linear program)",
    )
    parser.add_argument(
        "--k-max", type=int, default=None, help="override GAT's K_max (None: GAT's default)"
    )
    parser.add_argument(
        "--generator",
        choices=GENERATOR_NAMES,
        default=GENERATOR_NAMES[0],
        help="the NN of GAT (demo only)",
    )
    parser.add_argument(
        "--image-period",
        type=finite_positive_float,
        default=DEFAULT_IMAGE_PERIOD_S,
        help="least simulated seconds between recorded camera frames (taken as subtasks begin)",
    )
    parser.add_argument("--no-record", action="store_true", help="do not write rollout.rrd")
    add_progress_argument(parser)


def run_rollout(options: RolloutOptions, *, plan_path: Path | None) -> dict[str, Any]:
    """Reset, plan (GAT, or the plan file), execute with recording, write the summary."""
    from planners.gat import GATConfig
    from planners.generators.registry import make_generator

    if options.seed < 0:
        raise InvalidArgumentError(f"--seed must be a non-negative integer, got {options.seed}")
    if options.instruction is not None and not options.instruction.strip():
        raise InvalidArgumentError(
            "the instruction is empty; say what to disinfect (e.g. 'disinfect everything')"
        )
    criterion = pathogen_criterion(options.pathogen)
    # The folders are checked now and made once the plan is accepted: a refused input leaves
    # no empty folder behind.
    out = check_output_dir(options.out)
    rrd = Path(options.recording or out / "rollout.rrd")
    if options.record:
        if rrd.is_dir():
            raise InvalidArgumentError(f"recording {rrd} is a directory; give a .rrd file path")
        if rrd.suffix != ".rrd":
            raise InvalidArgumentError(
                f"--record {rrd}: a recording is a .rrd file (gat-sim view reads no other)"
            )
        check_output_dir(rrd.parent)
    config = GATConfig(seed=options.seed)
    if options.k_max is not None:
        config = GATConfig(seed=options.seed, k_max=options.k_max)
    plan_doc: tuple[list[Subtask], dict[str, Any]] | None = None
    if plan_path is not None:
        plan_doc = load_plan(plan_path)  # before the (slow) environment: a bad file fails at once
        check_plan_scene(plan_doc[1], options, plan_path)
    env = gym.make(
        "gat_sim/Disinfection-v0",
        mode=options.mode,
        track_all_surfaces=True,
        # No LiDAR in the observations: an observation's scan would draw range noise from the
        # episode's one LiDAR, which the people tracker reads, so recording would change the
        # run. The recording draws its own noise-free scans (_recording_lidar).
        lidar=False,
        dwell_allocation=options.dwell_allocation,
        **pathogen_env_kwargs(options.pathogen),
    )
    u = cast(DisinfectionEnv, env.unwrapped)
    perceiving = Scenario(options.scenario) in PERCEPTION_SCENARIOS
    # Without a prior there is nothing to be out of date; moves during the episode would need
    # re-perception, which the agent does not do: the perception scenarios run a static room.
    dynamics = (
        STATIC_ROOM
        if perceiving
        else {
            "prior_moved": options.prior_moved,
            "prior_added": options.prior_added,
            "prior_removed": options.prior_removed,
            "move_events": options.move_events,
        }
    )
    env.reset(
        seed=options.seed,
        options={
            "scenario": options.scenario,
            "scene_seed": options.seed,
            "n_bystanders": options.bystanders,
            "time_budget_min": options.time_budget_min,
            "instruction": options.instruction or "",
            "prior_moved": dynamics["prior_moved"],
            "prior_added": dynamics["prior_added"],
            "prior_removed": dynamics["prior_removed"],
            "n_events": dynamics["move_events"],
        },
    )
    extra: dict[str, Any] = {
        "seed": options.seed,
        "mode": options.mode,
        "generator": options.generator,
        "pathogen": options.pathogen,
        "dwell_allocation": options.dwell_allocation,
        "target_mj_per_cm2": criterion.target_mj_per_cm2,
        "scenario": options.scenario,
    }
    history: list[dict[str, Any]] = []
    planned = None
    generator = make_generator(options.generator)
    if perceiving and plan_path is None:
        # The evaluator's request (the instruction on the true scene), before the first step.
        truth = requested_true_surfaces(u, options.instruction)
        u.set_requested(truth.surface_ids)
        extra.update(instruction=truth.instruction, requested=list(truth.surface_ids))
        sequence = []
    elif plan_path is None:
        planned = plan_episode(u, generator, config=config)
        sequence = planned.sequence
        history = [r.to_json() for r in planned.result.history]
        extra.update(_plan_fields(planned))
        _say(
            f"planned {len(sequence)} subtasks for {len(planned.spec.surface_ids)} surfaces of "
            f"{len(planned.problem.targets)} objects in {planned.planning_wall_s:.1f} s "
            f"({len(history)} GAT iterations, path {planned.result.path_length_m:.1f} m, "
            f"planned {planned.result.time.total_s / 60:.1f} min)"
            + (
                f"; {len(planned.unplanned)} surface(s) have no feasible sweep"
                if planned.unplanned
                else ""
            ),
            options.progress,
        )
    else:
        assert plan_doc is not None
        sequence, plan_file = plan_doc
        history = plan_file.get("history", [])
        if not isinstance(history, list) or not all(isinstance(h, dict) for h in history):
            raise SequenceFormatError(f"{plan_path}: 'history' must be a list of objects")
        requested = requested_by_plan(plan_file, sequence, u.knowledge, plan_path)
        u.set_requested(requested)
        basis = plan_file.get("dwell_basis_s", {})
        if not isinstance(basis, dict):
            raise SequenceFormatError(f"{plan_path}: 'dwell_basis_s' must be an object")
        try:
            u.set_dwell_basis(basis)
        except InvalidArgumentError as err:
            raise SequenceFormatError(f"{plan_path}: 'dwell_basis_s': {err}") from None
        extra.update(plan_file=str(plan_path), requested=list(requested))
    # The whole plan must be executable before anything runs (or is removed).
    if u.codec is None:
        raise InvalidArgumentError("the environment did not reset: no target table")
    unknown_targets = check_plan(u.codec, sequence)
    output_dir(out)
    if options.record:
        output_dir(rrd.parent)
    stale = [out / "summary.json", out / "overview.png"]
    if not options.record and options.recording is None:
        stale.append(out / "rollout.rrd")
    remove_stale(stale)
    ex, scene = u.executor, u.scene
    if ex is None or scene is None:
        raise InvalidArgumentError("the environment was not reset")  # reset above: cannot happen
    # In the perception scenarios the route is known once perception has named the targets.
    route = [] if perceiving else planned_route(ex, sequence)
    tracks = Tracks(ex.model, [b.id for b in ex.scene.bystanders])
    tracks.attach(ex)
    recorder = None
    if options.record:
        recorder = _recorder(u, rrd, options)
        if not perceiving or plan_doc is not None:
            recorder.log_gat_history(history)
            recorder.log_planned_path(route)
    stage = None
    try:
        if perceiving and plan_doc is None:
            stage = perceive_and_plan(
                u, generator, config=config, on_step=_step_logger(u, recorder)
            )
            planned = stage.planned
            if planned is not None:
                sequence = planned.sequence
                history = [r.to_json() for r in planned.result.history]
                extra.update(_plan_fields(planned, requested=False))
                _say(
                    f"perceived {len(u.knowledge.present_objects()) if u.knowledge else 0} "
                    f"objects in {len(stage.region_order)} regions; planned {len(sequence)} "
                    f"subtasks for {len(planned.spec.surface_ids)} measured surfaces",
                    options.progress,
                )
            else:
                _say(f"nothing planned: {stage.message}", True)
            route = planned_route(ex, sequence)
            if recorder is not None:
                recorder.log_gat_history(history)
                recorder.log_planned_path(route)
                perception = u.episode.perception
                if perception is not None and perception.fitted:
                    recorder.log_perceived(
                        float(ex.data.time),
                        perception.objects(),
                        perception.clouds(),
                        list(ex.measured_surfaces.values()),
                    )
        if stage is not None and stage.ended:
            loop = LoopRun(info=stage.info)
        elif stage is not None and planned is None:
            loop = LoopRun()
            _, _, _, _, loop.info = env.step(u.encode(None))
        elif planned is not None:
            policy = (
                on_measured_objects(ReplanOnEvents(name="gat_perceived"))
                if perceiving and options.replan
                else ReplanOnEvents()
                if options.replan
                else OpenLoop()
            )
            loop = run_closed_loop(
                env,
                generator,
                planned,
                policy=policy,
                config=config,
                progress=options.progress,
                on_step=_step_logger(u, recorder),
            )
        else:
            loop = LoopRun()
            run = run_plan(
                env,
                sequence,
                progress=options.progress,
                on_step=_event_collector(loop, _step_logger(u, recorder)),
                # Perceived ids become targets as the plan's PERCEIVEs run (the env records one
                # perception never produced as ``known_target`` at its step).
                unknown_targets=[] if perceiving else unknown_targets,
            )
            loop.info = run.info
            loop.end_reason = end_reason(run.info, loop.executed)
            extra.update(
                executed_subtasks=run.executed,
                not_executed=sequence_to_json(run.not_executed),
                ended_early=run.end_reason,
                unknown_targets=run.unknown_targets,
            )
    finally:
        if recorder is not None:
            recorder.close()
    info = loop.info
    extra.update(_loop_fields(loop, planned))
    extra["perception"] = perception_report(u.episode)
    if stage is not None:
        extra.update(
            perception_steps=sequence_to_json(stage.steps),
            region_order=stage.region_order,
            perception_message=stage.message,
        )
    summary = episode_summary(info["metrics"], sequence, gat_history=history, extra=extra)
    if recorder is not None:
        summary["recording"] = str(rrd)
    t0 = time.perf_counter()
    summary["overview"] = str(
        write_overview(out / "overview.png", scene, summary, tracks=tracks, route=route)
    )
    log.debug("overview.png in %.2f s", time.perf_counter() - t0)
    write_json_atomic(out / "summary.json", summary)
    _say(_human_summary(summary, out), True)
    env.close()
    return summary


def _plan_fields(planned: Any, *, requested: bool = True) -> dict[str, Any]:
    """The summary's fields of a GAT plan (``requested``: its surfaces are the request, as in
    ``with_prior``; in the perception scenarios the request is the truth's)."""
    out = {
        "instruction": planned.spec.instruction,
        "grounding_notes": list(planned.spec.notes),
        "unplanned": planned.unplanned,
        "dropped": [dataclasses.asdict(d) for d in planned.result.dropped],
        "path_length_m": planned.result.path_length_m,
        "planned_time_s": planned.result.time.total_s,
        "planning_cost_s": planned.planning_cost_s,
        "planning_work": planned.work.to_json(),
        "converged": planned.result.converged,
    }
    out["requested" if requested else "planned_surfaces"] = list(planned.spec.surface_ids)
    return out


def _loop_fields(loop: LoopRun, planned: Any) -> dict[str, Any]:
    """The summary's closed-loop fields: re-plans, events, planning wall time, timings."""
    wall = (planned.planning_wall_s if planned is not None else 0.0) + sum(
        p.planning_wall_s for p in loop.replans
    )
    planned_s = sum(t.planned_s for t in loop.timings)
    executed_s = sum(t.executed_s for t in loop.timings)
    return {
        "replans": len(loop.replans),
        "end_reason": loop.end_reason,
        "events": list(loop.events),
        "planning_wall_s": wall,
        "replan_cost_s": sum(p.planning_cost_s for p in loop.replans),
        "executed_plan": sequence_to_json(loop.executed),
        "agent_states": [s.value for s in loop.states],
        "subtask_times": [t.to_json() for t in loop.timings],
        "planned_vs_executed_s": {
            "planned": planned_s,
            "executed": executed_s,
            "paused": sum(t.paused_s for t in loop.timings),
        },
    }


def _event_collector(loop: LoopRun, log_step: Any) -> Any:
    """An ``on_step`` for an open-loop plan file: the events into ``loop``, then ``log_step``
    (the recorder's, or None)."""

    def on_step(k: int, subtask: Subtask, info: dict[str, Any]) -> None:
        loop.executed.append(subtask)
        for e in info["events"]:
            if e.get("kind") not in ("bystander_entered", "bystander_cleared"):
                loop.events.append(
                    {
                        "kind": e["kind"],
                        "t_s": round(float(e.get("time_s", 0.0)), 3),
                        "object": e.get("object_id") or e.get("target"),
                    }
                )
        if log_step is not None:
            log_step(k, subtask, info)

    return on_step


def _recorder(u: Any, path: Path, options: RolloutOptions) -> RolloutRecorder:
    from gat_sim.recording import RolloutRecorder
    from gat_sim.recording_observer import attach_recorder

    ex = u.executor
    recorder = RolloutRecorder(ex.model, path, image_period_s=options.image_period_s)
    cameras = Cameras(ex.model, {RECORDED_CAMERA: CameraConfig(*RECORDED_CAMERA_SIZE)})
    attach_recorder(recorder, ex, cameras=cameras, requested=u.requested)
    return recorder


def _recording_lidar(ex: Any) -> Lidar:
    """The recording's view of the robot's LiDAR: the executor's configuration without range
    noise (it draws no random numbers, so a recorded run is the run without a recording)."""
    config = dataclasses.replace(ex.config.lidar, noise_std_m=0.0)
    return Lidar.from_names(ex.model, config=config)


def _step_logger(u: Any, recorder: RolloutRecorder | None) -> Any:
    if recorder is None:
        return None
    lidar = _recording_lidar(u.executor)
    # Its own data: the scan's kinematics must not touch the executor's state.
    seen = mujoco.MjData(u.executor.model)

    def on_step(k: int, subtask: Subtask, info: dict[str, Any]) -> None:
        ex = u.executor
        t = float(ex.data.time)
        # The LiDAR's returns where the subtask ended (the people where they are now).
        seen.qpos[:] = ex.data.qpos
        seen.mocap_pos[:] = ex.data.mocap_pos
        seen.mocap_quat[:] = ex.data.mocap_quat
        mujoco.mj_kinematics(ex.model, seen)
        scan = lidar.scan(seen)
        recorder.log_lidar(t, lidar.to_world(seen, scan.points_m))
        # Violations and events at their own time (episode time_s; sim_time = data.time).
        offset = t - ex.time_s
        for v in info["violations"]:
            at = offset + float(v.get("time_s", ex.time_s))
            recorder.log_violation(at, v["rule"], v["level"], v.get("message", ""))
        for e in info["events"]:
            recorder.log_event(
                offset + float(e.get("time_s", ex.time_s)), json.dumps(e), level="WARN"
            )

    return on_step


def _human_summary(summary: dict[str, Any], out: Path) -> str:
    requested = [s for s in summary["surfaces"] if s["requested"]]
    done = sum(s["disinfected"] for s in requested)
    lines = [
        f"success: {summary['success']}",
        f"task time: {summary['task_time_min']:.1f} min (simulated execution + planning)",
        f"surfaces disinfected: {done}/{len(requested)} requested",
        f"rule violations: {summary['rule_violation_count']}; safety stops: "
        f"{summary['safety_stops']}; lamp exposure: {summary['lamp_exposure_s']:.2f} s; "
        f"re-plans: {summary['replans']}",
    ]
    by_rule: dict[tuple[str, str], list[int]] = {}
    for v in summary["violations"]:
        by_rule.setdefault((v["rule"], v["level"]), []).append(v["step"])
    for (rule, level), steps in sorted(by_rule.items()):
        lines.append(f"  - {rule} ({level}): {len(steps)}x, at steps {sorted(set(steps))}")
    p = summary.get("perception")
    if p:
        lines.append(
            f"perception ({summary['scenario']}): {p['detected']} objects detected of "
            f"{p['true_objects']} (recall {p['recall']:.2f}, precision {p['precision']:.2f}), "
            f"{p['views']} views, {p['scans']} scans, {p['perception_time_s'] / 60:.1f} min"
        )
        for item in p["unmeasured"]:
            lines.append(f"  not measured: {item['id']}: {item['reason']}")
    if summary.get("end_reason"):
        lines.append(f"why: {summary['end_reason']}")
    missing = [s["id"] for s in requested if not s["disinfected"]]
    if missing:
        lines.append(f"not disinfected: {', '.join(missing)}")
    for item in summary.get("unknown_targets", []):
        lines.append(f"not executed (known_target): {item['message']}")
    if summary.get("ended_early"):
        n = len(summary["plan"])
        lines.append(
            f"the episode ended after subtask {summary['executed_subtasks'] - 1} of {n} "
            f"({summary['ended_early']}): {len(summary['not_executed'])} subtask(s) not executed"
        )
    wrote = [str(out / "summary.json"), summary["overview"]]
    if "recording" in summary:
        wrote.append(summary["recording"])
    lines.append(f"wrote {', '.join(wrote[:-1])} and {wrote[-1]}")
    return "\n".join(lines)


def _say(text: str, enabled: bool) -> None:
    if enabled:
        print(text, file=sys.stdout, flush=True)
