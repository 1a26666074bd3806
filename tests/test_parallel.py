"""Tests of experiments.parallel: the same cells give the same results inline, in a local pool
and on a Dask local cluster."""

import os

import pytest

from experiments.parallel import cell_map, check_dask_address
from gat_sim.errors import CellFailedError, InvalidArgumentError


def square_plus(x: int, y: int, *, offset: int = 0) -> list[int]:
    return [x * x + y + offset]


CELLS = [(1, 2), (3, 4), (5, 6), (7, 8)]
EXPECTED = {(x, y): [x * x + y + 10] for x, y in CELLS}


def _collect(**kwargs) -> dict:
    out: dict = {}
    cell_map(square_plus, CELLS, out.__setitem__, offset=10, **kwargs)
    return out


def test_inline_and_a_local_pool_give_the_same_results():
    assert _collect() == EXPECTED
    assert _collect(workers=2) == EXPECTED


@pytest.mark.slow
def test_a_dask_local_cluster_gives_the_same_results():
    pytest.importorskip("distributed")
    assert _collect(dask="local:2") == EXPECTED


BLAS_THREADS = ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS")


def blas_thread_settings(k: int) -> list:
    return [os.environ.get(name) for name in BLAS_THREADS]


@pytest.mark.slow
def test_dask_local_workers_keep_the_blas_threads_of_the_local_pool(monkeypatch):
    # Dask's nanny would set them to 1; numpy's reductions then differ in the last bit from the
    # local pool's (the NN's loss in E1 records did).
    pytest.importorskip("distributed")
    monkeypatch.setenv("OPENBLAS_NUM_THREADS", "2")
    monkeypatch.delenv("OMP_NUM_THREADS", raising=False)
    monkeypatch.delenv("MKL_NUM_THREADS", raising=False)
    out: dict = {}
    cell_map(blas_thread_settings, [(0,), (1,)], out.__setitem__, dask="local:1")
    assert out == {(0,): [None, None, "2"], (1,): [None, None, "2"]}


def test_bad_workers_and_addresses_are_refused_with_the_valid_forms():
    with pytest.raises(InvalidArgumentError, match="--workers must be an integer >= 1"):
        _collect(workers=0)
    for bad in ("local:0", "local:x", "my cluster", ""):
        with pytest.raises(InvalidArgumentError, match="--dask"):
            check_dask_address(bad)
    assert check_dask_address("tcp://10.0.0.5:8786") == "tcp://10.0.0.5:8786"
    assert check_dask_address("scheduler:8786") == "scheduler:8786"
    assert check_dask_address("local:4") == "local:4"


def mark_and_fail_on_one(x: int, folder: str) -> list[int]:
    """Writes a file per cell it runs; cell 1 raises; the others take 0.2 s."""
    import pathlib
    import time

    pathlib.Path(folder, f"ran_{x}").touch()
    if x == 1:
        raise RuntimeError("a bug in cell 1")
    time.sleep(0.2)
    return [x]


@pytest.mark.parametrize("workers", [1, 2])
def test_a_cell_that_raises_stops_the_suite_names_the_cell_and_runs_no_more_cells(
    tmp_path, workers
):
    got: list = []
    with pytest.raises(CellFailedError, match=r"cell \(1,\) raised RuntimeError: a bug in cell 1"):
        cell_map(
            mark_and_fail_on_one,
            [(x,) for x in range(30)],
            lambda cell, r: got.append(r),
            workers=workers,
            folder=str(tmp_path),
        )
    ran = len(list(tmp_path.glob("ran_*")))
    # The cells not started were dropped, not run to be thrown away (a local pool has handed a
    # few to its workers' queue ahead; those run).
    assert ran <= 8
    assert all(r != [1] for r in got)


def sleep_and_note_pid(seconds: float, *, folder: str) -> int:
    """A cell that writes its worker's pid, then sleeps."""
    import time
    from pathlib import Path

    Path(folder, f"pid_{os.getpid()}").write_text("")
    time.sleep(seconds)
    return os.getpid()


def _interrupt(cell, result):
    raise KeyboardInterrupt  # as Ctrl-C lands in the client while it hands out a result


def test_ctrl_c_stops_a_local_pools_running_cells_at_once(tmp_path):
    import time

    cells = [(0.0,), (60.0,), (60.0,), (60.0,)]
    t0 = time.perf_counter()
    with pytest.raises(KeyboardInterrupt):
        cell_map(sleep_and_note_pid, cells, _interrupt, workers=2, folder=str(tmp_path))
    # Not a timing target: the two 60 s cells are not waited for, their workers are gone.
    assert time.perf_counter() - t0 < 30.0
    pids = [int(p.name.split("_")[1]) for p in tmp_path.glob("pid_*")]
    assert pids
    for pid in pids:
        with pytest.raises(ProcessLookupError):
            os.kill(pid, 0)


def worker_pid(x: int) -> list[int]:
    return [os.getpid()]


def test_a_pool_starts_no_more_workers_than_cells_and_warns_beyond_the_cpus(caplog):
    pids: set = set()
    cell_map(worker_pid, [(1,), (2,)], lambda cell, r: pids.update(r), workers=12)
    assert 1 <= len(pids) <= 2  # two cells: at most two workers, not twelve
    cpus = len(os.sched_getaffinity(0))
    caplog.clear()
    cell_map(worker_pid, [(k,) for k in range(cpus + 1)], lambda c, r: None, workers=cpus + 1)
    assert f"{cpus + 1} worker processes on {cpus} CPU(s) share the cores" in caplog.text
