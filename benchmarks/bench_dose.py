"""Benchmark: patch irradiance evaluations per second, without and with occlusion.

A room-like scene (floor, 4 walls, 12 box "objects" of 3 geoms each = 41 geoms) with the 5
semantic surfaces of each object's top and sides gridded at 5 cm, a lamp 0.3 m above the first
object. Prints patch evaluations per second for the free-space model and for the occluded model
(one ``mj_multiRay`` per emitter), for the default point lamp and a 7-emitter ring lamp, and the
ratios between them.

Run: ``python benchmarks/bench_dose.py [--repeats N]``. Timings on a shared machine are noisy.
"""

from __future__ import annotations

import argparse
import time

import mujoco
import numpy as np

from gat_sim.dose import DoseConfig, DoseIntegrator, LampModel
from gat_sim.patches import SurfacePatches
from gat_sim.surfaces import SemanticSurface


def scene_xml(n_objects: int = 12) -> tuple[str, list[SemanticSurface]]:
    """The benchmark scene's MJCF text and its semantic surfaces (seeded)."""
    rng = np.random.default_rng(0)
    bodies, surfaces = [], []
    for i in range(n_objects):
        x, y = rng.uniform(-3, 3, 2)
        hx, hy, hz = rng.uniform(0.2, 0.4), rng.uniform(0.2, 0.4), rng.uniform(0.2, 0.4)
        name = f"obj_{i:02d}"
        bodies.append(
            f'<body name="{name}" pos="{x} {y} {hz}">'
            f'<geom name="{name}/box" type="box" size="{hx} {hy} {hz}" group="3"/>'
            f'<geom name="{name}/vis" type="box" size="{hx} {hy} {hz}" group="2" contype="0" '
            f'conaffinity="0"/>'
            f'<geom name="{name}/leg" type="cylinder" size="0.03 0.2" pos="{hx} {hy} {hz}" '
            f'group="3"/></body>'
        )
        c = np.array([x, y, hz])
        surfaces.append(
            SemanticSurface(
                f"{name}/top", "top", c + np.array([0.0, 0.0, hz]), [0, 0, 1], [1, 0, 0], hx, hy
            )
        )
        for k, (n, u, h) in enumerate(
            [
                ([1, 0, 0], [0, 1, 0], (hy, hz)),
                ([-1, 0, 0], [0, 1, 0], (hy, hz)),
                ([0, 1, 0], [1, 0, 0], (hx, hz)),
                ([0, -1, 0], [1, 0, 0], (hx, hz)),
            ]
        ):
            off = np.array(n) * (hx if k < 2 else hy)
            surfaces.append(SemanticSurface(f"{name}/side_{k}", f"side_{k}", c + off, n, u, *h))
    walls = "".join(
        f'<geom name="wall_{i}" type="box" size="{sx} {sy} 1.5" pos="{px} {py} 1.5" group="3"/>'
        for i, (sx, sy, px, py) in enumerate(
            [(5, 0.1, 0, 5), (5, 0.1, 0, -5), (0.1, 5, 5, 0), (0.1, 5, -5, 0)]
        )
    )
    xml = f"""<mujoco><worldbody>
      <geom name="floor" type="plane" size="6 6 0.1" group="3"/>{walls}{"".join(bodies)}
      <body name="lamp_house" mocap="true" pos="0 0 1.2">
        <geom name="lamp_shell" type="cylinder" size="0.05 0.03" pos="0 0 0.03" group="3"/>
        <site name="lamp_site" zaxis="0.3 0 -1"/>
      </body></worldbody></mujoco>"""
    return xml, surfaces


def build_scene(n_objects: int = 12) -> tuple[mujoco.MjModel, list[SemanticSurface]]:
    xml, surfaces = scene_xml(n_objects)
    return mujoco.MjModel.from_xml_string(xml), surfaces


def rate(fn, n_patches: int, repeats: int) -> float:
    fn()  # warm up
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return n_patches / best


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=20)
    args = parser.parse_args()
    model, surfaces = build_scene()
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    patches = SurfacePatches.from_surfaces(surfaces)
    n = len(patches)
    print(f"scene: {model.ngeom} geoms, {len(surfaces)} surfaces, {n} patches at 5 cm")
    results = {}
    for label, lamp in (
        ("point lamp", LampModel()),
        ("ring lamp (7 emitters)", LampModel.ring(0.03, 6)),
    ):
        free = DoseIntegrator.from_names(model, patches, lamp, config=DoseConfig(occlusion=False))
        occ = DoseIntegrator.from_names(model, patches, lamp, config=DoseConfig(occlusion=True))
        lit = int((occ.irradiance_mw_per_cm2(data) > 0).sum())
        r_free = rate(lambda d=free: d.irradiance_mw_per_cm2(data), n, args.repeats)
        r_occ = rate(lambda d=occ: d.irradiance_mw_per_cm2(data), n, args.repeats)
        results[label] = (r_free, r_occ)
        print(
            f"{label:24s} free space: {r_free / 1e6:7.3f} M patch evals/s   "
            f"occluded: {r_occ / 1e6:7.3f} M patch evals/s   "
            f"(occluded/free {r_occ / r_free:.3f}; {lit} patches lit; "
            f"one occluded update {n / r_occ * 1e3:.2f} ms)"
        )
    point, ring = results["point lamp"], results["ring lamp (7 emitters)"]
    print(f"ring/point occluded throughput: {ring[1] / point[1]:.3f}")
    print("note: best of repeats on a shared, noisy machine")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
