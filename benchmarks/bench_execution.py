"""Real-time factor of executing a full disinfection plan, physics mode and kinematic mode.

The plan: on a sampled 12-object scene (seed 0 by default, no cameras rendered), visit every object
in nearest-neighbour order over the geodesic distance matrix of the approach poses (the spatial
level's graph G, from the robot's start), and at each one NAVIGATE, PERCEIVE, UVC_ON, DISINFECT
each of its surfaces (analytic dwell), UVC_OFF. The same plan is executed in both modes from the
same start; the script prints, per mode, simulated time, wall time, the real-time factor
(simulated / wall), the same without the sweep planning (IK and sweep planning happen inside
DISINFECT, during execution), the surfaces disinfected, the subtasks that failed, and the ratio of the real-time
factor to the issue's aim (physics 50x, kinematic 500x), and in physics mode the overhead of the
execution loop over a replay of the same ``mj_step`` calls with the same controls, bare, in the
same run (``overhead vs bare mj_step``), by wall time and by this process's CPU time (the
steadier one when other jobs share the machine: a loaded machine stretches wall times unevenly).
Each subtask's calls are replayed right after the subtask, from a copy of the state it started
in: a machine whose speed drifts over the minute of a run moves both sides alike. (With one
replay of the whole log after the execution, the loop's own ``mj_step`` calls took 1.07-1.25
times as long as the replay's, and the overhead moved by as much from run to run.) Beside them,
the wall time of the same ``mj_step`` calls timed inside the loop as it ran: 0.97-1.11 times
the interleaved replays' on this machine (likely what the Python between the steps does to the
caches, which the bare replay does not pay; not measured apart).
Wall times are of this process on this machine: one thread, but for the batches of rays (the
dose's occlusion tests, the LiDAR's scans) that :mod:`gat_sim.raycast` splits over the cores
(``GAT_SIM_RAY_THREADS``; the CPU time counts every thread's).

Usage (from the repository root)::

    python benchmarks/bench_execution.py [--seed 0] [--objects 12] [--bystanders 2]
                                         [--modes physics kinematic]
"""

from __future__ import annotations

import argparse
import math
import os
import time
from typing import Any

import mujoco
import numpy as np

from experiments.arguments import non_negative_int, positive_int
from gat_sim.executor import ExecutionMode, Executor, ExecutorConfig, SubtaskResult
from gat_sim.fsm import ExecState
from gat_sim.scene import sample_scene
from gat_sim.tasks import Op, Subtask

AIM = {ExecutionMode.PHYSICS: 50.0, ExecutionMode.KINEMATIC: 500.0}


def nearest_neighbour(names: list[str], dist: np.ndarray) -> list[str]:
    """Visit order from node 0 (the robot), always to the nearest unvisited reachable node."""
    left = set(range(1, len(names)))
    order, cur = [], 0
    while left:
        nxt = min(left, key=lambda j: dist[cur, j])
        if not math.isfinite(dist[cur, nxt]):
            break
        order.append(names[nxt])
        left.remove(nxt)
        cur = nxt
    return order


def full_plan(ex: Executor) -> list[Subtask]:
    objects = [o.id for o in ex.scene.objects]
    reachable = []
    for oid in objects:
        try:
            ex.approach_pose_of(oid)
            reachable.append(oid)
        except Exception:
            print(f"  (no approach pose for {oid}; left out of the plan)")
    names, dist, _, _ = ex.planning_graph(reachable)
    seq: list[Subtask] = []
    for oid in nearest_neighbour(names, dist):
        seq.append(Subtask(Op.NAVIGATE, target=oid))
        seq.append(Subtask(Op.PERCEIVE, target=oid))
        seq.append(Subtask(Op.UVC_ON))
        for s in ex.scene.object(oid).surfaces():
            seq.append(Subtask(Op.DISINFECT, target=s.id))
        seq.append(Subtask(Op.UVC_OFF))
    return seq


class InterleavedReplay:
    """Times each subtask's ``mj_step`` calls bare, right after the subtask ran.

    Installed as the executor's ``execute`` (which :meth:`Executor.run` calls for each subtask):
    before a subtask, the state is copied into a scratch ``MjData``; after it, the subtask's
    slice of the control log is replayed there (the same controls, the same ``mj_step`` calls,
    with no Python around them). Sums wall and CPU time [s] of the execution (less the sweep
    planning inside it, whose CPU time ``planning_cpu[0]`` sums) and of the replays.
    """

    def __init__(
        self, ex: Executor, log: list[tuple[np.ndarray, int]], planning_cpu: list[float]
    ) -> None:
        self.ex, self.log, self.planning_cpu = ex, log, planning_cpu
        self.scratch = mujoco.MjData(ex.model)
        self.exec_s = self.exec_cpu_s = self.bare_s = self.bare_cpu_s = 0.0
        self._execute = ex.execute
        ex.execute = self.execute  # type: ignore[method-assign]

    def execute(self, subtask: Subtask, step: int) -> SubtaskResult:
        ex, m, d = self.ex, self.ex.model, self.scratch
        mujoco.mj_copyData(d, m, ex.data)
        first = len(self.log)
        plan_wall, plan_cpu = ex.sweeps.planning_wall_s, self.planning_cpu[0]
        t0, c0 = time.perf_counter(), time.process_time()
        result = self._execute(subtask, step)
        self.exec_s += time.perf_counter() - t0 - (ex.sweeps.planning_wall_s - plan_wall)
        self.exec_cpu_s += time.process_time() - c0 - (self.planning_cpu[0] - plan_cpu)
        t0, c0 = time.perf_counter(), time.process_time()
        for ctrl, n in self.log[first:]:
            d.ctrl[:] = ctrl
            mujoco.mj_step(m, d, n)
        self.bare_s += time.perf_counter() - t0
        self.bare_cpu_s += time.process_time() - c0
        return result


def run(mode: ExecutionMode, seed: int, n_objects: int, n_bystanders: int) -> None:
    scene = sample_scene(seed, n_objects=n_objects, n_bystanders=n_bystanders)
    t0 = time.perf_counter()
    ex = Executor(scene, ExecutorConfig(mode=mode))
    setup = time.perf_counter() - t0
    plan = full_plan(ex)
    log: list[tuple[np.ndarray, int]] = []
    if mode is ExecutionMode.PHYSICS:
        ex.control.ctrl_log = log
    planning_cpu = [0.0]  # CPU time [s] of the sweep planning (the executor measures its wall)
    plan_sweep = ex.sweeps.plan

    def timed_planning(*args: Any, **kwargs: Any) -> Any:
        c = time.process_time()
        try:
            return plan_sweep(*args, **kwargs)
        finally:
            planning_cpu[0] += time.process_time() - c

    ex.sweeps.plan = timed_planning  # type: ignore[method-assign]
    replay = InterleavedReplay(ex, log, planning_cpu) if mode is ExecutionMode.PHYSICS else None
    t1 = time.perf_counter()
    results = ex.run(plan)
    wall = time.perf_counter() - t1 - (replay.bare_s if replay is not None else 0.0)
    planning = ex.sweeps.planning_wall_s
    sim = ex.time_s
    done = ex.dose.disinfected()
    n_dis = sum(1 for sub in plan if sub.op is Op.DISINFECT)
    failed = [r for r in results if r.state in (ExecState.REPLANNING, ExecState.FAILED)]
    rtf = sim / wall
    rtf_exec = sim / max(wall - planning, 1e-9)
    print(
        f"{mode.value:9s}  sim {sim:7.1f} s  wall {wall:6.2f} s (of which sweep planning"
        f" {planning:5.2f} s; setup {setup:4.2f} s)  RTF {rtf:7.1f}x  (execution only"
        f" {rtf_exec:7.1f}x)  aim {AIM[mode]:.0f}x  ratio {rtf / AIM[mode]:5.2f}"
        f" ({rtf_exec / AIM[mode]:5.2f})"
    )
    print(
        f"           subtasks {len(results)}/{len(plan)}, failed {len(failed)}"
        f" ({', '.join(sorted({str(r.subtask.target) for r in failed})) or '-'}),"
        f" surfaces disinfected {sum(done.values())}/{n_dis},"
        f" violations {len(ex.fsm.violations)}, final state {ex.fsm.state.value}"
    )
    if replay is not None:
        calls = sum(n for _, n in log)
        execution, bare = replay.exec_s, replay.bare_s
        print(
            f"           {len(log)} control calls ({calls} mj_step substeps): execution"
            f" {execution:.2f} s, bare mj_step replays {bare:.2f} s;"
            f" overhead vs bare mj_step: {execution / bare:.2f}"
        )
        print(
            f"           CPU time: execution {replay.exec_cpu_s:.2f} s, bare replays"
            f" {replay.bare_cpu_s:.2f} s; overhead vs bare mj_step (CPU):"
            f" {replay.exec_cpu_s / replay.bare_cpu_s:.2f}"
            f"  (load average {os.getloadavg()[0]:.1f})"
        )
        inside = ex.control.step_wall_s
        print(
            f"           the same mj_step calls inside the loop: {inside:.2f} s"
            f" ({inside / bare:.2f} x the replays); execution / them: {execution / inside:.2f}"
        )


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seed", type=non_negative_int, default=0)
    parser.add_argument("--objects", type=positive_int, default=12)
    parser.add_argument("--bystanders", type=non_negative_int, default=2)
    parser.add_argument(
        "--modes",
        nargs="+",
        default=["kinematic", "physics"],
        choices=[m.value for m in ExecutionMode],
    )
    args = parser.parse_args()
    print(
        f"scene seed {args.seed}, {args.objects} objects, {args.bystanders} bystanders, no cameras"
    )
    for m in args.modes:
        run(ExecutionMode(m), args.seed, args.objects, args.bystanders)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
