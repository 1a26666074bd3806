"""Tests of experiments.people_aware: where the lamp will be, when a dwell is clear, holding,
deferring a target to the next one."""

import numpy as np
import pytest

from experiments.people_aware import (
    DwellHold,
    block_at,
    clear_start_s,
    defer_block,
    lamp_reach_xy,
)
from gat_sim.footprints import Footprint, FootprintKind
from gat_sim.navigation import OccupancyGrid
from gat_sim.people_tracking import PeopleTracker, Track
from gat_sim.surfaces import SemanticSurface
from gat_sim.tasks import Op, Subtask


def walker(x0: float, v: float, y: float = 5.0) -> PeopleTracker:
    """A tracker with one person at (x0, y) at t = 0 s walking +x at v [m/s] for the last 10 s."""
    box = Footprint(
        "box", FootprintKind.RECT, np.array([9.5, 9.5]), np.array([0.1, 0.1]), 0.0, 0.0, 1.0, "b"
    )
    tracker = PeopleTracker(OccupancyGrid.from_footprints([box], (0, 0, 10, 10), 0.3))
    hist = [(t, x0 + v * t, y) for t in np.arange(-10.0, 0.01, 0.5)]
    tracker.tracks = [Track(0, np.array([x0, y]), np.array([v, 0.0]), 0.0, 0.0, hist)]
    return tracker


def test_the_lamp_reach_of_a_top_is_its_outline_and_of_a_back_is_moved_out_by_the_stand_off():
    top = SemanticSurface(
        "t/top", "top", np.array([1.0, 2.0, 0.7]), np.array([0.0, 0.0, 1.0]),
        np.array([1.0, 0.0, 0.0]), 0.5, 0.25,
    )  # fmt: skip
    pts = lamp_reach_xy([top], 0.2)
    assert pts.shape == (9, 2)
    assert pts[:, 0].min() == pytest.approx(0.5) and pts[:, 0].max() == pytest.approx(1.5)
    assert pts[:, 1].min() == pytest.approx(1.75) and pts[:, 1].max() == pytest.approx(2.25)
    back = SemanticSurface(
        "c/back", "back", np.array([1.0, 2.0, 0.8]), np.array([1.0, 0.0, 0.0]),
        np.array([0.0, 1.0, 0.0]), 0.2, 0.3,
    )  # fmt: skip
    pts = lamp_reach_xy([back], 0.15)
    np.testing.assert_allclose(pts[:, 0], 1.15)  # 0.15 m out along the normal
    assert pts[:, 1].min() == pytest.approx(1.8) and pts[:, 1].max() == pytest.approx(2.2)


def test_a_dwell_may_start_once_the_walker_has_passed_its_reach():
    # At x = 2 walking +x at 1 m/s past (4, 5): within 1 m from t = 1 s to t = 3 s.
    tracker = walker(2.0, 1.0)
    assert clear_start_s(tracker, np.array([[4.0, 5.0]]), 1.0, 0.0, 2.0, 10.0) == 3.0
    assert clear_start_s(tracker, np.array([[4.0, 5.0]]), 1.0, 0.0, 2.0, 2.0) is None
    assert clear_start_s(tracker, np.array([[4.0, 1.0]]), 1.0, 0.0, 2.0, 10.0) == 0.0


def test_the_hold_is_on_while_the_walker_is_predicted_near_the_lamp_within_its_look_ahead():
    hold = DwellHold(walker(2.0, 1.0), radius_m=1.0, lookahead_s=2.0)
    assert hold(0.0, np.array([4.5, 5.0]))  # predicted at x = 4 at t = 2 s: 0.5 m away
    assert not hold(0.0, np.array([6.0, 5.0]))  # ... 2 m away at most
    assert not hold(0.0, np.array([4.5, 7.0]))
    assert hold.held_steps == 1


def test_a_lamp_creeping_towards_the_predicted_walker_is_held_from_the_step_it_comes_inside():
    # Between refreshes the hold skips the distances while the lamp stays inside what the last
    # ones left clear; its answers are still those of the distances, at every step.
    tracker = walker(2.0, 1.0)  # predicted from (2, 5) to (4, 5) over the look-ahead
    hold = DwellHold(tracker, radius_m=1.0, lookahead_s=2.0)
    points = tracker.tracks[0].xy + np.outer(np.arange(0.0, 2.0 + 1e-9, 0.25), [1.0, 0.0])
    answers, expected = [], []
    for x in np.linspace(7.0, 4.5, 201):  # 1.25 cm a step, all at t = 0 (no refresh)
        lamp = np.array([x, 5.0])
        answers.append(hold(0.0, lamp))
        expected.append(bool(np.min(np.hypot(*(points - lamp).T)) < 1.0))
    assert answers == expected
    assert answers.index(True) == 161  # x = 4.9875: 0.9875 m from (4, 5)
    assert hold.held_steps == 40


def test_a_walker_who_stopped_near_the_lamp_holds_it_and_an_unmapped_object_does_not():
    tracker = walker(2.0, 1.0)  # walked from x = -8 to x = 2 ...
    tracker.tracks[0].v_xy = np.array([0.05, 0.0])  # ... and stands at x = 2 now
    hold = DwellHold(tracker, radius_m=1.0, lookahead_s=2.0)
    assert hold(0.0, np.array([2.5, 5.0]))  # where they stand, 0.5 m from the lamp
    assert not hold(0.3, np.array([4.5, 5.0]))  # not extrapolated: 2.5 m away
    still = walker(2.0, 0.0)  # a cluster that never moved: an object the map lacks
    assert not DwellHold(still, radius_m=1.0, lookahead_s=2.0)(0.0, np.array([2.5, 5.0]))


def blocks() -> tuple[list[Subtask], list[float]]:
    queue = [
        Subtask(Op.NAVIGATE, target="a"),
        Subtask(Op.UVC_ON),
        Subtask(Op.DISINFECT, target="a/top"),
        Subtask(Op.UVC_OFF),
        Subtask(Op.NAVIGATE, target="b"),
        Subtask(Op.UVC_ON),
        Subtask(Op.DISINFECT, target="b/top"),
        Subtask(Op.UVC_OFF),
        Subtask(Op.NAVIGATE, target="c"),
    ]
    return queue, [1.0, 0.0, 5.0, 0.0, 1.0, 0.0, 5.0, 0.0, 1.0]


def test_a_block_is_a_targets_navigate_through_its_disinfects():
    queue, times = blocks()
    a = block_at(queue, times, 0)
    assert (a.object_id, a.start, a.stop, a.surfaces) == ("a", 0, 4, ("a/top",))
    assert (a.lead_s, a.dwell_s, a.span_s) == (1.0, 5.0, 6.0)
    assert block_at(queue, times, 1) is None  # not a NAVIGATE
    assert block_at(queue, times, 8) is None  # no DISINFECT after it


def test_a_target_the_walker_will_cross_is_deferred_behind_a_clear_one_and_not_otherwise():
    # The walker crosses a's reach at t = 1-3 s, during a's dwell [1, 6] s; b is 4 m off its
    # line; after b (6 s) and the drive back (1 s), a's dwell [7, 12] s is clear.
    reach = {"a": np.array([[4.0, 5.0]]), "b": np.array([[4.0, 1.0]])}
    queue, times = blocks()
    assert defer_block(queue, times, walker(2.0, 1.0), reach, 1.0, 0.0, 0.0)
    assert [s.target for s in queue] == [
        "b", None, "b/top", None, "a", None, "a/top", None, "c",
    ]  # fmt: skip
    assert times == [1.0, 0.0, 5.0, 0.0, 1.0, 0.0, 5.0, 0.0, 1.0]
    # A wait of 2 s makes a's dwell clear: wait, do not drive away.
    queue, times = blocks()
    assert not defer_block(queue, times, walker(2.0, 1.0), reach, 1.0, 0.0, 2.0)
    assert queue[0].target == "a"
    # When b meets the walker too, there is nothing better to do first.
    queue, times = blocks()
    both = {"a": reach["a"], "b": np.array([[4.0, 5.5]])}
    assert not defer_block(queue, times, walker(2.0, 1.0), both, 1.0, 0.0, 0.0)
    assert queue[0].target == "a"
