import json

import pytest

from experiments.cli import main
from gat_sim.tasks import sequence_from_json
from planners.logic import verify
from planners.problem import PlanningProblem, problem_from_json, problem_to_json


def test_plan_writes_the_sequence_its_length_time_and_history(tmp_path):
    out = tmp_path / "plan.json"
    assert main(["plan", "--patrol", "15", "--seed", "2", "--baseline", "--json", str(out)]) == 0
    doc = json.loads(out.read_text())
    assert {"sequence", "path_length_m", "planned_time_s", "history", "baseline"} <= set(doc)
    h = doc["history"][0]
    assert {"k", "L_nn", "L_am", "violations", "nn_loss"} <= set(h) and h["k"] == 1
    assert doc["path_length_m"] <= doc["baseline"]["path_length_m"] + 1e-9
    assert len(sequence_from_json(doc)) == 15


def test_plan_reads_a_problem_file(tmp_path):
    p = PlanningProblem.patrol([(1.0, 0.0), (2.0, 3.0), (0.0, 4.0)])
    (tmp_path / "p.json").write_text(json.dumps(problem_to_json(p)))
    out = tmp_path / "plan.json"
    assert main(["plan", "--problem", str(tmp_path / "p.json"), "--json", str(out)]) == 0
    doc = json.loads(out.read_text())
    q = problem_from_json(json.loads((tmp_path / "p.json").read_text()))
    assert verify(sequence_from_json(doc), q) == []


def test_plan_refuses_an_unreadable_problem_with_a_message(tmp_path, capsys):
    assert main(["plan", "--problem", str(tmp_path / "missing.json")]) == 2
    assert "cannot read problem" in capsys.readouterr().err


@pytest.mark.slow
def test_plan_on_a_sampled_scene_targets_the_scene_objects(tmp_path):
    from gat_sim.scene import sample_scene

    out = tmp_path / "plan.json"
    # A 10 h budget: nothing needs dropping (the default 60 min drops a rack on seed 0).
    assert main(["plan", "--seed", "0", "--time-budget", "600", "--json", str(out)]) == 0
    doc = json.loads(out.read_text())
    navigated = [s["target"] for s in doc["sequence"] if s["op"] == "NAVIGATE"]
    assert sorted(navigated) == sorted(o.id for o in sample_scene(0).objects)
    assert doc["planned_time_s"] > doc["path_length_m"]  # dwell dominates


@pytest.mark.slow
def test_plan_enforces_its_time_budget_less_the_pause_reserve(tmp_path):
    from experiments.problems import OPEN_LOOP_PAUSE_RESERVE_FRACTION

    out = tmp_path / "plan.json"
    args = ["plan", "--seed", "0", "--analytic-sweeps", "--time-budget", "10", "--json", str(out)]
    assert main(args) == 0
    doc = json.loads(out.read_text())
    assert doc["dropped"]  # every surface of seed 0 takes far more than 10 min
    limit_s = 10 * 60 * (1 - OPEN_LOOP_PAUSE_RESERVE_FRACTION)
    assert doc["planned_time_s"] <= limit_s + 1e-6
    # No reserve: the plan may use the whole budget, and this one uses more than the reserve
    # leaves (the temporal level fills the budget with what fits).
    assert main([*args, "--pause-reserve", "0"]) == 0
    unreserved = json.loads(out.read_text())
    assert limit_s < unreserved["planned_time_s"] <= 10 * 60 + 1e-6


@pytest.mark.parametrize("bad", ["1", "-0.1", "nan", "x"])
def test_plan_refuses_a_pause_reserve_outside_zero_to_one(bad, capsys):
    with pytest.raises(SystemExit) as exc:
        main(["plan", "--pause-reserve", bad])
    assert exc.value.code == 2
    assert "--pause-reserve" in capsys.readouterr().err


@pytest.mark.parametrize(
    "option",
    [
        ["--time-budget", "10"],
        ["--instruction", "disinfect the chairs"],
        ["--pathogen", "e_coli"],
        ["--pause-reserve", "0.5"],
        ["--analytic-sweeps"],
        ["--prior-moved", "3"],
        ["--move-events", "1"],
        ["--scenario", "no_prior"],
    ],
)
def test_plan_refuses_an_option_of_a_sampled_scene_for_a_patrol(capsys, option):
    assert main(["plan", "--patrol", "5", *option]) == 2
    err = capsys.readouterr().err.strip()
    assert f"error: {option[0]} " in err and err.endswith("it does nothing with a --patrol")


@pytest.mark.slow
def test_scene_dynamics_flags_refuse_negative_counts(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["demo", "--prior-moved", "-1"])
    assert exc.value.code == 2
    assert "expected a non-negative integer, got -1" in capsys.readouterr().err


def test_a_json_path_that_cannot_be_written_is_refused_before_any_planning(
    tmp_path, capsys, monkeypatch
):
    import experiments.cmd_plan as cmd_plan

    def no_planning(*args, **kwargs):
        raise AssertionError("planned before refusing --json")

    monkeypatch.setattr(cmd_plan, "load_problem", no_planning)
    monkeypatch.setattr(cmd_plan, "run_gat", no_planning)
    assert main(["plan", "--seed", "0", "--json", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.strip() == f"gat-sim plan: error: cannot write --json {tmp_path}: it is a folder"
    (tmp_path / "a_file").write_text("")
    # A parent that cannot be a folder (a file stands there): refused before planning too.
    assert main(["plan", "--seed", "0", "--json", str(tmp_path / "a_file" / "plan.json")]) == 2
    assert "cannot create output folder" in capsys.readouterr().err


@pytest.mark.slow
def test_plan_in_a_perception_scenario_perceives_then_plans(tmp_path):
    out = tmp_path / "plan.json"
    argv = [
        "plan",
        "--seed",
        "0",
        "--scenario",
        "no_prior",
        "--instruction",
        "disinfect all chairs",
    ]
    assert main([*argv, "--json", str(out), "--no-progress"]) == 0
    doc = json.loads(out.read_text())
    assert doc["scenario"] == "no_prior" and doc["perception"]["detected"] > 0
    sequence = sequence_from_json(doc)
    assert (sequence[0].op.value, sequence[0].target) == ("PERCEIVE", "room")
    # The plan's targets are perceived objects (ids <label>_p<kk>), the request the true chairs.
    disinfected = {s.target.split("/")[0] for s in sequence if s.op.value == "DISINFECT"}
    assert disinfected and all("_p" in t for t in disinfected)
    assert doc["requested"] and all(s.startswith("chair_") for s in doc["requested"])


def _one_line(capsys) -> str:
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1, err
    return err.strip()


def test_a_problem_without_targets_is_refused_and_no_plan_is_written(tmp_path, capsys):
    problem = tmp_path / "p.json"
    problem.write_text(json.dumps({"targets": [], "kind": "patrol"}))
    out = tmp_path / "plan.json"
    assert main(["plan", "--problem", str(problem), "--json", str(out)]) == 2
    assert _one_line(capsys) == (
        f"gat-sim plan: error: nothing to plan: the problem {problem} has no targets"
    )
    assert not out.exists()


def test_a_budget_that_drops_every_target_is_refused_naming_it_and_no_plan_is_written(
    tmp_path, capsys
):
    target = {"id": "c", "approach_pose": [1, 1, 0], "surfaces": [{"id": "c/seat", "dwell_s": 50}]}
    problem = tmp_path / "p.json"
    problem.write_text(json.dumps({"targets": [target], "time_budget_s": 1}))
    out = tmp_path / "plan.json"
    assert main(["plan", "--problem", str(problem), "--json", str(out), "--no-progress"]) == 2
    assert _one_line(capsys) == (
        "gat-sim plan: error: nothing to plan: the temporal level dropped its only target to "
        f"meet the time budget T_max 1 s (time_budget_s of {problem}); give a larger one"
    )
    assert not out.exists()


@pytest.mark.slow
def test_a_scene_plan_whose_budget_drops_every_target_names_the_time_budget(tmp_path, capsys):
    out = tmp_path / "tb.json"
    argv = ["plan", "--seed", "0", "--time-budget", "1e-9", "--analytic-sweeps", "--json", str(out)]
    assert main([*argv, "--pause-reserve", "0.5", "--no-progress"]) == 2
    assert _one_line(capsys) == (
        "gat-sim plan: error: nothing to plan: the temporal level dropped all 15 targets to meet "
        "the time budget T_max 3e-08 s (--time-budget 1e-09 min less --pause-reserve 0.5 of it); "
        "give a larger --time-budget"
    )
    assert not out.exists()


@pytest.mark.slow
def test_a_scene_plan_records_the_scene_it_was_made_on_and_a_problem_plan_none(tmp_path):
    from experiments.plan_files import PLAN_SCENE_KEYS

    out = tmp_path / "plan.json"
    argv = ["plan", "--seed", "3", "--analytic-sweeps", "--pathogen", "e_coli", "--json", str(out)]
    assert main([*argv, "--prior-moved", "1", "--no-progress"]) == 0
    doc = json.loads(out.read_text())
    assert {k: doc[k] for k in PLAN_SCENE_KEYS} == {
        "seed": 3,
        "scenario": "with_prior",
        "pathogen": "e_coli",
        "prior_moved": 1,
        "prior_added": 0,
        "prior_removed": 0,
    }
    # A problem file or a patrol is no sampled scene: nothing to record, nothing to compare.
    problem = tmp_path / "p.json"
    problem.write_text(json.dumps(problem_to_json(PlanningProblem.patrol([(1.0, 0.0)]))))
    assert main(["plan", "--problem", str(problem), "--json", str(out), "--no-progress"]) == 0
    assert not set(PLAN_SCENE_KEYS) & set(json.loads(out.read_text()))


def test_json_dash_writes_the_plan_to_stdout_not_to_a_file_named_dash(
    tmp_path, capsys, monkeypatch
):
    monkeypatch.chdir(tmp_path)
    assert main(["plan", "--patrol", "5", "--k-max", "1", "--json", "-", "--no-progress"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert len(doc["sequence"]) > 0 and "history" in doc
    assert not (tmp_path / "-").exists()


def test_room_without_a_patrol_is_refused_not_ignored(capsys):
    assert main(["plan", "--room", "2"]) == 2
    assert "--room sets a --patrol's area; it does nothing without one" in capsys.readouterr().err
