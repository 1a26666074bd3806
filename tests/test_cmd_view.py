"""``gat-sim view``: argument errors, the recording's time span, and screenshots of the real
viewer (slow; skipped where Mesa's software Vulkan, lavapipe, is not installed)."""

import subprocess
import sys
from pathlib import Path

import mujoco
import numpy as np
import pytest

from experiments import cmd_view
from experiments.cli import main
from gat_sim.errors import InvalidArgumentError
from gat_sim.recording import RolloutRecorder
from gat_sim.recording_observer import attach_recorder

SHARED_TOOL = Path(__file__).resolve().parents[1] / ".." / "shared" / "tools" / "rrd_screenshot.py"
needs_lavapipe = pytest.mark.skipif(
    not cmd_view.LAVAPIPE_ICD.is_file(),
    reason=f"lavapipe missing ({cmd_view.LAVAPIPE_ICD}): apt-get install mesa-vulkan-drivers "
    "libvulkan1",
)


def _tiny(path: Path, t_end_s: float = 3.0) -> Path:
    model = mujoco.MjModel.from_xml_string(
        "<mujoco><worldbody><body name='b'><joint type='slide' axis='1 0 0'/>"
        "<geom type='box' size='.2 .2 .2' rgba='1 .5 0 1'/></body></worldbody></mujoco>"
    )
    data = mujoco.MjData(model)
    with RolloutRecorder(model, path) as rec:
        for t in np.arange(0.5, t_end_s + 1e-9, 0.5):
            data.time, data.qpos[0] = t, t
            mujoco.mj_kinematics(model, data)
            rec.log_state(data)
    return path


def test_the_sim_time_span_is_read_back_from_the_file(tmp_path):
    assert cmd_view.sim_time_span_s(_tiny(tmp_path / "r.rrd", 3.0)) == (0.5, 3.0)


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--times", "-1"], "--times must be finite and >= 0 s, got [-1.0]"),
        (["--size", "big"], "--size must be WIDTHxHEIGHT in pixels, e.g. 1600x1000; got 'big'"),
    ],
)
def test_bad_screenshot_arguments_are_one_line_errors(tmp_path, capsys, extra, message):
    rrd = _tiny(tmp_path / "r.rrd")
    assert main(["view", str(rrd), "--screenshot", str(tmp_path / "shots"), *extra]) == 2
    assert capsys.readouterr().err.strip() == f"gat-sim view: error: {message}"


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--times", "1"], "--times sets the screenshots: give --screenshot DIR too"),
        (["--size", "800x600"], "--size sets the screenshots: give --screenshot DIR too"),
        (["--times", "1", "--size", "800x600"], "--times and --size set the screenshots"),
    ],
)
def test_screenshot_options_without_screenshot_are_refused_not_ignored(
    tmp_path, capsys, extra, message
):
    rrd = _tiny(tmp_path / "r.rrd")
    assert main(["view", str(rrd), *extra]) == 2
    assert message in capsys.readouterr().err


@pytest.mark.filterwarnings("ignore:RRD file has no footer")  # rerun says so too, as it reads
def test_a_truncated_recording_is_a_one_line_error(tmp_path, capsys, monkeypatch):
    rrd = _tiny(tmp_path / "r.rrd")
    rrd.write_bytes(rrd.read_bytes()[:-40])
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    assert main(["view", str(rrd)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "is not a" in err and str(rrd) in err


def test_without_lavapipe_the_screenshot_error_says_what_to_install(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(cmd_view, "LAVAPIPE_ICD", tmp_path / "none.json")
    rrd = _tiny(tmp_path / "r.rrd")
    assert main(["view", str(rrd), "--screenshot", str(tmp_path / "shots")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("gat-sim view: error: no software Vulkan driver at ")
    assert err.endswith("apt-get install -y --no-install-recommends mesa-vulkan-drivers libvulkan1")


def test_a_screenshot_folder_that_is_a_file_is_refused_before_the_viewer_starts(
    tmp_path, capsys, monkeypatch
):
    def no_viewer(*args, **kwargs):
        raise AssertionError("the viewer started before --screenshot was refused")

    monkeypatch.setattr(cmd_view, "screenshots", no_viewer)
    rrd = _tiny(tmp_path / "r.rrd")
    a_file = tmp_path / "afile"
    a_file.write_text("keep me")
    assert main(["view", str(rrd), "--screenshot", str(a_file)]) == 2
    assert capsys.readouterr().err.strip() == (
        f"gat-sim view: error: cannot write --screenshot {a_file}: it is a file, not a folder"
    )
    assert a_file.read_text() == "keep me"


def test_the_screenshot_folder_is_made_before_the_viewer_or_refused_in_one_line(
    tmp_path, monkeypatch
):
    import rerun as rr

    def no_viewer(*args, **kwargs):
        raise AssertionError("the viewer started")

    monkeypatch.setattr(cmd_view, "LAVAPIPE_ICD", tmp_path / "r.rrd")  # any file: "installed"
    monkeypatch.setattr(cmd_view, "_rerun_executable", lambda: "rerun")
    monkeypatch.setattr(rr.Viewer, "spawn", no_viewer)
    rrd = _tiny(tmp_path / "r.rrd")
    (tmp_path / "afile").write_text("")
    with pytest.raises(InvalidArgumentError, match="cannot create output folder"):
        cmd_view.screenshots(rrd, tmp_path / "afile" / "shots", [1.0])


@pytest.fixture(scope="module")
def executed_rrd(tmp_path_factory):
    """A short recorded execution with the default layout (as the rollouts write it)."""
    from gat_sim.executor import Executor, ExecutorConfig
    from gat_sim.scene import sample_scene
    from gat_sim.tasks import Op, Subtask

    scene = sample_scene(0, n_objects=12, n_bystanders=1)
    ex = Executor(scene, ExecutorConfig(), surfaces_tracked=("chair_00/back", "chair_00/seat"))
    path = tmp_path_factory.mktemp("view") / "exec.rrd"
    with RolloutRecorder(ex.model, path) as rec:
        attach_recorder(rec, ex, requested=["chair_00/back"])
        ex.run([Subtask(Op.NAVIGATE, target="chair_00"), Subtask(Op.UVC_ON)])
    return path


def _colours(png: Path) -> int:
    from PIL import Image

    with Image.open(png) as im:
        return len(
            np.unique(np.asarray(im.convert("RGB").resize((160, 100))).reshape(-1, 3), axis=0)
        )


@pytest.mark.slow
@needs_lavapipe
def test_gat_sim_view_screenshot_shows_every_view_without_errors(executed_rrd, tmp_path, capsys):
    out = tmp_path / "shots"
    code = main(
        ["view", str(executed_rrd), "--screenshot", str(out), "--times", "20", "--size", "960x600"]
    )
    printed = capsys.readouterr().out
    assert code == 0, printed
    for name in ("room from above", "following the robot", "events, violations", "lamp on"):
        assert name in printed
    assert "error" not in printed.lower()
    assert _colours(out / "shot_t0020.png") > 50  # a picture, not a flat colour


@pytest.mark.slow
@needs_lavapipe
@pytest.mark.skipif(not SHARED_TOOL.is_file(), reason=f"no {SHARED_TOOL}")
def test_the_shared_screenshot_tool_sees_the_layout_with_no_view_reports(executed_rrd, tmp_path):
    out = tmp_path / "shots"
    result = subprocess.run(
        [
            sys.executable,
            str(SHARED_TOOL),
            str(executed_rrd),
            "--out",
            str(out),
            "--times",
            "20",
            "--size",
            "960x600",
            "--port",
            str(cmd_view._free_port()),
        ],
        capture_output=True,
        text=True,
        timeout=180,
    )
    assert result.returncode == 0, result.stdout + result.stderr
    views = [line for line in result.stdout.splitlines() if line.startswith("view ")]
    assert len(views) >= 8 and all(line.endswith("reports=[]") for line in views), views
    assert not [line for line in result.stdout.splitlines() if line.startswith("LOG ERROR")]
    assert _colours(out / "shot_t0020.png") > 50


def test_a_folder_given_as_the_recording_names_the_file_to_give(tmp_path, capsys):
    assert main(["view", str(tmp_path)]) == 2
    assert f"{tmp_path} is a folder; give its .rrd file" in capsys.readouterr().err
