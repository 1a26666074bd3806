import json

import mujoco
import pytest

from experiments.cli import main
from gat_sim.scene import MAX_BYSTANDERS, MAX_MOVE_EVENTS, MAX_OBJECTS, sample_scene


def test_scene_prints_a_short_description(capsys):
    assert main(["scene", "--seed", "0"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("scene seed 0:") and "chair_00" in out and "model:" in out


def test_scene_writes_the_json_and_the_mjcf_it_describes(tmp_path):
    js, xml = tmp_path / "s.json", tmp_path / "s.xml"
    assert (
        main(["scene", "--seed", "3", "--objects", "11", "--json", str(js), "--xml", str(xml)]) == 0
    )
    doc = json.loads(js.read_text())
    assert doc == json.loads(json.dumps(sample_scene(3, n_objects=11).to_json()))
    assert len(doc["objects"]) == 11
    model = mujoco.MjModel.from_xml_path(str(xml))
    assert model.body(doc["objects"][0]["id"]).id > 0


def test_scene_passes_the_prior_and_event_options_through(tmp_path):
    js = tmp_path / "s.json"
    args = ["scene", "--seed", "2", "--prior-moved", "2", "--prior-removed", "1", "--events", "2"]
    assert main([*args, "--json", str(js)]) == 0
    doc = json.loads(js.read_text())
    assert len(doc["prior"]["moved"]) == 2 and len(doc["prior"]["removed"]) == 1
    assert len(doc["events"]) == 2


@pytest.mark.parametrize(
    ("flag", "limit"),
    [("--objects", MAX_OBJECTS), ("--bystanders", MAX_BYSTANDERS), ("--events", MAX_MOVE_EVENTS)],
)
def test_a_count_beyond_its_limit_is_a_clear_error_naming_the_flag(capsys, flag, limit):
    with pytest.raises(SystemExit) as info:
        main(["scene", "--seed", "0", flag, "99"])
    assert info.value.code == 2
    low = 1 if flag == "--objects" else 0
    err = capsys.readouterr().err  # "argument --events/--move-events: ..." for an alias
    assert f"argument {flag}" in err and f": expected an integer in [{low}, {limit}], got 99" in err


@pytest.mark.parametrize("bad", [["--seed", "abc"], ["--seed", "-1"], []])
def test_a_malformed_seed_is_refused_by_the_parser(bad, capsys):
    with pytest.raises(SystemExit) as exc:
        main(["scene", *bad])
    assert exc.value.code == 2
    assert "--seed" in capsys.readouterr().err


def test_an_output_path_in_a_missing_directory_is_a_clear_error(tmp_path, capsys):
    target = tmp_path / "missing" / "s.json"
    assert main(["scene", "--seed", "0", "--json", str(target)]) == 2
    assert "does not exist" in capsys.readouterr().err


def test_xml_dash_writes_the_mjcf_to_stdout_not_to_a_file_named_dash(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["scene", "--seed", "3", "--objects", "11", "--xml", "-"]) == 0
    out = capsys.readouterr().out
    assert not (tmp_path / "-").exists()
    model = mujoco.MjModel.from_xml_string(out)
    assert model.body("chair_00").id > 0


def test_json_and_xml_both_to_stdout_is_refused(capsys):
    assert main(["scene", "--seed", "0", "--json", "-", "--xml", "-"]) == 2
    assert "both write to stdout" in capsys.readouterr().err
