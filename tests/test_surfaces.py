import numpy as np
import pytest

from gat_sim.errors import InvalidArgumentError
from gat_sim.surfaces import SemanticSurface
from gat_sim.tasks import object_of


def seat(**kw):
    args = dict(
        id="chair_03/seat",
        part="seat",
        center=np.array([1.0, 2.0, 0.45]),
        normal=np.array([0.0, 0.0, 1.0]),
        u_axis=np.array([1.0, 0.0, 0.0]),
        half_u=0.2,
        half_v=0.25,
    )
    args.update(kw)
    return SemanticSurface(**args)


def test_the_object_id_is_the_part_of_the_surface_id_before_the_first_slash():
    assert object_of("chair_03/back") == "chair_03"
    assert object_of("rack_01/shelf_2/front") == "rack_01"
    assert seat().object_id == "chair_03"


def test_a_rectangles_area_is_four_half_extents_and_v_is_normal_cross_u():
    s = seat()
    assert s.area_m2 == pytest.approx(0.2)
    np.testing.assert_allclose(s.v_axis, [0.0, 1.0, 0.0])


def test_bad_geometry_is_rejected_naming_the_surface_and_the_value():
    with pytest.raises(InvalidArgumentError, match=r"chair_03/seat: normal .*2\."):
        seat(normal=np.array([0.0, 0.0, 2.0]))
    with pytest.raises(InvalidArgumentError, match=r"half extents .*-0\.1"):
        seat(half_u=-0.1)
    with pytest.raises(InvalidArgumentError, match=r"'rect' or 'disk'.*'oval'"):
        seat(shape="oval")
