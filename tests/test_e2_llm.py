"""E2 with the real LLM: where the generator comes from, the committed replays, refusals."""

import dataclasses

import pytest

import experiments.e2 as e2
from experiments import e2_llm
from experiments.cli import main
from experiments.e2 import E2_JSONL, E2Options, run_suite
from experiments.e2_llm import E2LLM, REPLAYED_FIELDS
from experiments.instructions import Instruction, load_instructions
from experiments.llm_replays import LLM_K_MAX, ModelIdentity, read_manifest
from gat_sim.errors import InvalidArgumentError
from planners.generators.llm_config import LLMConfigError
from tests.test_e2 import _fake_trial

IDENTITY = ModelIdentity("SmolLM2-135M-Instruct.Q4_1", "ab" * 32)


def test_a_replay_folder_without_a_manifest_is_refused_with_the_command_that_records_it(
    tmp_path,
):
    with pytest.raises(InvalidArgumentError, match=r"no LLM replays in .*--llm-source record"):
        E2LLM.open("replay", tmp_path / "empty")
    with pytest.raises(InvalidArgumentError, match="unknown LLM source 'gpt'; valid: replay"):
        E2LLM.open("gpt")


def test_the_environment_source_without_its_settings_is_refused_before_any_trial(
    monkeypatch, tmp_path
):
    for name in ("GAT_SIM_LLM_MODEL", "OPENAI_MODEL", "GAT_SIM_LLM_BASE_URL", "OPENAI_BASE_URL"):
        monkeypatch.delenv(name, raising=False)
    with pytest.raises(LLMConfigError, match="set GAT_SIM_LLM_MODEL"):
        E2LLM.open("env")
    monkeypatch.setenv("GAT_SIM_LLM_MODEL", "some-model")
    monkeypatch.setenv("GAT_SIM_LLM_BASE_URL", "http://127.0.0.1:9/v1")
    assert E2LLM.open("env").source == "env"
    assert E2LLM.open("env").model == "some-model"  # what a resume checks the records against
    assert E2LLM("replay", tmp_path, None, IDENTITY).model == IDENTITY.model


def test_an_unrecorded_trial_is_refused_before_any_trial_runs(tmp_path, monkeypatch):
    folder = tmp_path / "rec"
    E2LLM("record", folder, None, IDENTITY).done(
        ("gat", "with_prior", "a", 0), {f: 1 for f in REPLAYED_FIELDS}
    )
    calls = []
    monkeypatch.setattr(e2, "run_trial", lambda *a, **k: calls.append(a))
    options = E2Options(
        methods=("gat", "llm_stat", "rule_based"),  # rule_based needs no recording
        scenarios=("with_prior",),
        instructions=(Instruction("a", "Disinfect all chairs."),),
        seeds=(0,),
        out=tmp_path / "out",
        generator="llm",
        llm=E2LLM.open("replay", folder),
        progress=False,
    )
    with pytest.raises(InvalidArgumentError, match=r"1 E2 trial\(s\).*llm_stat/with_prior/a/0"):
        run_suite(options)
    assert calls == [] and not (tmp_path / "out" / E2_JSONL).exists()


def test_recorded_only_runs_the_trials_every_method_has_recorded_and_keeps_them_paired(
    tmp_path, monkeypatch
):
    folder = tmp_path / "rec"
    rec = E2LLM("record", folder, None, IDENTITY)
    for key in (("gat", "with_prior", "a", 0), ("llm_stat", "with_prior", "a", 0)):
        rec.done(key, {f: 1 for f in REPLAYED_FIELDS})
    rec.done(("gat", "with_prior", "b", 0), {f: 1 for f in REPLAYED_FIELDS})  # llm_stat lacks b
    calls = []
    monkeypatch.setattr(e2, "run_trial", _fake_trial(calls))
    options = E2Options(
        methods=("gat", "llm_stat", "rule_based"),
        scenarios=("with_prior",),
        instructions=(Instruction("a", "Disinfect all chairs."), Instruction("b", "The tables.")),
        seeds=(0, 1),
        out=tmp_path / "out",
        generator="llm",
        llm=E2LLM.open("replay", folder),
        progress=False,
        recorded_only=True,
    )
    run_suite(options)
    # Instruction a on seed 0, for every method (rule_based needs no recording); b lacks
    # llm_stat, seed 1 has nothing.
    assert calls == [
        ("gat", "with_prior", "a", 0),
        ("llm_stat", "with_prior", "a", 0),
        ("rule_based", "with_prior", "a", 0),
    ]
    assert options.trials() == calls
    nothing = dataclasses.replace(options, seeds=(1,))
    with pytest.raises(InvalidArgumentError, match="none of the 6 E2 trial"):
        nothing.trials()
    with pytest.raises(InvalidArgumentError, match="selects from the replay's manifest"):
        dataclasses.replace(options, llm=E2LLM("record", folder, None, IDENTITY)).trials()
    with pytest.raises(InvalidArgumentError, match="--recorded-only needs --generator llm"):
        dataclasses.replace(options, generator="nn", llm=None)


def test_recording_adds_each_trial_and_its_figures_to_the_manifest_and_a_replay_never_does(
    tmp_path,
):
    rec = E2LLM("record", tmp_path, None, IDENTITY)
    record = {f: i for i, f in enumerate(REPLAYED_FIELDS)} | {"trial_wall_s": 3.0}
    rec.done(("llm_stat", "with_prior", "i02", 1), record)
    rec.done(("gat", "with_prior", "i01", 0), record)
    manifest = read_manifest(tmp_path)
    assert manifest["model"] == IDENTITY.model
    assert manifest["weights_sha256"] == IDENTITY.weights_sha256
    assert manifest["settings"]["k_max"] == LLM_K_MAX
    assert list(manifest["trials"]) == ["gat/with_prior/i01/0", "llm_stat/with_prior/i02/1"]
    assert manifest["trials"]["gat/with_prior/i01/0"] == {
        f: i for i, f in enumerate(REPLAYED_FIELDS)
    }  # the figures a replay must reproduce, not wall times
    E2LLM.open("replay", tmp_path).done(("rule_based", "with_prior", "i01", 0), record)
    assert len(read_manifest(tmp_path)["trials"]) == 2


def test_recording_on_dask_is_refused_with_one_line(tmp_path, capsys):
    argv = ["e2", "--generator", "llm", "--llm-source", "record", "--dask", "local:1"]
    assert main([*argv, "--out", str(tmp_path), "--no-progress"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "use --workers, not --dask" in err


def test_llm_flags_without_the_llm_generator_are_refused(tmp_path, capsys):
    assert main(["e2", "--llm-threads", "2", "--out", str(tmp_path), "--no-progress"]) == 2
    assert "--llm-threads needs --generator llm" in capsys.readouterr().err
    assert main(["e2", "--recorded-only", "--out", str(tmp_path), "--no-progress"]) == 2
    assert "--recorded-only needs --generator llm" in capsys.readouterr().err


_CHEAP = "llm_stat/with_prior/i05/0"


@pytest.mark.slow
@pytest.mark.skipif(
    _CHEAP not in e2_llm.recorded_trials(), reason="no committed E2 LLM replay of " + _CHEAP
)
def test_committed_llm_trials_replay_offline_bit_identically():
    # No endpoint and no llama_cpp needed: the replay rebuilds the recorded requests from the
    # manifest's model identity and settings.
    recorded = e2_llm.recorded_trials()
    text = {i.id: i.text for i in load_instructions()}
    for name in (_CHEAP, _CHEAP.replace("llm_stat", "gat")):
        if name not in recorded:
            continue
        method, scenario, instruction_id, seed = name.split("/")
        r = e2.run_trial(
            method, scenario, instruction_id, text[instruction_id], int(seed), generator="llm"
        )
        assert {f: r[f] for f in REPLAYED_FIELDS} == recorded[name]  # exact, not approximate
        assert r["model"].startswith("SmolLM2-135M") and len(r["weights_sha256"]) == 64
        assert r["generator_calls"] <= (1 + LLM_K_MAX) * (1 + r["replans"])
