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
    assert main(["plan", "--seed", "0", "--json", str(out)]) == 0
    doc = json.loads(out.read_text())
    navigated = [s["target"] for s in doc["sequence"] if s["op"] == "NAVIGATE"]
    assert sorted(navigated) == sorted(o.id for o in sample_scene(0).objects)
    assert doc["planned_time_s"] > doc["path_length_m"]  # dwell dominates
