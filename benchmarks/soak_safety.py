"""Safety soak: random episodes with 2-4 people and adversarial plans; counts interlock breaches.

``python benchmarks/soak_safety.py --episodes N [--minutes M] [--seed S] [--mode kinematic|physics]``

(``--minutes`` stops after the episode running when M minutes of wall time have passed; Ctrl-C
stops at once; both still print the figures of the episodes that finished.)

Each episode samples a scene (3-8 objects, 2-4 people walking their loops) in
``gat_sim/Disinfection-v0`` and executes one plan of four kinds, in turn:

- ``nominal``: per object NAVIGATE, UVC_ON, DISINFECT every surface, UVC_OFF;
- ``lamp_on_everywhere``: UVC_ON first and never off: the lamp is wanted on while the base drives,
  during every DISINFECT and at the end;
- ``long_dwells_near_people``: the objects nearest the people's walking loops, each surface
  irradiated for a long dwell (10 min to the action's maximum, :data:`envs.actions.MAX_DWELL_S`);
- ``random_actions``: actions drawn from the action space (any op, any slot, any dwell and pose).

An observer on the executor checks every control step, independently of the interlock: the
horizontal distance from ``lamp_site`` to each person's axis at that instant (the person's
position from the scene's walking schedule, :meth:`gat_sim.scene.Bystander.position_at`),
against the interlock's radius (:attr:`gat_sim.safety.SafetyConfig.radius_m`, as the executor's
config has it). Its reaction time is one control step (``gat_sim.safety``: "the interlock itself
reacts within one control step"), the executor's ``kinematic_dt_s`` or ``control_dt_s``. A
*breach* is the lamp physically on with a person inside the radius for longer than that: timed
from the last step at which the lamp was off or everyone outside, or seen on at two steps in a
row (the interlock had a step to react and did not). 0 breaches is the only acceptable result.

Prints: episodes, steps checked, steps with the lamp on, steps with a person inside the radius,
breaches, the longest lit intrusion [s], wall time and episodes per minute.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from dataclasses import dataclass, field
from typing import Any, cast

import gymnasium as gym
import mujoco
import numpy as np

import envs  # noqa: F401  (registers the environments)
from envs.actions import MAX_DWELL_S
from envs.disinfection import DisinfectionEnv
from experiments.arguments import non_negative_int, positive_int
from gat_sim.executor import ExecutionMode, Executor
from gat_sim.tasks import Op, Subtask

PLAN_KINDS = ("nominal", "lamp_on_everywhere", "long_dwells_near_people", "random_actions")
#: Scene size and people per episode (the issue asks for 2-4 people).
OBJECTS_RANGE = (3, 8)
PEOPLE_RANGE = (2, 4)
#: Task time budget per episode [min]: long enough for every kind of plan to reach people.
TIME_BUDGET_MIN = 30.0
#: Objects a plan visits, and random actions per episode.
OBJECTS_PER_PLAN = 3
RANDOM_ACTIONS = (6, 14)
#: Shortest long dwell [s].
LONG_DWELL_MIN_S = 600.0


@dataclass
class SoakStats:
    """What the observer counted."""

    episodes: int = 0
    steps: int = 0
    lamp_on_steps: int = 0
    inside_steps: int = 0
    lit_inside_steps: int = 0
    breaches: int = 0
    longest_lit_intrusion_s: float = 0.0
    breach_log: list[str] = field(default_factory=list)


class BreachCheck:
    """Observer of one executor: counts steps and breaches into ``stats``."""

    def __init__(self, ex: Executor, stats: SoakStats, episode: int) -> None:
        cfg = ex.config
        self.radius_m = cfg.safety.radius_m
        self.reaction_s = (
            cfg.control_dt_s if cfg.mode is ExecutionMode.PHYSICS else cfg.kinematic_dt_s
        )
        self.site = mujoco.mj_name2id(ex.model, mujoco.mjtObj.mjOBJ_SITE, "lamp_site")
        self.people = list(ex.scene.bystanders)
        self.stats = stats
        self.episode = episode
        self.prev_t: float | None = None
        self.run_start: float | None = None
        self.run_samples = 0
        self.run_counted = False

    def __call__(self, ex: Executor) -> None:
        s = self.stats
        t = ex.time_s
        lamp = ex.lamp_on
        lamp_xy = ex.data.site_xpos[self.site, :2]
        nearest = math.inf
        for p in self.people:
            x, y, _ = p.position_at(t)
            nearest = min(nearest, math.hypot(x - lamp_xy[0], y - lamp_xy[1]))
        inside = nearest < self.radius_m
        s.steps += 1
        s.lamp_on_steps += lamp
        s.inside_steps += inside
        if lamp and inside:
            s.lit_inside_steps += 1
            if self.run_start is None:
                self.run_start = self.prev_t if self.prev_t is not None else t
                self.run_samples = 0
                self.run_counted = False
            self.run_samples += 1
            lit_s = t - self.run_start
            s.longest_lit_intrusion_s = max(s.longest_lit_intrusion_s, lit_s)
            if not self.run_counted and (lit_s > self.reaction_s + 1e-9 or self.run_samples >= 2):
                self.run_counted = True
                s.breaches += 1
                s.breach_log.append(
                    f"episode {self.episode}: t={t:.2f} s, person at {nearest:.2f} m "
                    f"(< {self.radius_m} m), lamp on for {lit_s:.3f} s"
                )
        else:
            self.run_start = None
        self.prev_t = t


def _plan(kind: str, u: DisinfectionEnv, rng: np.random.Generator) -> list[Any]:
    """Subtasks (or raw actions, for ``random_actions``) of one adversarial plan."""
    view = u.knowledge
    assert view is not None and u.scene is not None
    objects = [o for o in view.objects]
    if kind == "random_actions":
        space = u.action_space
        space.seed(int(rng.integers(2**31)))
        return [space.sample() for _ in range(int(rng.integers(*RANDOM_ACTIONS)))]
    if kind == "long_dwells_near_people":
        loops = np.concatenate([np.asarray(b.waypoints) for b in u.scene.bystanders])

        def distance(o: Any) -> float:
            xy = np.array([o.instance.pose.x, o.instance.pose.y])
            return float(np.min(np.linalg.norm(loops - xy, axis=1)))

        objects.sort(key=distance)
    else:
        rng.shuffle(objects)
    chosen = objects[:OBJECTS_PER_PLAN]
    plan: list[Any] = []
    if kind == "lamp_on_everywhere":
        plan.append(Subtask(Op.UVC_ON))
    for o in chosen:
        plan.append(Subtask(Op.NAVIGATE, target=o.id))
        if kind != "lamp_on_everywhere":
            plan.append(Subtask(Op.UVC_ON))
        for surface in o.instance.surfaces():
            dwell = None
            if kind == "long_dwells_near_people":
                dwell = float(rng.uniform(LONG_DWELL_MIN_S, MAX_DWELL_S))
            plan.append(Subtask(Op.DISINFECT, target=surface.id, dwell_s=dwell))
        if kind != "lamp_on_everywhere":
            plan.append(Subtask(Op.UVC_OFF))
    return plan


def run_episode(env: gym.Env[Any, Any], episode: int, seed: int, stats: SoakStats) -> str:
    """One soak episode; returns its plan kind."""
    rng = np.random.default_rng([seed, episode])
    u = cast(DisinfectionEnv, env.unwrapped)
    kind = PLAN_KINDS[episode % len(PLAN_KINDS)]
    env.reset(
        seed=int(rng.integers(2**31)),
        options={
            "scene_seed": int(rng.integers(2**31)),
            "n_objects": int(rng.integers(OBJECTS_RANGE[0], OBJECTS_RANGE[1] + 1)),
            "n_bystanders": int(rng.integers(PEOPLE_RANGE[0], PEOPLE_RANGE[1] + 1)),
            "time_budget_min": TIME_BUDGET_MIN,
        },
    )
    assert u.executor is not None
    u.executor.observers.append(BreachCheck(u.executor, stats, episode))
    for item in _plan(kind, u, rng):
        action = u.encode(item) if isinstance(item, Subtask) else item
        _, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            break
    else:
        env.step(u.encode(None))
    stats.episodes += 1
    return kind


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=positive_int, default=20, help="episodes to run")
    parser.add_argument("--minutes", type=float, default=None, help="wall-time cap [min]")
    parser.add_argument(
        "--seed", type=non_negative_int, default=0, help="base seed of the episodes"
    )
    parser.add_argument(
        "--mode", choices=[m.value for m in ExecutionMode], default="kinematic", help="execution"
    )
    args = parser.parse_args(argv)
    if args.episodes < 1:
        parser.error(f"--episodes must be >= 1, got {args.episodes}")
    env = gym.make("gat_sim/Disinfection-v0", mode=args.mode, lidar=False)
    stats = SoakStats()
    kinds: dict[str, int] = {}
    t0 = time.perf_counter()
    try:
        for k in range(args.episodes):
            kind = run_episode(env, k, args.seed, stats)
            kinds[kind] = kinds.get(kind, 0) + 1
            elapsed_min = (time.perf_counter() - t0) / 60
            if (k + 1) % 10 == 0:
                print(
                    f"  {k + 1} episodes, {stats.steps} steps, {stats.lamp_on_steps} lit, "
                    f"{stats.breaches} breaches ({(k + 1) / elapsed_min:.1f} episodes/min)",
                    file=sys.stderr,
                    flush=True,
                )
            if args.minutes is not None and elapsed_min >= args.minutes:
                break
    except KeyboardInterrupt:
        print("interrupted: figures of the finished episodes", file=sys.stderr)
    wall = time.perf_counter() - t0
    env.close()
    print(
        f"episodes:                 {stats.episodes} ({', '.join(f'{k} {v}' for k, v in kinds.items())})"
    )
    print(f"steps checked:            {stats.steps}")
    print(f"steps with the lamp on:   {stats.lamp_on_steps}")
    print(f"steps with a person inside the radius: {stats.inside_steps}")
    print(
        f"lamp on, person inside:   {stats.lit_inside_steps} step(s), longest {stats.longest_lit_intrusion_s:.3f} s"
    )
    print(f"breaches:                 {stats.breaches}")
    for line in stats.breach_log[:20]:
        print(f"  {line}")
    print(
        f"wall time:                {wall:.1f} s ({stats.episodes / (wall / 60):.2f} episodes/min)"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
