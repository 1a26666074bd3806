"""Wall time of E2 trials (or of the demo), broken down by stage: grounding, perception,
planning, sweeps, the people tracker, execution, recording.

Runs a few trials of :func:`experiments.e2.run_trial` (kinematic, no recording, as the suite
runs them) in this process, one after another, with timers wrapped around the stages:

- ``grounding``: :func:`experiments.problems.ground_on_objects` (the interaction level);
- ``sweeps (plan)``: ``env.sweep_estimates`` (the IK-checked sweep of every requested surface,
  the temporal level's input), at every planning point;
- ``planning``: ``env.planning_graph`` (geodesic graph G) and the method's planner
  (:func:`planners.method_planning.plan_problem`: GAT, the generator, rules);
- ``perception``: the PERCEIVE steps (verifications and the people-aware holds);
- ``sweeps (exec)``: :meth:`gat_sim.sweep_planning.SweepPlanner.plan` inside DISINFECT steps;
- ``tracker``: the people tracker's LiDAR scans and updates (an executor observer,
  :func:`experiments.lidar_tracking.attach_tracker`, run inside the steps at
  :data:`~experiments.lidar_tracking.TRACK_PERIOD_S`);
- ``execution``: every other part of ``env.step`` (navigation, trajectories, dose);
- ``recording``: 0: E2 trials do not record;
- ``other``: the trial's wall time minus the above (env construction and reset, imports on the
  first trial, the loop's own work).

``--demo`` times ``gat-sim demo`` (recorded; seed 0 unless ``--seeds``) with the same stages
instead, ``recording`` then being the recorder's setup, observer, step logger and close; its last
line adds the CLI's imports (timed in a fresh interpreter) for the wall time ``gat-sim demo``
takes, against issue 15's target.

Each line also gives the trial's CPU time of this process (a fairer figure when the machine is
shared).

The issue's target is a median trial <= 9 s (kinematic, no recording, perception included).
Wall times are of this process on this machine; with other jobs on it they are noisy.

Usage (from the repository root)::

    python benchmarks/bench_e2.py [--methods gat llm_stat] [--instructions i01 i04 i08]
                                  [--seeds 0] [--demo]
"""

from __future__ import annotations

import argparse
import functools
import os
import statistics
import subprocess
import sys
import tempfile
import time
from collections import defaultdict
from collections.abc import Callable
from pathlib import Path
from typing import Any

import experiments.agent as agent
import experiments.closed_loop as closed_loop
import experiments.problems as problems
import experiments.rollout as rollout
import gat_sim.recording_observer as recording_observer
from envs.disinfection import DisinfectionEnv
from experiments.arguments import non_negative_int
from experiments.cmd_demo import demo_options
from experiments.e2 import run_trial
from experiments.instructions import load_instructions
from experiments.lidar_tracking import Tracking
from experiments.rollout import run_rollout
from gat_sim.executor import Executor
from gat_sim.recording import RolloutRecorder
from gat_sim.sweep_planning import SweepPlanner
from gat_sim.tasks import Op, Subtask

STAGES = (
    "grounding",
    "sweeps (plan)",
    "planning",
    "perception",
    "sweeps (exec)",
    "tracker",
    "execution",
    "recording",
    "other",
)
TARGET_MEDIAN_S = 9.0
#: Issue 15's target for ``gat-sim demo`` [s] (recorded, imports included).
TARGET_DEMO_S = 7.0

#: The stages timed inside ``env.step`` (its own time, ``execution`` or ``perception``, is the
#: rest).
_INSIDE_STEPS = ("sweeps (exec)", "tracker", "recording")
_acc: dict[str, float] = defaultdict(float)
_in_step: list[bool] = [False]


def _timed(stage: str, fn: Callable[..., Any]) -> Callable[..., Any]:
    @functools.wraps(fn)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        t0 = time.perf_counter()
        try:
            return fn(*args, **kwargs)
        finally:
            _acc[stage] += time.perf_counter() - t0

    return wrapper


def _install() -> None:
    ground = _timed("grounding", problems.ground_on_objects)
    problems.ground_on_objects = ground
    agent.ground_on_objects = ground
    agent.plan_problem = _timed("planning", agent.plan_problem)
    DisinfectionEnv.sweep_estimates = _timed(  # type: ignore[method-assign]
        "sweeps (plan)", DisinfectionEnv.sweep_estimates
    )
    DisinfectionEnv.planning_graph = _timed(  # type: ignore[method-assign]
        "planning", DisinfectionEnv.planning_graph
    )
    plan_sweep = SweepPlanner.plan

    def exec_sweep(self: SweepPlanner, *args: Any, **kwargs: Any) -> Any:
        if not _in_step[0]:
            return plan_sweep(self, *args, **kwargs)
        t0 = time.perf_counter()
        try:
            return plan_sweep(self, *args, **kwargs)
        finally:
            _acc["sweeps (exec)"] += time.perf_counter() - t0

    SweepPlanner.plan = exec_sweep  # type: ignore[method-assign]
    attach = closed_loop.attach_tracker

    def timed_attach(u: DisinfectionEnv, ex: Executor) -> Tracking:
        tracking = attach(u, ex)
        observer = _timed("tracker", tracking.observer)
        # In the observer's place, so the loop removes it when it ends as it would the original.
        ex.observers[ex.observers.index(tracking.observer)] = observer
        tracking.observer = observer
        return tracking

    closed_loop.attach_tracker = timed_attach
    step = DisinfectionEnv.step

    def timed_step(self: DisinfectionEnv, action: Any) -> Any:
        t0 = time.perf_counter()
        inside0 = sum(_acc[s] for s in _INSIDE_STEPS)
        _in_step[0] = True
        try:
            return step(self, action)
        finally:
            _in_step[0] = False
            inside = sum(_acc[s] for s in _INSIDE_STEPS) - inside0
            dt = time.perf_counter() - t0 - inside
            perceive = isinstance(action, Subtask) and action.op is Op.PERCEIVE
            _acc["perception" if perceive else "execution"] += dt

    DisinfectionEnv.step = timed_step  # type: ignore[method-assign]


def _install_recording() -> None:
    """Time the demo's recording: the recorder's setup, its observer, the step logger, the
    close (everything :func:`experiments.rollout.run_rollout` does only when it records)."""
    attach = recording_observer.attach_recorder

    def timed_attach(recorder: Any, executor: Executor, **kwargs: Any) -> None:
        before = len(executor.observers)
        attach(recorder, executor, **kwargs)
        added = executor.observers[before:]
        executor.observers[before:] = [_timed("recording", o) for o in added]

    recording_observer.attach_recorder = timed_attach
    rollout._recorder = _timed("recording", rollout._recorder)
    step_logger = rollout._step_logger

    def timed_logger(u: Any, recorder: Any) -> Any:
        on_step = step_logger(u, recorder)
        return None if on_step is None else _timed("recording", on_step)

    rollout._step_logger = timed_logger
    RolloutRecorder.close = _timed("recording", RolloutRecorder.close)  # type: ignore[method-assign]


def _demo_imports_s() -> float:
    """Wall time [s] of a fresh interpreter importing what ``gat-sim demo`` imports first."""
    code = "import experiments.cli, experiments.cmd_demo, experiments.rollout"
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-c", code], check=True)
    return time.perf_counter() - t0


def _trials(args: argparse.Namespace, out: Path) -> list[tuple[str, Callable[[], str]]]:
    """(label, run) of each timed run (a demo writes into ``out``); run returns what the line
    says of its outcome."""
    if args.demo:

        def demo(seed: int) -> str:
            argv = ["--seed", str(seed), "--out", str(out), "--no-progress"]
            summary = run_rollout(demo_options(argv), plan_path=None)
            surfaces = [s for s in summary["surfaces"] if s["requested"]]
            done = sum(s["disinfected"] for s in surfaces)
            return f"{done}/{len(surfaces)} surfaces, {summary['replans']} re-plans"

        return [(f"demo s{seed}", functools.partial(demo, seed)) for seed in args.seeds]
    texts = {i.id: i.text for i in load_instructions()}

    def trial(method: str, iid: str, seed: int) -> str:
        rec = run_trial(method, "with_prior", iid, texts[iid], seed)
        return f"{rec['surfaces_requested']} surfaces, {rec['replans']} re-plans"

    return [
        (f"{method} {iid} s{seed}", functools.partial(trial, method, iid, seed))
        for method in args.methods
        for iid in args.instructions
        for seed in args.seeds
    ]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--methods", nargs="+", default=["gat", "llm_stat"])
    parser.add_argument("--instructions", nargs="+", default=["i01", "i04", "i08"])
    parser.add_argument("--seeds", nargs="+", type=non_negative_int, default=[0])
    parser.add_argument(
        "--demo",
        action="store_true",
        help="time `gat-sim demo` (recorded) on each seed instead of trials (no methods, no "
        "instructions)",
    )
    args = parser.parse_args()
    os.environ.setdefault("MUJOCO_GL", "egl")
    _install()
    if args.demo:
        _install_recording()
    header = f"{'run':<24}" + "".join(f"{s:>14}" for s in STAGES) + f"{'total':>10}"
    print(header)
    totals: list[float] = []
    cpus: list[float] = []
    per_stage: dict[str, list[float]] = defaultdict(list)
    with tempfile.TemporaryDirectory(prefix="bench_e2_") as out:
        for label, run in _trials(args, Path(out)):
            _acc.clear()
            t0, c0 = time.perf_counter(), time.process_time()
            outcome = run()
            total, cpu = time.perf_counter() - t0, time.process_time() - c0
            cpus.append(cpu)
            known = sum(_acc[s] for s in STAGES if s != "other")
            _acc["other"] = total - known
            totals.append(total)
            for s in STAGES:
                per_stage[s].append(_acc[s])
            print(
                f"{label:<24}"
                + "".join(f"{_acc[s]:>14.2f}" for s in STAGES)
                + f"{total:>10.2f}"
                + f"   (cpu {cpu:.2f} s; {outcome})"
            )
    med = statistics.median(totals)
    print(
        f"{'median':<24}"
        + "".join(f"{statistics.median(per_stage[s]):>14.2f}" for s in STAGES)
        + f"{med:>10.2f}"
    )
    if args.demo:
        imports = _demo_imports_s()
        print(
            f"median demo {med:.2f} s wall in this process, {statistics.median(cpus):.2f} s cpu;"
            f" with the CLI's imports ({imports:.2f} s in a fresh interpreter) "
            f"{med + imports:.2f} s; issue 15's target {TARGET_DEMO_S:.0f} s: "
            f"{(med + imports) / TARGET_DEMO_S:.2f}x"
        )
    else:
        print(
            f"median trial {med:.2f} s wall, {statistics.median(cpus):.2f} s cpu; target "
            f"{TARGET_MEDIAN_S:.0f} s: {med / TARGET_MEDIAN_S:.2f}x"
        )


if __name__ == "__main__":
    main()
