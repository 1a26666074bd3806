"""Where a suite's cells run: in this process, in a local process pool, or on a Dask cluster.

Every suite (E1 now, E2 and the transfer study as they land) maps one *cell function* (a
picklable, top-level function of one trial's parameters that returns its records) over the cells
still to do, and the client (this process) appends each cell's records to the suite's resumable
JSONL as the cell finishes. :func:`cell_map` is that one loop, whatever runs the cells:

- ``workers == 1`` and no Dask: in this process, in order;
- ``workers > 1``: a local :class:`concurrent.futures.ProcessPoolExecutor`, its workers (and a
  Dask cluster's) casting rays in one thread each (:func:`gat_sim.raycast.set_ray_threads`);
- ``dask="local:N"``: a :class:`distributed.LocalCluster` of N single-threaded worker processes
  on this machine;
- ``dask="tcp://HOST:PORT"`` (or ``HOST:PORT``): a running Dask scheduler, with workers on as
  many machines as you like (see the README for the commands).

The cells are the same function with the same arguments in every case, so a Dask run and a local
run give the same records (only their order in the file differs, as with the local pool); the
client alone writes the file. Dask is an optional extra (``pip install 'gat-sim[dask]'``).
"""

from __future__ import annotations

import logging
import re
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import Executor, Future, ProcessPoolExecutor, as_completed
from contextlib import contextmanager
from typing import Any, TypeVar

from gat_sim.errors import CellFailedError, InvalidArgumentError

__all__ = ["DASK_INSTALL_HINT", "cell_map", "check_dask_address"]

log = logging.getLogger(__name__)

#: How to install what ``--dask`` needs.
DASK_INSTALL_HINT = "pip install 'gat-sim[dask]'"
#: Seconds to wait for a scheduler given by address before giving up.
CONNECT_TIMEOUT_S = 30.0

_LOCAL = re.compile(r"^local:(\d+)$")
_ADDRESS = re.compile(r"^(tcp://)?[A-Za-z0-9_.\-\[\]:]+:\d+$")

Cell = TypeVar("Cell")
Result = TypeVar("Result")


def check_dask_address(text: str) -> str:
    """``text`` if it names a Dask cluster: ``local:N`` (N >= 1) or ``[tcp://]HOST:PORT``.

    Raises:
        InvalidArgumentError: anything else; the message shows the two valid forms.
    """
    m = _LOCAL.match(text)
    if m is not None:
        if int(m.group(1)) < 1:
            raise InvalidArgumentError(f"--dask local:N needs N >= 1, got {text!r}")
        return text
    if _ADDRESS.match(text) is None:
        raise InvalidArgumentError(
            f"--dask must be 'local:N' (a local cluster of N workers) or a scheduler address "
            f"'tcp://HOST:PORT', got {text!r}"
        )
    return text


def _local_workers(asked: int, cells: int, flag: str) -> int:
    """How many local worker processes to start: no more than there are cells (a worker with
    no cell is a process forked for nothing), with a warning when they outnumber the CPUs this
    process may use (they then share the cores)."""
    import os

    n = max(1, min(asked, cells))
    cpus = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    if cpus and n > cpus:
        log.warning("%s %d: %d worker processes on %d CPU(s) share the cores", flag, asked, n, cpus)
    return n


@contextmanager
def _dask_executor(address: str, cells: int) -> Iterator[Executor]:
    try:
        from distributed import Client, LocalCluster
    except ImportError:
        raise InvalidArgumentError(f"--dask needs the dask extra: {DASK_INSTALL_HINT}") from None
    m = _LOCAL.match(check_dask_address(address))
    if m is not None:
        import dask

        # Dask's nanny sets OMP/MKL/OPENBLAS_NUM_THREADS=1 in its workers; the local pool's
        # workers keep this process's BLAS threads, and numpy's reductions differ in the last
        # bit between thread counts (the NN's loss did). Local workers spawn with this
        # process's environment, so a local cluster's records are the local pool's exactly.
        # It also sets MALLOC_TRIM_THRESHOLD_=65536 (glibc hands freed memory back to the OS at
        # 64 KiB): a trial allocates and frees many small arrays, and on 30 E2 trials (gat and
        # llm_dyn, with_prior, seed 0) one worker spent 45 s of system CPU with it, 14 s
        # without, 5 s inline.
        environ = dict(dask.config.get("distributed.nanny.pre-spawn-environ"))
        for name in (
            "OMP_NUM_THREADS",
            "MKL_NUM_THREADS",
            "OPENBLAS_NUM_THREADS",
            "MALLOC_TRIM_THRESHOLD_",
        ):
            environ.pop(name, None)
        # The workers' statistical profiler walks the task thread's stack every 10 ms, under
        # the GIL; a suite never reads that profile (there is no dashboard).
        settings = {
            "distributed.nanny.pre-spawn-environ": environ,
            "distributed.worker.profile.enabled": False,
        }
        with dask.config.set(settings):
            cluster = LocalCluster(
                n_workers=_local_workers(int(m.group(1)), cells, "--dask local:N"),
                threads_per_worker=1,
                processes=True,
                dashboard_address=None,
            )
        try:
            with Client(cluster) as client:
                yield client.get_executor()
        finally:
            cluster.close()
        return
    try:
        client = Client(address, timeout=CONNECT_TIMEOUT_S)
    except OSError as err:
        raise InvalidArgumentError(f"cannot reach the Dask scheduler at {address}: {err}") from None
    with client:
        yield client.get_executor()


def cell_map(
    fn: Callable[..., Result],
    cells: Sequence[Cell],
    on_result: Callable[[Cell, Result], None],
    *,
    workers: int = 1,
    dask: str | None = None,
    **kwargs: Any,
) -> None:
    """Run ``fn(*cell, **kwargs)`` for every cell and hand each result to ``on_result`` in this
    process as soon as it is ready (in finishing order; in cell order when run inline).

    Args:
        fn: The cell function (top-level, so that it pickles).
        cells: The cells to run, each a tuple of ``fn``'s positional arguments.
        on_result: Called with (cell, result) in this process: the suite's writer.
        workers: Local worker processes when ``dask`` is None (1: in this process).
        dask: ``local:N`` or a scheduler address (see the module docstring).
        **kwargs: Passed to every call of ``fn``.

    Raises:
        CellFailedError: a cell raised (the cells not started are dropped and, in a local pool,
            the running ones killed; those finished were handed to ``on_result``).
        InvalidArgumentError: a bad ``workers`` or ``dask``, a missing dask extra, an
            unreachable scheduler.
    """
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise InvalidArgumentError(f"--workers must be an integer >= 1, got {workers!r}")
    if dask is None and (workers == 1 or len(cells) <= 1):
        for done, cell in enumerate(cells):
            try:
                result = fn(*_args(cell), **kwargs)
            except Exception as err:
                raise _failed(cell, err, done) from err
            on_result(cell, result)
        return
    if dask is not None:
        with _dask_executor(dask, len(cells)) as executor:
            _drain(executor, fn, cells, on_result, kwargs)
        return
    pool = ProcessPoolExecutor(
        max_workers=_local_workers(workers, len(cells), "--workers"),
        initializer=_ignore_interrupts,
    )
    try:
        _drain(pool, fn, cells, on_result, kwargs)
    except BaseException:
        _stop(pool)
        raise
    pool.shutdown(wait=True)


def _ignore_interrupts() -> None:
    """In a pool worker: leave Ctrl-C to the client. A terminal sends SIGINT to the whole
    process group, and a worker that takes it fails its cell and goes on to the next one it
    holds; the client stops the workers instead (:func:`_stop`)."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _stop(pool: ProcessPoolExecutor) -> None:
    """Stop a local pool now: the cells not started are dropped and the running ones killed
    (a suite that stops, on Ctrl-C or on a failed cell, throws their results away; the cells
    finished before are in its log). Waiting for them took up to a whole cell (23 s of E2)."""
    # CPython's pid -> Process map (Python 3.14 has pool.terminate_workers() for this).
    procs = list((getattr(pool, "_processes", None) or {}).values())
    pool.shutdown(wait=False, cancel_futures=True)
    for proc in procs:
        proc.terminate()
    for proc in procs:
        proc.join(timeout=5.0)


def _failed(cell: Any, err: Exception, done: int) -> CellFailedError:
    """The error a suite stops with when ``cell`` raised ``err`` (its traceback logged)."""
    log.error("cell %r raised", cell, exc_info=err)
    return CellFailedError(
        f"cell {cell!r} raised {type(err).__name__}: {err} (the {done} cell(s) finished before "
        "it are kept; fix the cause and run the same command again to resume)"
    )


def _one_ray_thread(fn: Callable[..., Result], *args: Any, **kwargs: Any) -> Result:
    """``fn(*args, **kwargs)`` in a worker process that casts its rays in one thread: the
    workers already fill the cores (:mod:`gat_sim.raycast`; the results are the same)."""
    from gat_sim.raycast import set_ray_threads  # here: importing it imports mujoco

    set_ray_threads(1)
    return fn(*args, **kwargs)


def _args(cell: Any) -> tuple[Any, ...]:
    return tuple(cell) if isinstance(cell, tuple) else (cell,)


def _drain(
    executor: Executor,
    fn: Callable[..., Any],
    cells: Sequence[Any],
    on_result: Callable[[Any, Any], None],
    kwargs: dict[str, Any],
) -> None:
    futures: dict[Future[Any], Any] = {
        executor.submit(_one_ray_thread, fn, *_args(cell), **kwargs): cell for cell in cells
    }
    done = 0
    try:
        for future in as_completed(futures):
            try:
                result = future.result()
            except Exception as err:
                raise _failed(futures[future], err, done) from err
            on_result(futures[future], result)
            done += 1
    finally:
        # Cells not started yet are dropped at once: leaving the executor would otherwise run
        # every one of them first (and throw their results away).
        for future in futures:
            future.cancel()
