import math

import mujoco
import numpy as np
import pytest

from gat_sim.rotations import quat_wxyz_to_xyzw, quat_xyzw_to_wxyz, yaw_to_quat_wxyz


@pytest.mark.parametrize("yaw", [0.0, 0.3, -2.0, math.pi, 7.0])
def test_a_yaw_quaternion_is_mujocos_rotation_about_plus_z(yaw):
    expected = np.zeros(4)
    mujoco.mju_axisAngle2Quat(expected, np.array([0.0, 0.0, 1.0]), yaw)
    np.testing.assert_allclose(yaw_to_quat_wxyz(yaw), expected, atol=1e-15)


def test_the_two_quaternion_orders_convert_back_and_forth():
    wxyz = np.array([[0.5, 0.1, -0.2, 0.3], [1.0, 0.0, 0.0, 0.0]])
    xyzw = quat_wxyz_to_xyzw(wxyz)
    np.testing.assert_array_equal(xyzw[0], [0.1, -0.2, 0.3, 0.5])
    np.testing.assert_array_equal(quat_xyzw_to_wxyz(xyzw), wxyz)
