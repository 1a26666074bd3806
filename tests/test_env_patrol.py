"""Tests of gat_sim/Patrol-v0."""

import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import envs  # noqa: F401  (registers the ids)
from envs.patrol import PatrolEnv
from gat_sim.errors import InvalidArgumentError
from gat_sim.patrol import DEFAULT_MIN_SPACING_M, max_patrol_waypoints, tour_length_m

N = 8


def make(**kwargs):
    return gym.make("gat_sim/Patrol-v0", n_waypoints=N, **kwargs)


def test_check_env_passes_without_any_warning():
    env = make(render_mode="rgb_array")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env.unwrapped)
    env.close()
    assert [str(w.message) for w in caught] == []


@pytest.mark.slow
def test_check_env_passes_without_any_warning_with_default_arguments():
    env = gym.make("gat_sim/Patrol-v0", render_mode="rgb_array")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env.unwrapped)
    env.close()
    assert [str(w.message) for w in caught] == []


@pytest.mark.slow
def test_make_with_default_arguments_works_headless():
    env = gym.make("gat_sim/Patrol-v0")
    obs, info = env.reset(seed=0)
    assert env.unwrapped.n_waypoints == 51
    assert obs["waypoints_m"].shape == (51, 2)
    assert info["distance_matrix_m"].shape == (51, 51)
    env.close()


def test_a_closed_tour_terminates_and_its_length_is_the_tour_on_the_distance_matrix():
    env = make()
    _, info = env.reset(seed=5)
    matrix = info["distance_matrix_m"]
    order = [0, 3, 1, 7, 2, 6, 4, 5]
    total = 0.0
    for k, a in enumerate([*order[1:], 0]):
        _obs, reward, terminated, truncated, info = env.step(a)
        assert reward == sum(info["reward_terms"].values())
        total += reward
        assert terminated == (k == len(order) - 1)
        assert not truncated
    assert -total == pytest.approx(tour_length_m(matrix, order), abs=1e-9)
    m = info["metrics"]
    assert m["path_length_m"] == pytest.approx(-total)
    assert m["order"] == [*order, 0]
    assert m["complete"] and m["revisits"] == 0
    # Driving at most 0.8 m/s, the drive takes at least length / v_max.
    assert m["sim_time_s"] >= m["path_length_m"] / 0.8
    env.close()


def test_an_open_tour_terminates_at_the_last_new_waypoint():
    env = make(return_to_start=False)
    env.reset(seed=1)
    for a in range(1, N):
        _, _, terminated, _, _ = env.step(a)
    assert terminated
    env.close()


def test_observation_tracks_position_visits_and_distances():
    env = make()
    obs, _ = env.reset(seed=2)
    assert obs["current"] == 0 and obs["visited"].tolist() == [1] + [0] * (N - 1)
    obs, _, _, _, _info = env.step(4)
    assert obs["current"] == 4 and obs["visited"][4] == 1
    np.testing.assert_allclose(obs["position_m"], obs["waypoints_m"][4])
    np.testing.assert_allclose(
        obs["distances_m"], env.unwrapped.geodesic.matrix_m[4].astype(np.float32)
    )
    assert obs["distances_m"][4] == 0
    q = env.unwrapped.data.qpos[env.unwrapped.index.base_qpos_adr]
    np.testing.assert_allclose(q[:2], env.unwrapped.geodesic.waypoints[4])
    env.close()


def test_revisits_are_counted_and_the_step_cap_truncates():
    env = make(max_steps=3)
    env.reset(seed=3)
    env.step(1)
    _, _, _, truncated, info = env.step(0)
    assert info["revisits"] == 1 and not truncated
    _, reward, terminated, truncated, info = env.step(0)  # staying put: zero length
    assert reward == 0.0 and info["revisits"] == 2
    assert truncated and not terminated and not info["metrics"]["complete"]
    env.close()


def test_same_seed_gives_identical_rollouts_and_different_seeds_differ():
    def rollout(seed):
        env = make()
        obs, info = env.reset(seed=seed)
        out = [(obs, info)]
        for a in [2, 5, 1]:
            obs, r, te, tr, info = env.step(a)
            out.append((obs, r, te, tr, info))
        env.close()
        return out

    a, b, c = rollout(11), rollout(11), rollout(12)
    assert gym.utils.env_checker.data_equivalence(a, b, exact=True)
    assert not np.allclose(a[0][0]["waypoints_m"], c[0][0]["waypoints_m"])


def test_explicit_waypoints_and_start_index_are_used():
    env = make()
    wp = np.array([[1.0 + 1.5 * k, 9.3] for k in range(N)])
    obs, info = env.reset(options={"waypoints": wp, "start_index": 2})
    np.testing.assert_allclose(obs["waypoints_m"], wp.astype(np.float32))
    assert obs["current"] == 2
    # Along the straight corridor the geodesic distance is the straight-line distance.
    assert info["distance_matrix_m"][0, N - 1] == pytest.approx(1.5 * (N - 1), abs=1e-9)
    env.close()


def test_bad_arguments_and_options_are_refused():
    with pytest.raises(InvalidArgumentError, match="n_waypoints"):
        PatrolEnv(1)
    with pytest.raises(InvalidArgumentError, match="render_camera"):
        PatrolEnv(4, render_camera="ceiling")
    env = PatrolEnv(4)
    with pytest.raises(InvalidArgumentError, match="unknown reset options"):
        env.reset(options={"n": 3})
    with pytest.raises(InvalidArgumentError, match="shape"):
        env.reset(options={"waypoints": np.zeros((3, 2))})
    with pytest.raises(InvalidArgumentError, match=r"waypoints.*got 'abc'"):
        env.reset(options={"waypoints": "abc"})
    with pytest.raises(InvalidArgumentError, match=r"start_index.*got 1\.7"):
        env.reset(options={"start_index": 1.7})
    env.reset(seed=0)
    with pytest.raises(InvalidArgumentError, match="waypoint index"):
        env.step(4)


@pytest.mark.parametrize("camera", ["overview", "top", "lamp"])
def test_render_gives_a_small_rgb_frame_from_the_chosen_camera(camera):
    env = make(render_mode="rgb_array", render_camera=camera, render_size=(64, 48))
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape == (48, 64, 3) and frame.dtype == np.uint8
    assert frame.std() > 0  # not a blank image
    env.close()


@pytest.mark.parametrize("vector_mode", ["sync", "async"])
def test_vector_envs_run(vector_mode):
    venv = gym.make_vec(
        "gat_sim/Patrol-v0", num_envs=2, vectorization_mode=vector_mode, n_waypoints=4
    )
    obs, _ = venv.reset(seed=[0, 1])
    assert obs["waypoints_m"].shape == (2, 4, 2)
    obs, reward, _terminated, _truncated, _ = venv.step(np.array([1, 2]))
    assert reward.shape == (2,) and np.all(reward < 0)
    venv.close()


def test_the_robot_top_camera_moves_with_the_robot():
    env = make(render_mode="rgb_array", render_camera="top", render_size=(48, 36))
    env.reset(seed=0)
    a = env.render()
    env.step(5)
    b = env.render()
    assert not np.array_equal(a, b)
    env.close()


@pytest.mark.parametrize(
    ("argument", "value"),
    [
        ("grid_resolution_m", 0.0),  # once a ZeroDivisionError
        ("grid_resolution_m", float("nan")),  # once a ValueError
        ("grid_resolution_m", -0.1),
        ("grid_resolution_m", "0.05"),
        ("max_steps", "x"),  # once a ValueError
        ("max_steps", 2.7),  # once truncated to 2
        ("max_steps", True),
        ("return_to_start", "no"),  # once taken as True
        ("return_to_start", 1),
        ("min_spacing_m", -1.0),
        ("min_spacing_m", float("inf")),
    ],
)
def test_a_bad_constructor_argument_is_refused_naming_it_and_the_value(argument, value):
    with pytest.raises(InvalidArgumentError, match=rf"{argument} must be .*, got {value!r}"):
        PatrolEnv(4, **{argument: value})


def test_more_waypoints_than_the_sampler_can_place_are_refused_at_construction():
    limit = max_patrol_waypoints(DEFAULT_MIN_SPACING_M)
    assert limit is not None and limit == max_patrol_waypoints()  # E1's bound, the same owner
    with pytest.raises(InvalidArgumentError, match=rf"n_waypoints {limit + 1} exceeds {limit}"):
        PatrolEnv(limit + 1)
    # Twice the spacing: a quarter of the disks fit.
    wide = max_patrol_waypoints(2 * DEFAULT_MIN_SPACING_M)
    assert wide == int(limit / 4)
    with pytest.raises(InvalidArgumentError, match=rf"exceeds {wide}"):
        PatrolEnv(wide + 1, min_spacing_m=2 * DEFAULT_MIN_SPACING_M)
    assert max_patrol_waypoints(0.0) is None  # no spacing: no packing bound


def test_duplicate_explicit_waypoints_are_refused_naming_them():
    env = PatrolEnv(3)
    wp = [[2.0, 9.3], [4.0, 9.3], [2.0, 9.3]]
    with pytest.raises(InvalidArgumentError, match=r"distinct.*waypoints 0 and 2 .*\(2, 9\.3\) m"):
        env.reset(options={"waypoints": wp})
    env.close()


def test_a_step_after_the_episode_ended_is_refused_and_the_metrics_stand():
    env = make(return_to_start=True)
    env.reset(seed=0)
    for a in [*range(1, N), 0]:
        _, _, terminated, _, info = env.step(a)
    assert terminated and info["metrics"]["complete"]
    with pytest.raises(InvalidArgumentError, match=r"the episode has ended .*call reset\(\)"):
        env.step(1)
    assert env.unwrapped.metrics() == info["metrics"]
    env.reset(seed=0)  # a new episode steps again
    _, reward, _, _, _ = env.step(1)
    assert reward < 0
    env.close()


def test_a_step_after_truncation_is_refused():
    env = make(max_steps=1)
    env.reset(seed=0)
    _, _, _, truncated, _ = env.step(1)
    assert truncated
    with pytest.raises(InvalidArgumentError, match="the episode has ended"):
        env.step(2)
    env.close()
