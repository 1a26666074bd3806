"""Batched ray casts spread over the cores: ``mujoco.mj_multiRay`` cast as chunks at once.

The testbed casts rays in batches: every LiDAR scan (:class:`gat_sim.sensors.Lidar`, 2,880
beams) and every lamp pose's occlusion test (:class:`gat_sim.dose.DoseIntegrator`, a ray per
patch). ``mj_multiRay`` releases the GIL, and each ray's first hit depends on that ray alone, so
a batch cast as k chunks on k threads gives the same geom ids and distances, bit for bit, as one
call (``tests/test_raycast.py``), in about 1/k of the time (a full scan of the demo's room:
2.0 ms in one call, 1.0 ms as two chunks on this machine's two cores).

``mj_multiRay`` must not run twice at once on one ``MjData``: it takes its scratch from the
data's stack. So each extra thread casts on an ``MjData`` of its own, into which the poses a cast
reads (:data:`POSE_FIELDS`: the bodies' and the geoms' frames) are copied from the caller's data
before each split cast. A model with flexes or skins (whose vertices a cast also reads) is cast in
one call.

How many threads: the environment variable ``GAT_SIM_RAY_THREADS`` (a whole number >= 1), else
the CPUs this process may run on, at most :data:`MAX_THREADS`; :func:`set_ray_threads` changes it
for this process (the suites' worker processes cast in one thread: they already fill the cores).
A batch is split only into chunks of at least :data:`MIN_RAYS_PER_CHUNK` rays: a cast first
computes the bounding angles of every geom (about 30 µs in the demo's model), and a thread's
hand-over costs about as much again, so small batches (a standing LiDAR's recast of the beams a
person crossed, about 100) are cast in the calling thread.
"""

from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor

import mujoco
import numpy as np

from gat_sim.errors import InvalidArgumentError

__all__ = [
    "MAX_THREADS",
    "MIN_RAYS_PER_CHUNK",
    "POSE_FIELDS",
    "RAY_THREADS_ENV",
    "RayCaster",
    "ray_threads",
    "set_ray_threads",
]

#: The environment variable that sets how many threads a batch of rays is cast on.
RAY_THREADS_ENV = "GAT_SIM_RAY_THREADS"
#: Most threads a batch is split over by default (a LiDAR scan's 2,880 rays in four chunks of
#: 720 already cost little more than the per-chunk setup).
MAX_THREADS = 4
#: Fewest rays per chunk (module docstring). Measured in the demo's room, from one point, on two
#: cores: 600 rays 407 µs in one call, 311 µs as two chunks; 2,000 rays 1,514 and 763 µs.
MIN_RAYS_PER_CHUNK = 256
#: The ``MjData`` fields ``mj_multiRay`` reads of a model of primitives and meshes (MuJoCo 4.1):
#: each body's bounding box, which rides on its inertial frame (``xipos``, ``ximat``), and each
#: geom's frame. Found by casting on a fresh data with fields copied in: without ``ximat``, 196 of
#: 2,880 beams in the demo's room hit something else; ``tests/test_raycast.py`` checks the split
#: cast against one call on a room with people and the arm moved.
POSE_FIELDS = ("xipos", "ximat", "geom_xpos", "geom_xmat")

_threads: int | None = None
_pool: ThreadPoolExecutor | None = None


def _default_threads() -> int:
    text = os.environ.get(RAY_THREADS_ENV)
    if text is None:
        try:
            cpus = len(os.sched_getaffinity(0))
        except AttributeError:  # not on Linux
            cpus = os.cpu_count() or 1
        return max(1, min(MAX_THREADS, cpus))
    try:
        n = int(text)
    except ValueError:
        n = 0
    if n < 1:
        raise InvalidArgumentError(f"{RAY_THREADS_ENV} must be a whole number >= 1, got {text!r}")
    return n


def ray_threads() -> int:
    """How many threads a large batch of rays is cast on in this process (module docstring)."""
    global _threads
    if _threads is None:
        _threads = _default_threads()
    return _threads


def set_ray_threads(n: int) -> None:
    """Cast batches on ``n`` threads from now on in this process (1: in the calling thread)."""
    global _threads, _pool
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise InvalidArgumentError(f"ray threads must be a whole number >= 1, got {n!r}")
    if _pool is not None and n != _threads:
        _pool.shutdown(wait=True)
        _pool = None
    _threads = n


def _forget_pool_in_child() -> None:
    """After a fork: the pool's threads are the parent's and do not run here; a child that
    splits a batch starts a pool of its own (without this it would wait on them for ever)."""
    global _pool
    _pool = None


os.register_at_fork(after_in_child=_forget_pool_in_child)


def _thread_pool(workers: int) -> ThreadPoolExecutor:
    global _pool
    if _pool is None:
        _pool = ThreadPoolExecutor(max_workers=workers, thread_name_prefix="gat-sim-rays")
    return _pool


class RayCaster:
    """``mj_multiRay`` of one model, split over :func:`ray_threads` threads for large batches.

    Args:
        model: The compiled model the rays are cast in.
    """

    def __init__(self, model: mujoco.MjModel) -> None:
        self.model = model
        self._splittable = model.nflex == 0 and model.nskin == 0
        self._datas: list[mujoco.MjData] = []  # one per extra thread, made when first needed

    def cast(
        self,
        data: mujoco.MjData,
        pnt: np.ndarray,
        vec: np.ndarray,
        geomgroup: np.ndarray | None,
        flg_static: bool,
        bodyexclude: int,
        geomid: np.ndarray,
        dist: np.ndarray,
        cutoff: float,
    ) -> None:
        """``mujoco.mj_multiRay(model, data, pnt, vec, geomgroup, flg_static, bodyexclude,
        geomid, dist, None, len(geomid), cutoff)``: the first hit of each ray from ``pnt`` along
        ``vec`` (flat, 3 per ray) into ``geomid`` (int32) and ``dist`` (float64), the same
        whatever the number of threads."""
        n = len(geomid)
        rays = np.ascontiguousarray(vec, dtype=np.float64).reshape(-1, 3)

        def cast_part(on: mujoco.MjData, a: int, b: int) -> None:  # rays a..b-1, on ``on``
            mujoco.mj_multiRay(
                self.model,
                on,
                pnt,
                rays[a:b].ravel(),
                geomgroup,
                flg_static,
                bodyexclude,
                geomid[a:b],
                dist[a:b],
                None,
                b - a,
                cutoff,
            )

        chunks = min(ray_threads(), n // MIN_RAYS_PER_CHUNK) if self._splittable else 1
        if chunks <= 1:
            cast_part(data, 0, n)
            return
        while len(self._datas) < chunks - 1:
            self._datas.append(mujoco.MjData(self.model))
        bounds = np.linspace(0, n, chunks + 1).round().astype(int).tolist()
        pool = _thread_pool(ray_threads() - 1)
        futures = []
        for k in range(1, chunks):
            own = self._datas[k - 1]
            for name in POSE_FIELDS:
                getattr(own, name)[:] = getattr(data, name)
            futures.append(pool.submit(cast_part, own, bounds[k], bounds[k + 1]))
        cast_part(data, 0, bounds[1])
        for f in futures:
            f.result()
