"""Tests of experiments.discovery: static clusters off the believed map are candidates."""

import numpy as np

from experiments.discovery import new_candidates, unmapped_candidates
from gat_sim.footprints import Footprint, FootprintKind
from gat_sim.navigation import OccupancyGrid
from gat_sim.people_tracking import PeopleTracker, Track


def tracker_with(*tracks: Track) -> PeopleTracker:
    box = Footprint(
        "box", FootprintKind.RECT, np.array([8.0, 8.0]), np.array([0.5, 0.5]), 0.0, 0.0, 1.0, "b"
    )
    tracker = PeopleTracker(OccupancyGrid.from_footprints([box], (0, 0, 10, 10), 0.1))
    tracker.tracks = list(tracks)
    return tracker


def still(k: int, x: float, y: float, scans: int) -> Track:
    hist = [(0.25 * i, x, y) for i in range(scans)]
    return Track(k, np.array([x, y]), np.zeros(2), hist[-1][0], hist[-1][0], hist)


def test_a_static_cluster_off_the_map_seen_long_enough_is_a_candidate_and_nothing_else_is():
    walker = Track(
        3, np.array([2.0, 2.0]), np.array([1.0, 0.0]), 5.0, 5.0,
        [(0.5 * i, 0.5 * i - 0.5, 2.0) for i in range(11)],
    )  # fmt: skip
    tracker = tracker_with(
        still(0, 5.0, 5.0, 6),  # off the map, seen on 6 scans
        still(1, 3.0, 7.0, 2),  # seen on 2 scans only
        still(2, 8.0, 8.0, 6),  # on the mapped box
        walker,
    )
    found = unmapped_candidates(tracker)
    assert len(found) == 1
    np.testing.assert_allclose(found[0], [5.0, 5.0])


def test_candidates_near_one_already_reported_are_the_same_obstacle():
    known = [np.array([5.0, 5.0])]
    found = [np.array([5.3, 5.0]), np.array([2.0, 2.0]), np.array([2.5, 2.0])]
    kept = new_candidates(found, known)
    assert [c.tolist() for c in kept] == [[2.0, 2.0]]
