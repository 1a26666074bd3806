"""What recording a rollout costs: the demo's rollout with and without ``rollout.rrd``.

Runs :func:`experiments.rollout.run_rollout` (the code behind ``gat-sim demo``) on the same seed
twice per repeat, recorded and not, alternating so that the machine's load falls on both alike,
and prints the wall time of each run, the median of each and their ratio (the issue's target:
recording <= 1.3x a run without it). It also checks that the two summaries agree apart from the
wall-clock fields and the file names (a recording must not change the run), and prints the
recording's size. Wall times are of this process on this machine (one thread, but for the ray casts a scan or an
occlusion test splits over the cores, :mod:`gat_sim.raycast`): with other
jobs on the machine they are noisy (the load average is printed).

Usage (from the repository root)::

    MUJOCO_GL=egl python benchmarks/bench_recording.py [--seed 0] [--repeats 1] [--open-loop]
                                                       [--out /tmp/bench_recording]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import time
from pathlib import Path
from typing import Any

from experiments.arguments import non_negative_int, positive_int
from experiments.cmd_demo import demo_options
from experiments.rollout import run_rollout

#: Summary fields that are wall-clock measurements or output paths, not results of the run.
WALL_FIELDS = ("planning_wall_s", "recording", "overview")


def comparable(summary: dict[str, Any]) -> dict[str, Any]:
    """The summary without wall-clock fields (also inside the GAT history's records)."""
    out = {k: v for k, v in summary.items() if k not in WALL_FIELDS}
    out["gat_history"] = [
        {k: v for k, v in rec.items() if k != "time_s"} for rec in summary.get("gat_history", [])
    ]
    return out


def run_once(seed: int, out: Path, *, record: bool, replan: bool) -> tuple[float, float, dict]:
    """One rollout: (wall time [s], CPU time of this process, all threads [s], summary)."""
    argv = ["--seed", str(seed), "--out", str(out), "--no-progress"]
    options = demo_options(
        argv + ([] if record else ["--no-record"]) + ([] if replan else ["--open-loop"])
    )
    t0, c0 = time.perf_counter(), time.process_time()
    summary = run_rollout(options, plan_path=None)
    return time.perf_counter() - t0, time.process_time() - c0, summary


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=non_negative_int, default=0)
    parser.add_argument("--repeats", type=positive_int, default=1)
    parser.add_argument("--open-loop", action="store_true", help="execute the first plan as is")
    parser.add_argument("--out", type=Path, default=Path("/tmp/bench_recording"))
    args = parser.parse_args()
    os.environ.setdefault("MUJOCO_GL", "egl")
    walls: dict[bool, list[float]] = {True: [], False: []}
    cpus: dict[bool, list[float]] = {True: [], False: []}
    summaries: dict[bool, dict] = {}
    print(f"load average before: {os.getloadavg()[0]:.2f} (1 min)")
    for k in range(args.repeats):
        for record in (True, False):
            out = args.out / ("recorded" if record else "plain")
            wall, cpu, summary = run_once(args.seed, out, record=record, replan=not args.open_loop)
            walls[record].append(wall)
            cpus[record].append(cpu)
            summaries[record] = summary
            what = "recorded" if record else "no recording"
            print(f"  repeat {k}: {what}: wall {wall:.2f} s, CPU {cpu:.2f} s")
    rec, plain = statistics.median(walls[True]), statistics.median(walls[False])
    size_mb = (args.out / "recorded" / "rollout.rrd").stat().st_size / 1e6
    same = json.dumps(comparable(summaries[True]), sort_keys=True) == json.dumps(
        comparable(summaries[False]), sort_keys=True
    )
    print(f"load average after: {os.getloadavg()[0]:.2f} (1 min)")
    print(f"wall time recorded: {rec:.2f} s (median of {args.repeats}); recording {size_mb:.2f} MB")
    print(f"wall time without recording: {plain:.2f} s")
    cpu_rec, cpu_plain = statistics.median(cpus[True]), statistics.median(cpus[False])
    print(f"CPU time recorded: {cpu_rec:.2f} s, without: {cpu_plain:.2f} s (all threads)")
    print(f"recording / no recording: wall {rec / plain:.2f}, CPU {cpu_rec / cpu_plain:.2f}")
    print("  (target <= 1.30; on a loaded machine the CPU ratio is the steadier one)")
    print(f"summaries identical apart from wall-clock fields: {same}")


if __name__ == "__main__":
    main()
