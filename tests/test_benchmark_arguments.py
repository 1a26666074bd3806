"""The benchmark scripts refuse bad counts in one line (exit 2) and answer --help, from any folder."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

BENCHMARKS = Path(__file__).resolve().parents[1] / "benchmarks"


def _run(tmp_path: Path, script: str, *argv: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, str(BENCHMARKS / script), *argv],
        cwd=tmp_path,  # not the repository root
        capture_output=True,
        text=True,
        timeout=120,
    )


@pytest.mark.slow
@pytest.mark.parametrize(
    ("script", "argv", "message"),
    [
        (
            "bench_dose.py",
            ["--repeats", "0"],
            "argument --repeats: expected an integer >= 1, got 0",
        ),
        ("bench_lidar.py", ["--repeats", "-3"], "argument --repeats: expected an integer >= 1"),
        ("bench_scene.py", ["--seeds", "0"], "argument --seeds: expected an integer >= 1, got 0"),
        ("bench_gat.py", ["--sizes", "0"], "argument --sizes: expected an integer >= 1, got 0"),
        ("bench_tsp.py", ["--no-reference", "--instances", "nosuch"], "unknown TSPLIB instances"),
    ],
)
def test_a_bad_count_or_name_is_a_one_line_error(tmp_path, script, argv, message):
    if script == "bench_tsp.py":  # a folder of one instance, not ../shared (absent in a clone)
        (tmp_path / "tiny.json").write_text(
            json.dumps(
                {"name": "tiny4", "dimension": 4, "edge_weight_type": "EUC_2D",
                 "best_known_cost": 4.0, "coords": [[0, 0], [1, 0], [1, 1], [0, 1]]}
            )
        )  # fmt: skip
        argv = [*argv, "--tsplib", str(tmp_path)]
    done = _run(tmp_path, script, *argv)
    assert done.returncode in (1, 2) and "Traceback" not in done.stderr
    assert message in done.stderr


@pytest.mark.slow
def test_the_prompt_benchmark_answers_help_instead_of_running():
    done = _run(Path.cwd(), "bench_llm_prompt.py", "--help")
    assert done.returncode == 0 and done.stdout.startswith("usage: bench_llm_prompt.py")
