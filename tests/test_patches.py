import math

import numpy as np
import pytest

from gat_sim.errors import InvalidArgumentError, UnknownNameError
from gat_sim.patches import SurfacePatches, grid_surface
from gat_sim.surfaces import SemanticSurface


def table_top(half_u=0.3, half_v=0.2):
    return SemanticSurface(
        "table_01/top", "top", [1, 2, 0.75], [0, 0, 1], [1, 0, 0], half_u, half_v
    )


def stool_seat(radius=0.17):
    n = np.array([0.0, 0.6, 0.8])
    return SemanticSurface(
        "stool_02/seat", "seat", [0, 0, 0.45], n, [1, 0, 0], radius, radius, "disk"
    )


def test_a_rectangle_becomes_a_grid_of_5_cm_cells_whose_areas_sum_to_its_area():
    centers, normals, areas = grid_surface(table_top())
    assert len(centers) == 12 * 8
    assert areas.sum() == pytest.approx(0.6 * 0.4, rel=1e-12)
    np.testing.assert_allclose(areas, 0.0025)
    np.testing.assert_allclose(normals, np.tile([0, 0, 1.0], (96, 1)))
    assert centers[:, 0].min() == pytest.approx(1 - 0.3 + 0.025)
    assert centers[:, 1].max() == pytest.approx(2 + 0.2 - 0.025)
    np.testing.assert_allclose(centers[:, 2], 0.75)


def test_the_spacing_is_configurable_and_a_small_surface_gets_one_patch():
    assert len(grid_surface(table_top(), spacing_m=0.1)[0]) == 6 * 4
    centers, _, areas = grid_surface(table_top(0.01, 0.01))
    assert len(centers) == 1
    assert areas[0] == pytest.approx(4e-4)


def test_a_disk_becomes_rings_whose_areas_sum_to_its_area_and_lie_in_its_plane():
    seat = stool_seat()
    centers, normals, areas = grid_surface(seat)
    assert areas.sum() == pytest.approx(math.pi * 0.17**2, rel=1e-12)
    offsets = centers - seat.center
    np.testing.assert_allclose(offsets @ seat.normal, 0.0, atol=1e-12)
    assert np.linalg.norm(offsets, axis=1).max() < 0.17
    # Cells are about the spacing in size.
    assert 0.5 * 0.05**2 < np.median(areas) < 2 * 0.05**2
    np.testing.assert_allclose(normals, np.tile(seat.normal, (len(centers), 1)))


def test_patches_of_several_surfaces_keep_track_of_their_surface():
    patches = SurfacePatches.from_surfaces([table_top(), stool_seat()])
    assert patches.surface_ids == ("table_01/top", "stool_02/seat")
    assert patches.mask("table_01/top").sum() == 96
    np.testing.assert_allclose(patches.surface_areas_m2, [0.24, math.pi * 0.17**2])
    flags = patches.mask("table_01/top")
    np.testing.assert_allclose(patches.area_fraction(flags), [1.0, 0.0])
    with pytest.raises(UnknownNameError, match="valid: table_01/top, stool_02/seat"):
        patches.index_of("chair_01/seat")


def test_bad_patch_input_is_refused():
    with pytest.raises(InvalidArgumentError, match="spacing_m"):
        grid_surface(table_top(), spacing_m=0.0)
    with pytest.raises(InvalidArgumentError, match="duplicate surface ids"):
        SurfacePatches.from_surfaces([table_top(), table_top()])
