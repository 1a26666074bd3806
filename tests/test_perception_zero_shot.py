"""Zero-shot objects: valid geometry outside the known vocabulary, placed by replacement."""

import numpy as np
import pytest

from gat_sim.catalog import Category, ZeroShotCategory
from gat_sim.catalog_zero_shot import (
    ZERO_SHOT_VARIANTS,
    make_zero_shot_geometry,
    with_zero_shot_objects,
)
from gat_sim.errors import UnknownNameError
from gat_sim.perception.naming import known_categories, name_planes
from gat_sim.perception.perceiver import PerceivedObject
from gat_sim.perception.planes import MeasuredPlane
from gat_sim.scene import sample_scene


def test_zero_shot_categories_are_not_known_to_the_planner():
    assert not {c.value for c in ZeroShotCategory} & set(known_categories())
    assert not {c.value for c in ZeroShotCategory} & {c.value for c in Category}


def test_zero_shot_geometry_has_its_surfaces_on_its_parts():
    walker = make_zero_shot_geometry("walker", "rollator")
    assert {s.part for s in walker.surfaces} == {"seat", "handle_left", "handle_right"}
    cab = make_zero_shot_geometry(ZeroShotCategory.BEDSIDE_CABINET, "drawer_door")
    top = next(s for s in cab.surfaces if s.part == "top")
    assert top.center[2] == pytest.approx(cab.height)
    with pytest.raises(UnknownNameError, match="rollator"):
        make_zero_shot_geometry("walker", "wheelchair")


def test_replacement_keeps_the_footprint_centre_inside_the_replaced_object():
    scene = sample_scene(0, n_bystanders=0)
    mixed = with_zero_shot_objects(scene)
    assert len(mixed.objects) == len(scene.objects)
    new = [o for o in mixed.objects if isinstance(o.category, ZeroShotCategory)]
    assert sorted(o.category.value for o in new) == ["bedside_cabinet", "walker"]
    gone = set(scene.object_ids) - set(mixed.object_ids)
    assert len(gone) == 2
    for o in new:
        host = next(
            h for h in scene.objects if h.id in gone and np.allclose(h.obb()[0], o.obb()[0])
        )
        assert all(
            a <= b for a, b in zip(o.geometry.bbox_half, host.geometry.bbox_half, strict=True)
        )
    mixed.compile()  # the scene still builds
    assert set(ZERO_SHOT_VARIANTS) == set(ZeroShotCategory)


def test_a_zero_shot_objects_planes_become_generic_surfaces():
    plane = MeasuredPlane(
        np.array([1, 2, 0.56]),
        np.array([0, 0, 1.0]),
        np.array([1.0, 0, 0]),
        0.2,
        0.28,
        "rect",
        500,
        0.004,
    )
    names = name_planes("walker", [plane])
    obj = PerceivedObject(3, "walker", (plane,), tuple(names), (), 4, 500)
    (surface,) = obj.surfaces()
    assert surface.id == "walker_p03/plane_0"
    assert surface.area_m2 == pytest.approx(0.4 * 0.56)
