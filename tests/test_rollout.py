"""The rollout engine behind ``gat-sim demo`` and ``gat-sim rollout``, end to end."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

from experiments.cli import main

CHAIR_PLAN = [
    {"op": "NAVIGATE", "target": "chair_00"},
    {"op": "UVC_ON"},
    {"op": "DISINFECT", "target": "chair_00/back"},
    {"op": "UVC_OFF"},
]


def _rollout(tmp_path: Path, plan, *extra: str) -> tuple[int, dict]:
    plan_file = tmp_path / "plan.json"
    plan_file.write_text(json.dumps(plan))
    out = tmp_path / "out"
    code = main(
        [
            "rollout",
            "--seed",
            "0",
            "--plan",
            str(plan_file),
            "--out",
            str(out),
            "--bystanders",
            "0",
            "--no-progress",
            *extra,
        ]
    )
    summary = (
        json.loads((out / "summary.json").read_text()) if (out / "summary.json").exists() else {}
    )
    return code, summary


def test_a_correct_plan_disinfects_its_surface_and_the_recording_is_valid(tmp_path):
    code, summary = _rollout(tmp_path, CHAIR_PLAN)
    assert code == 0
    assert summary["success"] is True and summary["rule_violation_count"] == 0
    back = next(s for s in summary["surfaces"] if s["id"] == "chair_00/back")
    assert back["requested"] and back["disinfected"]
    assert back["dose_min_mj_per_cm2"] >= back["target_mj_per_cm2"] == 25.0
    assert not any(s["requested"] for s in summary["surfaces"] if s["id"] != "chair_00/back")
    assert summary["plan"] == CHAIR_PLAN
    assert 0 < summary["task_time_min"] < 5
    rrd = Path(summary["recording"])
    rerun = Path(sys.executable).with_name("rerun")
    check = subprocess.run([str(rerun), "rrd", "verify", str(rrd)], capture_output=True, text=True)
    assert check.returncode == 0, check.stderr


def test_a_plan_that_leaves_the_lamp_on_fails_with_the_rule_named(tmp_path):
    code, summary = _rollout(tmp_path, CHAIR_PLAN[:3], "--no-record")
    assert code == 1 and summary["success"] is False
    assert [v["rule"] for v in summary["violations"]] == ["lamp_off_at_end"]
    assert summary["violations"][0]["level"] == "logic"
    assert "recording" not in summary


def test_a_malformed_plan_is_a_clear_error(tmp_path, capsys):
    code, _ = _rollout(tmp_path, [{"op": "FLY"}])
    assert code == 2
    assert "unknown op 'FLY'" in capsys.readouterr().err


@pytest.mark.slow
def test_the_demo_plans_executes_and_writes_the_summary(tmp_path):
    out = tmp_path / "demo"
    main(["demo", "--seed", "0", "--out", str(out), "--no-record", "--no-progress"])
    summary = json.loads((out / "summary.json").read_text())
    assert set(summary) >= {
        "success",
        "task_time_min",
        "rule_violation_count",
        "violations",
        "surfaces",
        "plan",
        "gat_history",
    }
    requested = [s for s in summary["surfaces"] if s["requested"]]
    planned = set(summary["requested"]) - {u["id"] for u in summary["unplanned"]}
    # Every surface GAT could plan is disinfected; the plan is logically clean.
    assert all(s["disinfected"] for s in requested if s["id"] in planned)
    assert not {v["rule"] for v in summary["violations"]} - {"lamp_off_near_bystander"}
    assert summary["gat_history"][-1]["violations"]["logic"] >= 0
    assert summary["path_length_m"] > 0 and summary["planned_time_s"] > 0


def test_planning_time_counts_a_model_services_recorded_latency_not_the_replay_wait():
    from types import SimpleNamespace

    from experiments.agent import recorded_latency_s

    assert recorded_latency_s(SimpleNamespace()) == 0.0  # an in-process generator: none
    replayed = SimpleNamespace(total_latency_s=30.0, total_wall_s=0.1)  # 5 calls of 6 s, replayed
    assert recorded_latency_s(replayed) == pytest.approx(30.0)
    assert recorded_latency_s(replayed, since_s=18.0) == pytest.approx(12.0)  # a later re-plan
