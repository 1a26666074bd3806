"""What a ``gat-sim rollout`` writes besides the summary: the recording's LiDAR is the scan of
the environment's observations, and overview.png is there."""

import json
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import envs  # noqa: F401
from experiments.cli import main
from gat_sim.sensors import LidarConfig
from gat_sim.tasks import Op, Subtask

CHAIR_PLAN = [
    {"op": "NAVIGATE", "target": "chair_00"},
    {"op": "UVC_ON"},
    {"op": "DISINFECT", "target": "chair_00/back"},
    {"op": "UVC_OFF"},
]


@pytest.mark.slow
def test_the_env_keeps_the_scan_of_its_observation_in_the_world_frame():
    env = gym.make("gat_sim/Disinfection-v0")
    options = {"scene_seed": 0, "n_objects": 3, "surfaces": ["chair_00/seat"]}
    obs, _ = env.reset(seed=0, options=options)
    obs, *_ = env.step(env.unwrapped.encode(Subtask(Op.NAVIGATE, target="chair_00")))
    u = env.unwrapped
    points = u.last_lidar_world_m
    ranges = obs["lidar_m"].astype(float)
    returns = ranges < np.float32(LidarConfig().max_range_m)  # no return: clipped to the max
    assert points.shape == (int(returns.sum()), 3)
    site = u.executor.data.site_xpos[u.executor.index.site["lidar_site"]]
    np.testing.assert_allclose(
        np.linalg.norm(points - site, axis=1), ranges[returns], rtol=1e-6, atol=1e-5
    )
    env.close()


@pytest.mark.slow
def test_a_rollout_records_one_observation_scan_per_step_and_draws_the_overview(tmp_path):
    from rerun.chunk import RrdReader

    plan = tmp_path / "plan.json"
    plan.write_text(json.dumps(CHAIR_PLAN))
    out = tmp_path / "out"
    argv = ["rollout", "--seed", "0", "--plan", str(plan), "--out", str(out), "--no-progress"]
    assert main([*argv, "--bystanders", "1"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    scans = sum(
        c.num_rows
        for c in RrdReader(summary["recording"]).stream()
        if c.entity_path == "/world/lidar"
    )
    assert scans == len(CHAIR_PLAN)  # the observation of each subtask's step
    assert Path(summary["overview"]) == out / "overview.png" and (out / "overview.png").is_file()
