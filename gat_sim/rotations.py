"""Rotation helpers: the one place that knows quaternion conventions.

MuJoCo stores quaternions as (w, x, y, z); rerun and SciPy use (x, y, z, w).
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

__all__ = ["matrix_to_quat_xyzw", "quat_wxyz_to_xyzw", "quat_xyzw_to_wxyz", "yaw_to_quat_wxyz"]


def quat_wxyz_to_xyzw(quat: np.ndarray) -> np.ndarray:
    """MuJoCo (w, x, y, z) to rerun/SciPy (x, y, z, w); works on (..., 4) arrays."""
    quat = np.asarray(quat, dtype=float)
    return np.concatenate([quat[..., 1:], quat[..., :1]], axis=-1)


def quat_xyzw_to_wxyz(quat: np.ndarray) -> np.ndarray:
    """rerun/SciPy (x, y, z, w) to MuJoCo (w, x, y, z); works on (..., 4) arrays."""
    quat = np.asarray(quat, dtype=float)
    return np.concatenate([quat[..., 3:], quat[..., :3]], axis=-1)


def yaw_to_quat_wxyz(yaw_rad: float) -> np.ndarray:
    """Quaternion (w, x, y, z) of a rotation by ``yaw_rad`` [rad] about world +z."""
    half = float(yaw_rad) / 2
    return np.array([math.cos(half), 0.0, 0.0, math.sin(half)])


def matrix_to_quat_xyzw(rot: np.ndarray) -> np.ndarray:
    """A rotation matrix (3x3) as a rerun/SciPy quaternion (x, y, z, w)."""
    quat = np.empty(4)
    mujoco.mju_mat2Quat(quat, np.ascontiguousarray(rot, dtype=float).ravel())
    return quat_wxyz_to_xyzw(quat)
