"""The E2 instruction set grounds on the sampled scenes, each to the surfaces it names.

The expectations are computed here from the scene (positions, categories, parts, usage), not
from the grounding's notes: "two nearest" is two objects, an exclusion's objects are absent.
"""

import math

import pytest

from experiments.instructions import load_instructions
from experiments.problems import ground_on_objects
from gat_sim.scene import sample_scene

SEEDS = range(5)
INSTRUCTIONS = {i.id: i.text for i in load_instructions()}
TRAINERS = ("hand_trainer", "leg_trainer")


@pytest.fixture(scope="module", params=SEEDS)
def scene(request):
    return sample_scene(request.param)


def _ground(scene, key):
    return ground_on_objects(INSTRUCTIONS[key], scene.prior.objects, scene.room)


def _of(scene, *categories):
    return [o for o in scene.prior.objects if o.category.value in categories]


def _surfaces(objects, keep=lambda part: True):
    return {s.id for o in objects for s in o.surfaces() if keep(s.id.split("/", 1)[1])}


def _landmark(scene, kind):
    return [
        (0.5 * (op.rect.xmin + op.rect.xmax), 0.5 * (op.rect.ymin + op.rect.ymax))
        for op in scene.room.openings
        if op.kind == kind
    ]


def _dist(o, points):
    return min(math.dist((o.pose.x, o.pose.y), p) for p in points)


def test_the_set_has_fifteen_instructions_with_unique_ids():
    assert len(INSTRUCTIONS) == 15


def test_every_scene_has_at_least_ten_objects_of_every_kind(scene):
    objects = scene.prior.objects
    assert len(objects) >= 10
    assert {o.category.value for o in objects} >= {"chair", "table", "rack", *TRAINERS}


def test_categories_and_parts(scene):
    chairs = _of(scene, "chair")
    assert set(_ground(scene, "i01").surface_ids) == _surfaces(chairs)
    assert set(_ground(scene, "i02").surface_ids) == _surfaces(chairs, lambda p: p == "back")
    spec = _ground(scene, "i03")
    assert set(spec.surface_ids) == _surfaces(chairs, lambda p: p in ("seat", "back"))
    assert spec.time_budget_s == 20 * 60
    spec = _ground(scene, "i08")
    parts = ("handle", "grip_bar", "pedal")
    assert set(spec.surface_ids) == _surfaces(_of(scene, *TRAINERS), lambda p: p.startswith(parts))


def test_counts_and_superlatives(scene):
    chairs = _of(scene, "chair")
    door = _landmark(scene, "door")
    by_door = sorted(chairs, key=lambda o: _dist(o, door))
    assert set(_ground(scene, "i04").object_ids) == {o.id for o in by_door[:2]}
    racks = [(r.pose.x, r.pose.y) for r in _of(scene, "rack")]
    closest = min(chairs, key=lambda o: _dist(o, racks))
    assert _ground(scene, "i05").object_ids == (closest.id,)
    window = _landmark(scene, "window")
    spec = _ground(scene, "i14")
    two = sorted(chairs, key=lambda o: _dist(o, window))[:2]
    assert set(spec.object_ids) == {o.id for o in two}
    assert set(spec.surface_ids) == _surfaces(two, lambda p: not p.startswith("armrest"))


def test_exclusions_are_absent(scene):
    spec = _ground(scene, "i06")
    assert set(spec.surface_ids) == _surfaces(_of(scene, "table", *TRAINERS))
    assert not any(o.startswith("rack") for o in spec.object_ids)
    spec = _ground(scene, "i07")
    assert set(spec.surface_ids) == _surfaces(_of(scene, "table", "rack", *TRAINERS))
    assert spec.time_budget_s == 30 * 60
    spec = _ground(scene, "i15")
    door = _landmark(scene, "door")
    nearest = min(_of(scene, "chair"), key=lambda o: _dist(o, door))
    others = [o for o in _of(scene, "chair", "rack") if o.id != nearest.id]
    assert set(spec.surface_ids) == _surfaces(others)
    assert nearest.id not in spec.object_ids and spec.time_budget_s == 15 * 60


def test_top_shelves_and_the_farthest_table(scene):
    spec = _ground(scene, "i09")
    tops = {
        f"{r.id}/shelf_{max(int(s.id.rsplit('_', 1)[1]) for s in r.surfaces())}"
        for r in _of(scene, "rack")
    }
    window = _landmark(scene, "window")
    far = max(_of(scene, "table"), key=lambda o: _dist(o, window))
    assert set(spec.surface_ids) == tops | {f"{far.id}/top"}


def test_the_half_of_the_room_nearest_the_door(scene):
    spec = _ground(scene, "i10")
    door = _landmark(scene, "door")
    inside = set(spec.object_ids)
    d = {o.id: _dist(o, door) for o in scene.prior.objects}
    assert inside and len(inside) < len(d)
    assert max(d[i] for i in inside) < min(v for k, v in d.items() if k not in inside)
    # The nearer half of the room's area holds about half of the objects, not one or all.
    assert 0.25 <= len(inside) / len(d) <= 0.75


def test_a_distance_from_the_object_before(scene):
    spec = _ground(scene, "i11")
    door = _landmark(scene, "door")
    table = min(_of(scene, "table"), key=lambda o: _dist(o, door))
    near = {
        o.id
        for o in _of(scene, "chair")
        if math.dist((o.pose.x, o.pose.y), (table.pose.x, table.pose.y)) <= 3.0
    }
    assert set(spec.object_ids) == {table.id} | near


def test_usage_orders_and_counts(scene):
    spec = _ground(scene, "i12")
    assert set(spec.surface_ids) == _surfaces(scene.prior.objects)
    assert spec.time_budget_s == 10 * 60
    usage = {o.id: o.usage.mean_per_day for o in scene.prior.objects}
    assert sorted(spec.priority) == sorted(usage)
    assert [usage[i] for i in spec.priority] == sorted(usage.values(), reverse=True)
    spec = _ground(scene, "i13")
    trainers = {o.id: o.usage.mean_per_day for o in _of(scene, *TRAINERS)}
    assert len(spec.object_ids) == 3 and set(spec.object_ids) <= set(trainers)
    assert min(trainers[i] for i in spec.object_ids) >= max(
        v for k, v in trainers.items() if k not in spec.object_ids
    )


@pytest.mark.parametrize(
    ("content", "match"),
    [
        ("not json", "cannot read"),
        ("[]", "non-empty JSON list"),
        ('[{"id": "a"}]', "item 0"),
        ('[{"id": "a", "text": " "}]', "item 0"),
        ('[{"id": "a", "text": "x"}, {"id": "a", "text": "y"}]', "repeated ids"),
    ],
)
def test_a_bad_instruction_file_is_a_typed_error(tmp_path, content, match):
    from gat_sim.errors import InvalidArgumentError

    path = tmp_path / "set.json"
    path.write_text(content)
    with pytest.raises(InvalidArgumentError, match=match):
        load_instructions(path)
