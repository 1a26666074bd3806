"""What the NN's features can express: imitation of the reference tours, base vs tour features.

Run from the repository root::

    python benchmarks/bench_nn_features.py [--train 40] [--steps 1200]

The upper end of what any training (knowledge transfer included) can teach the NN: a network is
fitted by Adam (mini-batches of 8, learning rate 0.01) to the best known tours
(:func:`planners.spatial.solve_tour` at its default budget) of ``--train`` E1 patrols of 51
waypoints (seeds 10, 11, ...; each tour in both directions, each under a random permutation as
its hint, as the NN meets it alone), once with the shipped features
(:data:`planners.generators.nn.FEATURES`) and once with :data:`~planners.generators.nn.TOUR_FEATURES`
added, both from the pretrained weights. Printed per network, every 400 steps: the imitation
loss and the gap of the NN alone (:func:`experiments.transfer.nn_alone_gap`: best of 8 calls,
no AM) on the held-out E1 seeds 0-2, against E1's long reference tour; and, for scale, the
nearest-neighbour tour's gap on the same seeds.
"""

from __future__ import annotations

import argparse
import os
import time
from typing import Any

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # small matrices; see bench_gat.py

import numpy as np

from experiments.arguments import positive_int
from experiments.transfer import held_out_instance, nn_alone_gap, patrol_problem
from gat_sim.tasks import Op, Subtask
from planners.gat import random_permutation_sequence
from planners.generators.nn import NNGenerator, stack_replays
from planners.logic import object_order
from planners.spatial import solve_tour

TEST_SEEDS = (0, 1, 2)


def _nearest_neighbour_gap(distance_m: np.ndarray, best_m: float) -> float:
    cur, todo, length = 0, set(range(1, len(distance_m))), 0.0
    while todo:
        nxt = min(todo, key=lambda j: distance_m[cur, j])
        length += distance_m[cur, nxt]
        cur = nxt
        todo.remove(nxt)
    return (length + distance_m[cur, 0]) / best_m - 1.0


def _held_out_gaps(nn: NNGenerator, tests: list[tuple[Any, float]]) -> list[float]:
    return [nn_alone_gap(nn, p, best, s) for (p, best), s in zip(tests, TEST_SEEDS, strict=True)]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--train", type=positive_int, default=40, help="training patrols")
    parser.add_argument("--steps", type=positive_int, default=1200, help="Adam steps")
    args = parser.parse_args()
    t0 = time.perf_counter()
    tests = [held_out_instance(51, s) for s in TEST_SEEDS]
    tours = []
    for seed in range(10, 10 + args.train):
        problem = patrol_problem(51, seed)
        order, _ = solve_tour(problem.distance_m, start=0, closed=True, seed=seed)
        visits = [Subtask(Op.NAVIGATE, target=problem.targets[i - 1].object_id) for i in order[1:]]
        tours += [(problem, visits), (problem, visits[::-1])]
    print(f"{len(tours)} reference tours in {time.perf_counter() - t0:.0f} s")
    nn_gaps = [_nearest_neighbour_gap(p.distance_m, best) for p, best in tests]
    print(
        "nearest neighbour, gap on seeds 0-2 [%]: " + ", ".join(f"{100 * g:.1f}" for g in nn_gaps)
    )
    for name in ("base", "tour"):
        nn = NNGenerator.pretrained()
        if name == "tour":
            nn = nn.with_tour_features()
        rng = np.random.default_rng(0)
        data = [
            nn.replay(p, t, object_order(random_permutation_sequence(p, rng), p)) for p, t in tours
        ]

        gaps = _held_out_gaps(nn, tests)
        print(f"{name:>4} features, step    0: NN alone {100 * np.mean(gaps):5.1f} % (pretrained)")
        for step in range(1, args.steps + 1):
            pick = rng.choice(len(data), size=min(8, len(data)), replace=False)
            loss, grads = nn.loss_and_grads(*stack_replays([data[i] for i in pick]))
            nn.adam_step(grads, 0.01)
            if step % 400 == 0:
                gaps = _held_out_gaps(nn, tests)
                per_seed = ", ".join(f"{100 * g:.1f}" for g in gaps)
                print(
                    f"{name:>4} features, step {step:4d}: loss {loss:.3f}, NN alone "
                    f"{100 * np.mean(gaps):5.1f} % ({per_seed})"
                )
    print(f"wall {time.perf_counter() - t0:.0f} s")


if __name__ == "__main__":
    main()
