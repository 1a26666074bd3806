import math

import numpy as np
import pytest

from gat_sim.errors import InvalidArgumentError
from gat_sim.footprints import (
    Footprint,
    FootprintKind,
    Pose2D,
    Rect,
    obb_gap_ok,
    obb_overlap,
    wrap_angle,
)


def test_a_pose_transforms_local_points_into_the_world():
    pose = Pose2D(1.0, 2.0, math.pi / 2)
    np.testing.assert_allclose(pose.transform(np.array([1.0, 0.0])), [1.0, 3.0], atol=1e-12)
    with pytest.raises(InvalidArgumentError):
        Pose2D(float("nan"), 0.0)


def test_rotated_rectangles_overlap_only_when_no_axis_separates_them():
    assert obb_overlap((0, 0), (1, 1), 0.0, (1.9, 0), (1, 1), 0.0)
    assert not obb_overlap((0, 0), (1, 1), 0.0, (2.1, 0), (1, 1), 0.0)
    # A diamond's corner reaches sqrt(2) from its center.
    assert obb_overlap((0, 0), (1, 1), 0.0, (2.3, 0), (1, 1), math.pi / 4)
    assert not obb_overlap((0, 0), (1, 1), 0.0, (2.5, 0), (1, 1), math.pi / 4)


def test_the_gap_test_requires_the_full_gap():
    assert obb_gap_ok((0, 0), (0.5, 0.5), 0.0, (1.8, 0), (0.5, 0.5), 0.0, gap=0.75)
    assert not obb_gap_ok((0, 0), (0.5, 0.5), 0.0, (1.7, 0), (0.5, 0.5), 0.0, gap=0.75)


def test_footprints_report_bounds_and_containment():
    rect = Footprint("r", FootprintKind.RECT, (0.0, 0.0), (1.0, 0.5), math.pi / 2, 0.0, 1.0, "wall")
    assert rect.aabb() == pytest.approx((-0.5, -1.0, 0.5, 1.0))
    assert rect.contains(0.0, 0.9) and not rect.contains(0.9, 0.0)
    assert rect.contains(0.6, 0.0, margin=0.2)
    disk = Footprint("c", FootprintKind.CIRCLE, (1.0, 1.0), (0.3, 0.3), 0.0, 0.0, 1.0, "x")
    assert disk.contains(1.2, 1.2) and not disk.contains(1.3, 1.3)
    assert disk.to_json()["kind"] == "circle"


def test_rects_and_angles_are_checked_and_wrapped():
    with pytest.raises(InvalidArgumentError):
        Rect(1.0, 0.0, 0.0, 1.0)
    assert Rect(0, 0, 2, 1).area_m2 == 2
    assert wrap_angle(3 * math.pi / 2) == pytest.approx(-math.pi / 2)
