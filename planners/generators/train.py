"""Pretraining of the neural generator on AM-repaired sequences of random problems.

Reproducible (fixed seed, no data files)::

    python -m planners.generators.train --out planners/data/nn_generator.npz

Each random problem (:func:`random_problem`: patrols of 8-40 waypoints, disinfection tasks of 3-12
objects with 1-4 surfaces, some objects not in the prior, rooms of 6-20 m, uniform or clustered
layouts) is solved by the analytical model from a random permutation; its sequence is the target.
The generator is shown three contexts for it, as in the GAT loop: a random S_c (it must order by
itself), the target's order with two random 2-opt moves (a near-good S_c to follow with care), and
the target's own order (a good S_c to follow). The network is trained by Adam on mini-batches of
these teacher-forced sequences.

The budget is deliberately modest (a few hundred problems, a few hundred Adam steps): the
pretrained generator should know the rules' shape and a greedy sense of distance but not be the
AM, so that it makes the mistakes the GAT loop corrects.
"""

from __future__ import annotations

import argparse
import logging
import sys
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from gat_sim.tasks import Subtask
from planners.analytical_model import AnalyticalModel, SpatialSolver
from planners.gat import random_permutation_sequence
from planners.generators.nn import NNConfig, NNGenerator, stack_replays
from planners.logic import object_order
from planners.problem import PlanningProblem, ProblemKind, SurfaceTask, TargetObject

__all__ = ["main", "random_problem", "train"]

log = logging.getLogger(__name__)

_PARTS = ("seat", "back", "top", "handle", "armrest_left", "armrest_right", "shelf_1", "pedal")


def random_problem(
    rng: np.random.Generator,
    kind: ProblemKind | None = None,
    n_targets: int | None = None,
    *,
    time_budget_s: float | None = None,
) -> PlanningProblem:
    """A random Euclidean problem (patrol or disinfection) for training and tests.

    Args:
        rng: Source of randomness.
        kind: Patrol or disinfection; random when None.
        n_targets: Number of targets; 8-40 waypoints or 3-12 objects when None.
        time_budget_s: T_max of a disinfection problem.
    """
    if kind is None:
        kind = ProblemKind.PATROL if rng.random() < 0.5 else ProblemKind.DISINFECTION
    if n_targets is None:
        n_targets = int(rng.integers(8, 41) if kind is ProblemKind.PATROL else rng.integers(3, 13))
    w, h = rng.uniform(6.0, 20.0), rng.uniform(5.0, 15.0)
    if rng.random() < 0.5:
        xy = rng.uniform((0, 0), (w, h), (n_targets, 2))
    else:
        k = int(rng.integers(2, 6))
        centers = rng.uniform((0, 0), (w, h), (k, 2))
        xy = centers[rng.integers(0, k, n_targets)] + rng.normal(
            0, 0.08 * min(w, h), (n_targets, 2)
        )
    start = (float(rng.uniform(0, w)), float(rng.uniform(0, h)), 0.0)
    if kind is ProblemKind.PATROL:
        return PlanningProblem.patrol(xy, start_pose=start)
    targets = []
    for i, (x, y) in enumerate(xy):
        oid = f"obj_{i:02d}"
        parts = rng.choice(len(_PARTS), size=int(rng.integers(1, 5)), replace=False)
        surfaces = tuple(
            SurfaceTask(f"{oid}/{_PARTS[p]}", float(rng.uniform(5, 60)), float(rng.uniform(3, 10)))
            for p in parts
        )
        targets.append(
            TargetObject(
                oid,
                (float(x), float(y), float(rng.uniform(-np.pi, np.pi))),
                surfaces,
                known=bool(rng.random() < 0.7),
                usage_history=tuple(int(c) for c in rng.poisson(rng.uniform(0.2, 5), 7)),
            )
        )
    return PlanningProblem.euclidean(targets, start, time_budget_s=time_budget_s)


def _two_opt_noise(order: list[str], rng: np.random.Generator, moves: int) -> list[str]:
    order = list(order)
    for _ in range(moves):
        if len(order) < 3:
            break
        i, j = sorted(rng.choice(len(order), size=2, replace=False))
        order[i : j + 1] = order[i : j + 1][::-1]
    return order


def _samples(
    n_problems: int, rng: np.random.Generator, solver: SpatialSolver | None
) -> list[tuple[PlanningProblem, list[Subtask], list[str]]]:
    out = []
    for i in range(n_problems):
        problem = random_problem(rng)
        am = AnalyticalModel(problem, solver=solver)
        s0 = random_permutation_sequence(problem, rng)
        target = am.evaluate(s0, seed=i).sequence
        t_order = object_order(target, problem)
        for hint in (object_order(s0, problem), _two_opt_noise(t_order, rng, 2), t_order):
            out.append((problem, target, hint))
    return out


def train(
    *,
    n_problems: int = 200,
    steps: int = 400,
    batch: int = 16,
    learning_rate: float = 0.01,
    seed: int = 0,
    config: NNConfig | None = None,
    solver: SpatialSolver | None = None,
) -> tuple[NNGenerator, list[float]]:
    """Pretrain a generator; returns it and its mini-batch loss per step."""
    rng = np.random.default_rng(seed)
    gen = NNGenerator(config=config, seed=seed)
    samples = _samples(n_problems, rng, solver)
    data = [gen.replay(p, t, h) for p, t, h in samples]
    losses: list[float] = []
    for step in range(steps):
        pick = rng.choice(len(data), size=min(batch, len(data)), replace=False)
        loss, grads = gen.loss_and_grads(*stack_replays([data[i] for i in pick]))
        gen.adam_step(grads, learning_rate)
        losses.append(loss)
        if step % 50 == 0:
            log.info("step %d loss %.4f", step, loss)
    return gen, losses


def main(argv: Sequence[str] | None = None) -> int:
    """Command line: train and save the pretrained weights."""
    parser = argparse.ArgumentParser(
        prog="python -m planners.generators.train", description=__doc__.splitlines()[0]
    )
    parser.add_argument("--out", type=Path, default=Path("planners/data/nn_generator.npz"))
    parser.add_argument("--problems", type=int, default=200)
    parser.add_argument("--steps", type=int, default=400)
    parser.add_argument("--batch", type=int, default=16)
    parser.add_argument("--lr", type=float, default=0.01)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    gen, losses = train(
        n_problems=args.problems,
        steps=args.steps,
        batch=args.batch,
        learning_rate=args.lr,
        seed=args.seed,
    )
    args.out.parent.mkdir(parents=True, exist_ok=True)
    head = float(np.mean(losses[:20]))
    tail = float(np.mean(losses[-20:]))
    gen.save(
        args.out,
        command=" ".join(["python -m planners.generators.train", *(argv or sys.argv[1:])]),
        problems=args.problems,
        steps=args.steps,
        batch=args.batch,
        lr=args.lr,
        seed=args.seed,
        loss_first20=head,
        loss_last20=tail,
    )
    log.info("saved %s: loss %.4f -> %.4f", args.out, head, tail)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
