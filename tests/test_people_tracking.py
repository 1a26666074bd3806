"""Tests of gat_sim.people_tracking: people from LiDAR returns off the static map."""

import math

import numpy as np
import pytest

from gat_sim.errors import InvalidArgumentError
from gat_sim.footprints import Footprint, FootprintKind
from gat_sim.navigation import OccupancyGrid
from gat_sim.people_tracking import PeopleTracker, TrackerConfig

BOUNDS = (0.0, 0.0, 10.0, 10.0)


def empty_room() -> OccupancyGrid:
    box = Footprint(
        "box", FootprintKind.RECT, np.array([9.0, 9.0]), np.array([0.2, 0.2]), 0.0, 0.0, 1.0, "box"
    )
    return OccupancyGrid.from_footprints([box], BOUNDS, robot_radius_m=0.3)


def person_returns(xy, rng, n=12, z=1.0) -> np.ndarray:
    """Returns on a 0.18 m capsule around ``xy`` (the side facing the sensor) at height z."""
    a = rng.uniform(0, np.pi, n)
    pts = np.stack([xy[0] + 0.18 * np.cos(a), xy[1] + 0.18 * np.sin(a), np.full(n, z)], axis=1)
    return pts


def test_returns_on_the_map_or_the_floor_are_not_people():
    tracker = PeopleTracker(empty_room())
    on_box = np.array([[9.0, 9.0, 0.5], [9.05, 8.95, 0.6]])
    floor = np.array([[5.0, 5.0, 0.02]])
    free = np.array([[5.0, 5.0, 1.0]])
    kept = tracker.people_points(np.concatenate([on_box, floor, free]))
    assert kept.tolist() == [[5.0, 5.0]]


def test_person_sized_clusters_are_kept_and_a_wall_of_points_is_not():
    rng = np.random.default_rng(0)
    tracker = PeopleTracker(empty_room())
    person = person_returns((3.0, 3.0), rng)[:, :2]
    wall = np.stack([np.linspace(5.0, 7.0, 40), np.full(40, 5.0)], axis=1)  # 2 m long
    (c,) = tracker.clusters(np.concatenate([person, wall]))
    assert np.hypot(*(c - (3.0, 3.06))) < 0.15


def test_a_walking_person_is_tracked_with_its_velocity_and_predicted_ahead():
    rng = np.random.default_rng(1)
    tracker = PeopleTracker(empty_room())
    for k in range(20):  # 1 m/s along +x at 2 Hz
        t = 0.5 * k
        tracker.update(person_returns((1.0 + t, 5.0), rng), t)
    (track,) = tracker.tracks
    assert track.v_xy[0] == pytest.approx(1.0, abs=0.15) and abs(track.v_xy[1]) < 0.15
    assert track.walking(tracker.config)
    # At t = 9.5 s it is near x = 10.5 - 0.? ; 3 s on it is about 3 m further.
    assert tracker.approach_within(np.array([track.xy[0] + 3.0, 5.0]), 0.5, 9.5, 12.5)
    assert not tracker.approach_within(np.array([track.xy[0], 1.0]), 2.0, 9.5, 12.5)


def test_a_static_unmapped_obstacle_is_not_predicted_as_a_person():
    rng = np.random.default_rng(2)
    tracker = PeopleTracker(empty_room())
    for k in range(40):
        tracker.update(person_returns((4.0, 4.0), rng), 0.5 * k)
    (track,) = tracker.tracks
    assert not track.walking(tracker.config)
    assert not tracker.approach_within(np.array([4.0, 4.0]), 2.0, 20.0, 40.0)


def test_a_person_walking_a_loop_is_predicted_to_come_back_after_leaving_view():
    rng = np.random.default_rng(3)
    cfg = TrackerConfig()
    tracker = PeopleTracker(empty_room(), cfg)
    # A 20 m square loop at 1 m/s (period 20 s), seen except on the side y = 8 (out of view).
    corners = np.array([[3.0, 3.0], [8.0, 3.0], [8.0, 8.0], [3.0, 8.0]])

    def at(t):
        s = t % 20.0
        k = int(s // 5.0)
        return corners[k] + (corners[(k + 1) % 4] - corners[k]) * ((s % 5.0) / 5.0)

    for k in range(130):  # 65 s
        t = 0.5 * k
        xy = at(t)
        if 10.0 <= (t % 20.0) < 15.0:  # the hidden side
            tracker.update(np.zeros((0, 3)), t)
        else:
            tracker.update(person_returns(xy, rng), t)
    # The first lap's track was lost at the hidden side (nothing of it was near where the person
    # reappeared); the second one took the person up and has come back round since.
    live = max(tracker.tracks, key=lambda tr: tr.seen_s)
    assert live.walking(cfg) and live.seen_s == pytest.approx(64.5)
    assert live.period_s(cfg) == pytest.approx(20.0, abs=1.5)
    # Now t = 64.5 s (s = 4.5, near corner (8, 3)); it reaches (3, 3) again at s = 20 (t = 80 s)
    # and the corner (3, 8) at t = 75 s: beyond constant velocity, the loop predicts it.
    assert tracker.approach_within(np.array([3.0, 3.0]), 0.6, 78.0, 82.0)
    assert not tracker.approach_within(np.array([3.0, 3.0]), 0.6, 66.0, 70.0)


def test_bad_settings_are_refused_with_the_value():
    with pytest.raises(InvalidArgumentError, match=r"gate_m must be finite and > 0, got 0\.0"):
        TrackerConfig(gate_m=0.0)
    with pytest.raises(InvalidArgumentError, match="alpha"):
        TrackerConfig(alpha=1.5)


def test_clusters_are_the_single_linkage_components_in_order_of_their_first_point():
    """Against union-find over every pair: the same groups, numbered by their first point."""
    tracker = PeopleTracker(empty_room())
    gap = tracker.config.cluster_gap_m
    rng = np.random.default_rng(7)
    for trial in range(20):
        xy = rng.uniform(0.0, 3.0, (int(rng.integers(1, 120)), 2))
        parent = list(range(len(xy)))

        def root(i: int, parent: list[int] = parent) -> int:
            while parent[i] != i:
                i = parent[i]
            return i

        for i in range(len(xy)):
            for j in range(i):
                if math.hypot(*(xy[i] - xy[j])) <= gap:
                    parent[root(i)] = root(j)
        groups: dict[int, list[int]] = {}
        for i in range(len(xy)):
            groups.setdefault(root(i), []).append(i)
        cfg = tracker.config
        want = [
            xy[g].mean(axis=0)
            for g in sorted(groups.values(), key=min)
            if len(g) >= cfg.min_points
            and (np.max(np.ptp(xy[g], axis=0)) if len(g) > 1 else 0.0) <= cfg.max_extent_m
        ]
        got = tracker.clusters(xy)
        assert len(got) == len(want), trial
        for a, b in zip(got, want, strict=True):
            np.testing.assert_allclose(a, b, rtol=0, atol=1e-12)


def test_a_tracks_history_array_follows_its_history_as_it_grows_and_forgets():
    rng = np.random.default_rng(2)
    tracker = PeopleTracker(empty_room(), TrackerConfig(history_s=2.0))
    for k in range(12):  # 0.5 s apart: after 2 s the oldest entries are dropped
        tracker.update(person_returns((1.0 + 0.5 * k, 5.0), rng), 0.5 * k)
        (track,) = tracker.tracks
        assert np.array_equal(track.history_array(), np.asarray(track.history))
    assert track.history[0][0] == pytest.approx(3.5)  # 5.5 s - 2 s: it forgot
