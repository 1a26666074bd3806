"""Tests of experiments.e2 and ``gat-sim e2``: resume, the records, bad arguments."""

import json

import pytest

import experiments.e2 as e2
from experiments.cli import main
from experiments.e2 import E2_JSONL, E2Options, run_suite
from experiments.instructions import Instruction
from gat_sim.errors import InvalidArgumentError, UnknownNameError

INSTRUCTIONS = (
    Instruction("a", "Disinfect all chairs."),
    Instruction("b", "Disinfect all tables."),
)


def _fake_trial(calls):
    def trial(method, scenario, instruction_id, text, seed, **kwargs):
        calls.append((method, scenario, instruction_id, seed))
        return {
            "method": method,
            "scenario": scenario,
            "instruction_id": instruction_id,
            "seed": seed,
            "instruction": text,
            "generator": kwargs["generator"],
            "mode": kwargs["mode"],
            "success": seed % 2 == 0,
            "task_time_min": 10.0 + seed,
            "rule_violation_count": seed,
            "violations_by_level": {"temporal": seed},
        }

    return trial


def _options(tmp_path, **kw):
    base = dict(
        methods=("gat", "rule_based"),
        scenarios=("with_prior",),
        instructions=INSTRUCTIONS,
        seeds=(0, 1),
        out=tmp_path,
        progress=False,
    )
    base.update(kw)
    return E2Options(**base)


def test_a_resume_redoes_only_the_torn_last_trial(tmp_path, monkeypatch):
    calls: list = []
    monkeypatch.setattr(e2, "run_trial", _fake_trial(calls))
    path = run_suite(_options(tmp_path))
    assert len(calls) == 8 and path == tmp_path / E2_JSONL
    lines = path.read_bytes().splitlines(keepends=True)
    last = json.loads(lines[-1])
    path.write_bytes(b"".join(lines[:-1]) + lines[-1][:20])  # killed mid-write
    calls.clear()
    run_suite(_options(tmp_path))
    assert calls == [(last["method"], "with_prior", last["instruction_id"], last["seed"])]
    records = [json.loads(x) for x in path.read_text().splitlines()]
    assert len(records) == 8
    assert len({(r["method"], r["instruction_id"], r["seed"]) for r in records}) == 8


def test_a_new_seed_runs_only_its_trials(tmp_path, monkeypatch):
    calls: list = []
    monkeypatch.setattr(e2, "run_trial", _fake_trial(calls))
    run_suite(_options(tmp_path))
    calls.clear()
    run_suite(_options(tmp_path, seeds=(0, 1, 2)))
    assert sorted(calls) == sorted(
        (m, "with_prior", i, 2) for m in ("gat", "rule_based") for i in ("a", "b")
    )


@pytest.mark.parametrize(
    ("change", "field"),
    [
        ({"instructions": (Instruction("a", "Disinfect all tables."),)}, "instruction"),
        ({"mode": "physics"}, "mode"),
    ],
)
def test_a_resume_with_another_instruction_text_or_mode_is_refused(
    tmp_path, monkeypatch, change, field
):
    calls: list = []
    monkeypatch.setattr(e2, "run_trial", _fake_trial(calls))
    path = run_suite(_options(tmp_path))
    before = path.read_bytes()
    calls.clear()
    with pytest.raises(InvalidArgumentError, match=f"made with {field}=.*this run asks for"):
        run_suite(_options(tmp_path, **change))
    assert calls == [] and path.read_bytes() == before


def test_the_real_trial_records_what_a_resume_checks():
    record = {"method": "gat", "scenario": "with_prior", "instruction_id": "a", "seed": 0}
    options = _options("/tmp/unused", mode="physics")
    settings = e2.trial_settings(options, {"a": "Disinfect all chairs."}, record)
    assert settings == {
        "instruction": "Disinfect all chairs.",
        "generator": "nn",
        "mode": "physics",
    }
    assert e2.trial_settings(options, {"b": "x"}, record) == {}  # not a trial of this run
    with_llm = e2.trial_settings(options, {"a": "x"}, record, model="smollm2")
    assert with_llm["model"] == "smollm2"


def test_bad_options_are_refused_with_the_valid_values(tmp_path):
    with pytest.raises(UnknownNameError, match="valid: llm_stat, llm_dyn"):
        _options(tmp_path, methods=("ours",))
    with pytest.raises(UnknownNameError, match="with_prior"):
        _options(tmp_path, scenarios=("kitchen",))
    with pytest.raises(InvalidArgumentError, match="seeds must be integers >= 0, got \\[-1\\]"):
        _options(tmp_path, seeds=(-1,))
    with pytest.raises(InvalidArgumentError, match="unknown generator 'gpt'; valid: nn, llm"):
        _options(tmp_path, generator="gpt")


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--methods", "ours"], "valid: llm_stat, llm_dyn, embodiment, rule_based, gat"),
        (["--scenarios", "kitchen"], "valid: with_prior, no_prior, zero_shot"),
        (["--seeds", "-1"], "expected a non-negative integer, got -1"),
        (["--workers", "0"], "expected an integer >= 1, got 0"),
        (["--dask", "nowhere"], "--dask must be 'local:N'"),
        (["--generator", "gpt"], "invalid choice: 'gpt'"),
    ],
)
def test_bad_arguments_exit_2_with_one_line_naming_the_valid_values(
    tmp_path, capsys, argv, message
):
    with pytest.raises(SystemExit) as info:
        main(["e2", *argv, "--out", str(tmp_path), "--no-progress"])
    assert info.value.code == 2
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / E2_JSONL).exists()


def test_a_bad_instruction_file_exits_2(tmp_path, capsys):
    bad = tmp_path / "i.json"
    bad.write_text('[{"id": "x"}]')
    assert main(["e2", "--instructions", str(bad), "--out", str(tmp_path), "--no-progress"]) == 2
    assert "item 0 must be" in capsys.readouterr().err


@pytest.mark.slow
def test_one_real_trial_end_to_end_writes_the_record_table_and_figure(tmp_path, capsys):
    ins = tmp_path / "one.json"
    # The cheapest trial of the set: one chair's two surfaces, nobody in the way on seed 1.
    ins.write_text(json.dumps([{"id": "i05", "text": "Disinfect the chair closest to the rack."}]))
    argv = ["e2", "--methods", "rule_based", "--scenarios", "with_prior"]
    argv += ["--instructions", str(ins), "--seeds", "1"]
    assert main([*argv, "--out", str(tmp_path), "--no-progress"]) == 0
    (r,) = [json.loads(x) for x in (tmp_path / E2_JSONL).read_text().splitlines()]
    assert (r["method"], r["scenario"], r["instruction_id"], r["seed"]) == (
        "rule_based",
        "with_prior",
        "i05",
        1,
    )
    for field in (
        "success",
        "task_time_min",
        "rule_violation_count",
        "violations_by_level",
        "safety_stops",
        "surfaces_requested",
        "surfaces_disinfected",
        "planning_time_s",
        "generator_calls",
        "replans",
        "failure_reason",
    ):
        assert field in r
    # The fixed dwell table under-doses a chair surface: a temporal error, not a success.
    assert sum(r["violations_by_level"].values()) == r["rule_violation_count"]
    dwell = r["violations_by_rule"].get("dwell_meets_dose", 0)
    assert dwell > 0 and r["violations_by_level"]["temporal"] >= dwell
    assert r["surfaces_disinfected"] == r["surfaces_requested"] - dwell
    assert not r["success"] and "not disinfected" in r["failure_reason"]
    assert r["generator_calls"] == 0 and r["replans"] == 0 and r["planning"] == "rules"
    table = (tmp_path / "table1.md").read_text()
    assert "| rule_based | 1 | 0.0 |" in table
    assert (tmp_path / "fig5.png").stat().st_size > 1000
    assert "wrote" in capsys.readouterr().out
    # What a resume checks is in the record: the same trial id under another text is refused.
    assert (r["instruction"], r["generator"], r["mode"]) == (
        "Disinfect the chair closest to the rack.",
        "nn",
        "kinematic",
    )
    ins.write_text(json.dumps([{"id": "i05", "text": "Disinfect all tables."}]))
    assert main([*argv, "--out", str(tmp_path), "--no-progress"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "made with instruction=" in err


@pytest.mark.slow
def test_a_no_prior_trial_perceives_the_room_and_is_judged_on_the_true_surfaces():
    from experiments.e2 import run_trial

    r = run_trial("llm_stat", "no_prior", "i05", "Disinfect the chair closest to the rack.", 1)
    p = r["perception"]
    assert p["true_objects"] == p["detected"] > 0 and p["recall"] == 1.0
    assert p["perception_time_s"] > 60.0  # the scans and views cost simulated time
    assert "objects" not in p  # the record stays small
    # The request is the instruction grounded on the truth: the chair's two true surfaces.
    assert r["surfaces_requested"] == 2
    assert 0 <= r["surfaces_disinfected"] <= 2
    assert r["success"] == (r["surfaces_disinfected"] == 2 and r["rule_violation_count"] == 0)
