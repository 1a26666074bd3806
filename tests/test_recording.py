import subprocess
import sys
from pathlib import Path

import mujoco
import numpy as np
import pytest

from gat_sim.errors import InvalidArgumentError
from gat_sim.recording import RolloutRecorder, dose_colors
from gat_sim.surfaces import SemanticSurface

XML = """
<mujoco model="rec">
  <worldbody>
    <geom name="floor" type="plane" size="0 0 1"/>
    <body name="cart" pos="0 0 0.1">
      <joint name="slide_joint" type="slide" axis="1 0 0"/>
      <geom name="cart/box" type="box" size="0.1 0.1 0.1" group="2"/>
      <geom name="cart/box_col" type="box" size="0.1 0.1 0.1" group="3"/>
      <geom name="cart/pole" type="capsule" size="0.02 0.2" pos="0 0 0.3"/>
      <body name="wheel" pos="0 0 -0.05">
        <geom name="wheel/cyl" type="cylinder" size="0.05 0.02"/>
      </body>
    </body>
    <body name="table" pos="1 0 0">
      <geom name="table/top" type="box" size="0.4 0.4 0.02" pos="0 0 0.7"/>
      <geom name="table/ball" type="sphere" size="0.05"/>
    </body>
  </worldbody>
</mujoco>
"""


def _surface() -> SemanticSurface:
    return SemanticSurface(
        id="table/top",
        part="top",
        center=np.array([1.0, 0, 0.72]),
        normal=np.array([0, 0, 1.0]),
        u_axis=np.array([1.0, 0, 0]),
        half_u=0.4,
        half_v=0.4,
    )


def test_moving_bodies_are_those_with_joints_and_their_children():
    model = mujoco.MjModel.from_xml_string(XML)
    rec = RolloutRecorder(model, "/dev/null")
    names = {model.body(int(i)).name for i in rec._moving_bodies}
    assert names == {"cart", "wheel"}
    rec.close()


def test_collision_duplicates_are_hidden_when_a_body_has_visual_geoms():
    model = mujoco.MjModel.from_xml_string(XML)
    rec = RolloutRecorder(model, "/dev/null")
    shown = {model.geom(g).name for g in rec._visible_geoms()}
    assert "cart/box_col" not in shown and {"cart/box", "cart/pole", "table/top"} <= shown
    rec.close()


def test_state_is_rate_limited_on_simulated_time():
    model = mujoco.MjModel.from_xml_string(XML)
    data = mujoco.MjData(model)
    rec = RolloutRecorder(model, "/dev/null", state_period_s=0.1)
    logged = 0
    for _ in range(100):  # 100 steps of 2 ms = 0.2 s of simulated time
        mujoco.mj_step(model, data)
        logged += rec.log_state(data)
    assert logged == 2
    rec.close()


def test_dose_colours_go_from_red_to_green():
    colors = dose_colors(np.array([0.0, 0.5, 1.0, 3.0]))
    assert colors[0].tolist() == [255, 0, 0, 255]
    assert colors[1].tolist() == [255, 255, 0, 255]
    assert colors[2].tolist() == colors[3].tolist() == [0, 255, 0, 255]


def test_dose_fractions_must_match_the_declared_surfaces():
    model = mujoco.MjModel.from_xml_string(XML)
    rec = RolloutRecorder(model, "/dev/null")
    rec.set_surfaces([_surface()])
    with pytest.raises(InvalidArgumentError, match="expected 1 dose fractions"):
        rec.log_dose(0.0, np.array([0.1, 0.2]))
    rec.close()


def test_a_recording_is_a_valid_rrd_file(tmp_path: Path):
    model = mujoco.MjModel.from_xml_string(XML)
    data = mujoco.MjData(model)
    path = tmp_path / "rollout.rrd"
    with RolloutRecorder(model, path) as rec:
        rec.set_surfaces([_surface()])
        for step in range(50):
            data.qvel[0] = 1.0
            mujoco.mj_step(model, data)
            rec.log_state(data)
            rec.log_dose(data.time, np.array([step / 50]))
        rec.log_robot_status(data.time, lamp_on=True, fsm_state="irradiating", subtask="DISINFECT")
        rec.log_lidar(data.time, np.zeros((10, 3)))
        rec.log_image(data.time, "top_camera", np.zeros((8, 8, 3), dtype=np.uint8))
        rec.log_image(data.time, "depth", np.ones((8, 8)), depth=True)
        rec.log_event(data.time, "bystander entered", level="WARN")
        rec.log_violation(data.time, "lamp_off_at_end", "logic", "UVC_OFF missing")
        rec.log_gat_history([{"k": 1, "L_nn": 10.0, "L_am": 8.0, "violations": {"logic": 2}}])
    assert path.stat().st_size > 1000
    rerun = Path(sys.executable).with_name("rerun")
    result = subprocess.run(
        [str(rerun), "rrd", "verify", str(path)], capture_output=True, text=True
    )
    assert result.returncode == 0, result.stderr


def test_an_attached_recorder_follows_an_executed_plan(tmp_path: Path):
    from gat_sim.executor import Executor, ExecutorConfig
    from gat_sim.scene import sample_scene
    from gat_sim.tasks import Op, Subtask

    scene = sample_scene(0, n_objects=12, n_bystanders=0)
    ex = Executor(scene, ExecutorConfig(), surfaces_tracked=("chair_00/back",))
    path = tmp_path / "exec.rrd"
    rec = RolloutRecorder(ex.model, path, state_period_s=0.5)
    rec.attach(ex, dose_period_s=1.0)
    logged_dose: list[float] = []
    original = rec.log_dose
    rec.log_dose = lambda t, f: (logged_dose.append(float(f[0])), original(t, f))  # type: ignore[method-assign]
    ex.run(
        [
            Subtask(Op.NAVIGATE, target="chair_00"),
            Subtask(Op.UVC_ON),
            Subtask(Op.DISINFECT, target="chair_00/back"),
            Subtask(Op.UVC_OFF),
        ]
    )
    rec.close()
    # The dose fraction of the back was logged rising from 0 to 1 as the sweep ran.
    assert logged_dose[0] == 0.0 and max(logged_dose) == pytest.approx(1.0)
    assert np.all(np.diff(logged_dose) >= -1e-12)
    rerun = Path(sys.executable).with_name("rerun")
    result = subprocess.run(
        [str(rerun), "rrd", "verify", str(path)], capture_output=True, text=True
    )
    assert result.returncode == 0, result.stderr
