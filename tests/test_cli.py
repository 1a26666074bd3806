import subprocess
import sys

import pytest

from experiments.cli import COMMANDS, main


def test_unknown_commands_are_refused_by_argparse(capsys):
    with pytest.raises(SystemExit) as info:
        main(["fly"])
    assert info.value.code == 2
    assert "invalid choice: 'fly'" in capsys.readouterr().err


def test_view_of_a_missing_file_is_a_clear_error(tmp_path, capsys):
    assert main(["view", str(tmp_path / "nope.rrd")]) == 2
    assert "no such recording" in capsys.readouterr().err


def test_view_of_a_file_that_is_no_recording_is_a_clear_error(tmp_path, capsys):
    fake = tmp_path / "notes.rrd"
    fake.write_text("not a recording\n")
    for extra in ([], ["--screenshot", str(tmp_path / "shots")]):
        assert main(["view", str(fake), *extra]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and f"{fake} is not a Rerun recording" in err
    assert not (tmp_path / "shots").exists()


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


def _limits():
    from experiments.arguments import MAX_TIME_BUDGET_MINUTES
    from gat_sim.scene import MAX_BYSTANDERS, MAX_MOVE_EVENTS, MAX_PRIOR_REMOVED
    from gat_sim.streams import MAX_SEED

    return [
        ("--seed", "-1", f"expected an integer in [0, {MAX_SEED}], got -1"),
        (
            "--seed",
            str(MAX_SEED + 1),
            f"expected an integer in [0, {MAX_SEED}], got {MAX_SEED + 1}",
        ),
        ("--bystanders", "99", f"expected an integer in [0, {MAX_BYSTANDERS}], got 99"),
        ("--prior-removed", "9", f"expected an integer in [0, {MAX_PRIOR_REMOVED}], got 9"),
        ("--move-events", "21", f"expected an integer in [0, {MAX_MOVE_EVENTS}], got 21"),
        ("--time-budget", "1e9", f"expected at most {MAX_TIME_BUDGET_MINUTES:g} min, got '1e9'"),
    ]


@pytest.mark.parametrize(("flag", "value", "message"), _limits())
@pytest.mark.parametrize("command", [["demo"], ["rollout", "--plan", "plan.json"]])
def test_a_value_beyond_its_flags_limit_is_refused_naming_the_flag_and_no_folder_is_made(
    tmp_path, capsys, command, flag, value, message
):
    out = tmp_path / "out"
    argv = [*command, flag, value, "--no-progress", "--out", str(out)]
    if command[0] == "rollout" and flag != "--seed":
        argv += ["--seed", "0"]
    with pytest.raises(SystemExit) as info:
        main(argv)
    assert info.value.code == 2
    assert f"argument {flag}: {message}" in _one_line(capsys.readouterr().err)
    assert not out.exists()


def test_a_refused_plan_file_leaves_no_output_folder(tmp_path, capsys):
    out = tmp_path / "out"
    argv = ["rollout", "--seed", "0", "--plan", str(tmp_path / "none.json"), "--no-progress"]
    assert main([*argv, "--out", str(out)]) == 2
    assert "none.json" in _one_line(capsys.readouterr().err)
    assert not out.exists()


@pytest.mark.parametrize(
    "argv",
    [
        ["plan", "--seed", "0", "--k-max", "-3"],
        ["demo", "--k-max", "-3", "--no-progress", "--out", "{tmp}/out"],
        ["e1", "--waypoints", "5", "--k-max", "-3", "--no-progress", "--out", "{tmp}"],
    ],
)
def test_a_negative_k_max_is_refused_before_any_planning(tmp_path, capsys, argv):
    assert main([a.format(tmp=tmp_path) for a in argv]) == 2
    err = capsys.readouterr().err
    assert "error: k_max must be an int >= 0, got -3" in err
    assert "Traceback" not in err
    assert not (tmp_path / "summary.json").exists() and not (tmp_path / "e1.jsonl").exists()
    assert not (tmp_path / "out").exists()  # a refused input leaves no empty folder


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--record", "r.rrd", "--no-record"], "--record FILE and --no-record contradict"),
        (["--record", "r.txt"], "--record r.txt: a recording is a .rrd file"),
    ],
)
def test_a_recording_flag_that_cannot_be_met_is_refused(tmp_path, capsys, extra, message):
    argv = ["rollout", "--seed", "0", "--plan", "plan.json", "--no-progress"]
    assert main([*argv, "--out", str(tmp_path), *extra]) == 2
    assert message in _one_line(capsys.readouterr().err)


def test_a_recording_path_that_is_a_folder_is_refused_before_the_episode(tmp_path, capsys):
    argv = ["rollout", "--seed", "0", "--plan", "plan.json", "--no-progress"]
    assert main([*argv, "--out", str(tmp_path), "--record", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip()
    assert err == (
        f"gat-sim rollout: error: recording {tmp_path} is a directory; give a .rrd file path"
    )


def _one_line(err: str) -> str:
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1, err
    return err.strip()


@pytest.mark.parametrize("command", sorted(COMMANDS))
def test_every_commands_help_lists_its_options_with_their_defaults(command, capsys):
    # Issue 10.1: `gat-sim demo --help` listed only -h.
    from experiments.cli import build_parser

    with pytest.raises(SystemExit) as info:
        main([command, "--help"])
    assert info.value.code == 0
    out = capsys.readouterr().out
    text = " ".join(out.split())
    packed = "".join(out.split())  # argparse wraps at hyphens too
    sub = build_parser([command])._subparsers._group_actions[0].choices[command]  # type: ignore[union-attr]
    options = [a for a in sub._actions if a.option_strings and a.dest not in ("help", "verbose")]
    assert options or command == "view"
    assert "(default: None)" not in text  # a default of None has nothing to show
    for action in options:
        assert action.option_strings[-1] in text
        help_text = "".join((action.help or "").split())
        if action.default is not None and "(default" not in help_text:
            default = "".join(str(action.default).split())
            assert f"{help_text}(default:{default})" in packed, action.option_strings
        else:  # the help says its default in words, once
            assert f"{help_text}(default:" not in packed, action.option_strings


def test_an_unknown_pathogen_is_a_one_line_error_listing_the_presets(capsys):
    from gat_sim.pathogens import PATHOGEN_PRESETS

    for command in (["demo"], ["rollout", "--seed", "0", "--plan", "p.json"], ["plan"]):
        with pytest.raises(SystemExit) as info:
            main([*command, "--pathogen", "ebola"])
        assert info.value.code == 2
        err = _one_line(capsys.readouterr().err)
        assert err.startswith(
            f"gat-sim {command[0]}: error: argument --pathogen: unknown pathogen preset 'ebola'"
        )
        assert all(name in err for name in PATHOGEN_PRESETS)


def test_the_pathogen_sets_the_planned_dwell(tmp_path):
    import json

    docs = {}
    for name in ("sars_cov_2", "c_difficile_spores"):
        out = tmp_path / f"{name}.json"
        argv = ["plan", "--seed", "0", "--instruction", "disinfect chair_00", "--k-max", "1"]
        argv.append("--analytic-sweeps")  # the analytic dwell, which surface_dwell_s gives
        assert main([*argv, "--pathogen", name, "--json", str(out)]) == 0
        docs[name] = json.loads(out.read_text())
    from experiments.problems import surface_dwell_s
    from gat_sim.pathogens import DoseCriterion
    from gat_sim.scene import sample_scene

    surfaces = {s.id: s for s in sample_scene(0).prior.objects[0].surfaces()}
    for name, doc in docs.items():
        planned = {s["target"]: s["dwell_s"] for s in doc["sequence"] if "dwell_s" in s}
        assert sorted(planned) == sorted(surfaces)
        for sid, dwell in planned.items():
            assert dwell == pytest.approx(
                surface_dwell_s(surfaces[sid], DoseCriterion.for_pathogen(name))[0]
            )
    assert all(
        a > b
        for a, b in zip(
            [s.get("dwell_s", 0) for s in docs["c_difficile_spores"]["sequence"]],
            [s.get("dwell_s", 0) for s in docs["sars_cov_2"]["sequence"]],
            strict=True,
        )
        if b
    )


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["plan", "--patrol", "5", "--room", "nan"], "argument --room: expected a finite number"),
        (["plan", "--patrol", "5", "--room", "inf"], "argument --room: expected a finite number"),
        (["demo", "--instruction", " "], "argument --instruction: the instruction is empty"),
        (["plan", "--instruction", ""], "argument --instruction: the instruction is empty"),
        (["demo", "--time-budget", "nan"], "argument --time-budget: expected a finite number"),
    ],
)
def test_hostile_numbers_and_empty_text_are_one_line_errors(argv, message, capsys):
    with pytest.raises(SystemExit) as info:
        main(argv)
    assert info.value.code == 2
    assert message in _one_line(capsys.readouterr().err)


def test_a_problem_file_that_is_not_utf8_is_a_one_line_error(tmp_path, capsys):
    path = tmp_path / "problem.json"
    path.write_bytes(b'{"targets": "\xff"}')
    assert main(["plan", "--problem", str(path)]) == 2
    assert "not UTF-8 text (byte 13)" in _one_line(capsys.readouterr().err)


def test_an_injection_like_instruction_is_refused_not_read_as_tables(capsys):
    argv = ["plan", "--seed", "0", "--instruction", "'; DROP TABLE surfaces; -- disinfect chairs"]
    assert main(argv) == 2
    assert "says 'drop'" in _one_line(capsys.readouterr().err)


def test_a_reader_that_closes_the_pipe_ends_the_command_quietly(tmp_path):
    # Issue 17.4: `gat-sim view FILE | head -1` ended in a BrokenPipeError traceback.
    import os
    import subprocess
    import sys

    import mujoco

    from gat_sim.recording import RolloutRecorder

    model = mujoco.MjModel.from_xml_string("<mujoco><worldbody/></mujoco>")
    path = tmp_path / "r.rrd"
    RolloutRecorder(model, path).close()
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    proc = subprocess.Popen(
        [sys.executable, "-m", "experiments.cli", "view", str(path)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        env=env,
    )
    assert proc.stdout is not None and proc.stderr is not None
    proc.stdout.close()  # the reader is gone before the command writes a byte
    err = proc.stderr.read().decode()
    assert proc.wait() == 141
    assert err == ""


@pytest.mark.slow
def test_commands_that_do_not_record_import_neither_rerun_nor_scipy_ndimage():
    # In a fresh interpreter (this one has imported everything): the modules `gat-sim plan`,
    # `gat-sim demo --help` and the env load. rerun is imported when a recording starts, and
    # scipy.ndimage when a grid takes LiDAR hits or its components are asked for.
    code = (
        "import sys\n"
        "import experiments.cmd_demo, experiments.cmd_plan, experiments.cmd_scene, envs\n"
        "import gat_sim.recording_layout\n"
        "print(sorted(m for m in ('rerun', 'scipy.ndimage') if m in sys.modules))\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=120
    )
    assert out.stdout.strip() == "[]"
