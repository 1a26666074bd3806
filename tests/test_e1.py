"""The E1 suite: arms, records, resumption after an interruption, summary files, LLM replays."""

import json

import numpy as np
import pytest

import experiments.e1 as e1
import experiments.e1_llm as e1_llm
from gat_sim.errors import InvalidArgumentError

OFFLINE = ("random", "nn_only", "am_only", "gat_nn")


def read(path):
    return [json.loads(line) for line in path.read_text().splitlines()]


def test_each_arm_records_a_closed_tour_whose_length_matches_its_matrix(tmp_path):
    path = e1.run_suite([12], [0], tmp_path, progress=False, arms=OFFLINE)
    records = read(path)
    assert [r["arm"] for r in records] == ["random", "nn_only", "am_only", "gat_nn"]
    for r in records:
        dist = np.asarray(r["distance_matrix"])
        order = r["order"]
        assert sorted(order) == list(range(12)) and order[0] == 0
        closed = sum(dist[a, b] for a, b in zip(order, order[1:] + order[:1], strict=True))
        assert r["length_m"] == pytest.approx(closed)
    by = {r["arm"]: r for r in records}
    assert by["gat_nn"]["length_m"] <= by["nn_only"]["length_m"] <= by["random"]["length_m"]
    calls = by["gat_nn"]["generator_calls"]
    assert by["nn_only"]["generator_calls"] == by["random"]["generator_calls"] == calls
    assert len(by["nn_only"]["history"]) == calls


def test_without_committed_replays_for_an_instance_the_default_arms_are_the_offline_ones():
    assert e1.default_arms([12], [0]) == ("random", "nn_only", "am_only", "gat_nn")
    recorded = sorted(e1_llm.recorded_instances())
    if recorded:
        sizes, seeds = [recorded[0][0]], [recorded[0][1]]
        assert e1.default_arms(sizes, seeds) == e1.ARMS


def test_an_interrupted_suite_resumes_without_redoing_finished_runs(tmp_path, monkeypatch):
    arms = ("nn_only", "gat_nn")
    e1.run_suite([10], [0, 1], tmp_path, progress=False, arms=arms)
    path = tmp_path / "e1.jsonl"
    lines = path.read_text().splitlines(keepends=True)
    # Killed while writing the second instance: its first record half written.
    path.write_text("".join(lines[:2]) + lines[2][:40])
    ran = []
    real = e1.run_instance
    monkeypatch.setattr(
        e1, "run_instance", lambda n, s, **kw: ran.append((n, s, kw["arms"])) or real(n, s, **kw)
    )
    e1.run_suite([10], [0, 1], tmp_path, progress=False, arms=arms)
    assert ran == [(10, 1, arms)]
    after = path.read_text().splitlines(keepends=True)
    assert after[:2] == lines[:2]  # the finished instance is untouched
    redone = [json.loads(line) for line in after[2:]]
    assert [(r["seed"], r["arm"]) for r in redone] == [(1, "nn_only"), (1, "gat_nn")]
    # Same lengths as the first time (seeded); only wall-clock fields differ.
    assert [r["length_m"] for r in redone] == [json.loads(line)["length_m"] for line in lines[2:]]


def test_a_new_arm_on_a_finished_suite_runs_only_that_arm(tmp_path, monkeypatch):
    e1.run_suite([10], [0], tmp_path, progress=False, arms=("gat_nn",))
    ran = []
    real = e1.run_instance
    monkeypatch.setattr(
        e1, "run_instance", lambda n, s, **kw: ran.append(kw["arms"]) or real(n, s, **kw)
    )
    e1.run_suite([10], [0], tmp_path, progress=False, arms=("gat_nn", "am_only"))
    assert ran == [("am_only",)]
    assert [r["arm"] for r in read(tmp_path / "e1.jsonl")] == ["gat_nn", "am_only"]


def test_a_resume_with_another_k_max_is_refused_for_the_arms_it_changes(tmp_path):
    e1.run_suite([10], [0], tmp_path, progress=False, arms=("gat_nn", "am_only"), k_max=2)
    records = read(tmp_path / "e1.jsonl")
    assert [(r["arm"], r.get("k_max")) for r in records] == [("am_only", None), ("gat_nn", 2)]
    with pytest.raises(InvalidArgumentError, match=r"made with k_max=2, and this run asks for"):
        e1.run_suite([10], [0], tmp_path, progress=False, arms=("gat_nn",), k_max=3)
    # The AM alone does not depend on K_max: its record is taken for done (and GAT's record is
    # not part of this run).
    e1.run_suite([10], [0], tmp_path, progress=False, arms=("am_only",), k_max=3)
    assert read(tmp_path / "e1.jsonl") == records


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"llm_replays": "/nonexistent"}, "--llm-replays is for the LLM arms"),
        ({"record_llm": True, "llm_threads": 2}, "--record-llm, --llm-threads are for the LLM"),
    ],
)
def test_llm_settings_for_arms_without_an_llm_arm_are_refused(tmp_path, kwargs, message):
    with pytest.raises(InvalidArgumentError, match=message):
        e1.run_suite([10], [0], tmp_path, progress=False, arms=("am_only",), **kwargs)
    assert not (tmp_path / "e1.jsonl").exists()


def test_records_written_before_arms_resume_under_their_arm():
    assert e1._key({"waypoints": 51, "seed": 2, "method": "gat"}) == (51, 2, "gat_nn")
    assert e1._key({"waypoints": 51, "seed": 2, "method": "generator_only"}) == (51, 2, "nn_only")


def test_the_summary_table_and_figure_show_every_arm_run(tmp_path):
    e1.run_suite([10], [0, 1], tmp_path, progress=False, arms=OFFLINE)
    md, fig = e1.write_summary(tmp_path / "e1.jsonl", tmp_path)
    table = md.read_text()
    for arm in OFFLINE:
        assert f"| 10 | {arm} | 2 |" in table
    records = read(tmp_path / "e1.jsonl")
    mean = {a: np.mean([r["length_m"] for r in records if r["arm"] == a]) for a in OFFLINE}
    row = next(s for s in table.splitlines() if s.startswith("| 10 | nn_only |"))
    assert f"| {mean['nn_only'] / mean['gat_nn']:.3f} |" in row
    assert fig.stat().st_size > 10_000


def test_the_paper_ratio_is_shown_beside_the_llm_only_row():
    p = e1.PAPER_LENGTHS_M
    assert round(p[51]["llm_only"] / p[51]["gat_llm"], 2) == 3.38
    assert round(p[125]["llm_only"] / p[125]["gat_llm"], 2) == 7.68


def test_bad_suite_arguments_are_refused():
    with pytest.raises(InvalidArgumentError, match="waypoint counts"):
        e1.run_suite([2], [0], "/tmp/unused", progress=False)
    with pytest.raises(InvalidArgumentError, match="workers"):
        e1.run_suite([10], [0], "/tmp/unused", workers=0, progress=False)
    with pytest.raises(InvalidArgumentError, match="seeds"):
        e1.run_suite([10], [-1], "/tmp/unused", progress=False)
    with pytest.raises(InvalidArgumentError, match="k_max"):
        e1.run_suite([10], [0], "/tmp/unused", k_max=-1, progress=False)
    with pytest.raises(InvalidArgumentError, match="unknown E1 arms \\['gpt'\\]; valid: random"):
        e1.run_suite([10], [0], "/tmp/unused", progress=False, arms=("gpt",))


def test_an_unrecorded_llm_instance_is_refused_before_any_run_with_how_to_record(tmp_path):
    with pytest.raises(InvalidArgumentError, match=r"record.*--record-llm"):
        e1.run_suite([7], [0], tmp_path, progress=False, arms=("gat_llm",))
    assert not (tmp_path / "e1.jsonl").exists()
    with pytest.raises(InvalidArgumentError, match=r"no LLM replays in .*--record-llm"):
        e1_llm.LLMArms(folder=tmp_path / "empty")


@pytest.mark.slow
@pytest.mark.skipif(
    (51, 0) not in e1_llm.recorded_instances(), reason="no committed E1 LLM replays"
)
def test_the_committed_llm_runs_replay_offline_bit_identically():
    records = e1.run_instance(51, 0, arms=e1.LLM_ARMS)
    lengths = e1_llm.recorded_lengths()
    assert [r["arm"] for r in records] == ["llm_only", "gat_llm"]
    for r in records:
        assert r["length_m"] == lengths[f"51/0/{r['arm']}"]  # exact, not approximate
        assert r["model"].startswith("SmolLM2-135M") and len(r["weights_sha256"]) == 64
    only, gat = records
    assert only["generator_calls"] == gat["generator_calls"] <= e1_llm.LLM_K_MAX + 1


def test_the_command_refuses_an_unknown_arm_with_one_line_and_exit_2(tmp_path, capsys):
    from experiments.cli import main

    code = main(
        ["e1", "--waypoints", "5", "--arms", "gpt", "--no-progress", "--out", str(tmp_path)]
    )
    assert code == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "unknown E1 arms ['gpt']; valid: random, llm_only" in err
    assert not (tmp_path / "e1.jsonl").exists()


def test_a_torn_baseline_record_is_redone_not_taken_for_done(tmp_path, monkeypatch):
    # Issue 17.1: the resume key was (waypoints, seed); a torn generator_only line left the
    # instance "done" and the table compared 2 GAT seeds with 1 baseline seed.
    arms = ("gat_nn", "nn_only")
    e1.run_suite([10], [0, 1], tmp_path, progress=False, arms=arms)
    path = tmp_path / "e1.jsonl"
    lines = path.read_text().splitlines(keepends=True)
    order = [json.loads(line)["arm"] for line in lines]
    assert sorted(order[:2]) == sorted(order[2:]) == sorted(arms)  # an instance's arms together
    path.write_text("".join(lines[:3]) + lines[3][: len(lines[3]) // 2])  # torn last record
    ran = []
    real = e1.run_instance
    monkeypatch.setattr(
        e1, "run_instance", lambda n, s, **kw: ran.append((n, s)) or real(n, s, **kw)
    )
    e1.run_suite([10], [0, 1], tmp_path, progress=False, arms=arms)
    assert ran == [(10, 1)]
    after = [json.loads(line) for line in path.read_text().splitlines()]
    assert [(r["seed"], r["arm"]) for r in after] == [
        (s, a) for s, a in zip((0, 0, 1, 1), order, strict=True)
    ]
    assert after[3]["length_m"] == json.loads(lines[3])["length_m"]
    md, _ = e1.write_summary(path, tmp_path)
    assert "| 10 | gat_nn | 2 |" in md.read_text() and "| 10 | nn_only | 2 |" in md.read_text()


def test_a_size_beyond_the_samplers_packing_limit_is_refused_naming_the_limit(tmp_path):
    from gat_sim.patrol import max_patrol_waypoints

    limit = max_patrol_waypoints()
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
    argv += ["--arms", "gat_nn", "nn_only"]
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
        (r["waypoints"], r["seed"], r["arm"])
        for r in map(json.loads, path.read_text().splitlines())
    ]
    assert sorted(keys) == sorted(
        (n, s, m) for n in sizes for s in seeds for m in ("gat_nn", "nn_only")
    )
    assert (tmp_path / "e1.md").exists()
