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


def _readme_demo_block() -> list[str]:
    """The lines of the README's "What the demo prints" block."""
    text = (Path(__file__).resolve().parents[1] / "README.md").read_text(encoding="utf-8")
    section = text.split("## What the demo prints", 1)[1]
    return section.split("```", 2)[1].strip().splitlines()


@pytest.mark.slow
def test_the_demo_plans_executes_and_writes_the_summary(tmp_path, capsys):
    out = tmp_path / "demo"
    main(["demo", "--seed", "0", "--out", str(out), "--no-record", "--no-progress"])
    printed = capsys.readouterr().out.strip().splitlines()
    # What the README says the demo prints, but for the recording this run leaves out.
    readme = _readme_demo_block()
    assert printed[:-1] == readme[:-1]
    assert readme[-1] == (
        "wrote out/demo/summary.json, out/demo/overview.png and out/demo/rollout.rrd"
    )
    assert printed[-1] == f"wrote {out / 'summary.json'} and {out / 'overview.png'}"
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


def _one_line_error(capsys) -> str:
    err = capsys.readouterr().err.strip()
    assert "Traceback" not in err and len(err.splitlines()) == 1, err
    return err


def test_a_bad_dwell_in_the_last_disinfect_is_refused_before_anything_runs(tmp_path, capsys):
    # Issue 17.2: the bad subtask was found only when reached, after the rest had run.
    out = tmp_path / "out"
    out.mkdir()
    (out / "summary.json").write_text('{"old": true}')
    plan = [*CHAIR_PLAN[:3], {"op": "DISINFECT", "target": "chair_00/seat", "dwell_s": 4000.0}]
    code, summary = _rollout(tmp_path, [*plan, {"op": "UVC_OFF"}])
    assert code == 2 and summary == {"old": True}  # the folder is as it was
    err = _one_line_error(capsys)
    assert "1 of 5 subtask(s) cannot be executed, nothing was run" in err
    assert "subtask 3 (DISINFECT chair_00/seat): dwell_s 4000.0 s exceeds" in err
    assert not (out / "rollout.rrd").exists()


def test_an_unknown_target_is_a_known_target_violation_not_an_abort(tmp_path):
    plan = [*CHAIR_PLAN[:3], {"op": "DISINFECT", "target": "chair_99/seat"}, CHAIR_PLAN[3]]
    code, summary = _rollout(tmp_path, plan, "--no-record")
    assert code == 0
    assert [v["rule"] for v in summary["violations"]] == ["known_target"]
    assert summary["violations"][0]["step"] == 3
    assert [u["subtask"] for u in summary["unknown_targets"]] == [plan[3]]
    assert summary["requested"] == ["chair_00/back"] and summary["executed_subtasks"] == 5


def test_an_empty_plan_is_refused_not_reported_as_success(tmp_path, capsys):
    code, summary = _rollout(tmp_path, [])
    assert code == 2 and summary == {}
    assert "the plan has no subtasks; nothing to execute" in _one_line_error(capsys)


def test_a_plan_that_requests_no_surface_is_refused(tmp_path, capsys):
    code, summary = _rollout(tmp_path, [{"op": "NAVIGATE", "target": "chair_00"}])
    assert code == 2 and summary == {}
    assert "requests no surface of this scene" in _one_line_error(capsys)


def test_a_plan_that_goes_on_past_the_episodes_end_is_reported(tmp_path, capsys):
    extra = {"op": "NAVIGATE", "target": "chair_00"}
    code, summary = _rollout(tmp_path, [*CHAIR_PLAN, extra], "--no-record")
    assert code == 0 and summary["success"] is True
    assert summary["executed_subtasks"] == 4 and summary["not_executed"] == [extra]
    assert summary["ended_early"] == "every requested surface disinfected and the lamp off"
    assert "the episode ended after subtask 3 of 5" in capsys.readouterr().out


def test_an_interrupted_rerun_leaves_no_stale_summary(tmp_path, monkeypatch):
    # Issue 17.3: the previous run's summary.json survived beside the new recording.
    import experiments.rollout as rollout

    code, first = _rollout(tmp_path, CHAIR_PLAN)
    assert code == 0 and first["success"] is True

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(rollout, "run_plan", interrupted)
    code, summary = _rollout(tmp_path, CHAIR_PLAN)
    assert code == 130 and summary == {}
    assert not (tmp_path / "out" / "summary.json").exists()
    assert [p.name for p in (tmp_path / "out").iterdir()] == ["rollout.rrd"]


def test_a_plan_file_that_is_not_utf8_is_a_one_line_error(tmp_path, capsys):
    plan_file = tmp_path / "plan.json"
    plan_file.write_bytes(b'[{"op": "UVC_ON", "x": "\xff\xfe"}]')
    argv = ["rollout", "--seed", "0", "--plan", str(plan_file), "--out", str(tmp_path / "o")]
    assert main([*argv, "--no-progress"]) == 2
    assert "not UTF-8 text (byte 24" in _one_line_error(capsys)


#: What ``gat-sim plan --seed 0`` records of its scene (``experiments.plan_files.PLAN_SCENE_KEYS``).
SEED_0_SCENE = {
    "seed": 0,
    "scenario": "with_prior",
    "pathogen": "sars_cov_2",
    "prior_moved": 0,
    "prior_added": 0,
    "prior_removed": 0,
}


@pytest.mark.parametrize(
    ("recorded", "message"),
    [
        ({"seed": 5}, "was planned with --seed 5, this rollout has --seed 0: pass --seed 5"),
        (
            {"scenario": "no_prior"},
            "was planned with --scenario no_prior, this rollout has --scenario with_prior: pass "
            "--scenario no_prior",
        ),
        (
            {"pathogen": "e_coli"},
            "was planned with --pathogen e_coli, this rollout has --pathogen sars_cov_2: pass "
            "--pathogen e_coli",
        ),
        (
            {"prior_moved": 2},
            "was planned with --prior-moved 2, this rollout has --prior-moved 0: pass "
            "--prior-moved 2",
        ),
    ],
)
def test_a_plan_made_on_another_scene_is_refused_naming_both_values_and_the_flag(
    tmp_path, capsys, recorded, message
):
    code, summary = _rollout(tmp_path, {"sequence": CHAIR_PLAN, **SEED_0_SCENE, **recorded})
    assert code == 2 and summary == {}
    err = _one_line_error(capsys)
    assert err == f"gat-sim rollout: error: {tmp_path / 'plan.json'} {message} (or plan again)"


def test_a_recorded_scene_value_of_the_wrong_type_is_a_format_error(tmp_path, capsys):
    code, _ = _rollout(tmp_path, {"sequence": CHAIR_PLAN, **SEED_0_SCENE, "seed": "0"})
    assert code == 2
    assert _one_line_error(capsys).endswith("plan.json: 'seed' must be an integer, got '0'")


@pytest.mark.slow
def test_a_plan_of_seed_0_is_refused_by_a_rollout_of_seed_5_before_anything_runs(tmp_path, capsys):
    plan = tmp_path / "p0.json"
    argv = ["plan", "--seed", "0", "--analytic-sweeps", "--json", str(plan), "--no-progress"]
    assert main(argv) == 0
    assert {k: json.loads(plan.read_text())[k] for k in SEED_0_SCENE} == SEED_0_SCENE
    capsys.readouterr()
    out = tmp_path / "o"
    argv = ["rollout", "--seed", "5", "--plan", str(plan), "--out", str(out), "--no-progress"]
    assert main(argv) == 2
    assert _one_line_error(capsys) == (
        f"gat-sim rollout: error: {plan} was planned with --seed 0, this rollout has --seed 5: "
        "pass --seed 0 (or plan again)"
    )
    assert not out.exists()  # refused before its output folder is made


@pytest.mark.parametrize("recorded", [SEED_0_SCENE, {}], ids=["same_scene", "no_record"])
def test_a_plan_of_the_same_scene_or_without_a_record_is_executed(tmp_path, recorded):
    code, summary = _rollout(tmp_path, {"sequence": CHAIR_PLAN, **recorded}, "--no-record")
    assert code == 0 and summary["success"] is True
    assert summary["plan"] == CHAIR_PLAN


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        ({"requested": []}, "requests no surface of this scene (its 'requested' list is empty)"),
        ({"dwell_basis_s": {"chair_00/back": -1}}, "plan.json: 'dwell_basis_s': dwell basis of"),
    ],
)
def test_a_plan_files_bad_request_or_dwell_basis_is_refused_naming_the_file(
    tmp_path, capsys, extra, message
):
    code, _ = _rollout(tmp_path, {"sequence": CHAIR_PLAN, **extra}, "--no-record")
    assert code == 2
    assert message in _one_line_error(capsys)
