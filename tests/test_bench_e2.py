"""benchmarks/bench_e2.py's stages: the people tracker counted once, apart from execution.

The benchmark wraps module globals (the env's step, the tracker's attachment), so it runs in a
process of its own here.
"""

import os
import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "benchmarks" / "bench_e2.py"
_ROW = re.compile(r"^(\S+ i\d+ s\d+)\s+((?:-?[\d.]+\s+)+)\(cpu")


def _rows(stdout: str) -> tuple[list[str], dict[str, list[float]]]:
    lines = stdout.splitlines()
    header = next(line for line in lines if line.startswith("run "))
    # A 24-character label, then the stages in columns of 14 and the total in one of 10.
    body = header[24:-10]
    stages = [body[k : k + 14].strip() for k in range(0, len(body), 14)] + [header[-10:].strip()]
    rows = {}
    for line in lines:
        m = _ROW.match(line)
        if m:
            rows[m.group(1)] = [float(v) for v in m.group(2).split()]
    return stages, rows


def test_tracker_is_a_stage_of_its_own_and_nothing_is_counted_twice():
    env = {**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}
    out = subprocess.run(
        [sys.executable, str(SCRIPT), "--methods", "gat", "llm_stat", "--instructions", "i01"],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
        check=True,
    ).stdout
    stages, rows = _rows(out)
    assert stages[-1] == "total" and "tracker" in stages and "execution" in stages
    assert set(rows) == {"gat i01 s0", "llm_stat i01 s0"}
    tracker = stages.index("tracker")
    # GAT's closed loop reads the people tracker; llm_stat's (no people-aware policy) does not.
    assert rows["gat i01 s0"][tracker] > 0.0
    assert rows["llm_stat i01 s0"][tracker] == 0.0
    for values in rows.values():
        *parts, total = values
        # "other" is the total less the timed stages: a stage counted twice drives it below 0.
        assert all(v >= -0.01 for v in parts), dict(zip(stages, values, strict=True))
        assert abs(sum(parts) - total) <= 0.01 * len(parts)
