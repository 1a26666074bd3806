"""benchmarks/bench_tracker.py: its capture of a run's tracker and hold inputs replays them to
the run's own tracks and answers."""

import importlib.util
import sys
from pathlib import Path

import numpy as np

from experiments.people_aware import DwellHold
from gat_sim.footprints import Footprint, FootprintKind
from gat_sim.navigation import OccupancyGrid
from gat_sim.people_tracking import PeopleTracker

SCRIPT = Path(__file__).resolve().parents[1] / "benchmarks" / "bench_tracker.py"
_spec = importlib.util.spec_from_file_location("bench_tracker", SCRIPT)
assert _spec is not None and _spec.loader is not None
bench_tracker = importlib.util.module_from_spec(_spec)
sys.modules["bench_tracker"] = bench_tracker  # its dataclass looks its module up
_spec.loader.exec_module(bench_tracker)


def grid(box_xy: tuple[float, float]) -> OccupancyGrid:
    box = Footprint(
        "box", FootprintKind.RECT, np.array(box_xy), np.array([0.2, 0.2]), 0.0, 0.0, 1.0, "b"
    )
    return OccupancyGrid.from_footprints([box], (0.0, 0.0, 10.0, 10.0), robot_radius_m=0.3)


def walk() -> list[bool]:
    """A person walking past a lamp at (5, 5), 40 scans with a hold asked after each; half-way
    the map gains an object on the walker's path (its returns are then the map's). Returns the
    hold's answers."""
    rng = np.random.default_rng(0)
    tracker = PeopleTracker(grid((9.0, 9.0)))
    hold = DwellHold(tracker, 1.0, lookahead_s=2.0)
    answers = []
    for k in range(40):
        t = 0.25 * k
        if k == 20:
            tracker.static_map = grid((7.5, 4.0))
        a = rng.uniform(0, np.pi, 12)
        x, y = 1.0 + 0.8 * t, 4.0
        pts = np.stack([x + 0.18 * np.cos(a), y + 0.18 * np.sin(a), np.full(12, 1.0)], axis=1)
        tracker.update(pts, t)
        answers.append(hold(t, np.array([5.0, 5.0])))
    return answers


def test_a_capture_replays_to_the_runs_own_tracks_and_answers():
    answers = walk()
    assert any(answers) and not all(answers)  # the walker comes near the lamp and goes
    cap = bench_tracker.capture(walk)
    kinds = [e[0] for e in cap.events]
    assert (kinds.count("scan"), kinds.count("map"), kinds.count("hold")) == (40, 2, 40)
    t_update, t_hold, digest = bench_tracker.replay(cap)
    assert digest == cap.digest.hexdigest()[:16]
    assert t_update > 0 and t_hold > 0
    # The classes are themselves again after the capture.
    assert PeopleTracker.update.__qualname__ == "PeopleTracker.update"
    assert DwellHold.__call__.__qualname__ == "DwellHold.__call__"
