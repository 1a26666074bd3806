"""The E1 suite: records, resumption after an interruption, summary files."""

import json

import numpy as np
import pytest

import experiments.e1 as e1
from gat_sim.errors import InvalidArgumentError


def test_each_record_holds_a_closed_tour_whose_length_matches_its_matrix(tmp_path):
    path = e1.run_suite([12], [0], tmp_path, progress=False)
    records = [json.loads(line) for line in path.read_text().splitlines()]
    assert [r["method"] for r in records] == ["gat", "generator_only"]
    for r in records:
        dist = np.asarray(r["distance_matrix"])
        order = r["order"]
        assert sorted(order) == list(range(12)) and order[0] == 0
        closed = sum(dist[a, b] for a, b in zip(order, order[1:] + order[:1], strict=True))
        assert r["length_m"] == pytest.approx(closed)
        assert r["length_m"] >= r["reference_length_m"] * (1 - 1e-9) or r["method"] == "gat"
    gat, base = records
    assert gat["length_m"] <= base["length_m"]
    assert gat["generator_calls"] == base["generator_calls"] == len(base["history"])


def test_an_interrupted_suite_resumes_without_redoing_finished_runs(tmp_path, monkeypatch):
    e1.run_suite([10], [0, 1], tmp_path, progress=False)
    path = tmp_path / "e1.jsonl"
    lines = path.read_text().splitlines(keepends=True)
    # Killed while writing the second instance: its first record half written.
    path.write_text("".join(lines[:2]) + lines[2][:40])
    ran = []
    real = e1.run_instance
    monkeypatch.setattr(
        e1, "run_instance", lambda n, s, **kw: ran.append((n, s)) or real(n, s, **kw)
    )
    e1.run_suite([10], [0, 1], tmp_path, progress=False)
    assert ran == [(10, 1)]
    after = path.read_text().splitlines(keepends=True)
    assert after[:2] == lines[:2]  # the finished instance is untouched
    redone = [json.loads(line) for line in after[2:]]
    assert [(r["seed"], r["method"]) for r in redone] == [(1, "gat"), (1, "generator_only")]
    # Same lengths as the first time (seeded); only wall-clock fields differ.
    assert [r["length_m"] for r in redone] == [json.loads(line)["length_m"] for line in lines[2:]]


def test_the_summary_table_and_figure_are_written(tmp_path):
    e1.run_suite([10], [0, 1], tmp_path, progress=False)
    md, fig = e1.write_summary(tmp_path / "e1.jsonl", tmp_path)
    table = md.read_text()
    assert "| 10 | gat | 2 |" in table and "| 10 | generator_only | 2 |" in table
    assert fig.stat().st_size > 10_000


def test_bad_suite_arguments_are_refused():
    with pytest.raises(InvalidArgumentError, match="waypoint counts"):
        e1.run_suite([2], [0], "/tmp/unused", progress=False)
    with pytest.raises(InvalidArgumentError, match="workers"):
        e1.run_suite([10], [0], "/tmp/unused", workers=0, progress=False)
    with pytest.raises(InvalidArgumentError, match="seeds"):
        e1.run_suite([10], [-1], "/tmp/unused", progress=False)
    with pytest.raises(InvalidArgumentError, match="k_max"):
        e1.run_suite([10], [0], "/tmp/unused", k_max=-1, progress=False)
