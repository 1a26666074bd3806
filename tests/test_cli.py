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
