import mujoco
import numpy as np
import pytest

from gat_sim.room import DOOR_H, SILL_H, WALL_T, default_room


@pytest.fixture(scope="module")
def room():
    return default_room()


def test_the_training_room_is_10_by_8_m_with_a_2_4_m_corridor_and_a_lounge(room):
    assert (room.training_room.width, room.training_room.depth) == (10.0, 8.0)
    assert room.corridor.depth == pytest.approx(2.4)
    assert room.lounge.area_m2 == pytest.approx(48.0)
    assert room.patrol_area == (room.corridor, room.lounge)


def test_the_door_and_the_lounge_opening_are_walkable_gaps_in_the_walls(room):
    walls = room.footprints()
    for name in ("door_0", "lounge_opening"):
        gap = next(o for o in room.openings if o.name == name)
        x, y = gap.rect.center
        assert room.is_walkable(x, y)
        low_walls = [f for f in walls if f.z_min < DOOR_H - 0.01 and f.source == "wall"]
        assert not any(f.contains(x, y) for f in low_walls), name


def test_walls_separate_the_rooms_everywhere_else(room):
    # The wall between training room and lounge, at mid height, is neither walkable nor free.
    x, y = 10.0 + WALL_T / 2, 4.0
    assert not room.is_walkable(x, y)
    assert any(f.contains(x, y) for f in room.footprints())


def test_a_wall_stands_between_two_rooms_but_not_across_a_door_or_within_one(room):
    assert room.wall_between((9.0, 3.6), (10.8, 3.6))  # training room -> lounge, through the wall
    assert room.wall_between((10.8, 3.6), (9.0, 3.6))
    assert not room.wall_between((2.0, 2.0), (9.5, 7.5))  # across the training room
    door = next(o for o in room.openings if o.name == "door_0").rect.center
    assert not room.wall_between((door[0], 7.0), (door[0], 9.5))  # through the door
    assert room.wall_between((door[0] + 1.5, 7.0), (door[0] + 1.5, 9.5))  # beside it
    assert room.wall_between((door[0], 7.0), (door[0], 9.5), height_m=2.5)  # the lintel
    # A point-like segment inside a wall is across it; the sampling cannot step over a wall.
    assert room.wall_between((10.07, 4.0), (10.07, 4.0))
    assert room.wall_between((9.9, 1.0), (10.25, 1.3), step_m=0.14)


def test_windows_leave_wall_below_the_sill_so_the_floor_plan_stays_closed(room):
    windows = [o for o in room.openings if o.kind == "window"]
    assert len(windows) == 5
    for w in windows:
        x, y = w.rect.center
        below = [f for f in room.footprints() if f.contains(x, y)]
        assert below and min(f.z_min for f in below) == 0.0
        assert max(f.z_max for f in below if f.z_min == 0.0) == pytest.approx(SILL_H)


def test_the_room_alone_compiles_with_named_static_geoms(room):
    spec = mujoco.MjSpec()
    room.add_to_spec(spec)
    model = spec.compile()
    names = [model.geom(i).name for i in range(model.ngeom)]
    assert all(names) and "floor" in names and "door_leaf" in names
    glass = [n for n in names if n.endswith("/glass")]
    assert len(glass) == 5
    assert np.all(model.geom_contype[[model.geom(n).id for n in glass]] == 0)


def test_the_lounge_furniture_is_an_obstacle_inside_the_lounge(room):
    assert len(room.furniture) == 4
    for piece in room.furniture:
        x, y, _ = piece.center
        assert room.lounge.contains(x, y)
        assert any(f.name == piece.name and f.source == "furniture" for f in room.footprints())
    assert {f.source for f in room.fixed_obstacles()} == {"door", "furniture"}
