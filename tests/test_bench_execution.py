"""benchmarks/bench_execution.py: its bare replay runs the same mj_step calls as the loop."""

import importlib.util
import sys
from pathlib import Path

import numpy as np

from gat_sim.executor import ExecutionMode, Executor, ExecutorConfig
from gat_sim.scene import sample_scene

SCRIPT = Path(__file__).resolve().parents[1] / "benchmarks" / "bench_execution.py"
_spec = importlib.util.spec_from_file_location("bench_execution", SCRIPT)
assert _spec is not None and _spec.loader is not None
bench_execution = importlib.util.module_from_spec(_spec)
sys.modules["bench_execution"] = bench_execution
_spec.loader.exec_module(bench_execution)


def test_each_subtask_is_replayed_from_its_start_to_the_state_the_loop_left():
    """After every subtask the replay's state is the executor's, bit for bit: the replay steps
    the calls the loop made, with its controls, from the state the subtask began in."""
    ex = Executor(
        sample_scene(0, n_objects=2, n_bystanders=2), ExecutorConfig(mode=ExecutionMode.PHYSICS)
    )
    log: list[tuple[np.ndarray, int]] = []
    ex.control.ctrl_log = log
    plan = bench_execution.full_plan(ex)[:5]  # NAVIGATE, PERCEIVE, UVC_ON, two DISINFECTs
    replay = bench_execution.InterleavedReplay(ex, log, [0.0])
    calls = []
    for k, sub in enumerate(plan):
        ex.execute(sub, k)  # the replay's, installed on the executor
        calls.append(len(log))
        np.testing.assert_array_equal(replay.scratch.qpos, ex.data.qpos)
        np.testing.assert_array_equal(replay.scratch.qvel, ex.data.qvel)
        assert replay.scratch.time == ex.data.time
    assert calls[0] > 100 and calls[-1] > calls[2]  # the NAVIGATE and the DISINFECTs stepped
    assert replay.bare_s > 0 and replay.exec_s > replay.bare_s
