import numpy as np
import pytest

from experiments.problems import problem_from_scene
from gat_sim.errors import InvalidArgumentError
from gat_sim.scene import sample_scene
from planners.logic import repair, verify
from planners.temporal import sequence_time


@pytest.mark.slow
def test_every_surface_of_every_prior_object_is_a_target_with_a_dose_dwell():
    scene = sample_scene(0)
    p = problem_from_scene(scene)
    assert p.target_ids == tuple(o.id for o in scene.prior.objects)
    assert {s for t in p.targets for s in t.surface_ids} == {s.id for s in scene.surfaces()}
    assert all(0 < s.dwell_s < 3600 and s.arm_time_s > 0 for t in p.targets for s in t.surfaces)
    assert all(t.usage_history == scene.object(t.object_id).usage.counts for t in p.targets)


def test_geodesic_distances_are_at_least_the_straight_lines():
    p = problem_from_scene(1)
    xy = np.array([p.start_pose[:2], *[t.approach_pose[:2] for t in p.targets]])
    euclid = np.linalg.norm(xy[:, None] - xy[None], axis=-1)
    assert np.all(p.distance_m >= euclid - 0.06)  # one grid cell of snapping
    assert np.all(np.isfinite(p.distance_m))


def test_an_instruction_narrows_the_targets_and_sets_the_budget():
    p = problem_from_scene(0, instruction="disinfect all chairs within 10 minutes", prior="none")
    assert p.targets and all(t.object_id.startswith("chair_") for t in p.targets)
    assert p.time_budget_s == pytest.approx(600.0)
    assert not any(t.known for t in p.targets)
    seq = repair([], p)
    assert verify(seq, p) == [] and sequence_time(seq, p).perception_s > 0


@pytest.mark.slow
def test_with_an_executor_the_times_are_those_of_the_sweeps_it_will_execute():
    from gat_sim.executor import Executor

    scene = sample_scene(0)
    ex = Executor(scene)
    p = problem_from_scene(scene, executor=ex, instruction="disinfect all chairs")
    estimate = problem_from_scene(scene, instruction="disinfect all chairs")
    assert np.allclose(p.distance_m, estimate.distance_m)
    for t in p.targets:
        for s in t.surfaces:
            plan = ex.sweeps.planned(s.surface_id)
            assert s.dwell_s == pytest.approx(plan.irradiation_time_s)
            assert s.dwell_s + s.arm_time_s == pytest.approx(plan.planned_time_s)


def test_a_seed_of_another_scene_than_the_executors_is_refused():
    from gat_sim.executor import Executor

    ex = Executor(sample_scene(0))
    with pytest.raises(InvalidArgumentError, match="seed 1 names another scene"):
        problem_from_scene(1, executor=ex)
