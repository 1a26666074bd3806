"""Tests of experiments.look_around: whom to look at before giving up, and saying so."""

import pytest

from experiments.look_around import given_up_events, look_around, working_reach_m
from gat_sim.execution_config import ExecutorConfig
from gat_sim.knowledge import knowledge_from_prior
from gat_sim.robot import LIMITS
from gat_sim.scene import sample_scene


@pytest.fixture(scope="module")
def seen():
    """Scene seed 2 with E2's prior changes, after the robot saw ``chair_03`` where it truly is:
    beside ``table_01``, which the map still holds but the room no longer has."""
    scene = sample_scene(2, n_bystanders=0, prior_moved=2, prior_added=1, prior_removed=1)
    truth = {o.id: o for o in scene.objects}
    assert "table_01" not in truth
    return knowledge_from_prior(scene).perceived("chair_03", truth["chair_03"], 1.0)


def test_the_working_reach_is_the_stand_off_the_arm_and_the_base():
    config = ExecutorConfig()
    expected = max(config.sweep.standoffs_m) + config.approach_reach_m
    assert working_reach_m(config) == pytest.approx(expected + LIMITS.footprint_radius_m)


def test_a_surface_without_a_sweep_looks_at_its_object_then_at_the_neighbour_beside_it(seen):
    reach = working_reach_m(ExecutorConfig())
    assert look_around(seen, ["chair_03/seat"], reach) == ["chair_03", "table_01"]
    # Verified objects are not looked at again; with no reach only the object itself.
    assert look_around(seen, ["chair_03/seat"], reach, skip={"chair_03"}) == ["table_01"]
    assert look_around(seen, ["chair_03/seat"], 0.0) == ["chair_03"]
    # A surface the view does not hold (its object gone or unknown) has nobody to look at.
    assert look_around(seen, ["chair_99/seat"], reach) == []


def test_a_surface_never_swept_is_reported_with_the_plans_reason():
    events = given_up_events(
        ["chair_03/seat", "chair_03/back", "table_01/top", "chair_04/seat"],
        swept={"chair_03/back"},
        present=lambda oid: oid != "table_01",
        unplannable={"chair_03/seat": "no sweep of chair_03/seat is feasible"},
        ended=False,
        t_s=12.3456,
    )
    assert [(e["surface"], e["reason"]) for e in events] == [
        ("chair_03/seat", "no sweep of chair_03/seat is feasible"),
        ("chair_04/seat", "no plan reached it"),
    ]
    assert events[0] == {
        "kind": "surface_given_up",
        "t_s": 12.346,
        "object": "chair_03",
        "surface": "chair_03/seat",
        "reason": "no sweep of chair_03/seat is feasible",
    }
    ended = given_up_events(["chair_04/seat"], (), lambda o: True, {}, ended=True, t_s=0.0)
    assert ended[0]["reason"] == "the episode ended before it was reached"
