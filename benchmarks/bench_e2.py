"""Wall time of E2 trials, broken down by stage: grounding, perception, planning, sweeps,
execution, recording.

Runs a few trials of :func:`experiments.e2.run_trial` (kinematic, no recording, as the suite
runs them) in this process, one after another, with timers wrapped around the stages:

- ``grounding``: :func:`experiments.problems.ground_on_objects` (the interaction level);
- ``sweeps (plan)``: ``env.sweep_estimates`` (the IK-checked sweep of every requested surface,
  the temporal level's input), at every planning point;
- ``planning``: ``env.planning_graph`` (geodesic graph G) and the method's planner
  (:func:`planners.method_planning.plan_problem`: GAT, the generator, rules);
- ``perception``: the PERCEIVE steps (verifications and the people-aware holds);
- ``sweeps (exec)``: :meth:`gat_sim.sweep_planning.SweepPlanner.plan` inside DISINFECT steps;
- ``execution``: every other part of ``env.step`` (navigation, trajectories, dose, LiDAR,
  the people tracker's scans);
- ``recording``: 0: E2 trials do not record;
- ``other``: the trial's wall time minus the above (env construction and reset, imports on the
  first trial, the loop's own work; GAT's people tracker runs inside ``execution``, as an
  executor observer).

Each line also gives the trial's CPU time of this process (a fairer figure when the machine is
shared).

The issue's target is a median trial <= 9 s (kinematic, no recording, perception included).
Wall times are of this process on this machine; with other jobs on it they are noisy.

Usage (from the repository root)::

    python benchmarks/bench_e2.py [--methods gat llm_stat] [--instructions i01 i04 i08]
                                  [--seeds 0]
"""

from __future__ import annotations

import argparse
import functools
import statistics
import time
from collections import defaultdict
from collections.abc import Callable
from typing import Any

import experiments.agent as agent
import experiments.problems as problems
from envs.disinfection import DisinfectionEnv
from experiments.e2 import run_trial
from experiments.instructions import load_instructions
from gat_sim.sweep_planning import SweepPlanner
from gat_sim.tasks import Op, Subtask

STAGES = (
    "grounding",
    "sweeps (plan)",
    "planning",
    "perception",
    "sweeps (exec)",
    "execution",
    "recording",
    "other",
)
TARGET_MEDIAN_S = 9.0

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
    step = DisinfectionEnv.step

    def timed_step(self: DisinfectionEnv, action: Any) -> Any:
        t0 = time.perf_counter()
        sweeps0 = _acc["sweeps (exec)"]
        _in_step[0] = True
        try:
            return step(self, action)
        finally:
            _in_step[0] = False
            dt = time.perf_counter() - t0 - (_acc["sweeps (exec)"] - sweeps0)
            perceive = isinstance(action, Subtask) and action.op is Op.PERCEIVE
            _acc["perception" if perceive else "execution"] += dt

    DisinfectionEnv.step = timed_step  # type: ignore[method-assign]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--methods", nargs="+", default=["gat", "llm_stat"])
    parser.add_argument("--instructions", nargs="+", default=["i01", "i04", "i08"])
    parser.add_argument("--seeds", nargs="+", type=int, default=[0])
    args = parser.parse_args()
    texts = {i.id: i.text for i in load_instructions()}
    _install()
    header = f"{'trial':<24}" + "".join(f"{s:>14}" for s in STAGES) + f"{'total':>10}"
    print(header)
    totals: list[float] = []
    cpus: list[float] = []
    per_stage: dict[str, list[float]] = defaultdict(list)
    for method in args.methods:
        for iid in args.instructions:
            for seed in args.seeds:
                _acc.clear()
                t0, c0 = time.perf_counter(), time.process_time()
                rec = run_trial(method, "with_prior", iid, texts[iid], seed)
                total, cpu = time.perf_counter() - t0, time.process_time() - c0
                cpus.append(cpu)
                known = sum(_acc[s] for s in STAGES if s != "other")
                _acc["other"] = total - known
                totals.append(total)
                for s in STAGES:
                    per_stage[s].append(_acc[s])
                print(
                    f"{method + ' ' + iid + ' s' + str(seed):<24}"
                    + "".join(f"{_acc[s]:>14.2f}" for s in STAGES)
                    + f"{total:>10.2f}"
                    + f"   (cpu {cpu:.2f} s; {rec['surfaces_requested']} surfaces, "
                    f"{rec['replans']} re-plans)"
                )
    med = statistics.median(totals)
    print(
        f"{'median':<24}"
        + "".join(f"{statistics.median(per_stage[s]):>14.2f}" for s in STAGES)
        + f"{med:>10.2f}"
    )
    print(
        f"median trial {med:.2f} s wall, {statistics.median(cpus):.2f} s cpu; target "
        f"{TARGET_MEDIAN_S:.0f} s: {med / TARGET_MEDIAN_S:.2f}x"
    )


if __name__ == "__main__":
    main()
