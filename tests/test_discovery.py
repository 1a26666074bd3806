"""Tests of experiments.discovery and envs.discovered: static clusters off the believed map are
candidates; a with-prior PERCEIVE of one reveals the object the map lacks."""

import gymnasium as gym
import numpy as np
import pytest

import envs  # noqa: F401  (registers the env)
from envs.discovered import add_candidate
from experiments.agent import plan_episode
from experiments.closed_loop import run_closed_loop
from experiments.discovery import added_requested, new_candidates, unmapped_candidates
from gat_sim.errors import InvalidArgumentError, UnknownNameError
from gat_sim.footprints import Footprint, FootprintKind
from gat_sim.navigation import OccupancyGrid
from gat_sim.people_tracking import PeopleTracker, Track
from gat_sim.tasks import Op, Subtask
from planners.gat import GATConfig
from planners.generators.registry import make_generator
from planners.policies import OpenLoop, ReplanOnEvents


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


# ---------------------------------------------------------------- discovering an added object
# Scene seed 3 with 4 objects and 1 added since the prior: chair_00 is on the map, chair_01 (the
# added one) is not; "disinfect all chairs" covers both.
ADDED_SCENE = {"scene_seed": 3, "n_objects": 4, "prior_added": 1}
ALL_CHAIRS = "disinfect all chairs"


@pytest.fixture
def added_env():
    env = gym.make("gat_sim/Disinfection-v0", lidar=False)
    env.reset(seed=3, options=ADDED_SCENE)
    yield env
    env.close()


def test_the_evaluator_request_covers_the_added_chair_which_the_planner_never_sees(added_env):
    u = added_env.unwrapped
    assert u.scene.prior.added == ("chair_01",)
    extra = added_requested(u, ALL_CHAIRS)
    assert extra == ["chair_01/seat", "chair_01/back"]
    u.set_requested(["chair_00/seat", *extra])
    assert u.requested == ("chair_00/seat", "chair_01/seat", "chair_01/back")
    assert u.knowledge.requested == ("chair_00/seat",)  # the planner's view
    assert int(u.episode.ledger.request.mask.sum()) == 1  # the observation's mask
    assert set(u.episode.ledger.request.tracked) == {"chair_00/seat", *extra}
    with pytest.raises(UnknownNameError, match="chair_09/seat"):
        u.set_requested(["chair_09/seat"])


def test_perceiving_a_candidate_on_the_added_chair_adds_it_with_its_true_pose(added_env):
    u = added_env.unwrapped
    u.set_requested(["chair_00/seat", *added_requested(u, ALL_CHAIRS)])
    added_env.step(Subtask(Op.PERCEIVE, target="chair_00"))  # a verified prior object ...
    assert u.knowledge.object("chair_00").source == "perceived"
    true = u.scene.object("chair_01")
    rid = add_candidate(u.episode, (true.pose.x + 0.1, true.pose.y - 0.1))
    assert rid == "region_00" and rid in u.episode.table.ids
    obs, _, _, _, info = added_env.step(Subtask(Op.PERCEIVE, target=rid))
    assert u.knowledge.object("chair_00").source == "perceived"  # ... is kept
    added = [e for e in info["events"] if e["kind"] == "object_added"]
    assert [e["object_id"] for e in added] == ["chair_01"]
    known = u.knowledge.object("chair_01")
    assert known.source == "perceived" and known.perceived_at_s == pytest.approx(2.0)
    assert (known.instance.pose.x, known.instance.pose.y) == (true.pose.x, true.pose.y)
    assert known.instance.usage.counts == ()  # the planner has no history of it
    assert {"chair_01", "chair_01/seat", "chair_01/back"} <= set(u.episode.table.ids)
    assert u.knowledge.requested == ("chair_00/seat", "chair_01/seat", "chair_01/back")
    assert int(obs["requested"].sum()) == 3
    u.encode(Subtask(Op.DISINFECT, target="chair_01/seat"))  # an action now


def test_a_candidate_nothing_unknown_explains_is_dropped_with_the_reason(added_env):
    u = added_env.unwrapped
    known = u.scene.object("chair_00")
    for xy, obj, why in (
        ((known.pose.x, known.pose.y), "chair_00", "which the map has"),
        ((0.6, 0.6), None, "no object of the room within"),
    ):
        rid = add_candidate(u.episode, xy)
        _, _, _, _, info = added_env.step(Subtask(Op.PERCEIVE, target=rid))
        (drop,) = [e for e in info["events"] if e["kind"] == "candidate_dropped"]
        assert drop["object_id"] == obj and why in drop["reason"]
    assert "chair_01" not in u.knowledge.object_ids


def test_candidates_are_refused_outside_with_prior_and_off_the_form():
    env = gym.make("gat_sim/Disinfection-v0", lidar=False)
    env.reset(seed=3, options={**ADDED_SCENE, "scenario": "with_prior"})
    with pytest.raises(InvalidArgumentError, match="got"):
        add_candidate(env.unwrapped.episode, (1.0, float("nan")))
    env.reset(seed=3, options={"scene_seed": 3, "n_objects": 4, "scenario": "no_prior"})
    with pytest.raises(InvalidArgumentError, match="'no_prior'"):
        add_candidate(env.unwrapped.episode, (1.0, 1.0))
    env.close()


@pytest.mark.slow
def test_an_added_chair_is_discovered_re_planned_on_and_disinfected():
    env = gym.make("gat_sim/Disinfection-v0", lidar=False)
    u = env.unwrapped
    env.reset(seed=3, options=ADDED_SCENE)
    planned = plan_episode(
        u, make_generator("nn"), instruction=ALL_CHAIRS, config=GATConfig(seed=3)
    )
    assert {s.object_id for s in planned.sequence} - {None} == {"chair_00"}
    run = run_closed_loop(
        env, make_generator("nn"), planned, policy=ReplanOnEvents(people_wait_s=0.0), progress=False
    )
    (added,) = [e for e in run.events if e["kind"] == "object_added"]
    assert added["object"] == "chair_01" and added["t_s"] > 0
    assert len(run.replans) >= 1
    replanned = {s.target for p in run.replans for s in p.sequence if s.op is Op.DISINFECT}
    assert {"chair_01/seat", "chair_01/back"} <= replanned
    m = run.info["metrics"]
    judged = {s["id"]: s["disinfected"] for s in m["surfaces"] if s["requested"]}
    assert judged["chair_01/seat"] and judged["chair_01/back"] and all(judged.values())
    assert m["success"] and m["rule_violation_count"] == 0
    # A method that never looks is judged on the same request, and fails on the added chair.
    env.reset(seed=3, options=ADDED_SCENE)
    planned = plan_episode(
        u, make_generator("nn"), instruction=ALL_CHAIRS, config=GATConfig(seed=3)
    )
    blind = run_closed_loop(env, make_generator("nn"), planned, policy=OpenLoop(), progress=False)
    assert not blind.info["metrics"]["success"]
    assert "chair_01/seat" in str(blind.end_reason)
    env.close()
