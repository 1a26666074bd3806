"""Throughput of the two environments: resets, steps and whole episodes per second.

- ``gat_sim/Patrol-v0``: reset (waypoint sampling and all-pairs geodesic paths) and a full closed
  tour in index order, for each waypoint count (51 and 125 by default: the paper's E1 sizes).
- ``gat_sim/Disinfection-v0``: reset (scene sampling, compile, executor), then the canonical
  plan over the requested objects in nearest-neighbour order on the env's planning graph
  (NAVIGATE, UVC_ON, DISINFECT each surface, UVC_OFF per object), then END; kinematic mode, LiDAR
  observation on, no cameras. It prints simulated task time, wall time, their ratio (the
  real-time factor of the env, observation assembly included), the surfaces disinfected and the
  violations.

Wall times are of this process on this machine (one thread, but for the ray casts a scan or an
occlusion test splits over the cores, :mod:`gat_sim.raycast`): with other jobs on the machine
they are noisy. Usage (from the repository root)::

    python benchmarks/bench_envs.py [--waypoints 51 125] [--seeds 0 1] [--objects 6]
"""

from __future__ import annotations

import argparse
import time
from typing import cast

import gymnasium as gym
import numpy as np

import envs  # noqa: F401  (registers the ids)
from envs.disinfection import DisinfectionEnv
from experiments.arguments import non_negative_int, positive_int
from gat_sim.tasks import Op, Subtask


def bench_patrol(n: int, seed: int) -> None:
    env = gym.make("gat_sim/Patrol-v0", n_waypoints=n)
    t0 = time.perf_counter()
    env.reset(seed=seed)
    t_reset = time.perf_counter() - t0
    t0 = time.perf_counter()
    total = 0.0
    for a in [*range(1, n), 0]:
        _, r, terminated, _, info = env.step(a)
        total -= float(r)
    t_steps = time.perf_counter() - t0
    assert terminated
    print(
        f"patrol N={n:4d} seed={seed}: reset {t_reset:6.2f} s, {n} steps {t_steps:6.3f} s "
        f"({n / t_steps:8.0f} steps/s), index-order tour {total:7.2f} m, "
        f"drive time {info['metrics']['sim_time_s'] / 60:5.1f} min"
    )
    env.close()


def nearest_neighbour(names: list[str], dist: np.ndarray) -> list[str]:
    left = set(range(1, len(names)))
    order, cur = [], 0
    while left:
        cur = min(left, key=lambda j: dist[cur, j])
        left.remove(cur)
        order.append(names[cur])
    return order


def bench_disinfection(n_objects: int, seed: int) -> None:
    env = gym.make("gat_sim/Disinfection-v0")
    t0 = time.perf_counter()
    _, info = env.reset(seed=seed, options={"n_objects": n_objects})
    t_reset = time.perf_counter() - t0
    u = cast(DisinfectionEnv, env.unwrapped)
    names, dist, _, _ = u.planning_graph()
    plan: list[Subtask | None] = []
    for oid in nearest_neighbour(names, dist):
        plan += [Subtask(Op.NAVIGATE, target=oid), Subtask(Op.UVC_ON)]
        plan += [Subtask(Op.DISINFECT, target=s) for s in u.requested if s.startswith(oid + "/")]
        plan.append(Subtask(Op.UVC_OFF))
    plan.append(None)
    t0 = time.perf_counter()
    for sub in plan:
        _, _, terminated, truncated, info = env.step(u.encode(sub))
        if terminated or truncated:
            break
    wall = time.perf_counter() - t0
    m = info["metrics"]
    done = sum(s["disinfected"] for s in m["surfaces"] if s["requested"])
    sim_s = 60 * m["execution_time_min"]
    print(
        f"disinfection objects={n_objects} seed={seed}: reset {t_reset:5.2f} s, "
        f"{m['subtasks']} steps in {wall:6.2f} s, task time {m['task_time_min']:5.1f} min, "
        f"real-time factor {sim_s / wall:6.0f}x, disinfected {done}/{len(u.requested)}, "
        f"violations {m['rule_violation_count']} {m['violations_by_level']}, "
        f"success {m['success']}"
    )
    env.close()


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--waypoints", type=positive_int, nargs="*", default=[51, 125])
    p.add_argument("--seeds", type=non_negative_int, nargs="*", default=[0, 1])
    p.add_argument("--objects", type=positive_int, default=6)
    args = p.parse_args()
    for n in args.waypoints:
        for s in args.seeds:
            bench_patrol(n, s)
    for s in args.seeds:
        bench_disinfection(args.objects, s)


if __name__ == "__main__":
    main()
