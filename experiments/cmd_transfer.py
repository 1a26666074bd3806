"""``gat-sim transfer``: keep the NN's fine-tuned weights over GAT runs, measure it alone on
held-out patrols (:mod:`experiments.transfer`).

Writes ``OUT/transfer.json`` and ``OUT/learning_curve.png``; ``--save-weights FILE.npz`` keeps the
weights (``NNGenerator.load(FILE.npz)`` reads them): a folder or a name without ``.npz`` is refused,
and a missing folder made, before any training.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from experiments.transfer import DEFAULT_FEATURES, DEFAULT_FIT, FEATURE_SETS, FITS, run_transfer


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--waypoints", type=int, default=51, help="patrol size N")
    parser.add_argument(
        "--train-seeds", type=int, nargs="+", default=list(range(10, 30)), help="GAT runs"
    )
    parser.add_argument(
        "--test-seeds", type=int, nargs="+", default=[0, 1, 2], help="held-out instances"
    )
    parser.add_argument("--out", type=Path, default=Path("out/transfer"), help="output folder")
    parser.add_argument(
        "--save-weights",
        type=Path,
        default=None,
        metavar="FILE.npz",
        help="write the fine-tuned weights to this .npz file (default: not kept)",
    )
    parser.add_argument(
        "--fit",
        choices=FITS,
        default=DEFAULT_FIT,
        help="train on the AM's final tours of all runs so far under random hints (tours) or "
        "with Algorithm 1's own fine-tuning (gat)",
    )
    parser.add_argument(
        "--features",
        choices=FEATURE_SETS,
        default=DEFAULT_FEATURES,
        help="the pretrained NN with the tour features added at zero weight (tour) or as "
        "shipped (base)",
    )


def run(args: argparse.Namespace) -> int:
    doc = run_transfer(
        args.waypoints,
        args.train_seeds,
        args.test_seeds,
        args.out,
        save_weights=args.save_weights,
        fit=args.fit,
        features=args.features,
    )
    before, after = np.mean(doc["nn_gap_before"]), np.mean(doc["nn_gap_after"])
    print(
        f"NN alone on held-out seeds {doc['test_seeds']}: gap {100 * before:.1f} % before, "
        f"{100 * after:.1f} % after {len(doc['train_seeds'])} GAT runs "
        f"(per seed: {', '.join(f'{100 * g:.1f}' for g in doc['nn_gap_after'])} %)"
    )
    print(f"wrote {args.out / 'transfer.json'}, {args.out / 'learning_curve.png'}")
    return 0
