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


def test_a_torn_baseline_record_is_redone_not_taken_for_done(tmp_path, monkeypatch):
    # Issue 17.1: the resume key was (waypoints, seed); a torn generator_only line left the
    # instance "done" and the table compared 2 GAT seeds with 1 baseline seed.
    e1.run_suite([10], [0, 1], tmp_path, progress=False)
    path = tmp_path / "e1.jsonl"
    lines = path.read_text().splitlines(keepends=True)
    assert [json.loads(line)["method"] for line in lines] == ["gat", "generator_only"] * 2
    path.write_text("".join(lines[:3]) + lines[3][: len(lines[3]) // 2])  # torn last record
    ran = []
    real = e1.run_instance
    monkeypatch.setattr(
        e1, "run_instance", lambda n, s, **kw: ran.append((n, s)) or real(n, s, **kw)
    )
    e1.run_suite([10], [0, 1], tmp_path, progress=False)
    assert ran == [(10, 1)]
    after = [json.loads(line) for line in path.read_text().splitlines()]
    assert [(r["seed"], r["method"]) for r in after] == [
        (0, "gat"),
        (0, "generator_only"),
        (1, "gat"),
        (1, "generator_only"),
    ]
    assert after[3]["length_m"] == json.loads(lines[3])["length_m"]
    md, _ = e1.write_summary(path, tmp_path)
    assert "| 10 | gat | 2 |" in md.read_text() and "| 10 | generator_only | 2 |" in md.read_text()


def test_a_summary_of_unpaired_records_is_refused(tmp_path):
    e1.run_suite([10], [0, 1], tmp_path, progress=False)
    path = tmp_path / "e1.jsonl"
    lines = path.read_text().splitlines(keepends=True)
    path.write_text("".join(lines[:3]))  # seed 1 has no baseline
    with pytest.raises(InvalidArgumentError, match="different seeds"):
        e1.write_summary(path, tmp_path)


def test_a_size_beyond_the_samplers_packing_limit_is_refused_naming_the_limit(tmp_path):
    limit = e1.max_waypoints()
    # 0.547 of the ~58 m² free public area in 0.30 m disks (gat_sim.patrol's default spacing).
    assert 300 < limit < 600
    with pytest.raises(InvalidArgumentError, match=f"waypoint count 100000 exceeds {limit}"):
        e1.run_suite([51, 100000], [0], tmp_path, progress=False)
    assert not (tmp_path / "e1.jsonl").exists()


@pytest.mark.slow
def test_a_suite_killed_at_random_moments_resumes_to_the_complete_set(tmp_path):
    """kill -9 at several moments, plus a torn tail, then a rerun: every record, once each."""
    import os
    import signal
    import subprocess
    import sys
    import time

    sizes, seeds = (30, 40, 50), (0, 1, 2, 3)  # about 20 s of work here: every kill lands mid-suite
    argv = [sys.executable, "-m", "experiments.cli", "e1", "--waypoints", *map(str, sizes)]
    argv += ["--seeds", *map(str, seeds), "--k-max", "2", "--no-progress", "--out", str(tmp_path)]
    path = tmp_path / "e1.jsonl"
    rng = np.random.default_rng(0)

    def lines() -> int:
        return path.read_bytes().count(b"\n") if path.exists() else 0

    counts = []
    for _ in range(3):
        before = lines()
        proc = subprocess.Popen(argv, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        # Kill after the run has added at least one record, at a random moment after that (by
        # progress, not by the clock, so a loaded machine changes nothing).
        deadline = time.monotonic() + 300
        while lines() <= before and proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.02)
        time.sleep(float(rng.uniform(0.0, 0.3)))
        os.kill(proc.pid, signal.SIGKILL)
        assert proc.wait() == -signal.SIGKILL  # killed, not finished
        counts.append(lines())
    assert counts[-1] > 0 and counts[-1] < 2 * len(sizes) * len(seeds)
    data = path.read_bytes()
    path.write_bytes(data[: len(data) - int(rng.integers(1, 100))])  # and a torn last record
    assert subprocess.run(argv, capture_output=True).returncode == 0
    keys = [
        (r["waypoints"], r["seed"], r["method"])
        for r in map(json.loads, path.read_text().splitlines())
    ]
    assert sorted(keys) == sorted(
        (n, s, m) for n in sizes for s in seeds for m in ("gat", "generator_only")
    )
    assert (tmp_path / "e1.md").exists()
