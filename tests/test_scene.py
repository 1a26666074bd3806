import itertools
import json
import math

import mujoco
import numpy as np
import pytest

import gat_sim.placement as placement
from gat_sim.bystanders import PERSON_RADIUS_M
from gat_sim.catalog import COLLISION_GROUP, SEEN_GROUPS, Category
from gat_sim.catalog_zero_shot import with_zero_shot_objects
from gat_sim.errors import InvalidArgumentError, ModelError, SamplingError, UnknownNameError
from gat_sim.footprints import Pose2D, obb_gap_ok, obb_overlap
from gat_sim.placement import CLEARANCE_M
from gat_sim.robot import LIMITS, RobotIndex
from gat_sim.scene import (
    MoveEvent,
    apply_object_pose,
    reset_data,
    sample_scene,
)

SEEDS = range(10)


@pytest.fixture(scope="module")
def scenes():
    return {seed: sample_scene(seed) for seed in SEEDS}


def _warnings(data: mujoco.MjData) -> int:
    return sum(w.number for w in data.warning)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_sampled_scenes_compile_and_simulate_one_second_without_warnings(scenes, seed):
    model = scenes[seed].compile()
    data = mujoco.MjData(model)
    reset_data(model, data)
    for _ in range(round(1.0 / model.opt.timestep)):
        mujoco.mj_step(model, data)
    assert _warnings(data) == 0
    assert np.all(np.isfinite(data.qpos))
    index = RobotIndex.from_model(model)
    start = scenes[seed].robot_start
    np.testing.assert_allclose(index.base_pose(data), (start.x, start.y, start.yaw), atol=1e-6)


def test_every_element_of_a_sampled_scene_is_named(scenes):
    model = scenes[0].compile()
    for kind, count in (
        (mujoco.mjtObj.mjOBJ_BODY, model.nbody),
        (mujoco.mjtObj.mjOBJ_GEOM, model.ngeom),
        (mujoco.mjtObj.mjOBJ_LIGHT, model.nlight),
        (mujoco.mjtObj.mjOBJ_MATERIAL, model.nmat),
        (mujoco.mjtObj.mjOBJ_SITE, model.nsite),
        (mujoco.mjtObj.mjOBJ_CAMERA, model.ncam),
    ):
        names = [mujoco.mj_id2name(model, kind, i) for i in range(1 if kind == 1 else 0, count)]
        assert all(names), f"unnamed {kind.name}"


def test_objects_and_people_are_mocap_bodies_named_after_their_ids(scenes):
    s = scenes[0]
    model = s.compile()
    for o in s.objects:
        assert model.body_mocapid[model.body(o.id).id] >= 0
        for part in o.geometry.parts:
            model.geom(f"{o.id}/{part.name}")
            model.geom(f"{o.id}/{part.name}/collision")
    for k, p in enumerate(s.bystanders):
        assert p.id == f"person_{k}"
        x, y, _ = p.position_at(0.0)
        np.testing.assert_allclose(model.body(p.id).pos[:2], (x, y))


def test_the_same_seed_gives_identical_json_and_mjcf():
    a, b = sample_scene(7), sample_scene(7)
    assert json.dumps(a.to_json()) == json.dumps(b.to_json())
    assert a.to_xml() == b.to_xml()


def test_different_seeds_give_different_scenes(scenes):
    texts = {json.dumps(s.to_json()["objects"]) for s in scenes.values()}
    assert len(texts) == len(scenes)
    assert scenes[0].to_xml() != scenes[1].to_xml()


def test_the_default_object_count_is_drawn_from_10_to_16_and_all_categories_occur(scenes):
    counts = [len(s.objects) for s in scenes.values()]
    assert all(10 <= n <= 16 for n in counts) and len(set(counts)) > 1
    seen = {o.category for s in scenes.values() for o in s.objects}
    assert seen == set(Category)


@pytest.mark.parametrize("seed", SEEDS)
def test_objects_keep_the_robot_clearance_from_each_other_and_from_the_walls(scenes, seed):
    s = scenes[seed]
    for a, b in itertools.combinations(s.objects, 2):
        ca, ha, ya = a.obb()
        cb, hb, yb = b.obb()
        assert obb_gap_ok(ca, ha, ya, cb, hb, yb, CLEARANCE_M - 1e-9), (a.id, b.id)
    room = s.room.training_room
    for o in s.objects:
        xmin, ymin, xmax, ymax = o.aabb_xy()
        assert room.xmin <= xmin and xmax <= room.xmax and room.ymin <= ymin and ymax <= room.ymax


@pytest.mark.parametrize("seed", SEEDS)
def test_a_robot_base_fits_in_front_of_every_object(scenes, seed):
    s = scenes[seed]
    r = LIMITS.footprint_radius_m
    obstacles = s.footprints()
    for o in s.objects:
        cx, cy = o.geometry.bbox_center
        hx, _ = o.geometry.bbox_half
        x, y = o.pose.transform(np.array([cx + hx + r + 0.03, cy]))
        assert s.room.training_room.contains(x, y, margin=r), o.id
        # Footprints grown by the robot radius (a square grow, which is conservative).
        assert not any(f.contains(x, y, margin=r) for f in obstacles), o.id


def test_objects_stay_out_of_the_door_keepout_where_the_robot_starts(scenes):
    for s in scenes.values():
        ko = s.room.door_keepout
        assert ko.contains(s.robot_start.x, s.robot_start.y)
        for f in s.footprints(include_room=False):
            xmin, ymin, xmax, ymax = f.aabb()
            assert xmax < ko.xmin or xmin > ko.xmax or ymax < ko.ymin or ymin > ko.ymax, f.name


def test_usage_counts_follow_each_objects_poisson_rate(scenes):
    total_counts = total_expected = 0.0
    for s in scenes.values():
        for o in s.objects:
            assert len(o.usage.counts) == s.history_days == 30
            assert all(isinstance(c, int) and c >= 0 for c in o.usage.counts)
            total_counts += sum(o.usage.counts)
            total_expected += o.usage.rate_per_day * s.history_days
    # ~130 objects x 30 days: the pooled count is within a few standard deviations.
    assert abs(total_counts - total_expected) < 4 * math.sqrt(total_expected)
    chairs = [
        o.usage.rate_per_day for s in scenes.values() for o in s.objects if o.id[:5] == "chair"
    ]
    racks = [o.usage.rate_per_day for s in scenes.values() for o in s.objects if o.id[:4] == "rack"]
    assert np.mean(chairs) > np.mean(racks)


def test_bystanders_walk_loops_that_avoid_objects_and_walls(scenes):
    s = scenes[3]
    assert len(s.bystanders) == 2
    objects = [o.obb() for o in s.objects]
    for p in s.bystanders:
        assert 0.5 <= p.speed_mps <= 1.2
        for t in np.arange(0.0, p.loop_length_m / p.speed_mps, 0.05):
            x, y, _ = p.position_at(float(t))
            assert s.room.is_walkable(x, y)
            r = PERSON_RADIUS_M
            for c, h, yaw in objects:
                assert not obb_overlap((x, y), (0.0, 0.0), 0.0, c, (h[0] + r, h[1] + r), yaw)
        # Loops are closed and continuous: a small time step moves at most speed x dt.
        p0 = np.array(p.position_at(0.0)[:2])
        p1 = np.array(p.position_at(0.1)[:2])
        assert np.linalg.norm(p1 - p0) <= p.speed_mps * 0.1 + 1e-9
        loop_t = p.loop_length_m / p.speed_mps
        np.testing.assert_allclose(p.position_at(loop_t)[:2], p0, atol=1e-9)


def test_the_furniture_does_not_depend_on_the_number_of_bystanders():
    a = sample_scene(4, n_bystanders=0)
    b = sample_scene(4, n_bystanders=5)
    assert [o.to_json() for o in a.objects] == [o.to_json() for o in b.objects]
    assert len(b.bystanders) == 5


def test_the_prior_map_differs_from_the_truth_as_requested():
    s = sample_scene(5, n_objects=12, prior_moved=3, prior_added=2, prior_removed=2)
    truth = {o.id: o for o in s.objects}
    prior = {o.id: o for o in s.prior.objects}
    assert len(s.prior.moved) == 3 and len(s.prior.added) == 2 and len(s.prior.removed) == 2
    assert set(prior) == (set(truth) - set(s.prior.added)) | set(s.prior.removed)
    assert not set(s.prior.removed) & set(truth)
    for oid in s.prior.moved:
        assert prior[oid].pose != truth[oid].pose
        assert prior[oid].variant == truth[oid].variant
    for oid in set(prior) & set(truth) - set(s.prior.moved):
        assert prior[oid].pose == truth[oid].pose
    for a, b in itertools.combinations(prior.values(), 2):
        assert obb_gap_ok(*a.obb(), *b.obb(), CLEARANCE_M - 1e-9)
    unchanged = sample_scene(5, n_objects=12)
    assert [o.to_json() for o in unchanged.objects] == [o.to_json() for o in s.objects]
    assert [o.id for o in unchanged.prior.objects] == [o.id for o in unchanged.objects]


def test_move_events_keep_clearance_and_can_be_applied_to_the_simulation():
    s = sample_scene(6, n_events=4, episode_s=600.0)
    times = [e.time_s for e in s.events]
    assert times == sorted(times) and all(0 <= t <= 600 for t in times)
    for e in s.events:
        state = s.objects_at(e.time_s)
        moved = next(o for o in state if o.id == e.object_id)
        assert moved.pose == e.after
        for other in state:
            if other.id != moved.id:
                assert obb_gap_ok(*moved.obb(), *other.obb(), CLEARANCE_M - 1e-9)
    model = s.compile()
    data = mujoco.MjData(model)
    reset_data(model, data)
    event = s.events[0]
    apply_object_pose(model, data, event.object_id, event.after)
    for _ in range(100):
        mujoco.mj_step(model, data)
    body = model.body(event.object_id).id
    np.testing.assert_allclose(data.xpos[body][:2], (event.after.x, event.after.y))
    assert _warnings(data) == 0
    with pytest.raises(UnknownNameError, match="unknown mocap object 'sofa_00'") as err:
        apply_object_pose(model, data, "sofa_00", Pose2D(0, 0))
    # The valid names are the model's mocap bodies: every object and every person.
    assert sorted(err.value.valid) == sorted([*s.object_ids, *(p.id for p in s.bystanders)])


@pytest.mark.parametrize("time_s", [math.nan, -5.0, math.inf, True, "1.0", None])
def test_a_move_event_needs_a_finite_time_of_at_least_zero(time_s):
    with pytest.raises(InvalidArgumentError, match=f"time_s must be a finite number.*{time_s!r}"):
        MoveEvent(time_s, "chair_00", Pose2D(1.0, 1.0), Pose2D(2.0, 2.0))


def test_a_move_event_needs_an_object_id_and_two_poses():
    pose = Pose2D(1.0, 1.0)
    assert MoveEvent(0, "chair_00", pose, pose).time_s == 0
    with pytest.raises(InvalidArgumentError, match="object_id must be a non-empty"):
        MoveEvent(1.0, "", pose, pose)
    with pytest.raises(InvalidArgumentError, match=r"after must be a Pose2D, got \(1.0, 2.0\)"):
        MoveEvent(1.0, "chair_00", pose, (1.0, 2.0))  # type: ignore[arg-type]


def test_footprints_cover_walls_and_every_object_part(scenes):
    s = scenes[0]
    fps = s.footprints()
    names = {f.name for f in fps}
    assert {f.source for f in fps} >= {"wall", "door"}
    for o in s.objects:
        for part in o.geometry.parts:
            assert f"{o.id}/{part.name}" in names
    prior_only = s.footprints(objects=s.prior.objects, include_room=False)
    assert {f.source for f in prior_only} == {o.id for o in s.prior.objects}
    assert json.dumps([f.to_json() for f in fps])


def test_surfaces_are_found_by_id_and_unknown_ids_list_the_valid_ones(scenes):
    s = scenes[0]
    first = s.surfaces()[0]
    assert s.surface(first.id) is not None
    with pytest.raises(UnknownNameError, match="valid: "):
        s.surface("nothing/here")
    with pytest.raises(UnknownNameError, match=s.objects[0].id):
        s.object("sofa_00")


def test_the_json_carries_the_fields_of_the_issue(scenes):
    doc = json.loads(json.dumps(scenes[0].to_json()))
    obj = doc["objects"][0]
    assert {"id", "category", "variant", "pose", "aabb_xy", "surfaces", "usage_per_day"} <= set(obj)
    assert set(obj["pose"]) == {"x", "y", "yaw"} and len(obj["aabb_xy"]) == 4
    assert {"id", "part", "center", "normal", "area_m2"} <= set(obj["surfaces"][0])
    assert [c["name"] for c in doc["robot"]["cameras"]] == [
        "top_camera",
        "lamp_rgb_camera",
        "lamp_depth_camera",
    ]
    assert doc["robot"]["lidar"]["channels"] == 16
    assert {"room", "bystanders", "prior", "events"} <= set(doc)
    assert doc["room"]["patrol_area"]


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"n_objects": 0}, r"n_objects must be an integer in \[1, 20\], got 0"),
        ({"n_objects": 30}, "got 30"),
        ({"n_objects": 2.5}, "got 2.5"),
        ({"n_bystanders": -1}, "n_bystanders"),
        ({"n_objects": 5, "prior_added": 6}, r"prior_added must be an integer in \[0, 5\]"),
        ({"n_objects": 5, "prior_added": 3, "prior_moved": 3}, r"prior_moved .* \[0, 2\]"),
        ({"episode_s": 0.0}, "episode_s"),
    ],
)
def test_bad_arguments_get_a_clear_error(kwargs, message):
    with pytest.raises(InvalidArgumentError, match=message):
        sample_scene(0, **kwargs)
    with pytest.raises(InvalidArgumentError, match="seed"):
        sample_scene(-1)


def test_placement_gives_up_with_a_sampling_error_after_capped_attempts(monkeypatch):
    monkeypatch.setattr(placement, "MAX_ATTEMPTS_PER_OBJECT", 1)
    monkeypatch.setattr(placement, "MAX_LAYOUTS", 2)
    with pytest.raises(SamplingError, match="no layout found in 2 tries"):
        sample_scene(0, n_objects=20)


def test_the_cameras_render_rgb_and_depth_in_a_sampled_scene(scenes):
    model = scenes[1].compile()
    data = mujoco.MjData(model)
    reset_data(model, data)
    with mujoco.Renderer(model, 43, 56) as renderer:
        for cam in ("top_camera", "lamp_rgb_camera"):
            renderer.update_scene(data, cam)
            assert renderer.render().std() > 1.0
        renderer.enable_depth_rendering()
        renderer.update_scene(data, "lamp_depth_camera")
        depth = renderer.render()
    # Indoors the depth camera sees a wall or an object within the venue's size.
    assert np.all(np.isfinite(depth)) and 0.1 < float(depth.min()) < 17.0


def test_the_dynamic_state_moves_people_along_their_loops_and_objects_after_events():
    s = sample_scene(8, n_events=2, episode_s=100.0)
    model = s.compile()
    data = mujoco.MjData(model)
    reset_data(model, data)
    ids = s.mocap_ids(model)
    t = s.events[-1].time_s + 1.0
    s.set_dynamic_state(model, data, t, ids)
    mujoco.mj_forward(model, data)
    for p in s.bystanders:
        x, y, _ = p.position_at(t)
        np.testing.assert_allclose(data.xpos[model.body(p.id).id][:2], (x, y), atol=1e-12)
    moved = s.events[-1]
    np.testing.assert_allclose(
        data.xpos[model.body(moved.object_id).id][:2], (moved.after.x, moved.after.y), atol=1e-12
    )
    with pytest.raises(ModelError, match="not compiled from this scene"):
        sample_scene(9).mocap_ids(model)


def test_the_robot_collides_with_objects_while_objects_touch_nothing_else(scenes):
    s = scenes[2]
    model = s.compile()
    data = mujoco.MjData(model)
    reset_data(model, data)
    index = RobotIndex.from_model(model)
    target = s.objects[0]
    data.qpos[index.base_qpos_adr[:2]] = (target.pose.x, target.pose.y)
    mujoco.mj_forward(model, data)
    robot = set(index.robot_geom_ids.tolist())
    pairs = [(int(c.geom1), int(c.geom2)) for c in data.contact[: data.ncon]]
    assert pairs, "the base standing inside an object must touch it"
    for g1, g2 in pairs:
        assert (g1 in robot) != (g2 in robot), "every contact is robot vs world"
        other = model.geom(g2 if g1 in robot else g1).name
        assert other.startswith(target.id + "/"), other


def _twin_key(model: mujoco.MjModel, data: mujoco.MjData, g: int) -> tuple:
    return (
        int(model.geom_type[g]),
        tuple(model.geom_size[g]),
        tuple(data.geom_xpos[g]),
        tuple(data.geom_xmat[g]),
    )


@pytest.mark.parametrize("zero_shot", [False, True])
def test_every_collision_geom_is_the_twin_of_a_geom_rays_see(scenes, zero_shot):
    """What lets the LiDAR and the dose cast only SEEN_GROUPS: every group-3 geom (parts,
    walls, people, the robot) has a geom of the same type and size at the same pose among them,
    and none of those is invisible to rays (zero alpha)."""
    scene = scenes[4]
    if zero_shot:
        scene = with_zero_shot_objects(scene)
    model = scene.compile()
    data = mujoco.MjData(model)
    reset_data(model, data)
    data.qpos[3:] += 0.2  # the lift, shoulder and wrist out of their home pose
    mujoco.mj_kinematics(model, data)
    seen = np.flatnonzero(np.isin(model.geom_group, SEEN_GROUPS))
    assert np.all(model.geom_rgba[seen, 3] > 0)
    twins = {_twin_key(model, data, int(g)) for g in seen}
    collision = np.flatnonzero(model.geom_group == COLLISION_GROUP)
    assert len(collision) > 100
    lone = [
        model.geom(int(g)).name for g in collision if _twin_key(model, data, int(g)) not in twins
    ]
    assert lone == []
    assert set(model.geom_group.tolist()) <= {*SEEN_GROUPS, COLLISION_GROUP}
