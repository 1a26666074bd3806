"""The replay folders' manifest: read back, and refused with one line naming the file when it is
malformed (the suites that replay an LLM all open it through :func:`open_model`)."""

import pytest

from experiments.cli import main
from experiments.llm_replays import (
    MANIFEST,
    MANIFEST_KEYS,
    ModelIdentity,
    open_model,
    read_manifest,
    write_manifest,
)
from gat_sim.errors import InvalidArgumentError


def _open(folder):
    return open_model(folder, record=False, threads=None, record_command="gat-sim x --record")


def test_a_written_manifest_is_read_back_as_the_model_identity(tmp_path):
    write_manifest(tmp_path, {"model": "m", "weights_sha256": "ab12", "seeds": [0]})
    assert read_manifest(tmp_path) == {"model": "m", "weights_sha256": "ab12", "seeds": [0]}
    assert _open(tmp_path) == (ModelIdentity("m", "ab12"), None)
    assert MANIFEST_KEYS == ("model", "weights_sha256")


def test_a_folder_without_a_manifest_has_none_and_its_replay_says_how_to_record(tmp_path):
    assert read_manifest(tmp_path) is None
    with pytest.raises(InvalidArgumentError, match="record them with `gat-sim x --record`"):
        _open(tmp_path)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("{bad", "not valid JSON: Expecting property name enclosed in double quotes"),
        ("[]", "a manifest is a JSON object with keys 'model', 'weights_sha256', got list"),
        ("{}", "missing key 'model'; a manifest needs 'model', 'weights_sha256'"),
        ('{"model": "m"}', "missing key 'weights_sha256'; a manifest needs 'model', "),
        ('{"model": 3, "weights_sha256": "ab"}', "'model' must be a non-empty string, got 3"),
    ],
)
def test_a_malformed_manifest_is_refused_naming_the_file_and_what_is_wrong(tmp_path, text, message):
    (tmp_path / MANIFEST).write_text(text)
    with pytest.raises(InvalidArgumentError) as err:
        _open(tmp_path)
    assert str(err.value).startswith(f"{tmp_path / MANIFEST}: ")
    assert message in str(err.value)


def test_a_manifest_that_is_not_utf8_is_refused_naming_the_file(tmp_path):
    (tmp_path / MANIFEST).write_bytes(b'{"model": "\xff"}')
    with pytest.raises(InvalidArgumentError, match=r"manifest.json: not UTF-8 text \(byte 11\)"):
        read_manifest(tmp_path)


@pytest.mark.parametrize("text", ["{bad", "[]", "{}"])
def test_the_grounding_command_exits_2_with_one_line_on_a_malformed_manifest(
    tmp_path, capsys, text
):
    replays = tmp_path / "replays"
    replays.mkdir()
    (replays / MANIFEST).write_text(text)
    out = tmp_path / "out"
    assert main(["grounding", "--llm-replays", str(replays), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"gat-sim grounding: error: {replays / MANIFEST}: ")
    assert len(err.strip().splitlines()) == 1
    assert not out.exists()


def test_the_committed_replays_all_name_one_model_and_its_weights():
    from experiments.llm_replays import REPLAYS_ROOT

    identities = {_open(REPLAYS_ROOT / suite)[0] for suite in ("e1", "e2", "grounding")}
    assert identities == {
        ModelIdentity(
            "SmolLM2-135M-Instruct.Q4_1",
            "b179c9523d0e6a0f98a330c7562b682750a6f8c8c15e5bc70ea373728110db53",
        )
    }
