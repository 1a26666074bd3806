"""Benchmark: time of one 16 × 360 LiDAR scan (aim: under 10 ms).

Scene: ``gat_sim.scene.sample_scene(0)`` (the robot at its home pose in the training room with
its objects and two bystanders). Prints the best and median scan time over the repeats, the
ratio of the median to the 10 ms aim, and the same for the VLP-16's real 0.2° resolution at
10 Hz (16 × 1800).

Run: ``python benchmarks/bench_lidar.py [--repeats N]``. Timings on a shared machine are noisy.
"""

from __future__ import annotations

import argparse
import statistics
import time

import mujoco

from experiments.arguments import non_negative_int, positive_int
from gat_sim.scene import reset_data, sample_scene
from gat_sim.sensors import Lidar, LidarConfig

AIM_S = 0.010


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=positive_int, default=50)
    parser.add_argument("--seed", type=non_negative_int, default=0)
    args = parser.parse_args()
    model = sample_scene(args.seed).compile()
    data = mujoco.MjData(model)
    reset_data(model, data)
    print(f"scene seed {args.seed}: {model.ngeom} geoms")
    for res in (1.0, 0.2):
        lidar = Lidar.from_names(model, config=LidarConfig(horizontal_resolution_deg=res), rng=0)
        scan = lidar.scan(data)
        times = []
        for _ in range(args.repeats):
            t0 = time.perf_counter()
            scan = lidar.scan(data)
            times.append(time.perf_counter() - t0)
        best, med = min(times), statistics.median(times)
        print(
            f"16 x {lidar.config.azimuth_count:4d} scan: best {best * 1e3:6.2f} ms, median "
            f"{med * 1e3:6.2f} ms (median / 10 ms aim = {med / AIM_S:.2f}; "
            f"{int(scan.valid.sum())} returns; {lidar.ray_count / med / 1e6:.2f} M rays/s)"
        )
    print(f"mujoco {mujoco.__version__}; shared machine, noisy timings")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
