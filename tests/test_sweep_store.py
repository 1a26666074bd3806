import mujoco
import numpy as np
import pytest

from gat_sim.errors import UnreachableError
from gat_sim.executor import Executor
from gat_sim.robot import STOWED_ARM
from gat_sim.scene import sample_scene
from gat_sim.sweep_store import SweepStore, configuration_key

SURFACE = "chair_00/seat"


def _start(ex: Executor) -> np.ndarray:
    """Full qpos with the robot at the chair's approach pose, arm stowed."""
    q = ex.data.qpos.copy()
    q[ex.index.qpos_adr] = [*ex.approach_pose_of("chair_00"), *STOWED_ARM]
    return q


def _samples(plan) -> np.ndarray:
    traj = plan.trajectory
    return traj.sample_many(np.linspace(0.0, traj.duration_s, 50))[0]


@pytest.fixture(scope="module")
def scene():
    return sample_scene(0)


@pytest.mark.slow
def test_a_sweep_planned_by_one_executor_is_reused_by_another_in_the_same_room_bit_for_bit(scene):
    store = SweepStore()
    first = Executor(scene, sweep_store=store)
    second = Executor(scene, sweep_store=store)
    alone = Executor(scene)  # plans its own
    planned = first.sweeps.plan(SURFACE, _start(first))
    reused = second.sweeps.plan(SURFACE, _start(second), total_dwell_s=40.0)
    assert store.reused == 1
    fresh = alone.sweeps.plan(SURFACE, _start(alone), total_dwell_s=40.0)
    # The same as planning it there: re-timing the shared geometry is exact.
    np.testing.assert_array_equal(_samples(reused), _samples(fresh))
    assert reused.lamp_intervals_s == fresh.lamp_intervals_s
    assert reused.irradiation_time_s == pytest.approx(40.0, rel=1e-12)
    assert planned.irradiation_time_s != pytest.approx(40.0)


@pytest.mark.slow
def test_a_shared_sweep_that_collides_in_the_other_room_is_not_reused(scene):
    store = SweepStore()
    first = Executor(scene, sweep_store=store)
    planned = first.sweeps.plan(SURFACE, _start(first))
    second = Executor(scene, sweep_store=store)
    start = _start(second)  # before the move: the same key as the first's
    # In the second room another chair stands where the first swept the seat.
    seat = next(s for s in scene.surfaces() if s.id == SURFACE)
    mocap = second.model.body_mocapid[second.model.body("chair_01").id]
    second.data.mocap_pos[mocap, :2] = seat.center[:2]
    mujoco.mj_kinematics(second.model, second.data)
    try:
        plan = second.sweeps.plan(SURFACE, start)
    except UnreachableError:
        plan = None
    assert store.reused == 0
    if plan is not None:  # it planned its own, around the chair
        assert not np.array_equal(_samples(plan), _samples(planned))


def test_configuration_keys_wrap_the_heading_and_round_to_a_tenth_of_a_millimetre():
    q = np.array([1.00001, 2.0, 0.5, 0.1, 0.2, 0.3])
    turned = q.copy()
    turned[2] += 2 * np.pi
    assert configuration_key(q) == configuration_key(turned)
    assert configuration_key(q) == (1.0, 2.0, 0.5, 0.1, 0.2, 0.3)
    nudged = q.copy()
    nudged[0] += 2e-4
    assert configuration_key(nudged) != configuration_key(q)
