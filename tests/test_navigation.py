"""Tests of gat_sim.navigation (grid, A*, smoothing, distance matrix) and gat_sim.approach."""

import itertools
import math

import numpy as np
import pytest

from gat_sim.approach import approach_pose
from gat_sim.errors import InvalidArgumentError, UnreachableError
from gat_sim.footprints import Footprint
from gat_sim.navigation import OccupancyGrid, distance_matrix, plan_path, room_grid
from gat_sim.robot import LIMITS
from gat_sim.scene import sample_scene
from gat_sim.surfaces import SemanticSurface

BOUNDS = (0.0, 0.0, 6.0, 4.0)
R = 0.3


def random_room(seed: int, n: int = 8) -> OccupancyGrid:
    rng = np.random.default_rng(seed)
    fps = []
    for k in range(n):
        c = (float(rng.uniform(0.5, 5.5)), float(rng.uniform(0.5, 3.5)))
        if k % 2:
            fps.append(
                Footprint.rect(c, (float(rng.uniform(0.1, 0.5)), 0.2), float(rng.uniform(-3, 3)))
            )
        else:
            fps.append(Footprint.circle(c, float(rng.uniform(0.1, 0.3))))
    return OccupancyGrid.from_footprints(fps, BOUNDS, R, resolution_m=0.05)


def path_is_collision_free(grid: OccupancyGrid, pts: np.ndarray) -> bool:
    return all(grid.line_of_sight(a, b) for a, b in itertools.pairwise(pts))


def test_clearance_is_the_exact_distance_to_a_rotated_rectangle():
    fp = Footprint.rect((3.0, 2.0), (0.5, 0.2), yaw=math.pi / 2)
    grid = OccupancyGrid.from_footprints([fp], BOUNDS, R, resolution_m=0.1)
    # (3.0, 2.95) is 0.45 m above the center along world y, the rectangle's long axis: inside.
    assert fp.signed_distance(np.array([3.0, 2.45])) == pytest.approx(-0.05)
    assert fp.signed_distance(np.array([3.5, 2.0])) == pytest.approx(0.3)
    # Cell center (3.55, 2.05): 0.35 m right of the 0.2 m half width.
    assert grid.clearance_m[grid.cell_of((3.55, 2.05))] == pytest.approx(0.35)


def test_a_grid_built_again_with_one_footprint_moved_is_the_grid_built_from_scratch():
    """Grid builds keep each footprint's cells near it (occupancy._footprint_near): a second
    build with one obstacle moved gives, cell for cell, what an empty memo gives."""
    from gat_sim import occupancy

    fps = [Footprint.circle((1.0 + 0.8 * k, 2.0), 0.2) for k in range(6)]
    OccupancyGrid.from_footprints(fps, BOUNDS, R)  # fills the memo
    moved = [*fps[:3], Footprint.rect((3.4, 1.1), (0.4, 0.2), 0.5), *fps[4:]]
    again = OccupancyGrid.from_footprints(moved, BOUNDS, R)
    assert occupancy._footprint_near.cache_info().hits >= 5
    occupancy._footprint_near.cache_clear()
    fresh = OccupancyGrid.from_footprints(moved, BOUNDS, R)
    assert np.array_equal(again.clearance_m, fresh.clearance_m)
    assert not np.array_equal(
        again.clearance_m, OccupancyGrid.from_footprints(fps, BOUNDS, R).clearance_m
    )
    fp = fps[0]
    kept = occupancy._footprint_near(fp.kind, fp.center_xy, fp.half_xy, fp.yaw, BOUNDS, 0.05)
    assert kept is not None and not kept[4].flags.writeable


def test_cells_within_robot_radius_of_an_obstacle_or_wall_are_not_free():
    grid = OccupancyGrid.from_footprints([Footprint.circle((3.0, 2.0), 0.2)], BOUNDS, R)
    assert not grid.is_free((3.0, 2.0 + 0.2 + R - 0.01))
    assert grid.is_free((3.0, 2.0 + 0.2 + R + 0.1))
    assert not grid.is_free((0.2, 2.0))  # 0.2 m from the wall < robot radius
    assert grid.is_free((0.4, 2.0))


def test_lidar_points_mark_their_cells_and_inflate_around_them():
    grid = OccupancyGrid.from_footprints([], BOUNDS, R)
    assert grid.is_free((3.0, 2.0))
    pts = np.array([[3.0, 2.0, 0.5], [3.0, 2.0, 0.01], [np.nan, 0, 0]])  # floor hit, no-hit ignored
    assert grid.add_points(pts) == 1
    assert not grid.is_free((3.0, 2.0)) and not grid.is_free((3.25, 2.0))
    assert grid.is_free((3.5, 2.0))
    only_lidar = OccupancyGrid.from_points(pts, BOUNDS, R)
    assert np.array_equal(only_lidar.free, grid.free)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_a_path_exists_between_free_cells_iff_they_are_connected(seed):
    grid = random_room(seed)
    rng = np.random.default_rng(100 + seed)
    free = np.argwhere(grid.free)
    labels = grid.labels()
    for _ in range(15):
        a, b = (free[i] for i in rng.integers(len(free), size=2))
        start, goal = grid.center_of(tuple(a)), grid.center_of(tuple(b))
        if labels[tuple(a)] == labels[tuple(b)]:
            path = plan_path(grid, (*start, 0.0), (*goal, 1.0))
            assert np.allclose(path.waypoints[0], start) and np.allclose(path.waypoints[-1], goal)
            assert path_is_collision_free(grid, path.waypoints)
            assert path.length_m >= np.linalg.norm(goal - start) - 1e-9
        else:
            with pytest.raises(UnreachableError):
                plan_path(grid, start, goal)


def test_an_enclosed_goal_is_reported_unreachable_by_name():
    walls = [
        Footprint.rect((4.5, 2.0), (0.05, 1.0)),
        Footprint.rect((5.5, 2.0), (0.05, 1.0)),
        Footprint.rect((5.0, 1.0), (0.55, 0.05)),
        Footprint.rect((5.0, 3.0), (0.55, 0.05)),
    ]
    grid = OccupancyGrid.from_footprints(walls, (0, 0, 7, 4), 0.2)
    assert grid.is_free((5.0, 2.0))
    with pytest.raises(UnreachableError, match="chair_03"):
        plan_path(grid, (1.0, 2.0, 0.0), (5.0, 2.0, 0.0), goal_name="chair_03")
    with pytest.raises(UnreachableError, match="clearance"):
        plan_path(grid, (1.0, 2.0), (4.5, 2.0))


def test_smoothing_gives_a_straight_line_in_an_empty_room():
    grid = OccupancyGrid.from_footprints([], BOUNDS, R)
    path = plan_path(grid, (0.5, 0.5), (5.3, 3.1))
    assert len(path.waypoints) == 2
    assert path.length_m == pytest.approx(math.hypot(4.8, 2.6))


def test_a_wall_with_a_gap_is_passed_through_the_gap():
    wall = [Footprint.rect((3.0, 1.2), (0.1, 1.2)), Footprint.rect((3.0, 3.7), (0.1, 0.3))]
    grid = OccupancyGrid.from_footprints(wall, BOUNDS, 0.2)
    path = plan_path(grid, (1.0, 1.0), (5.0, 1.0))
    crossing = [p for p in path.waypoints if 2.7 < p[0] < 3.3]
    assert all(2.4 < p[1] < 3.4 for p in crossing)
    assert path_is_collision_free(grid, path.waypoints)


def test_distance_matrix_is_symmetric_and_bounded_by_the_grid_length():
    grid = random_room(3)
    free = np.argwhere(grid.free)
    rng = np.random.default_rng(5)
    poses = [grid.center_of(tuple(free[i])) for i in rng.integers(len(free), size=6)]
    smooth = distance_matrix(grid, poses)
    coarse = distance_matrix(grid, poses, method="grid")
    assert np.allclose(smooth, smooth.T) and np.all(np.diag(smooth) == 0)
    finite = np.isfinite(coarse)
    assert np.array_equal(finite, np.isfinite(smooth))
    assert np.all(smooth[finite] <= coarse[finite] + 1e-9)
    straight = np.linalg.norm(np.asarray(poses)[:, None] - np.asarray(poses)[None], axis=2)
    assert np.all(smooth[finite] >= straight[finite] - 1e-9)
    i, j = np.argwhere(finite & (straight > 0))[0]
    assert smooth[i, j] == pytest.approx(plan_path(grid, poses[i], poses[j]).length_m, rel=1e-9)


def test_distance_matrix_rejects_unknown_methods_and_names_blocked_poses():
    grid = random_room(0)
    with pytest.raises(InvalidArgumentError, match="method"):
        distance_matrix(grid, [(1, 1)], method="euclid")  # type: ignore[arg-type]
    with pytest.raises(UnreachableError, match="rack_01"):
        distance_matrix(grid, [(0.0 + 0.01, 0.01)], names=["rack_01"])


def surface(center, normal, u_axis):
    return SemanticSurface(
        "chair_01/back", "back", np.array(center), np.array(normal), np.array(u_axis), 0.2, 0.2
    )


def test_approach_pose_stands_in_front_of_a_vertical_surface_facing_it():
    chair = Footprint.rect((3.0, 2.0), (0.25, 0.25))
    grid = OccupancyGrid.from_footprints([chair], BOUNDS, R)
    back = surface([3.0, 1.75, 0.7], [0.0, -1.0, 0.0], [1.0, 0.0, 0.0])
    x, y, yaw = approach_pose(grid, back, 0.3, reach_m=0.4)
    assert (x, y) == pytest.approx((3.0, 1.75 - 0.7))
    assert yaw == pytest.approx(math.pi / 2)
    assert grid.is_free((x, y))


def test_approach_pose_turns_aside_when_the_front_is_blocked_and_fails_clearly():
    chair = Footprint.rect((3.0, 2.0), (0.25, 0.25))
    blocker = Footprint.rect((3.0, 1.0), (0.3, 0.2))
    grid = OccupancyGrid.from_footprints([chair, blocker], BOUNDS, R)
    back = surface([3.0, 1.75, 0.7], [0.0, -1.0, 0.0], [1.0, 0.0, 0.0])
    x, y, _ = approach_pose(grid, back, 0.3, reach_m=0.4)
    assert grid.is_free((x, y))
    direction = np.array([x - 3.0, y - 1.75])
    assert np.degrees(np.arccos(-direction[1] / np.linalg.norm(direction))) <= 60 + 1e-6
    boxed = OccupancyGrid.from_footprints(
        [chair, Footprint.rect((3.0, 0.8), (2.0, 0.6))], BOUNDS, R
    )
    with pytest.raises(UnreachableError, match="chair_01/back"):
        approach_pose(boxed, back, 0.3, reach_m=0.4)


def test_approach_pose_of_a_horizontal_surface_prefers_the_given_side():
    table = Footprint.rect((3.0, 2.0), (0.4, 0.4))
    grid = OccupancyGrid.from_footprints([table], BOUNDS, R)
    top = SemanticSurface(
        "table_01/top",
        "top",
        np.array([3.0, 2.0, 0.75]),
        np.array([0, 0, 1.0]),
        np.array([1.0, 0, 0]),
        0.4,
        0.4,
    )
    x, y, _ = approach_pose(grid, top, 0.3, reach_m=0.8, prefer_xy=(3.0, 0.0))
    assert x == pytest.approx(3.0) and y < 2.0


def test_on_a_sampled_scene_a_path_exists_between_free_cells_or_the_planner_says_none():
    scene = sample_scene(7, n_objects=12)
    b = scene.room.bounds
    grid = OccupancyGrid.from_footprints(
        scene.footprints(),
        (b.xmin, b.ymin, b.xmax, b.ymax),
        LIMITS.footprint_radius_m,
    )
    rng = np.random.default_rng(7)
    free = np.argwhere(grid.free)
    labels = grid.labels()
    outcomes = set()
    for _ in range(12):
        a, b_ = (tuple(free[i]) for i in rng.integers(len(free), size=2))
        start, goal = grid.center_of(a), grid.center_of(b_)
        try:
            path = plan_path(grid, start, goal)
        except UnreachableError:
            assert labels[a] != labels[b_]
            outcomes.add("none")
            continue
        assert labels[a] == labels[b_]
        assert path_is_collision_free(grid, path.waypoints)
        # Never through an obstacle footprint: every waypoint keeps the robot's radius.
        assert np.all(grid.clearance_at(path.waypoints) > LIMITS.footprint_radius_m)
        outcomes.add("path")
    assert "path" in outcomes


def test_a_path_from_the_inflation_band_starts_with_the_move_out_of_it():
    from gat_sim.navigation import starting_at

    path = np.array([[1.02, 2.0], [3.0, 2.0]])  # snapped 2 cm off the true start
    np.testing.assert_array_equal(
        starting_at(np.array([1.0, 2.0, 0.5]), path), [[1.0, 2.0], [1.02, 2.0], [3.0, 2.0]]
    )
    np.testing.assert_array_equal(starting_at(np.array([1.02, 2.0]), path), path)


def test_room_grid_gives_each_caller_a_grid_of_its_own_equal_to_a_fresh_build():
    scene = sample_scene(seed=3)
    fps = scene.footprints()
    first = room_grid(scene.room, fps)
    again = room_grid(scene.room, fps)  # from the grids made before
    assert again is not first and again.clearance_m is not first.clearance_m
    bounds = scene.room.bounds
    fresh = OccupancyGrid.from_footprints(
        fps, (bounds.xmin, bounds.ymin, bounds.xmax, bounds.ymax), LIMITS.footprint_radius_m
    )
    assert np.array_equal(again.clearance_m, fresh.clearance_m)
    assert np.array_equal(again.origin_xy, fresh.origin_xy)
    # Points added to one grid are not in the next caller's.
    start = scene.robot_start
    assert first.add_points(np.array([[start.x, start.y, 1.0]])) == 1
    assert np.array_equal(room_grid(scene.room, fps).clearance_m, fresh.clearance_m)
    assert not np.array_equal(first.clearance_m, fresh.clearance_m)
