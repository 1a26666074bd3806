"""Benchmark: the vision system, true vs measured, on sampled scenes without prior knowledge.

Per seed: ``sample_scene(seed, n_bystanders=0)`` with one walker and one bedside cabinet (zero-shot
categories, :mod:`gat_sim.catalog_zero_shot`) in place of two larger objects (``--no-zero-shot``:
as sampled); the robot knows only the room. The perceiver
explores with the executor's LiDAR, perceives every candidate region by next-best views (depth
camera at its native 224 x 172 unless ``--size`` is given, the default noise and detector error
models), fuses, fits and names planes; :func:`gat_sim.perception.evaluation.score_objects`
scores the result against the true scene. ``--driven`` perceives as the demo does instead
(:class:`gat_sim.perception.driven.DrivenPerception`: every scan pose and view is driven to by
the executor, the arm raised, a view it cannot reach skipped), which is what the planner of
the perception scenarios really gets.

Printed and written (``--json OUT``): per true surface ``{id, category, fitted, normal_err_deg,
centroid_err_m, area_iou, name_ok, area_ratio}``; recall, precision, seconds_per_object (wall time of
exploration + perception + fitting per perceived object), views per object, and the medians,
for the known categories and the zero-shot ones apart. Targets (issue 11): median normal error
<= 3 deg, median centroid error <= 3 cm, median area IoU >= 0.8, recall >= 0.95, <= 1 s per
perceived object on 2 cores. A benchmark prints; it does not pass or fail.

Run: ``MUJOCO_GL=egl python benchmarks/bench_perception.py --seeds 0 1 2 --json OUT``.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from pathlib import Path
from typing import cast

import mujoco

from experiments.arguments import non_negative_int, positive_int
from gat_sim.catalog_zero_shot import with_zero_shot_objects
from gat_sim.executor import Executor
from gat_sim.knowledge import ROOM_TARGET, region_id
from gat_sim.perception import Perceiver, PerceiverConfig
from gat_sim.perception.driven import DrivenPerception
from gat_sim.perception.evaluation import SurfaceScore, score_objects
from gat_sim.perception.naming import known_categories
from gat_sim.scene import sample_scene
from gat_sim.tasks import Op, Subtask


def _median(values: list[float]) -> float | None:
    return statistics.median(values) if values else None


def _summary(surfaces: list[SurfaceScore], *, named: bool) -> dict[str, object]:
    """Medians over the fitted surfaces; name accuracy only where parts are named (known
    categories: zero-shot planes are ``plane_k`` by design)."""
    fitted = [s for s in surfaces if s.fitted]
    return {
        "surfaces": len(surfaces),
        "fitted": len(fitted),
        "median_normal_err_deg": _median([s.normal_err_deg or 0.0 for s in fitted]),
        "median_centroid_err_m": _median([s.centroid_err_m or 0.0 for s in fitted]),
        "median_area_iou": _median([s.area_iou or 0.0 for s in fitted]),
        "median_area_ratio": _median([s.area_ratio or 0.0 for s in fitted]),
        "name_accuracy": (sum(bool(s.name_ok) for s in fitted) / len(fitted))
        if fitted and named
        else None,
    }


def run_seed(
    seed: int, config: PerceiverConfig, zero_shot: bool, driven: bool = False
) -> dict[str, object]:
    scene = sample_scene(seed, n_bystanders=0)
    if zero_shot:
        scene = with_zero_shot_objects(scene)
    executor = Executor(scene)
    labels = {o.id: o.category.value for o in scene.objects}
    t0 = time.perf_counter()
    if driven:
        # As the demo perceives: the executor drives to every scan pose and view and raises the
        # arm (a view it cannot reach is skipped), from the robot's start.
        perception = DrivenPerception(executor, labels, config)
        executor.perceive_hook = perception
        executor.execute(Subtask(Op.PERCEIVE, target=ROOM_TARGET), 0)
        for k in range(len(perception.regions)):
            executor.execute(Subtask(Op.PERCEIVE, target=region_id(k)), k + 1)
        perceived = perception.objects()
        regions, views, frames = perception.regions, perception.views, perception.perceiver.frames
        perception.close()
    else:
        data = mujoco.MjData(executor.model)
        mujoco.mj_copyData(data, executor.model, executor.data)
        perceiver = Perceiver(executor.model, scene.room, labels, scene.seed, config)
        regions = perceiver.explore(data, executor.lidar)
        views = 0
        for region in regions:
            views += len(perceiver.perceive_region(data, region))
        perceived = perceiver.results()
        frames = perceiver.frames
        perceiver.close()
    wall = time.perf_counter() - t0
    score = score_objects(scene.objects, perceived)
    return {
        "seed": seed,
        "true_objects": score.true_objects,
        "regions": len(regions),
        "detected": score.detected,
        "true_positives": score.true_positives,
        "missed": list(score.missed),
        "views": views,
        "frames": frames,
        "wall_s": wall,
        "surfaces": [s.to_json() for s in score.surfaces],
        "_scores": score.surfaces,
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=non_negative_int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--size", type=positive_int, nargs=2, metavar=("W", "H"), default=None)
    parser.add_argument("--json", type=Path, default=None, help="write the results here")
    parser.add_argument(
        "--driven",
        action="store_true",
        help="perceive as the demo does: the executor drives to each scan pose and view and "
        "raises the arm, skipping what it cannot reach (gat_sim.perception.driven); the wall "
        "time then includes the motions",
    )
    parser.add_argument(
        "--no-zero-shot",
        action="store_true",
        help="leave the scenes as sampled (by default one walker and one bedside cabinet "
        "replace larger objects: gat_sim.catalog_zero_shot.with_zero_shot_objects)",
    )
    args = parser.parse_args(argv)
    config = PerceiverConfig() if args.size is None else PerceiverConfig(*args.size)
    runs = [run_seed(s, config, not args.no_zero_shot, args.driven) for s in args.seeds]
    known = set(known_categories())
    all_scores = [s for r in runs for s in r.pop("_scores")]  # type: ignore[attr-defined]
    tp = sum(int(r["true_positives"]) for r in runs)  # type: ignore[call-overload]
    n_true = sum(int(r["true_objects"]) for r in runs)  # type: ignore[call-overload]
    n_det = sum(int(r["detected"]) for r in runs)  # type: ignore[call-overload]
    wall = sum(float(cast(float, r["wall_s"])) for r in runs)
    views = sum(int(r["views"]) for r in runs)  # type: ignore[call-overload]
    out = {
        "seeds": args.seeds,
        "image_size": [config.width, config.height],
        "recall": tp / n_true if n_true else None,
        "precision": tp / n_det if n_det else None,
        "seconds_per_object": wall / tp if tp else None,
        "views_per_object": views / tp if tp else None,
        "known": _summary([s for s in all_scores if s.category in known], named=True),
        "zero_shot": _summary([s for s in all_scores if s.category not in known], named=False),
        "surfaces": [s.to_json() for s in all_scores],
        "runs": runs,
    }
    for r in runs:
        print(
            f"seed {r['seed']}: {r['true_positives']}/{r['true_objects']} objects, "
            f"{r['detected']} tracks, {r['views']} views, {float(r['wall_s']):.1f} s wall"  # type: ignore[arg-type]
        )
    print(
        f"recall {out['recall']:.3f}  precision {out['precision']:.3f}  "
        f"{out['seconds_per_object']:.2f} s/object  {out['views_per_object']:.1f} views/object"
    )
    for key in ("known", "zero_shot"):
        print(key, json.dumps(out[key]))
    by_part: dict[str, list[SurfaceScore]] = {}
    for s in all_scores:
        by_part.setdefault(f"{s.category}/{s.id.split('/')[1]}", []).append(s)
    for part, ss in sorted(by_part.items()):
        fitted = [s for s in ss if s.fitted]
        med = _median([s.area_iou or 0.0 for s in fitted])
        ne = _median([s.normal_err_deg or 0.0 for s in fitted])
        ce = _median([s.centroid_err_m or 0.0 for s in fitted])
        ar = _median([s.area_ratio or 0.0 for s in fitted])
        print(
            f"  {part:28s} fitted {len(fitted)}/{len(ss)}"
            + (
                f"  normal {ne:5.2f} deg  centroid {(ce or 0.0) * 100:5.2f} cm  IoU {med:.2f}"
                f"  area x{ar:.2f}"
                if fitted
                else ""
            )
        )
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
