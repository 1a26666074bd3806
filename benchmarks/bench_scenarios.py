"""Benchmark: the demo in the perception scenarios over several seeds (issue 11's demo target).

Runs ``gat-sim demo --scenario S --seed N --no-record`` for each scenario and seed (one process
each, ``--workers`` at a time), reads every ``summary.json`` and prints, per run and in total,
how many requested true surfaces reached Φ_target, and why the others did not:

- ``unmeasured``: perception gave no plane for the surface (``perception.unmeasured``, which
  also holds the surfaces of objects never found);
- ``unnamed``: a plane was fitted there, but no plane of its perceived object (a known
  category) carries its part's name, so nothing was planned for it (the naming left the plane
  ``plane_k`` or gave its name to none);
- ``unplanned``: the perceived surface it was measured as (same object, same part name) had no
  feasible sweep on the believed room (``unplanned``);
- ``not swept``: planned, but no sweep of it completed: the run ended first (the time budget,
  ``end_reason``), or the temporal level dropped its object (``dropped``). For an object of an
  unknown category (zero-shot), whose ``plane_k`` no name ties to a true surface: none of its
  planes was swept;
- ``under-dosed``: swept (for an unknown category: one of its object's planes was), but the true
  surface's minimum dose stayed below Φ_target: the measured plane is off the true one, or a
  part shades it.

Per scenario it also sums what the people cost (:data:`PEOPLE_FIGURES`: the interlock's stops,
the lamp's exposure, the time paused for people, the task time). ``--scenarios with_prior`` runs
the default demo's scenario (no perception report: nothing is unmeasured or unnamed).

Targets (issue 11): at least 95 % of the requested true surfaces at Φ_target. ``--reference
FILE`` (this script's ``--json`` of an earlier run) prints the reference's totals beside.
Simulated results do not depend on the machine's load; the wall time does.

Run: ``MUJOCO_GL=egl python benchmarks/bench_scenarios.py --seeds 0 1 2 3 4 5 --json OUT``
(``--dwell-allocation optimal``: the sweeps' per-viewpoint dwells, README "Dwell allocation").
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

from experiments.arguments import non_negative_int, positive_int
from gat_sim.knowledge import PERCEPTION_SCENARIOS, Scenario
from gat_sim.perception.naming import UNNAMED_PREFIX
from gat_sim.raycast import RAY_THREADS_ENV
from gat_sim.sweep import DWELL_ALLOCATIONS

TARGET_FRACTION = 0.95
REASONS = ("unmeasured", "unnamed", "unplanned", "not swept", "under-dosed")
#: What the people cost, summed over a scenario's runs: the interlock's stops, the lamp's time
#: on a person beyond its reaction time [s], the time paused for people [min], the task time.
PEOPLE_FIGURES = ("safety_stops", "lamp_exposure_s", "paused_min", "task_time_min")


def _run(scenario: str, seed: int, out: Path, demo_args: list[str]) -> dict[str, Any]:
    """One demo run in its own process (``demo_args``: more of its arguments); its summary."""
    cmd = [sys.executable, "-m", "experiments.cli", "demo", "--scenario", scenario]
    cmd += ["--seed", str(seed), "--out", str(out), "--no-record", "--no-progress", *demo_args]
    env = {**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}
    done = subprocess.run(cmd, env=env, capture_output=True, text=True, check=False)
    if done.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed:\n{done.stderr[-2000:]}")
    return json.loads((out / "summary.json").read_text())


def classify(summary: dict[str, Any]) -> dict[str, Any]:
    """Requested true surfaces, how many reached Φ_target, and the others by reason.

    A ``with_prior`` run has no perception report: its planner's objects are the true ones
    (an object the prior map lacks is perceived into them under its own id), so nothing is
    unmeasured or unnamed, and its perception figures are 0."""
    measured = summary["perception"] is not None  # the perception scenarios
    perception = summary["perception"] or {
        "unmeasured": [],
        "objects": [],
        "perception_time_s": 0.0,
        "views": 0,
        "glanced_regions": 0,
    }
    unmeasured = {u["id"] for u in perception["unmeasured"]}
    perceived_of = {o["truth_id"]: o["id"] for o in perception["objects"] if o.get("truth_id")}
    unplanned = {u["id"] for u in summary["unplanned"]}
    swept = {
        t["subtask"]["target"]
        for t in summary["subtask_times"]
        if t["subtask"]["op"] == "DISINFECT" and t["completed"]
    }
    swept_objects = {sid.split("/", 1)[0] for sid in swept}
    # The first plan's surfaces (with_prior writes them as its request).
    planned = set(summary.get("planned_surfaces", summary.get("requested", []))) | unplanned
    requested = [s for s in summary["surfaces"] if s["requested"]]
    failed: dict[str, list[str]] = {r: [] for r in REASONS}
    for s in requested:
        if s["disinfected"]:
            continue
        obj, part = s["id"].split("/", 1)
        perceived = perceived_of.get(obj) if measured else obj
        measured_as = f"{perceived}/{part}"
        names = {p.split("/", 1)[1] for p in planned if p.split("/", 1)[0] == perceived}
        generic = bool(names) and all(n.startswith(UNNAMED_PREFIX) for n in names)
        if s["id"] in unmeasured:
            failed["unmeasured"].append(s["id"])
        elif measured and not generic and measured_as not in planned:
            failed["unnamed"].append(s["id"])
        elif measured_as in unplanned:
            failed["unplanned"].append(s["id"])
        elif (perceived in swept_objects) if generic else (measured_as in swept):
            failed["under-dosed"].append(s["id"])
        else:
            failed["not swept"].append(s["id"])
    return {
        "requested": len(requested),
        "disinfected": sum(bool(s["disinfected"]) for s in requested),
        "failed": failed,
        "safety_stops": summary["safety_stops"],
        "lamp_exposure_s": summary["lamp_exposure_s"],
        "paused_min": (summary.get("planned_vs_executed_s") or {}).get("paused", 0.0) / 60.0,
        "rule_violations": summary["rule_violation_count"],
        "task_time_min": summary["task_time_min"],
        "perception_time_min": perception["perception_time_s"] / 60.0,
        "views": perception["views"],
        "glanced_regions": perception["glanced_regions"],
        "dropped": [d["object_id"] for d in summary["dropped"]],
        "end_reason": summary["end_reason"],
    }


def _totals(runs: list[dict[str, Any]], scenario: str) -> dict[str, Any]:
    mine = [r for r in runs if r["scenario"] == scenario]
    requested = sum(r["requested"] for r in mine)
    done = sum(r["disinfected"] for r in mine)
    return {
        "requested": requested,
        "disinfected": done,
        "fraction": done / requested if requested else None,
        **{r: sum(len(x["failed"][r]) for x in mine) for r in REASONS},
        **{k: sum(x[k] for x in mine) for k in PEOPLE_FIGURES},
    }


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--scenarios",
        nargs="+",
        choices=[s.value for s in Scenario],
        default=[s.value for s in PERCEPTION_SCENARIOS],
    )
    parser.add_argument("--seeds", nargs="+", type=non_negative_int, default=[0, 1, 2, 3, 4, 5])
    parser.add_argument("--workers", type=positive_int, default=2)
    parser.add_argument("--json", type=Path, default=None, help="write the results here")
    parser.add_argument("--reference", type=Path, default=None, help="an earlier --json")
    parser.add_argument(
        "--out", type=Path, default=None, help="keep each run's output in OUT/SCENARIO/SEED"
    )
    parser.add_argument(
        "--dwell-allocation",
        choices=DWELL_ALLOCATIONS,
        default=None,
        help="the demo's --dwell-allocation (default: the demo's default)",
    )
    args = parser.parse_args()
    demo_args = (
        [] if args.dwell_allocation is None else ["--dwell-allocation", args.dwell_allocation]
    )
    reference = json.loads(args.reference.read_text()) if args.reference else None
    if args.workers > 1:  # the runs fill the cores: each casts its rays in one thread
        os.environ.setdefault(RAY_THREADS_ENV, "1")
    started = time.perf_counter()
    cells = [(sc, seed) for sc in args.scenarios for seed in args.seeds]
    with tempfile.TemporaryDirectory() as tmp, ThreadPoolExecutor(args.workers) as pool:
        root = args.out if args.out is not None else Path(tmp)
        futures = [
            pool.submit(_run, sc, seed, root / sc / str(seed), demo_args) for sc, seed in cells
        ]
        runs = [
            {"scenario": sc, "seed": seed, **classify(f.result())}
            for (sc, seed), f in zip(cells, futures, strict=True)
        ]
    for r in runs:
        counts = ", ".join(f"{k} {len(v)}" for k, v in r["failed"].items())
        print(
            f"{r['scenario']:9s} seed {r['seed']}: {r['disinfected']:2d}/{r['requested']:2d} "
            f"at target ({counts}; safety stops {r['safety_stops']}; "
            f"{r['task_time_min']:.1f} min, perception {r['perception_time_min']:.1f} min, "
            f"{r['views']} views, {r['glanced_regions']} regions left after a glance"
            + (f"; dropped {', '.join(r['dropped'])}" if r["dropped"] else "")
            + ")"
        )
    totals = {sc: _totals(runs, sc) for sc in args.scenarios}
    for sc, t in totals.items():
        line = (
            f"{sc:9s} total: {t['disinfected']}/{t['requested']} = {t['fraction']:.3f} "
            f"(target {TARGET_FRACTION}); "
            + ", ".join(f"{r} {t[r]}" for r in REASONS)
            + "; "
            + ", ".join(f"{k} {t[k]:.6g}" for k in PEOPLE_FIGURES)
        )
        ref = (reference or {}).get("totals", {}).get(sc)
        if ref:
            line += (
                f"  | reference {ref['disinfected']}/{ref['requested']} = {ref['fraction']:.3f}; "
                + ", ".join(f"{r} {ref[r]}" for r in REASONS if r in ref)  # older: 3 reasons
            )
        print(line)
    wall = time.perf_counter() - started
    print(f"{len(runs)} runs in {wall:.0f} s with {args.workers} workers")
    if args.json:
        args.json.write_text(json.dumps({"seeds": args.seeds, "runs": runs, "totals": totals}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
