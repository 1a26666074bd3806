import math

import numpy as np
import pytest

from gat_sim.dose import LampModel, analytic_dwell, dwell_time_s, viewpoints_over_surface
from gat_sim.dwell import optimal_dwells, total_dwell_bound_s
from gat_sim.errors import InvalidArgumentError
from gat_sim.surfaces import SemanticSurface

TINY = SemanticSurface("cup_01/lid", "lid", [0, 0, 1], [0, 0, 1], [1, 0, 0], 0.01, 0.01)
TOP = SemanticSurface("table_01/top", "top", [2, 1, 0.75], [0, -1, 0], [1, 0, 0], 0.3, 0.2)


def test_the_dwell_of_a_small_patch_on_axis_is_target_over_rated_irradiance():
    # One patch on the axis at the reference distance: t = Φ / 11.2.
    assert dwell_time_s(TINY, 25.0, standoff_m=0.10) == pytest.approx(25.0 / 11.2, rel=1e-9)
    # Three times further: nine times longer.
    assert dwell_time_s(TINY, 25.0, standoff_m=0.30) == pytest.approx(9 * 25.0 / 11.2, rel=1e-9)


def test_the_limiting_patch_of_a_large_surface_is_a_corner():
    plan = analytic_dwell(TOP, 25.0, standoff_m=0.3)
    k = int(np.argmin(plan.patch_irradiance_mw_per_cm2))
    assert plan.effective_irradiance_mw_per_cm2 == plan.patch_irradiance_mw_per_cm2[k]
    # Corner patch centre at (±0.275, ±0.175) in the plane: E = E_ref·d_ref²·cos²θ / r²
    # (Lambertian beam and Lambert's cosine, cos θ = 0.3 / r).
    r2 = 0.275**2 + 0.175**2 + 0.3**2
    expected = 11.2 * 0.01 * (0.3**2 / r2) / r2
    assert plan.effective_irradiance_mw_per_cm2 == pytest.approx(expected, rel=1e-9)
    assert plan.dwell_s == pytest.approx(25.0 / expected, rel=1e-9)
    np.testing.assert_allclose(plan.lamp_positions_m[0], [2, 0.7, 0.75])
    np.testing.assert_allclose(plan.lamp_axes[0], [0, 1, 0])


def test_a_smaller_area_fraction_needs_a_shorter_dwell():
    full = analytic_dwell(TOP, 25.0, standoff_m=0.3)
    most = analytic_dwell(TOP, 25.0, standoff_m=0.3, area_fraction=0.5)
    assert most.dwell_s < full.dwell_s
    lit = most.patch_irradiance_mw_per_cm2 * most.dwell_s >= 25.0 * (1 - 1e-9)
    assert most.patch_areas_m2[lit].sum() >= 0.5 * 0.24 - 1e-12


def test_several_viewpoints_add_up_and_cut_the_dwell_of_each():
    views = viewpoints_over_surface(TOP, 0.3, 2, 2)
    assert len(views) == 4
    plan = analytic_dwell(TOP, 25.0, viewpoints=views)
    single = analytic_dwell(TOP, 25.0, standoff_m=0.3)
    assert plan.dwell_s < single.dwell_s
    assert plan.total_s == pytest.approx(4 * plan.dwell_s)
    # Sum of the four viewpoints, patch by patch.
    lamp = LampModel()
    from gat_sim.patches import grid_surface

    c, n, _ = grid_surface(TOP)
    total = sum(lamp.irradiance_mw_per_cm2(p, a, c, n) for p, a in views)
    np.testing.assert_allclose(plan.patch_irradiance_mw_per_cm2, total, rtol=1e-12)


def test_a_lamp_behind_the_surface_can_never_disinfect_it():
    plan = analytic_dwell(TOP, 25.0, viewpoints=[([2, 1.5, 0.75], [0, -1, 0])])
    assert math.isinf(plan.dwell_s)


def test_bad_dwell_arguments_are_refused():
    with pytest.raises(InvalidArgumentError, match="exactly one"):
        analytic_dwell(TOP, 25.0)
    with pytest.raises(InvalidArgumentError, match="standoff_m"):
        analytic_dwell(TOP, 25.0, standoff_m=-0.1)
    with pytest.raises(InvalidArgumentError, match="target_mj_per_cm2"):
        analytic_dwell(TOP, 0.0, standoff_m=0.3)


def test_a_tilted_viewpoint_aims_at_the_cell_obliquely_and_pays_lamberts_cosine():
    tilt = math.radians(50.0)
    ((pos, axis),) = viewpoints_over_surface(TINY, 0.1, 1, 1, tilt_rad=tilt, tilt_toward=[1, 0, 0])
    np.testing.assert_allclose(pos, [0.1 * math.sin(tilt), 0.0, 1.0 + 0.1 * math.cos(tilt)])
    np.testing.assert_allclose(axis, [-math.sin(tilt), 0.0, -math.cos(tilt)])
    # On the axis (beam profile 1) at the reference distance, incidence 50°: E = 11.2·cos 50°.
    plan = analytic_dwell(TINY, 25.0, viewpoints=[(pos, axis)])
    assert plan.dwell_s == pytest.approx(25.0 / (11.2 * math.cos(tilt)), rel=1e-9)
    # A direction out of the plane is projected onto it; one along the normal has no direction.
    ((pos2, _),) = viewpoints_over_surface(TINY, 0.1, 1, 1, tilt_rad=tilt, tilt_toward=[1, 0, 5])
    np.testing.assert_allclose(pos2, pos)
    with pytest.raises(InvalidArgumentError, match="tilt_toward"):
        viewpoints_over_surface(TINY, 0.1, 1, 1, tilt_rad=tilt, tilt_toward=[0, 0, 1])
    with pytest.raises(InvalidArgumentError, match="tilt_rad"):
        viewpoints_over_surface(TINY, 0.1, 1, 1, tilt_rad=math.pi / 2, tilt_toward=[1, 0, 0])


TABLE = SemanticSurface("table_00/top", "top", [0, 0, 0.75], [0, 0, 1], [1, 0, 0], 0.6, 0.4)


def test_optimal_dwells_dose_every_patch_in_far_less_time_than_one_dwell_for_all():
    vps = viewpoints_over_surface(TABLE, 0.2, 3, 3)
    memo: dict = {}
    uniform = analytic_dwell(TABLE, 25.0, viewpoints=vps, memo=memo)
    best = optimal_dwells(TABLE, 25.0, vps, memo=memo)
    assert best.total_s == pytest.approx(best.dwells_s.sum())
    assert best.total_s < 0.75 * uniform.total_s  # 183 s against 266 s
    assert np.all(best.dwells_s >= 0)
    # Every patch reaches Φ_target, the least-dosed one exactly: no dwell is longer than needed.
    assert best.patch_dose_mj_per_cm2.min() == pytest.approx(25.0, rel=1e-9)
    # The corners of the grid, which alone light the surface's corners, hold the longest.
    grid = best.dwells_s.reshape(3, 3)
    assert grid[0, 0] == pytest.approx(grid.max()) and grid[1, 1] == pytest.approx(grid.min())
    assert total_dwell_bound_s(TABLE, uniform, memo) <= best.total_s * (1 + 1e-9)


@pytest.mark.parametrize("grid", [(1, 1), (1, 2), (2, 2), (2, 1)])
def test_up_to_two_viewpoints_along_each_axis_the_uniform_dwell_is_optimal(grid):
    vps = viewpoints_over_surface(TABLE, 0.3, *grid)
    memo: dict = {}
    uniform = analytic_dwell(TABLE, 25.0, viewpoints=vps, memo=memo)
    # The bound proves it, so nothing is solved and the dwells are the uniform ones.
    assert total_dwell_bound_s(TABLE, uniform, memo) == pytest.approx(uniform.total_s, rel=1e-9)
    best = optimal_dwells(TABLE, 25.0, vps, memo=memo)
    np.testing.assert_allclose(best.dwells_s, uniform.dwell_s, rtol=1e-12)


def test_optimal_dwells_of_an_unlit_surface_are_infinite():
    vps = [(np.array([0, 0, 0.5]), np.array([0, 0, 1.0]))]  # above the table, looking up
    assert np.all(np.isinf(optimal_dwells(TABLE, 25.0, vps).dwells_s))
