"""E1-style figures of the GAT planner: GAT vs the generator alone, NN learning, proposal speed.

Run from the repository root::

    python benchmarks/bench_gat.py [--seeds 5] [--sizes 51 125]

Prints, per patrol size (waypoints uniform in a 20 m square, Euclidean G, closed cycle, seeds
0..S-1):

- GAT's path length L_c, the generator-only baseline's (same generator, same number of calls,
  its own best kept, logic repair only), their ratio, the iterations to convergence, and for
  reference the Christofides length L_approx and the spatial solver run alone at its full
  default budget (``planners.spatial.solve_tour``);
- the NN loss at the first and last iteration and L_nn at the first and last iteration;
- the wall time of one NN proposal and of one GAT run (noisy on a shared machine).

Then, on random disinfection problems, the generator's logic violations and path length before
and after fine-tuning: untrained (random weights), pretrained, and pretrained + fine-tuned by GAT
on that problem; and GAT started from an untrained generator, whose logic violations per
iteration show it learning the rules from the AM.
"""

from __future__ import annotations

import argparse
import os
import time

# One BLAS thread: the network's matrices are small, and on a shared two-core machine OpenBLAS
# threads contend (4x slower measured). Set before numpy is imported; a script, not the library.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np

from experiments.arguments import positive_int
from planners.gat import GATConfig, run_gat, run_generator_only
from planners.generators.base import Feedback
from planners.generators.nn import NNGenerator
from planners.generators.train import random_problem
from planners.logic import repair, sequence_path_length_m, verify
from planners.problem import PlanningProblem, ProblemKind
from planners.spatial import solve_tour


def _patrol(n: int, seed: int) -> PlanningProblem:
    return PlanningProblem.patrol(np.random.default_rng(seed).uniform(0.0, 20.0, (n, 2)))


def e1(sizes: list[int], seeds: int) -> None:
    print("E1 patrol: GAT vs generator alone (same generator, same number of calls)")
    print(
        f"{'n':>4} {'seed':>4} {'GAT [m]':>9} {'alone [m]':>10} {'ratio':>6} {'K':>3} "
        f"{'conv':>5} {'L_approx':>9} {'solve_tour':>10} {'loss k=1':>9} {'loss end':>9} {'L_nn k=1':>9} "
        f"{'L_nn end':>9} {'propose [s]':>11} {'GAT [s]':>8}"
    )
    for n in sizes:
        ratios = []
        for seed in range(seeds):
            p = _patrol(n, seed)
            gen = NNGenerator.pretrained()
            t0 = time.perf_counter()
            gen.propose(p, Feedback(), np.random.default_rng(seed))
            t_prop = time.perf_counter() - t0
            t0 = time.perf_counter()
            res = run_gat(p, gen, GATConfig(seed=seed))
            t_gat = time.perf_counter() - t0
            base = run_generator_only(p, NNGenerator.pretrained(), res.generator_calls, seed=seed)
            h0, h1 = res.history[0], res.history[-1]
            ratio = res.path_length_m / base.path_length_m
            _, ref = solve_tour(p.distance_m, start=0, closed=True, seed=seed)
            ratios.append(ratio)
            print(
                f"{n:>4} {seed:>4} {res.path_length_m:>9.2f} {base.path_length_m:>10.2f} "
                f"{ratio:>6.3f} {len(res.history):>3} {res.converged!s:>5} {res.L_approx:>9.2f} "
                f"{ref:>10.2f} "
                f"{h0.nn_loss:>9.4f} {h1.nn_loss:>9.4f} {h0.L_nn:>9.2f} {h1.L_nn:>9.2f} "
                f"{t_prop:>11.4f} {t_gat:>8.2f}"
            )
        print(f"{n:>4} mean GAT/alone ratio {np.mean(ratios):.3f}")


def learning(n_problems: int) -> None:
    print(
        "\nDisinfection problems (8 objects): mean logic violations / path length [m] of 8 samples"
    )
    print("(S_c: the generator is shown GAT's final sequence as its current solution)")
    heads = ["untrained", "pretrained", "fine-tuned", "pretrained+S_c", "fine-tuned+S_c"]
    print(f"{'problem':>7} " + " ".join(f"{h:>16}" for h in heads))
    rng = np.random.default_rng(100)
    for i in range(n_problems):
        p = random_problem(rng, ProblemKind.DISINFECTION, n_targets=8)
        cells = []
        tuned = NNGenerator.pretrained()
        res = run_gat(p, tuned, GATConfig(seed=i))
        fb_tuned = Feedback(best_sequence=tuple(res.sequence))
        pre = NNGenerator.pretrained()
        for gen, fb in (
            (NNGenerator(seed=i), Feedback()),
            (pre, Feedback()),
            (tuned, Feedback()),
            (pre, fb_tuned),
            (tuned, fb_tuned),
        ):
            r = np.random.default_rng(1000 + i)
            seqs = [gen.propose(p, fb, r) for _ in range(8)]
            v = np.mean([len(verify(s, p)) for s in seqs])
            length = np.mean([sequence_path_length_m(repair(s, p), p) for s in seqs])
            cells.append(f"{v:6.2f} / {length:6.2f}")
        print(f"{i:>7} " + " ".join(f"{c:>16}" for c in cells))


def learning_in_loop(n_problems: int) -> None:
    print(
        "\nGAT from an UNTRAINED generator (random weights) on disinfection problems (10 objects):"
    )
    print(
        f"{'problem':>7} {'K':>3} {'conv':>5} {'logic viol. per iteration':<60} {'loss k=1':>9} "
        f"{'loss end':>9} {'L_c [m]':>8} {'L_approx':>9}"
    )
    rng = np.random.default_rng(200)
    for i in range(n_problems):
        p = random_problem(rng, ProblemKind.DISINFECTION, n_targets=10)
        res = run_gat(p, NNGenerator(seed=i), GATConfig(seed=i))
        logic = " ".join(str(int(h.violations["logic"])) for h in res.history)
        print(
            f"{i:>7} {len(res.history):>3} {res.converged!s:>5} {logic:<60} "
            f"{res.history[0].nn_loss:>9.3f} {res.history[-1].nn_loss:>9.3f} "
            f"{res.path_length_m:>8.2f} {res.L_approx:>9.2f}"
        )


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=positive_int, default=5)
    parser.add_argument("--sizes", type=positive_int, nargs="+", default=[51, 125])
    parser.add_argument("--learning-problems", type=positive_int, default=5)
    args = parser.parse_args()
    e1(args.sizes, args.seeds)
    learning(args.learning_problems)
    learning_in_loop(args.learning_problems)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
