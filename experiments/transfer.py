"""Knowledge transfer across problems: one NN fine-tuned over a sequence of GAT runs.

The paper says both trained models "can be used independently"; E1 never tests it, because a fresh
pretrained NN is built for every problem and its fine-tuned weights are dropped. Here one
:class:`planners.generators.nn.NNGenerator` (from the pretrained weights) is kept over GAT runs on
the training instances (patrols of ``n_waypoints`` from :func:`experiments.e1.patrol_instance`,
seeded by ``train_seeds``), fine-tuned on the AM's output as Algorithm 1 does, and after each run
measured *alone* (no AM, no learning) on held-out instances (``test_seeds``, disjoint from the
training ones):

    gap = L(NN alone) / L(best known) − 1

where "NN alone" is :func:`planners.gat.run_generator_only` with :data:`NN_ALONE_CALLS` calls (the
``nn_only`` arm of E1 at 51 waypoints: its GAT run made 8 calls) and "best known" is
:func:`planners.spatial.solve_tour` with E1's long reference budget. ``transfer.json`` holds the
per-test-seed gaps before and after, and the learning curve (mean held-out gap after each training
run); ``learning_curve.png`` plots it.

What the NN is trained on (``fit``):

- ``"gat"``: Algorithm 1's own fine-tuning, on each iteration's S_am, with the S_c it was shown
  as its hint. From K = 1 on S_c is the AM's tour and S_am nearly the same tour, so what this
  teaches is mostly "follow the hint" (the features ``is_hint_next``/``is_hint_next2``). Alone,
  the NN's hint is a random S_0 and then its own best, so following it hurts.
- ``"tours"`` (the default): GAT runs without learning; after each, its final tour joins a
  buffer (in both directions: a closed tour is as short either way, each with a random
  permutation as its hint, the hint the NN meets alone), and the NN takes as many Adam steps as
  Algorithm 1's fine-tuning would have made in that run (iterations × ``finetune_steps``), each
  on a mini-batch of :data:`REPLAY_BATCH` sequences of the buffer: the same training effort,
  aimed at the geometry instead of at copying, and without forgetting the earlier runs.

Which network (``features``): ``"tour"`` (the default) is the pretrained NN with
:data:`planners.generators.nn.TOUR_FEATURES` added at zero weight, so it starts as the pretrained
NN does (the same gap before) and can learn what the GAT runs show; ``"base"`` is the pretrained
NN as shipped, whose features express little more than nearest neighbour
(``benchmarks/bench_nn_features.py``: fitted to 80 reference tours it stays 25-30 % above the
best tour, with the tour features 9 %).
"""

from __future__ import annotations

import logging
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any, Literal, get_args

import numpy as np

from experiments.e1 import _problem, patrol_instance, reference_length_m
from experiments.results import output_dir, write_atomic, write_json_atomic
from gat_sim.errors import InvalidArgumentError
from planners.gat import GATConfig, random_permutation_sequence, run_gat, run_generator_only
from planners.generators.nn import NNGenerator, stack_replays
from planners.logic import object_order
from planners.problem import PlanningProblem

__all__ = [
    "DEFAULT_FEATURES",
    "DEFAULT_FIT",
    "FEATURE_SETS",
    "FITS",
    "NN_ALONE_CALLS",
    "REPLAY_BATCH",
    "WEIGHTS_SUFFIX",
    "FeatureSet",
    "Fit",
    "held_out_instance",
    "nn_alone_gap",
    "patrol_problem",
    "run_transfer",
]

log = logging.getLogger(__name__)

#: What the NN is trained on over the GAT runs (see the module docstring).
Fit = Literal["gat", "tours"]
FITS: tuple[str, ...] = get_args(Fit)
DEFAULT_FIT: Fit = "tours"
#: The network trained (see the module docstring).
FeatureSet = Literal["tour", "base"]
FEATURE_SETS: tuple[str, ...] = get_args(FeatureSet)
DEFAULT_FEATURES: FeatureSet = "tour"
#: Sequences per Adam step of the ``tours`` fit.
REPLAY_BATCH = 8

#: The file type of ``--save-weights`` (``NNGenerator.save`` writes ``np.savez`` archives).
WEIGHTS_SUFFIX = ".npz"

#: Generator calls of the NN-alone measurement (GAT's call count at 51 waypoints, E1 seed 0).
NN_ALONE_CALLS = 8


def patrol_problem(n: int, seed: int) -> PlanningProblem:
    """E1's patrol of ``n`` waypoints, seed ``seed``, as a planning problem (0.1 mm distances)."""
    waypoints, exact = patrol_instance(n, seed)
    return _problem(waypoints, np.round(exact, 4))


def held_out_instance(n: int, seed: int) -> tuple[PlanningProblem, float]:
    """A held-out patrol and its best known length [m] (the long reference search)."""
    problem = patrol_problem(n, seed)
    return problem, reference_length_m(problem.distance_m, seed)


def nn_alone_gap(nn: NNGenerator, problem: PlanningProblem, best_m: float, seed: int) -> float:
    """The NN's gap alone on one problem: best of :data:`NN_ALONE_CALLS` calls over ``best_m``,
    minus 1. The NN is not changed (the baseline neither learns nor calls the AM)."""
    base = run_generator_only(problem, nn, NN_ALONE_CALLS, seed=seed)
    return float(base.path_length_m / best_m - 1.0)


class _TourBuffer:
    """The ``tours`` fit: every training run's final tour, both ways, each under a random hint."""

    def __init__(self, nn: NNGenerator, seed: int) -> None:
        self.nn = nn
        self.rng = np.random.default_rng(seed)
        self.batches: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []

    def add_and_fit(self, problem: PlanningProblem, tour: Sequence[Any], iterations: int) -> None:
        """Add a run's tour, then take Algorithm 1's step count for ``iterations`` iterations."""
        for order in (list(tour), list(reversed(tour))):
            hint = object_order(random_permutation_sequence(problem, self.rng), problem)
            self.batches.append(self.nn.replay(problem, order, hint))
        for _ in range(iterations * self.nn.config.finetune_steps):
            pick = self.rng.choice(
                len(self.batches), size=min(REPLAY_BATCH, len(self.batches)), replace=False
            )
            batch = stack_replays([self.batches[i] for i in pick])
            self.nn.adam_step(self.nn.loss_and_grads(*batch)[1], self.nn.config.learning_rate)


def run_transfer(
    n_waypoints: int,
    train_seeds: Sequence[int],
    test_seeds: Sequence[int],
    out_dir: str | Path,
    *,
    save_weights: str | Path | None = None,
    fit: Fit = DEFAULT_FIT,
    features: FeatureSet = DEFAULT_FEATURES,
) -> dict[str, Any]:
    """Fine-tune one NN over GAT runs on ``train_seeds``, measure it alone on ``test_seeds``.

    Returns the ``transfer.json`` document: ``nn_gap_before`` and ``nn_gap_after`` (one per test
    seed), ``train_seeds``, ``test_seeds``, ``waypoints``, ``curve`` (mean held-out gap after 0,
    1, ... training runs), ``train_lengths_m`` (GAT's length per training run), ``wall_s``.

    Writes ``out_dir/transfer.json`` and ``out_dir/learning_curve.png``; with ``save_weights``
    (a ``.npz`` file; its folder is made if missing) the fine-tuned weights too, atomically
    (``NNGenerator.load`` reads them), and ``transfer.json``'s ``weights`` names that file.

    Raises:
        InvalidArgumentError: fewer than 3 waypoints, no seeds, negative or repeated seeds, or a
            seed in both sets, an unknown ``fit`` or ``features``, or a ``save_weights`` that is
            a folder, lacks the ``.npz`` suffix or whose folder cannot be made: all before any
            training.
    """
    if fit not in FITS:
        raise InvalidArgumentError(f"fit must be one of {', '.join(FITS)}, got {fit!r}")
    if features not in FEATURE_SETS:
        raise InvalidArgumentError(
            f"features must be one of {', '.join(FEATURE_SETS)}, got {features!r}"
        )
    if isinstance(n_waypoints, bool) or not isinstance(n_waypoints, int) or n_waypoints < 3:
        raise InvalidArgumentError(f"--waypoints must be an integer >= 3, got {n_waypoints!r}")
    for name, seeds in (("--train-seeds", train_seeds), ("--test-seeds", test_seeds)):
        if not seeds:
            raise InvalidArgumentError(f"{name} needs at least one seed")
        if any(isinstance(s, bool) or not isinstance(s, int) or s < 0 for s in seeds):
            raise InvalidArgumentError(f"{name} must be non-negative integers, got {list(seeds)}")
        if len(set(seeds)) != len(seeds):
            raise InvalidArgumentError(f"{name} has repeats: {list(seeds)}")
    both = sorted(set(train_seeds) & set(test_seeds))
    if both:
        raise InvalidArgumentError(f"held-out seeds must not be trained on; in both sets: {both}")
    weights = None if save_weights is None else _weights_path(save_weights)
    out = output_dir(out_dir)
    t0 = time.perf_counter()
    tests = [held_out_instance(n_waypoints, s) for s in test_seeds]
    nn = NNGenerator.pretrained()
    if features == "tour":
        nn = nn.with_tour_features()
    buffer = _TourBuffer(nn, seed=int(train_seeds[0])) if fit == "tours" else None

    def gaps() -> list[float]:
        return [nn_alone_gap(nn, p, ref, s) for (p, ref), s in zip(tests, test_seeds, strict=True)]

    before = gaps()
    curve = [float(np.mean(before))]
    train_lengths: list[float] = []
    for i, seed in enumerate(train_seeds, 1):
        problem = patrol_problem(n_waypoints, seed)
        if buffer is None:  # Algorithm 1's fine-tuning
            result = run_gat(problem, nn, GATConfig(seed=seed))  # fine-tunes nn in place
        else:
            result = run_gat(problem, nn, GATConfig(seed=seed, learn=False))
            buffer.add_and_fit(problem, result.sequence, len(result.history))
        train_lengths.append(float(result.path_length_m))
        curve.append(float(np.mean(gaps())))
        log.info(
            "transfer: trained on %d/%d, mean held-out gap %.3f", i, len(train_seeds), curve[-1]
        )
    after = gaps()
    result_doc: dict[str, Any] = dict(
        waypoints=n_waypoints,
        train_seeds=list(train_seeds),
        test_seeds=list(test_seeds),
        nn_gap_before=before,
        nn_gap_after=after,
        curve=curve,
        train_lengths_m=train_lengths,
        nn_alone_calls=NN_ALONE_CALLS,
        fit=fit,
        features=features,
        wall_s=time.perf_counter() - t0,
    )
    if weights is not None:

        def save(tmp: Path) -> None:
            # np.savez appends ".npz" to a name without it, as the temporary one is.
            staged = tmp.with_name(tmp.name + WEIGHTS_SUFFIX)
            try:
                nn.save(staged, waypoints=n_waypoints, train_seeds=list(train_seeds))
                staged.replace(tmp)
            finally:
                staged.unlink(missing_ok=True)

        result_doc["weights"] = str(write_atomic(weights, save))
    write_json_atomic(out / "transfer.json", result_doc, indent=1)
    _plot(curve, before, after, out / "learning_curve.png")
    return result_doc


def _weights_path(path: str | Path) -> Path:
    """``--save-weights`` checked before any training: a ``.npz`` file path (what ``np.savez``
    writes, so the path recorded is the file written) whose folder exists or can be made.

    Raises:
        InvalidArgumentError: a folder, a name without ``.npz``, or a folder that cannot be made.
    """
    weights = Path(path)
    if weights.is_dir():
        raise InvalidArgumentError(f"cannot write --save-weights {weights}: it is a folder")
    if weights.suffix != WEIGHTS_SUFFIX:
        raise InvalidArgumentError(
            f"--save-weights must name a {WEIGHTS_SUFFIX} file, got {weights} (e.g. "
            f"{weights.with_name(weights.name + WEIGHTS_SUFFIX)})"
        )
    output_dir(weights.parent)
    return weights


def _plot(
    curve: Sequence[float], before: Sequence[float], after: Sequence[float], path: Path
) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import MaxNLocator

    fig, ax = plt.subplots(figsize=(6, 4))
    ax.plot(range(len(curve)), [100 * g for g in curve], marker="o")
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    ax.set_xlabel("GAT training runs")
    ax.set_ylabel("held-out gap of the NN alone [%] (mean)")
    ax.set_title(
        f"NN alone on held-out patrols: {100 * np.mean(before):.1f} % -> {100 * np.mean(after):.1f} %"
    )
    ax.grid(alpha=0.3)
    fig.tight_layout()
    write_atomic(path, lambda tmp: fig.savefig(tmp, dpi=110, format="png"))
    plt.close(fig)
