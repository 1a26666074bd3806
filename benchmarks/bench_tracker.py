"""What the people tracker and the dwell hold cost in the demo: a replay of their inputs.

Runs the demo's rollout once (:func:`experiments.rollout.run_rollout`, no recording) and keeps
what the agent's :class:`gat_sim.people_tracking.PeopleTracker` and
:class:`experiments.people_aware.DwellHold` were given: every scan's returns (world frame) and
time, each change of the tracker's static map, and every hold's questions (time, lamp position).
It then replays them ``--repeats`` times on fresh objects in this one process, timing
``PeopleTracker.update`` and ``DwellHold.__call__`` alone (no LiDAR casts, no control loop), and
prints the median times and a digest of every track after every update and of every hold
answer, beside the digest of the live run: equal digests show the replay is faithful, and equal
digests at two commits show a change kept the tracks and the answers. Run it at two commits (two
checkouts) for a side-by-side comparison: a replay in one process is far steadier than the
demo's wall time on a shared machine.

The capture wraps the two classes' methods for the rollout and restores them after. It holds
the demo's returns in memory (about 450 MB for seed 0's 6,452 scans).

Usage (from the repository root)::

    MUJOCO_GL=egl python benchmarks/bench_tracker.py [--seed 0] [--repeats 3]
                                                     [--out /tmp/bench_tracker]
"""

from __future__ import annotations

import argparse
import hashlib
import os
import statistics
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from experiments.arguments import non_negative_int, positive_int
from experiments.cmd_demo import demo_options
from experiments.people_aware import HOLD_LOOKAHEAD_S, DwellHold
from experiments.rollout import run_rollout
from gat_sim.navigation import OccupancyGrid
from gat_sim.people_tracking import PeopleTracker, Track


@dataclass
class Capture:
    """The inputs the run gave the tracker and the holds, in their order: ``("map", grid)``,
    ``("scan", points (n, 3) [m], t [s])``, ``("hold", hold number, t [s], lamp (x, y) [m])``;
    the holds' settings by number; the live run's digest."""

    events: list[tuple[Any, ...]] = field(default_factory=list)
    holds: list[tuple[float, float]] = field(default_factory=list)  # (radius_m, lookahead_s)
    digest: Any = field(default_factory=hashlib.sha256)


def digest_tracks(h: Any, tracks: list[Track]) -> None:
    for tr in tracks:
        h.update(
            np.asarray(
                [tr.id, *tr.xy, *tr.v_xy, tr.t_s, tr.seen_s, len(tr.history)], dtype=float
            ).tobytes()
        )


def demo_run(seed: int, out: Path) -> Callable[[], object]:
    """The demo's rollout of ``seed`` without recording, writing into ``out``."""
    options = demo_options(["--seed", str(seed), "--out", str(out), "--no-record", "--no-progress"])
    return lambda: run_rollout(options, plan_path=None)


def capture(run: Callable[[], object]) -> Capture:
    """Call ``run`` (e.g. :func:`demo_run`'s) once and keep the inputs it gives every
    :class:`PeopleTracker` and :class:`DwellHold` (one tracker: the agent has one)."""
    cap = Capture()
    update, ask, init = PeopleTracker.update, DwellHold.__call__, DwellHold.__init__
    maps: list[OccupancyGrid | None] = [None]
    numbers: dict[int, int] = {}

    def captured_update(self: PeopleTracker, points_world: np.ndarray, t_s: float) -> list[Track]:
        if self.static_map is not maps[0]:
            maps[0] = self.static_map
            cap.events.append(("map", self.static_map))
        cap.events.append(("scan", np.asarray(points_world, dtype=float), float(t_s)))
        tracks = update(self, points_world, t_s)
        digest_tracks(cap.digest, tracks)
        return tracks

    def captured_init(
        self: DwellHold,
        tracker: PeopleTracker,
        radius_m: float,
        lookahead_s: float = HOLD_LOOKAHEAD_S,
    ) -> None:
        init(self, tracker, radius_m, lookahead_s)
        numbers[id(self)] = len(cap.holds)
        cap.holds.append((self.radius_m, self.lookahead_s))

    def captured_ask(self: DwellHold, t_s: float, lamp_xy: np.ndarray) -> bool:
        lamp = np.array(lamp_xy[:2], dtype=float)
        cap.events.append(("hold", numbers[id(self)], float(t_s), lamp))
        held = ask(self, t_s, lamp_xy)
        cap.digest.update(bytes([held]))
        return held

    PeopleTracker.update = captured_update  # type: ignore[method-assign]
    DwellHold.__init__ = captured_init  # type: ignore[method-assign]
    DwellHold.__call__ = captured_ask  # type: ignore[method-assign]
    try:
        run()
    finally:
        PeopleTracker.update = update  # type: ignore[method-assign]
        DwellHold.__init__ = init  # type: ignore[method-assign]
        DwellHold.__call__ = ask  # type: ignore[method-assign]
    return cap


def replay(cap: Capture) -> tuple[float, float, str]:
    """(update time [s], hold time [s], digest) of one replay on fresh objects."""
    tracker: PeopleTracker | None = None
    holds: dict[int, DwellHold] = {}
    h = hashlib.sha256()
    t_update = t_hold = 0.0
    for event in cap.events:
        if event[0] == "map":
            if tracker is None:
                tracker = PeopleTracker(event[1])
            else:
                tracker.static_map = event[1]
        elif event[0] == "scan":
            assert tracker is not None
            t0 = time.perf_counter()
            tracks = tracker.update(event[1], event[2])
            t_update += time.perf_counter() - t0
            digest_tracks(h, tracks)
        else:
            assert tracker is not None
            _, k, t_s, lamp = event
            if k not in holds:
                radius_m, lookahead_s = cap.holds[k]
                holds[k] = DwellHold(tracker, radius_m, lookahead_s=lookahead_s)
            t0 = time.perf_counter()
            held = holds[k](t_s, lamp)
            t_hold += time.perf_counter() - t0
            h.update(bytes([held]))
    return t_update, t_hold, h.hexdigest()[:16]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=non_negative_int, default=0)
    parser.add_argument("--repeats", type=positive_int, default=3)
    parser.add_argument("--out", type=Path, default=Path("/tmp/bench_tracker"))
    args = parser.parse_args()
    os.environ.setdefault("MUJOCO_GL", "egl")
    cap = capture(demo_run(args.seed, args.out))
    kinds = [e[0] for e in cap.events]
    print(
        f"demo seed {args.seed}: {kinds.count('scan')} scans, {kinds.count('map')} static maps,"
        f" {kinds.count('hold')} hold questions to {len(cap.holds)} DwellHold object(s)"
    )
    updates, asks, digests = [], [], set()
    for k in range(args.repeats):
        t_update, t_hold, digest = replay(cap)
        updates.append(t_update)
        asks.append(t_hold)
        digests.add(digest)
        print(f"  replay {k}: update {t_update:.3f} s, hold {t_hold:.3f} s, digest {digest}")
    live = cap.digest.hexdigest()[:16]
    print(
        f"median of {args.repeats}: update {statistics.median(updates):.3f} s,"
        f" hold {statistics.median(asks):.3f} s"
    )
    print(f"digest {' '.join(sorted(digests))}; live run {live}; faithful: {digests == {live}}")


if __name__ == "__main__":
    main()
