import pytest

from experiments.cli import main


def test_unknown_commands_are_refused_by_argparse(capsys):
    with pytest.raises(SystemExit) as info:
        main(["fly"])
    assert info.value.code == 2
    assert "invalid choice: 'fly'" in capsys.readouterr().err


def test_view_of_a_missing_file_is_a_clear_error(tmp_path, capsys):
    assert main(["view", str(tmp_path / "nope.rrd")]) == 2
    assert "no such recording" in capsys.readouterr().err


def test_view_headless_verifies_the_file_and_says_how_to_watch_it(tmp_path, capsys, monkeypatch):
    import mujoco

    from gat_sim.recording import RolloutRecorder

    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    model = mujoco.MjModel.from_xml_string(
        "<mujoco><worldbody><geom size='1'/></worldbody></mujoco>"
    )
    path = tmp_path / "r.rrd"
    RolloutRecorder(model, path).close()
    assert main(["view", str(path)]) == 0
    assert "a valid Rerun recording" in capsys.readouterr().out


@pytest.mark.parametrize(
    "argv",
    [
        ["e1", "--waypoints", "5", "--seeds", "0", "--no-progress", "--out", "{blocked}"],
        ["demo", "--no-progress", "--out", "{blocked}"],
        ["rollout", "--seed", "0", "--plan", "plan.json", "--no-progress", "--out", "{blocked}"],
        ["plan", "--patrol", "5", "--k-max", "1", "--json", "{blocked}/plan.json"],
    ],
)
def test_an_output_path_under_a_file_is_a_one_line_error_naming_it(tmp_path, capsys, argv):
    (tmp_path / "file").write_text("")
    blocked = str(tmp_path / "file" / "out")
    assert main([a.format(blocked=blocked) for a in argv]) == 2
    err = capsys.readouterr().err
    assert f"error: cannot create output folder {blocked}" in err
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1


@pytest.mark.parametrize("command", [["demo"], ["rollout", "--plan", "plan.json"]])
def test_a_negative_seed_is_a_one_line_error_naming_it(tmp_path, capsys, command):
    argv = [*command, "--seed", "-1", "--no-progress", "--out", str(tmp_path)]
    assert main(argv) == 2
    assert capsys.readouterr().err.strip() == (
        f"gat-sim {command[0]}: error: --seed must be a non-negative integer, got -1"
    )


@pytest.mark.parametrize(
    "argv",
    [
        ["plan", "--seed", "0", "--k-max", "-3"],
        ["demo", "--k-max", "-3", "--no-progress", "--out", "{tmp}"],
        ["e1", "--waypoints", "5", "--k-max", "-3", "--no-progress", "--out", "{tmp}"],
    ],
)
def test_a_negative_k_max_is_refused_before_any_planning(tmp_path, capsys, argv):
    assert main([a.format(tmp=tmp_path) for a in argv]) == 2
    err = capsys.readouterr().err
    assert "error: k_max must be an int >= 0, got -3" in err
    assert "Traceback" not in err
    assert not (tmp_path / "summary.json").exists() and not (tmp_path / "e1.jsonl").exists()


def test_a_recording_path_that_is_a_folder_is_refused_before_the_episode(tmp_path, capsys):
    argv = ["rollout", "--seed", "0", "--plan", "plan.json", "--no-progress"]
    assert main([*argv, "--out", str(tmp_path), "--record", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip()
    assert err == (
        f"gat-sim rollout: error: recording {tmp_path} is a directory; give a .rrd file path"
    )
