"""gat_sim.raycast: a batch of rays split over threads hits what one mj_multiRay call hits."""

import multiprocessing

import mujoco
import numpy as np
import pytest

from gat_sim import raycast
from gat_sim.errors import InvalidArgumentError
from gat_sim.scene import reset_data, sample_scene


@pytest.fixture(autouse=True)
def _default_threads():
    yield
    raycast.set_ray_threads(raycast._default_threads())


@pytest.fixture(scope="module")
def room():
    """A sampled room with two people, its arm and people moved off their home poses."""
    model = sample_scene(2, n_bystanders=2).compile()
    data = mujoco.MjData(model)
    reset_data(model, data)
    rng = np.random.default_rng(0)
    data.qpos[:3] = (4.0, 3.0, 0.7)
    data.qpos[3:] += rng.normal(0.0, 0.3, model.nq - 3)
    data.mocap_pos[:, :2] += rng.normal(0.0, 0.5, (model.nmocap, 2))
    mujoco.mj_kinematics(model, data)
    return model, data


def _cast(caster, data, pnt, rays):
    geomid = np.empty(len(rays), dtype=np.int32)
    dist = np.empty(len(rays))
    groups = np.array([1, 1, 1, 0, 0, 0], dtype=np.uint8)
    caster.cast(data, pnt, rays.ravel(), groups, True, -1, geomid, dist, 100.0)
    return geomid, dist


def test_a_split_cast_hits_what_one_call_hits_bit_for_bit(room):
    model, data = room
    rng = np.random.default_rng(1)
    rays = rng.normal(size=(2880, 3))
    rays /= np.linalg.norm(rays, axis=1)[:, None]
    caster = raycast.RayCaster(model)
    for pnt in (data.site_xpos[model.site("lidar_site").id].copy(), np.array([2.0, 5.0, 1.2])):
        raycast.set_ray_threads(1)
        want = _cast(caster, data, pnt, rays)
        assert np.count_nonzero(want[0] >= 0) > 2000  # the room is hit, not the void
        for threads in (2, 3, 4):
            raycast.set_ray_threads(threads)
            got = _cast(caster, data, pnt, rays)
            np.testing.assert_array_equal(got[0], want[0])
            np.testing.assert_array_equal(got[1], want[1])
    assert len(caster._datas) == 3  # four chunks: three on threads of their own


def test_a_small_batch_is_cast_in_the_calling_thread(room):
    model, data = room
    raycast.set_ray_threads(4)
    caster = raycast.RayCaster(model)
    rays = np.tile([1.0, 0.0, 0.0], (2 * raycast.MIN_RAYS_PER_CHUNK - 1, 1))
    _cast(caster, data, np.array([4.0, 3.0, 0.5]), rays)
    assert caster._datas == []


def test_the_thread_count_is_checked(monkeypatch):
    for bad in (0, -1, 1.5, True, "2"):
        with pytest.raises(InvalidArgumentError, match="whole number >= 1"):
            raycast.set_ray_threads(bad)
    monkeypatch.setenv(raycast.RAY_THREADS_ENV, "two")
    with pytest.raises(InvalidArgumentError, match=r"GAT_SIM_RAY_THREADS.*'two'"):
        raycast._default_threads()
    monkeypatch.setenv(raycast.RAY_THREADS_ENV, "3")
    assert raycast._default_threads() == 3
    monkeypatch.delenv(raycast.RAY_THREADS_ENV)
    assert 1 <= raycast._default_threads() <= raycast.MAX_THREADS


def test_a_forked_child_splits_its_own_casts(room):
    """A process forked after a split cast (a user's fork-based pool) casts with threads of its
    own: the parent's pool threads do not exist in the child."""
    model, data = room
    raycast.set_ray_threads(2)
    caster = raycast.RayCaster(model)
    rays = np.tile([0.6, 0.8, 0.0], (4 * raycast.MIN_RAYS_PER_CHUNK, 1))
    pnt = np.array([4.0, 3.0, 0.5])
    want = _cast(caster, data, pnt, rays)
    queue = multiprocessing.get_context("fork").SimpleQueue()

    def child():
        queue.put(np.array_equal(_cast(caster, data, pnt, rays)[1], want[1]))

    proc = multiprocessing.get_context("fork").Process(target=child)
    proc.start()
    proc.join(timeout=60)
    if proc.is_alive():
        proc.kill()
    assert proc.exitcode == 0 and queue.get() is True
