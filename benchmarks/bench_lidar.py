"""Benchmark: time of one 16 × 360 LiDAR scan (aim: under 10 ms).

Scene: the dose benchmark's room (floor, 4 walls, 12 boxes with legs) plus a robot base with a
mast and the LiDAR at 0.5 m. Prints the best and median scan time over the repeats, the ratio of
the median to the 10 ms aim, and the same for the VLP-16's real 0.2° resolution (16 × 1800).

Run: ``python benchmarks/bench_lidar.py [--repeats N]``. Timings on a shared machine are noisy.
"""

from __future__ import annotations

import argparse
import statistics
import time

import mujoco
from bench_dose import scene_xml

from gat_sim.sensors import Lidar, LidarConfig

AIM_S = 0.010
ROBOT = """
  <body name="base" pos="0.5 0.5 0">
    <geom name="base/chassis" type="cylinder" size="0.25 0.1" pos="0 0 0.1" group="3"/>
    <geom name="base/mast" type="box" size="0.03 0.03 0.6" pos="-0.15 0 0.6" group="3"/>
    <site name="lidar_site" pos="0 0 0.5"/>
  </body>
"""


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=50)
    args = parser.parse_args()
    xml, _ = scene_xml()
    model = mujoco.MjModel.from_xml_string(xml.replace("</worldbody>", ROBOT + "</worldbody>"))
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    print(f"scene: {model.ngeom} geoms")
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
    print("note: a shared, noisy machine")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
