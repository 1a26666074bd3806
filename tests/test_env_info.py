"""gat_sim/Disinfection-v0's info has one schema at reset and step; vector envs autoreset."""

import gymnasium as gym
import numpy as np
import pytest

import envs  # noqa: F401  (registers the ids)
from envs.info import INFO_KEYS, SUBTASK_RESULT_KEYS
from envs.rewards import REWARD_TERMS
from gat_sim.tasks import Op, Subtask

SMALL = {"scene_seed": 0, "n_objects": 3}


def make(**kwargs):
    kwargs.setdefault("lidar", False)
    return gym.make("gat_sim/Disinfection-v0", **kwargs)


def shape_of(value):
    """The type structure of an info value: dicts by key, lists and leaves by type."""
    if isinstance(value, dict):
        return {k: shape_of(v) for k, v in value.items()}
    return type(value).__name__


def test_reset_and_every_kind_of_step_give_the_same_keys_with_the_same_types():
    env = make()
    _, reset_info = env.reset(seed=0, options={**SMALL, "surfaces": ["chair_00/seat"]})
    u = env.unwrapped
    steps = [
        u.encode(Subtask(Op.UVC_ON)),  # executed
        {"op": 0, "target": 250, "dwell": np.zeros(1), "pose": np.zeros(3)},  # refused
        u.encode(Subtask(Op.NAVIGATE, target="chair_00")),  # executed, with a drive
        u.encode(None),  # END
    ]
    infos = [reset_info]
    for action in steps:
        *_, terminated, truncated, info = env.step(action)
        infos.append(info)
    env.close()
    assert terminated and not truncated
    assert "metrics" in infos[-1] and all("metrics" not in i for i in infos[:-1])
    for info in infos:
        assert tuple(k for k in info if k != "metrics") == INFO_KEYS
        assert tuple(info["subtask_result"]) == SUBTASK_RESULT_KEYS
        assert tuple(info["reward_terms"]) == REWARD_TERMS
    fixed = [k for k in INFO_KEYS if k not in ("subtask", "dose_map")]
    for info in infos[1:]:
        for k in fixed:
            assert shape_of(info[k]) == shape_of(reset_info[k]), k
        assert isinstance(info["subtask"], dict)
    assert reset_info["subtask"] == {} and infos[2]["subtask"] == {} and infos[4]["subtask"] == {}
    assert infos[1]["subtask"] == {"op": "UVC_ON"}
    assert not reset_info["subtask_result"]["executed"] and infos[1]["subtask_result"]["executed"]
    assert not infos[2]["subtask_result"]["executed"]  # the empty slot is not executed
    assert reset_info["reward_terms"] == dict.fromkeys(REWARD_TERMS, 0.0)
    assert reset_info["step"] == 0 and infos[-1]["step"] == 4
    # The knowledge in info is the view now: requested after the reset options.
    assert reset_info["knowledge"]["requested"] == ["chair_00/seat"]


def _autoreset_rollout(venv, n_steps=30):
    """The issue-17 repro: reset(seed=[3, 4]), seeded random actions, until an autoreset."""
    _, info = venv.reset(seed=[3, 4], options={"n_objects": 3})
    assert set(INFO_KEYS) <= set(info)
    venv.action_space.seed(0)
    ended = np.zeros(2, dtype=bool)
    for _ in range(n_steps):
        _, reward, terminated, truncated, info = venv.step(venv.action_space.sample())
        # The step after an end is that env's reset (Gymnasium's next-step autoreset).
        if ended.any():
            assert info["step"][ended].tolist() == [0] * int(ended.sum())
            assert info["subtask_result"]["executed"][ended].tolist() == [False] * int(ended.sum())
            return info, reward
        ended = terminated | truncated
    pytest.fail(f"no env ended within {n_steps} random steps")


@pytest.mark.slow
@pytest.mark.parametrize("vector_mode", ["sync", "async"])
def test_vector_envs_autoreset_beside_a_running_env(vector_mode):
    venv = gym.make_vec(
        "gat_sim/Disinfection-v0", num_envs=2, vectorization_mode=vector_mode, lidar=False
    )
    info, reward = _autoreset_rollout(venv)
    venv.close()
    assert reward.shape == (2,)
    assert info["scene_seed"].dtype.kind == "i" and info["_scene_seed"].all()
    assert info["reward_terms"]["success"].dtype == np.float64


def test_flatten_observation_and_episode_statistics_wrap_each_vector_env():
    venv = gym.make_vec(
        "gat_sim/Disinfection-v0",
        num_envs=2,
        vectorization_mode="sync",
        lidar=False,
        wrappers=[gym.wrappers.FlattenObservation, gym.wrappers.RecordEpisodeStatistics],
    )
    obs, _ = venv.reset(seed=[3, 4], options={"n_objects": 3})
    assert obs in venv.observation_space and obs.shape[0] == 2
    _autoreset_rollout(venv)
    venv.close()


@pytest.mark.slow
def test_the_vector_wrappers_record_the_episode_return():
    venv = gym.wrappers.vector.RecordEpisodeStatistics(
        gym.wrappers.vector.FlattenObservation(
            gym.make_vec(
                "gat_sim/Disinfection-v0", num_envs=2, vectorization_mode="async", lidar=False
            )
        )
    )
    obs, _ = venv.reset(seed=[3, 4], options={"n_objects": 3})
    assert obs in venv.observation_space
    venv.action_space.seed(0)
    returns = np.zeros(2)
    for _ in range(30):
        _, reward, terminated, truncated, info = venv.step(venv.action_space.sample())
        returns += reward
        done = terminated | truncated
        if done.any():
            break
    venv.close()
    assert done.any()
    np.testing.assert_allclose(info["episode"]["r"][done], returns[done], rtol=1e-6)
    assert info["metrics"]["subtasks"][done].tolist() == info["episode"]["l"][done].tolist()


def test_a_single_env_wrapped_flat_with_statistics_reports_its_return():
    env = gym.wrappers.RecordEpisodeStatistics(gym.wrappers.FlattenObservation(make()))
    obs, _ = env.reset(seed=0, options=SMALL)
    assert obs in env.observation_space
    u = env.unwrapped
    total = 0.0
    for sub in (Subtask(Op.UVC_ON), Subtask(Op.UVC_OFF), None):  # None: END
        obs, reward, terminated, _, info = env.step(u.encode(sub))
        total += reward
    env.close()
    assert terminated and obs in env.observation_space
    assert info["episode"]["r"] == pytest.approx(total) and info["episode"]["l"] == 3


def test_info_knowledge_is_the_view_now_and_each_info_has_its_own_copy():
    env = make()
    _, info = env.reset(seed=0, options={"scene_seed": 3, "n_objects": 3, "prior_moved": 1})
    u = env.unwrapped
    moved = u.scene.prior.moved[0]
    assert info["knowledge"] == u.knowledge.to_json()
    info["knowledge"]["objects"].clear()  # a consumer's edit does not reach the next info
    _, _, _, _, info = env.step(u.encode(Subtask(Op.UVC_ON)))
    before = {o["id"]: o["pose"] for o in info["knowledge"]["objects"]}
    _, _, _, _, info = env.step(u.encode(Subtask(Op.PERCEIVE, target=moved)))
    after = {o["id"]: o["pose"] for o in info["knowledge"]["objects"]}
    env.close()
    assert info["knowledge"] == u.knowledge.to_json()
    assert after[moved] != before[moved]
    assert {k: v for k, v in after.items() if k != moved} == {
        k: v for k, v in before.items() if k != moved
    }
