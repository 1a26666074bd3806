"""The ablation suite: instances, equal AM calls per arm, records, the table."""

import json

import numpy as np
import pytest

import experiments.ablation as ab
from experiments.cli import main
from gat_sim.errors import InvalidArgumentError


def test_beyond_the_venue_the_instance_is_uniform_at_the_stated_density_with_euclidean_distances():
    n = ab.VENUE_MAX_WAYPOINTS + 50
    xy, dist, kind = ab.ablation_instance(n, 3)
    assert kind == "uniform" and xy.shape == (n, 2) and dist.shape == (n, n)
    side = np.sqrt(n / ab.UNIFORM_DENSITY_PER_M2)
    assert xy.min() >= 0.0 and xy.max() <= side
    assert dist[4, 9] == pytest.approx(np.hypot(*(xy[4] - xy[9])), abs=5e-5)
    again = ab.ablation_instance(n, 3)[0]
    assert np.array_equal(xy, again)


@pytest.mark.slow
def test_every_arm_makes_the_same_number_of_am_calls_and_the_records_resume(tmp_path):
    arms = ("am_only", "gat_random", "gat_nn", "am_christofides_wall")
    path = ab.run_suite([12], [0], [0.5], tmp_path, iterations=3, arms=arms)
    records = [json.loads(line) for line in path.read_text().splitlines()]
    assert [r["arm"] for r in records] == list(arms)
    for r in records:
        assert r["am_calls"] == 3 and len(r["L_am"]) == 3
        assert r["length_m"] == r["L_am"][-1] >= r["reference_length_m"] - 1e-9
        assert r["instance"] == "venue" and r["budget"] == 0.5
    wall = records[-1]
    assert wall["moves_per_node"] == pytest.approx(0.5 * wall["wall_ratio"])
    before = path.read_text()
    ab.run_suite([12], [0], [0.5], tmp_path, iterations=3, arms=arms)  # all done: nothing runs
    assert path.read_text() == before
    assert {r["iterations"] for r in records} == {3}
    with pytest.raises(InvalidArgumentError, match="made with iterations=3, and this run asks"):
        ab.run_suite([12], [0], [0.5], tmp_path, iterations=4, arms=arms)
    assert path.read_text() == before
    md = ab.write_summary(path, tmp_path).read_text()
    rows = [line for line in md.splitlines() if line.startswith("| 12 |")]
    assert [row.split(" | ")[3] for row in rows] == list(arms)
    gap = 100 * (records[0]["length_m"] / records[0]["reference_length_m"] - 1)
    assert f"| {gap:.2f} |" in rows[0]


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"sizes": [2]}, "waypoint counts must be integers >= 3, got 2"),
        ({"seeds": [-1]}, "seeds must be non-negative integers, got -1"),
        ({"budgets": [0.0]}, "max_moves_per_node must be a finite number > 0"),
        ({"iterations": 0}, "iterations must be an integer >= 1, got 0"),
        ({"arms": ["lkh"]}, r"unknown ablation arms \['lkh'\]; valid: am_only, am_christofides"),
    ],
)
def test_bad_suite_arguments_are_refused_before_any_run(tmp_path, kwargs, message):
    args = {"sizes": [12], "seeds": [0], "budgets": [0.5]} | kwargs
    iterations = args.pop("iterations", 2)
    with pytest.raises(InvalidArgumentError, match=message):
        ab.run_suite(
            args["sizes"],
            args["seeds"],
            args["budgets"],
            tmp_path,
            iterations=iterations,
            arms=args.get("arms"),
        )
    assert not (tmp_path / "ablation.jsonl").exists()


def test_the_command_refuses_a_bad_budget_with_one_line_and_exit_2(tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:
        main(["ablation", "--moves-per-node", "0", "--out", str(tmp_path)])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert len(err.splitlines()) == 1 and "argument --moves-per-node" in err
