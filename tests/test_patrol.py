"""Tests of gat_sim.patrol: waypoint sampling in the public area and geodesic paths."""

import itertools

import numpy as np
import pytest

from gat_sim.errors import InvalidArgumentError, SamplingError, UnreachableError
from gat_sim.navigation import distance_matrix, room_grid
from gat_sim.patrol import (
    geodesic_paths,
    patrol_distance_matrix,
    sample_patrol_waypoints,
    tour_length_m,
)
from gat_sim.room import default_room


@pytest.fixture(scope="module")
def room():
    return default_room()


@pytest.fixture(scope="module")
def grid(room):
    return room_grid(room)


def test_waypoints_lie_on_free_cells_of_the_public_area_and_respect_the_spacing(room, grid):
    wp = sample_patrol_waypoints(room, 125, 7, grid, min_spacing_m=0.4)
    assert wp.shape == (125, 2)
    assert all(grid.is_free(p) for p in wp)
    assert all(any(r.contains(x, y) for r in room.patrol_area) for x, y in wp)
    assert not any(room.training_room.contains(x, y) for x, y in wp)
    d = np.linalg.norm(wp[:, None] - wp[None], axis=-1) + np.eye(125) * 1e9
    assert d.min() >= 0.4


def test_waypoints_cover_both_the_corridor_and_the_lounge(room, grid):
    wp = sample_patrol_waypoints(room, 51, 0, grid)
    assert any(room.corridor.contains(x, y) for x, y in wp)
    assert any(room.lounge.contains(x, y) for x, y in wp)


def test_the_same_seed_gives_the_same_waypoints_and_another_seed_others(room, grid):
    a = sample_patrol_waypoints(room, 20, 3, grid)
    b = sample_patrol_waypoints(room, 20, np.random.default_rng(3), grid)
    c = sample_patrol_waypoints(room, 20, 4, grid)
    np.testing.assert_array_equal(a, b)
    assert not np.allclose(a, c)


def test_waypoints_avoid_the_lounge_furniture(room, grid):
    wp = sample_patrol_waypoints(room, 125, 5, grid)
    for f in room.furniture:
        fp = f.footprint()
        assert not any(fp.contains(x, y, margin=0.3) for x, y in wp)


def test_impossible_spacing_raises_sampling_error_after_capped_attempts(room, grid):
    with pytest.raises(SamplingError, match="placed only"):
        sample_patrol_waypoints(room, 125, 0, grid, min_spacing_m=2.0, max_attempts=2000)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"n": 0}, "n must be"),
        ({"n": 5, "min_spacing_m": -1.0}, "min_spacing_m"),
        ({"n": 5, "max_attempts": 2}, "max_attempts"),
    ],
)
def test_bad_arguments_are_refused_with_the_bad_value_named(room, grid, kwargs, match):
    n = kwargs.pop("n")
    with pytest.raises(InvalidArgumentError, match=match):
        sample_patrol_waypoints(room, n, 0, grid, **kwargs)


def test_geodesic_paths_agree_with_the_navigation_distance_matrix(room, grid):
    wp = sample_patrol_waypoints(room, 12, 1, grid)
    gp = geodesic_paths(grid, wp)
    nav = distance_matrix(grid, list(wp), method="smoothed")
    np.testing.assert_allclose(gp.matrix_m, nav, rtol=0, atol=1e-9)
    np.testing.assert_allclose(patrol_distance_matrix(wp, grid), nav, atol=1e-9)
    assert np.array_equal(gp.matrix_m, gp.matrix_m.T)
    assert np.all(np.diag(gp.matrix_m) == 0)


def test_paths_start_and_end_at_their_waypoints_and_stay_free(room, grid):
    wp = sample_patrol_waypoints(room, 10, 2, grid)
    gp = geodesic_paths(grid, wp)
    for i, j in [(0, 5), (5, 0), (3, 9), (9, 3)]:
        p = gp.path(i, j)
        np.testing.assert_array_equal(p[0], wp[i])
        np.testing.assert_array_equal(p[-1], wp[j])
        length = float(np.sum(np.linalg.norm(np.diff(p, axis=0), axis=1)))
        assert length == pytest.approx(gp.matrix_m[i, j], abs=1e-12)
        assert length >= np.linalg.norm(wp[i] - wp[j]) - 1e-12
        assert all(grid.line_of_sight(a, b) for a, b in itertools.pairwise(p))
    np.testing.assert_array_equal(gp.path(4, 4), wp[4:5])


def test_a_path_from_the_corridor_to_the_lounge_goes_through_the_opening(room, grid):
    wp = np.array([[2.0, 9.3], [12.0, 3.5]])  # corridor west end, lounge
    gp = geodesic_paths(grid, wp)
    opening = next(o for o in room.openings if o.name == "lounge_opening").rect
    p = gp.path(0, 1)
    # The shortest path crosses y = 8.0..8.15 (the middle wall) only inside the opening.
    assert gp.matrix_m[0, 1] > np.linalg.norm(wp[1] - wp[0])
    y_wall = 8.075
    for a, b in itertools.pairwise(p):
        if (a[1] - y_wall) * (b[1] - y_wall) < 0:
            x = a[0] + (b[0] - a[0]) * (y_wall - a[1]) / (b[1] - a[1])
            assert opening.xmin <= x <= opening.xmax


def test_a_blocked_waypoint_is_reported_unreachable(grid):
    with pytest.raises(UnreachableError, match="waypoint 1"):
        geodesic_paths(grid, np.array([[2.0, 9.3], [10.07, 4.0]]))  # inside the room/lounge wall


def test_tour_length_sums_the_legs_and_closes_the_loop():
    m = np.array([[0, 1, 4], [1, 0, 2], [4, 2, 0]], dtype=float)
    assert tour_length_m(m, [0, 1, 2]) == 7.0
    assert tour_length_m(m, [0, 1, 2], closed=False) == 3.0
    with pytest.raises(InvalidArgumentError):
        tour_length_m(m, [0, 3])
