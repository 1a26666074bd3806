"""The whole pipeline on sampled scenes: explore, perceive, fit, score against the truth."""

import dataclasses

import mujoco
import numpy as np
import pytest

from gat_sim.executor import Executor
from gat_sim.perception import Perceiver, PerceiverConfig
from gat_sim.perception.detection import DetectorConfig
from gat_sim.perception.evaluation import score_objects
from gat_sim.scene import sample_scene


def _run(seed, n_objects, config=None):
    scene = sample_scene(seed, n_objects=n_objects, n_bystanders=0)
    executor = Executor(scene)
    data = mujoco.MjData(executor.model)
    mujoco.mj_copyData(data, executor.model, executor.data)
    labels = {o.id: o.category.value for o in scene.objects}
    perceiver = Perceiver(executor.model, scene.room, labels, seed, config)
    regions = perceiver.explore(data, executor.lidar)
    for r in regions:
        perceiver.perceive_region(data, r)
    out = perceiver.results()
    perceiver.close()
    return scene, regions, out


@pytest.mark.slow
def test_three_objects_are_found_and_their_large_planes_measured():
    scene, regions, perceived = _run(4, 3)
    assert len(regions) == 3
    score = score_objects(scene.objects, perceived)
    assert score.recall == 1.0 and score.precision == 1.0
    fitted = [s for s in score.surfaces if s.fitted]
    large = {s.id for o in scene.objects for s in o.surfaces() if s.area_m2 >= 0.05}
    assert large and large <= {s.id for s in fitted}
    assert np.median([s.normal_err_deg for s in fitted]) < 3.0
    assert np.median([s.centroid_err_m for s in fitted]) < 0.03
    # Geometry is measured: every plane's normal is a unit vector, areas are positive.
    for p in perceived:
        for q in p.planes:
            assert abs(np.linalg.norm(q.normal) - 1) < 1e-9 and q.area_m2 > 0


@pytest.mark.slow
def test_an_object_never_detected_is_reported_missing_not_faked():
    blind = PerceiverConfig(detector=DetectorConfig(p_max=0.0, fp_rate_per_frame=0.0))
    scene, regions, perceived = _run(4, 1, blind)
    assert len(regions) == 1 and perceived == []
    score = score_objects(scene.objects, perceived)
    assert score.recall == 0.0 and score.missed == (scene.objects[0].id,)
    assert all(not s.fitted for s in score.surfaces)


@pytest.mark.slow
def test_the_same_seed_gives_the_same_planes_and_another_seed_other_noise():
    small = PerceiverConfig(width=112, height=86)
    _, _, a = _run(4, 1, small)
    _, _, b = _run(4, 1, small)
    assert [p.names for p in a] == [p.names for p in b]
    for pa, pb in zip(a, b, strict=True):
        for qa, qb in zip(pa.planes, pb.planes, strict=True):
            np.testing.assert_array_equal(qa.center, qb.center)
    scene = sample_scene(4, n_objects=1, n_bystanders=0)
    executor = Executor(scene)
    data = mujoco.MjData(executor.model)
    mujoco.mj_copyData(data, executor.model, executor.data)
    labels = {o.id: o.category.value for o in scene.objects}
    frames = []
    for seed in (4, 4, 5):
        p = Perceiver(executor.model, scene.room, labels, seed, small)
        frames.append(p.sensor.capture(data).depth_m)
        p.close()
    np.testing.assert_array_equal(frames[0], frames[1])
    assert not np.array_equal(frames[0], frames[2])


@pytest.mark.slow
def test_an_objects_planes_are_its_clouds_fit_whatever_was_fitted_before():
    import gat_sim.perception.planes as planes_module
    from gat_sim.perception.planes import fit_planes
    from gat_sim.streams import Stream, stream_rng

    small = PerceiverConfig(width=112, height=86)
    scene = sample_scene(4, n_objects=2, n_bystanders=0)
    executor = Executor(scene)
    data = mujoco.MjData(executor.model)
    mujoco.mj_copyData(data, executor.model, executor.data)
    labels = {o.id: o.category.value for o in scene.objects}
    perceiver = Perceiver(executor.model, scene.room, labels, 4, small)
    for r in perceiver.explore(data, executor.lidar):
        perceiver.perceive_region(data, r)
    perceived = {p.track: p for p in perceiver.results()}
    perceiver.close()
    assert len(perceived) == 2
    # Fitted afresh, one after the other in the reverse order, with nothing remembered: the same
    # planes, so neither object's planes depend on the fits made before it.
    planes_module._FITS.clear()
    for track in reversed(perceiver.tracks.confirmed()):
        cloud = track.fused(small.fusion)
        again, _ = fit_planes(cloud, stream_rng(4, Stream.DETECTOR, 2), small.planes)
        before = perceived[track.index].planes
        assert len(again) == len(before) > 0
        for a, b in zip(again, before, strict=True):
            for f in dataclasses.fields(a):
                np.testing.assert_array_equal(getattr(a, f.name), getattr(b, f.name))


def test_a_detection_on_a_wall_is_clutter_and_a_chair_back_5_cm_from_it_is_not():
    """With 1 % depth noise: points on a wall seen from the depth camera's farthest range are
    the room's; the back of a chair against that wall faces the room 5 cm off it (placement's
    2 cm gap and the back's thickness) and, seen from 1 m, is not, as it was at a 5 cm margin."""
    scene = sample_scene(0, n_objects=1, n_bystanders=0)
    executor = Executor(scene)
    perceiver = Perceiver(executor.model, scene.room, {}, 0)
    rng = np.random.default_rng(0)
    # The west wall's room-facing side: a point's distance to the room is its x there.
    y0 = 4.0
    assert perceiver._room_clearance(np.array([[0.05, y0, 1.0]]), 0.1)[0] == pytest.approx(0.05)
    patch = np.column_stack(
        [np.zeros(400), rng.uniform(y0 - 0.2, y0 + 0.2, 400), rng.uniform(0.5, 0.9, 400)]
    )
    wall = patch + np.outer(rng.normal(0.0, 0.01 * 4.0, 400), [1.0, 0.0, 0.0])
    back = patch + np.outer(0.05 + rng.normal(0.0, 0.01 * 1.0, 400), [1.0, 0.0, 0.0])
    assert perceiver.room_explains(wall)
    assert not perceiver.room_explains(back)
    wide = dataclasses.replace(PerceiverConfig(), room_reject_margin_m=0.06)
    assert Perceiver(executor.model, scene.room, {}, 0, wide).room_explains(back)
    perceiver.close()
