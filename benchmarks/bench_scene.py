"""Time to sample and compile one scene (issue 2 aims at under 50 ms).

Run: ``python benchmarks/bench_scene.py [--seeds N]``. Prints the median and the 90th percentile
of ``sample_scene(seed)`` and of ``Scene.compile()`` over seeds 0..N-1 (after one warm-up call,
which pays for imports and the cached robot XML), and the ratio of their sum to the 50 ms aim.
Timings on a shared machine are noisy; rerun before comparing.
"""

from __future__ import annotations

import argparse
import statistics
import time

from experiments.arguments import positive_int
from gat_sim.scene import sample_scene

TARGET_MS = 50.0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=positive_int, default=30, help="number of seeds to time")
    args = parser.parse_args()
    sample_scene(0).compile()  # warm-up
    sample_ms, compile_ms, objects = [], [], []
    for seed in range(args.seeds):
        t0 = time.perf_counter()
        scene = sample_scene(seed)
        t1 = time.perf_counter()
        model = scene.compile()
        t2 = time.perf_counter()
        sample_ms.append((t1 - t0) * 1e3)
        compile_ms.append((t2 - t1) * 1e3)
        objects.append(len(scene.objects))
    total = [a + b for a, b in zip(sample_ms, compile_ms, strict=True)]

    def p90(v: list[float]) -> float:
        return sorted(v)[int(0.9 * (len(v) - 1))]

    print(
        f"scenes: {args.seeds} seeds, {min(objects)}-{max(objects)} objects, "
        f"last model {model.ngeom} geoms, {model.nbody} bodies"
    )
    for label, values in (("sample_scene  ", sample_ms), ("compile       ", compile_ms)):
        print(f"{label}: median {statistics.median(values):6.2f} ms  p90 {p90(values):6.2f} ms")
    med = statistics.median(total)
    print(
        f"sample+compile: median {med:6.2f} ms  p90 {p90(total):6.2f} ms  "
        f"({med / TARGET_MS:.2f} x the {TARGET_MS:.0f} ms aim)"
    )


if __name__ == "__main__":
    main()
