"""Regression pins: the world gives the same numbers as before the issue-10 refactor.

The values were recorded at commit 19cd96a (before the single-owner refactor and the module
splits) with the same calls; a refactor must reproduce them bit for bit. A change that is meant
to alter the physics, the dose model, the scene sampler or the geodesics updates them on purpose
and says so in its commit.
"""

import hashlib
import json

import numpy as np
import pytest

from gat_sim.executor import Executor
from gat_sim.navigation import room_grid
from gat_sim.patrol import patrol_distance_matrix, sample_patrol_waypoints
from gat_sim.room import default_room
from gat_sim.scene import sample_scene
from gat_sim.tasks import Op, Subtask


def test_a_sampled_scene_is_the_same_scene():
    doc = json.dumps(sample_scene(5).to_json(), sort_keys=True).encode()
    assert hashlib.sha256(doc).hexdigest() == (
        "901d29f61e29c8cc5856c8bb9267226c9e5e669f306b85039fca7e163ca5d44c"
    )


@pytest.mark.slow
def test_executing_a_fixed_plan_with_people_gives_the_same_time_dose_and_violations():
    ex = Executor(sample_scene(0, n_bystanders=2))
    seq = [
        Subtask(Op.NAVIGATE, target="chair_00"),
        Subtask(Op.UVC_ON),
        Subtask(Op.DISINFECT, target="chair_00/seat"),
        Subtask(Op.DISINFECT, target="chair_00/back"),
        Subtask(Op.UVC_OFF),
        Subtask(Op.NAVIGATE, target="table_00"),
        Subtask(Op.UVC_ON),
        Subtask(Op.DISINFECT, target="table_00/top"),
        Subtask(Op.UVC_OFF),
    ]
    ex.run(seq)
    assert ex.time_s == 548.533521771381
    dose = ex.dose.surface_min_dose_mj_per_cm2()
    assert dose["chair_00/seat"] == 25.506512517146543
    assert dose["chair_00/back"] == 25.549670898848483
    assert dose["table_00/top"] == 25.499999999989004
    assert [v.rule.value for v in ex.fsm.violations] == ["lamp_off_near_bystander"] * 3


@pytest.mark.slow
def test_the_e1_geodesics_are_the_same():
    room = default_room()
    grid = room_grid(room)
    waypoints = sample_patrol_waypoints(room, 51, 0, grid)
    assert float(np.sum(patrol_distance_matrix(waypoints, grid))) == 13384.833305102891
