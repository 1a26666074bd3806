"""The observation of ``gat_sim/Disinfection-v0``: its space and how a state is observed.

See the ``Observation Space`` section of :class:`envs.disinfection.DisinfectionEnv`. The space is
fixed at construction (the venue and the robot are the same in every scene); the observation is
read from an :class:`envs.episode.Episode` and cast to the space's dtypes, clipped to its bounds.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import mujoco
import numpy as np
from gymnasium import spaces

from envs.actions import TARGET_SLOTS
from envs.episode import Episode
from envs.options import MAX_TIME_BUDGET_MIN
from envs.rendering import update_poses
from gat_sim.budget import SECONDS_PER_MINUTE
from gat_sim.fsm import ExecState
from gat_sim.robot import ARM, DEPTH_CAMERA, DEPTH_RANGE_M, LIMITS, RobotIndex, robot_xml_path
from gat_sim.room import default_room
from gat_sim.sensors import NATIVE_CAMERA_CONFIGS, CameraConfig, Cameras, LidarConfig

__all__ = [
    "build_sensors",
    "camera_configs",
    "observation_space",
    "observe",
]

#: Depth observations are clipped to the pmd flexx2's range (datasheet: 0.1-4 m; gat_sim.sensors).
_DEPTH_MAX_M = DEPTH_RANGE_M[1]
_FSM_STATES = tuple(ExecState)


def camera_configs(cameras: Sequence[str], size: tuple[int, int]) -> dict[str, CameraConfig]:
    """Render configs of the observation cameras at ``size`` (w, h) [px], native depth range."""
    w, h = size
    return {
        c: CameraConfig(w, h, max_depth_m=NATIVE_CAMERA_CONFIGS[c].max_depth_m) for c in cameras
    }


def observation_space(
    lidar: LidarConfig | None, cameras: Sequence[str], camera_size: tuple[int, int]
) -> spaces.Dict:
    """The observation space (bounded; float32 unless stated, see the env's docstring)."""
    b = default_room().bounds
    speed, yaw_rate = LIMITS.base_speed_mps, LIMITS.yaw_rate_radps
    # Joint ranges from the robot's MJCF (the same in every scene).
    jr = RobotIndex.from_model(mujoco.MjModel.from_xml_path(robot_xml_path())).joint_range[ARM]
    obs: dict[str, spaces.Space[Any]] = {
        "base_pose": spaces.Box(
            np.array([b.xmin, b.ymin, -math.pi], dtype=np.float32),
            np.array([b.xmax, b.ymax, math.pi], dtype=np.float32),
            dtype=np.float32,
        ),
        "base_velocity": spaces.Box(
            np.array([-speed, -speed, -yaw_rate], dtype=np.float32),
            np.array([speed, speed, yaw_rate], dtype=np.float32),
            dtype=np.float32,
        ),
        "arm_joints": spaces.Box(
            jr[:, 0].astype(np.float32), jr[:, 1].astype(np.float32), dtype=np.float32
        ),
        "lamp": spaces.MultiBinary(2),
        "dose_fraction": spaces.Box(0.0, 1.0, shape=(TARGET_SLOTS,), dtype=np.float32),
        "requested": spaces.MultiBinary(TARGET_SLOTS),
        "time_min": spaces.Box(
            0.0, np.float32(2 * MAX_TIME_BUDGET_MIN), shape=(2,), dtype=np.float32
        ),
        "fsm_state": spaces.Discrete(len(_FSM_STATES)),
    }
    if lidar is not None:
        obs["lidar_m"] = spaces.Box(
            0.0,
            np.float32(lidar.max_range_m),
            shape=(len(lidar.elevations_deg), lidar.azimuth_count),
            dtype=np.float32,
        )
    w, h = camera_size
    for c in cameras:
        if c == DEPTH_CAMERA.name:
            obs[f"image_{c}"] = spaces.Box(
                0.0, np.float32(_DEPTH_MAX_M), shape=(h, w), dtype=np.float32
            )
        else:
            obs[f"image_{c}"] = spaces.Box(0, 255, shape=(h, w, 3), dtype=np.uint8)
    return spaces.Dict(obs)


def build_sensors(ep: Episode, lidar: LidarConfig | None, cameras: dict[str, CameraConfig]) -> None:
    """Bind the episode's LiDAR and cameras to its executor's model (closing the old cameras)."""
    ep.close()
    model = ep.executor.model
    ep.cameras = Cameras(model, cameras) if cameras else None
    # One LiDAR per episode: the executor's (its config is the env's, see DisinfectionEnv).
    ep.lidar = ep.executor.lidar if lidar is not None else None


def observe(space: spaces.Dict, ep: Episode, cameras: Sequence[str]) -> dict[str, Any]:
    """The observation of the episode's state now (in ``space``, which observes ``cameras``)."""
    ex = ep.executor
    boxes = {k: v for k, v in space.spaces.items() if isinstance(v, spaces.Box)}
    q = ex.robot_q()
    pose = np.array([q[0], q[1], math.remainder(q[2], 2 * math.pi)])
    vel = ex.data.qvel[ex.index.base_dof_adr]
    dose = np.zeros(TARGET_SLOTS, dtype=np.float32)
    for sid, frac in ep.ledger.fraction.items():
        if sid in ep.table.ids:
            dose[ep.table.slot_of(sid)] = frac
    obs: dict[str, Any] = {
        "base_pose": _clip(pose, boxes["base_pose"]),
        "base_velocity": _clip(vel, boxes["base_velocity"]),
        "arm_joints": _clip(q[ARM], boxes["arm_joints"]),
        "lamp": np.array([ex.fsm.lamp_on, ex.dose.lamp_on], dtype=np.int8),
        "dose_fraction": np.clip(dose, 0.0, 1.0),
        "requested": ep.ledger.request.mask.copy(),
        "time_min": _clip(
            np.array(
                [
                    ep.task_time_s() / SECONDS_PER_MINUTE,
                    ep.ledger.time_budget_s / SECONDS_PER_MINUTE,
                ]
            ),
            boxes["time_min"],
        ),
        "fsm_state": np.int64(_FSM_STATES.index(ex.fsm.state)),
    }
    if ep.lidar is not None or ep.cameras is not None:
        update_poses(ex.model, ex.data)
    if ep.lidar is not None:
        scan = ep.lidar.scan(ex.data)
        ep.last_lidar_world_m = ep.lidar.to_world(ex.data, scan.points_m)
        top = ep.lidar.config.max_range_m
        obs["lidar_m"] = np.minimum(scan.ranges_m, top).astype(np.float32)
    if ep.cameras is not None:
        for c in cameras:
            if c == DEPTH_CAMERA.name:
                d = ep.cameras.depth_m(ex.data, c)
                obs[f"image_{c}"] = np.minimum(d, _DEPTH_MAX_M).astype(np.float32)
            else:
                obs[f"image_{c}"] = ep.cameras.rgb(ex.data, c).copy()
    return obs


def _clip(values: np.ndarray, space: spaces.Box) -> np.ndarray:
    return np.clip(np.asarray(values, dtype=np.float32), space.low, space.high)
