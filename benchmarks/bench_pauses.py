"""Benchmark: how much of an open-loop run the interlock's pauses for people take.

The measurement behind :data:`experiments.problems.OPEN_LOOP_PAUSE_RESERVE_FRACTION`, the share
of the budget a plan that ``rollout --plan`` executes keeps free. Per scene seed, the way
``gat-sim plan`` then ``rollout --plan`` runs it: ``gat_sim/Disinfection-v0`` (kinematic, the
people of ``rollout`` (2), a static room, every surface requested, the default 60 min budget), GAT's plan
(:func:`experiments.agent.plan_episode`), executed open loop with the interlock alone
(:class:`planners.policies.OpenLoop`: no holds, no re-plans) through the closed loop, which
times every subtask. Prints per seed the planned time, the task time, the time paused for people
and its share of the task time; then the largest share, which a reserve must cover (a plan of
(1 − r)·budget that pauses a share p of its run fits when r ≥ p), and the seeds that ran out.

The plan itself is made with the closed loop's reserve (``PAUSE_RESERVE_FRACTION``), so the
plans are long and the pauses are measured on runs near the budget.

Run: ``python benchmarks/bench_pauses.py --seeds 0 1 2 ... [--json OUT]``. Simulated times:
the figures do not depend on the machine.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any, cast

import gymnasium as gym

import envs  # noqa: F401  (registers gat_sim/Disinfection-v0)
from envs.disinfection import DEFAULT_TIME_BUDGET_MIN, DisinfectionEnv
from experiments.agent import plan_episode
from experiments.arguments import non_negative_int
from experiments.closed_loop import run_closed_loop
from experiments.problems import OPEN_LOOP_PAUSE_RESERVE_FRACTION
from experiments.rollout import RolloutOptions
from planners.gat import GATConfig
from planners.generators.registry import make_generator
from planners.policies import OpenLoop


def measure(seed: int) -> dict[str, Any]:
    """One seed's planned, task and paused time [min]."""
    env = gym.make("gat_sim/Disinfection-v0", track_all_surfaces=True, lidar=False)
    u = cast(DisinfectionEnv, env.unwrapped)
    env.reset(
        seed=seed,
        options={
            "scene_seed": seed,
            "n_bystanders": RolloutOptions.bystanders,
            "time_budget_min": DEFAULT_TIME_BUDGET_MIN,
        },
    )
    generator = make_generator("nn")
    planned = plan_episode(u, generator, config=GATConfig(seed=seed))
    loop = run_closed_loop(
        env, generator, planned, policy=OpenLoop(), config=GATConfig(seed=seed), progress=False
    )
    metrics = loop.info["metrics"]
    env.close()
    paused_min = sum(t.paused_s for t in loop.timings) / 60.0
    task_min = float(metrics["task_time_min"])
    return {
        "seed": seed,
        "planned_min": planned.result.time.total_s / 60.0,
        "task_min": task_min,
        "paused_min": paused_min,
        "paused_share": paused_min / task_min,
        "safety_stops": int(metrics["safety_stops"]),
        "over_budget": any(v["rule"] == "time_budget" for v in metrics["violations"]),
    }


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=non_negative_int, nargs="+", default=list(range(10)))
    parser.add_argument("--json", type=Path, default=None, help="write the rows here")
    args = parser.parse_args()
    rows = []
    print(f"{'seed':>4} {'planned':>8} {'task':>6} {'paused':>7} {'share':>6} {'stops':>5}")
    for seed in args.seeds:
        r = measure(seed)
        rows.append(r)
        print(
            f"{seed:>4} {r['planned_min']:>8.1f} {r['task_min']:>6.1f} {r['paused_min']:>7.1f} "
            f"{r['paused_share']:>6.3f} {r['safety_stops']:>5}"
            + ("  over budget" if r["over_budget"] else ""),
            flush=True,
        )
    shares = sorted(r["paused_share"] for r in rows)
    print(
        f"paused share: median {shares[len(shares) // 2]:.3f}, largest {shares[-1]:.3f}; "
        f"open-loop reserve {OPEN_LOOP_PAUSE_RESERVE_FRACTION:.3f} "
        f"({'covers' if OPEN_LOOP_PAUSE_RESERVE_FRACTION >= shares[-1] else 'BELOW'} it); "
        f"over budget: {[r['seed'] for r in rows if r['over_budget']]}"
    )
    if args.json is not None:
        args.json.write_text(json.dumps(rows, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
