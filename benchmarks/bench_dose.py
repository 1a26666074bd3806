"""Benchmark: patch irradiance evaluations per second, without and with occlusion.

Scene: ``gat_sim.scene.sample_scene(0, n_bystanders=2)`` (the robot, the training room and its
objects) with all semantic surfaces gridded at 5 cm. For each surface in turn the lamp is put on
the surface normal at 0.3 m, aimed at it, and the irradiance of *all* patches of the scene is
evaluated (free space, then with occlusion: one ``mj_multiRay`` per emitter over the patches the
emitter lights). Prints patch evaluations per second for the default point lamp and a 7-emitter
ring lamp, the time of one occluded update, and the ratios.

Run: ``python benchmarks/bench_dose.py [--repeats N] [--seed S]``. Timings on a shared machine
are noisy: the figure is the best of the repeats.
"""

from __future__ import annotations

import argparse
import time

import mujoco
import numpy as np

from experiments.arguments import non_negative_int, positive_int
from gat_sim.dose import DoseConfig, DoseIntegrator, LampModel, lamp_pose_along_normal
from gat_sim.lamp import frame_from_axis
from gat_sim.patches import SurfacePatches
from gat_sim.scene import reset_data, sample_scene


def sweep(dose: DoseIntegrator, data: mujoco.MjData, poses) -> float:
    t0 = time.perf_counter()
    for pos, rot in poses:
        dose.irradiance_at_pose_mw_per_cm2(data, pos, rot)
    return time.perf_counter() - t0


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=positive_int, default=5)
    parser.add_argument("--seed", type=non_negative_int, default=0)
    args = parser.parse_args()
    scene = sample_scene(args.seed, n_bystanders=2)
    model = scene.compile()
    data = mujoco.MjData(model)
    reset_data(model, data)
    surfaces = scene.surfaces()
    patches = SurfacePatches.from_surfaces(surfaces)
    poses = []
    for s in surfaces:
        pos, axis = lamp_pose_along_normal(s, 0.3)
        poses.append((pos, frame_from_axis(axis)))
    n_evals = len(patches) * len(poses)
    print(
        f"scene seed {args.seed}: {model.ngeom} geoms, {len(surfaces)} surfaces, "
        f"{len(patches)} patches at 5 cm; {len(poses)} lamp poses per sweep"
    )
    free_point = DoseIntegrator.from_names(model, patches, config=DoseConfig(occlusion=False))
    rays = sum(
        int((free_point.irradiance_at_pose_mw_per_cm2(data, p, r) > 0).sum()) for p, r in poses
    )
    print(f"point lamp casts {rays} rays per sweep ({rays / n_evals:.1%} of the patch evaluations)")
    results = {}
    for label, lamp in (
        ("point lamp", LampModel()),
        ("ring lamp, 7 emitters", LampModel.ring(0.03, 6)),
    ):
        row = []
        for occlusion in (False, True):
            dose = DoseIntegrator.from_names(
                model, patches, lamp, config=DoseConfig(occlusion=occlusion)
            )
            sweep(dose, data, poses[:2])  # warm up
            best = min(sweep(dose, data, poses) for _ in range(args.repeats))
            row.append(n_evals / best)
        results[label] = row
        free, occ = row
        print(
            f"{label:22s} free space {free / 1e6:6.2f} M patch evals/s | occluded "
            f"{occ / 1e6:6.2f} M patch evals/s | occluded/free {occ / free:.3f} | one occluded "
            f"update of all {len(patches)} patches {len(patches) / occ * 1e3:.2f} ms"
        )
    ratio = results["ring lamp, 7 emitters"][1] / results["point lamp"][1]
    print(f"ring/point occluded throughput: {ratio:.3f}")
    print(f"numpy {np.__version__}, mujoco {mujoco.__version__}; shared machine, noisy timings")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
