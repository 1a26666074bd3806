"""Tests of gat_sim.knowledge: scenarios and the knowledge view."""

import numpy as np
import pytest

from gat_sim.errors import UnknownNameError
from gat_sim.knowledge import (
    Scenario,
    check_scenario,
    knowledge_from_prior,
)
from gat_sim.scene import sample_scene


@pytest.fixture(scope="module")
def scene():
    return sample_scene(
        4, n_objects=5, n_bystanders=0, prior_moved=1, prior_added=1, prior_removed=1
    )


def test_every_scenario_runs_and_an_unknown_one_lists_the_three():
    for s in Scenario:
        assert check_scenario(s.value) is s
    with pytest.raises(UnknownNameError, match=r"with_prior.*no_prior.*zero_shot"):
        check_scenario("oracle")


def test_without_a_prior_the_view_knows_the_room_and_no_object(scene):
    for scenario in ("no_prior", "zero_shot"):
        view = knowledge_from_prior(scene, scenario)
        assert view.objects == () and view.surfaces() == () and view.regions == ()
        assert view.room is scene.room
        # The believed grid is the room's alone.
        assert view.footprints() == scene.room.footprints()


def test_the_view_holds_the_prior_map_never_the_truth(scene):
    view = knowledge_from_prior(scene)
    assert set(view.object_ids) == {o.id for o in scene.prior.objects}
    added = scene.prior.added[0]
    assert added not in view.object_ids  # in the room, unknown to the planner
    assert scene.prior.removed[0] in view.object_ids  # known, but gone
    moved = scene.prior.moved[0]
    assert view.object(moved).instance.pose != scene.object(moved).pose
    assert "bystanders" not in view.to_json() and "events" not in view.to_json()


def test_perceiving_reveals_the_true_pose_or_absence(scene):
    view = knowledge_from_prior(scene)
    moved = scene.prior.moved[0]
    after = view.perceived(moved, scene.object(moved), 12.0)
    known = after.object(moved)
    assert known.instance.pose == scene.object(moved).pose
    assert known.source == "perceived" and known.perceived_at_s == 12.0
    gone = scene.prior.removed[0]
    after = after.perceived(gone, None, 20.0)
    assert after.object(gone).absent
    assert gone not in {o.id for o in after.present_objects()}
    assert not any(s.startswith(gone + "/") for s in after.surface_ids())
    # The original view is unchanged (views are values).
    assert not view.object(gone).absent


def test_footprints_are_the_room_and_the_believed_objects(scene):
    view = knowledge_from_prior(scene)
    sources = {f.source for f in view.footprints()}
    assert "wall" in sources and set(view.object_ids) <= sources


def test_the_planning_graph_is_built_on_the_believed_map(scene):
    view = knowledge_from_prior(scene)
    present = [o.id for o in view.present_objects()]
    names, matrix, poses, _ = view.planning_graph(
        (9.0, 7.2, 0.0), present, standoff_m=0.2, reach_m=0.9
    )
    assert names == ["robot", *present]
    assert matrix.shape == (len(present) + 1,) * 2
    assert np.allclose(matrix, matrix.T) and np.all(np.isfinite(matrix))
    grid = view.grid()
    assert all(grid.is_free(p[:2]) for p in poses.values())
    # The moved object's approach pose is near its believed pose, not its true one.
    moved = scene.prior.moved[0]
    believed = view.object(moved).instance.pose
    true = scene.object(moved).pose
    p = np.array(poses[moved][:2])
    assert np.linalg.norm(p - [believed.x, believed.y]) < np.linalg.norm(p - [true.x, true.y])
    # A removed object found absent is no longer a node.
    gone = scene.prior.removed[0]
    with pytest.raises(UnknownNameError, match="present object"):
        view.perceived(gone, None, 1.0).planning_graph(
            (9.0, 7.2), [gone], standoff_m=0.2, reach_m=0.9
        )


def test_the_true_usage_rate_is_hidden_and_the_counts_kept(scene):
    view = knowledge_from_prior(scene)
    for known in view.objects:
        truth = next(o for o in scene.prior.objects if o.id == known.id)
        assert known.instance.usage.counts == truth.usage.counts
        assert known.instance.usage.rate_per_day == pytest.approx(truth.usage.mean_per_day)
        assert "usage_rate_true_per_day" not in known.to_json()
    moved = scene.prior.moved[0]
    after = view.perceived(moved, scene.object(moved), 3.0).object(moved)
    assert after.instance.usage == view.object(moved).instance.usage


def test_the_believed_scene_holds_only_what_the_planner_knows(scene):
    view = knowledge_from_prior(scene)
    gone = scene.prior.removed[0]
    view = view.perceived(gone, None, 1.0)
    believed = view.believed_scene()
    assert believed.object_ids == tuple(sorted(o.id for o in view.present_objects()))
    assert gone not in believed.object_ids and scene.prior.added[0] not in believed.object_ids
    assert believed.bystanders == () and believed.events == ()
    moved = scene.prior.moved[0]
    assert believed.object(moved).pose == view.object(moved).instance.pose
    assert believed.compile().nbody > 0
