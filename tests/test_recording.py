import subprocess
import sys
from pathlib import Path

import mujoco
import numpy as np
import pytest

from gat_sim.errors import InvalidArgumentError
from gat_sim.recording import RolloutRecorder, dose_colors
from gat_sim.recording_observer import attach_recorder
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
    logged_dose: list[float] = []
    original = rec.log_dose
    rec.log_dose = lambda t, f: (logged_dose.append(float(f[0])), original(t, f))  # type: ignore[method-assign]
    attach_recorder(rec, ex, dose_period_s=1.0)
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


# ---------------------------------------------------------------------- read back with rerun
GREY = 0x969696FF  # UNREQUESTED_RGBA packed as rerun stores colours (0xRRGGBBAA)
GREEN = 0x00FF00FF


def _read(path: Path) -> dict[str, list[dict]]:
    """Every chunk of the recording, by entity path: static flag, times and components."""
    import pyarrow as pa
    from rerun.chunk import RrdReader

    out: dict[str, list[dict]] = {}
    for chunk in RrdReader(path).stream():
        batch = chunk.to_record_batch()
        row: dict = {"static": chunk.is_static, "timelines": set(chunk.timeline_names)}
        for name in batch.schema.names:
            col = batch.column(name)
            if name in ("sim_time", "gat_iteration"):
                row[name] = col.cast(pa.int64()).to_numpy()
            elif ":" in name:
                row[name] = col.to_pylist()
        out.setdefault(chunk.entity_path, []).append(row)
    return out


def _temporal(rows: list[dict], component: str) -> tuple[np.ndarray, list]:
    """(sim_time [s], values) of one component over all temporal chunks, in time order."""
    times, values = [], []
    for r in rows:
        if not r["static"] and component in r:
            times.extend((r["sim_time"] / 1e9).tolist())
            values.extend(r[component])
    order = np.argsort(times, kind="stable")
    return np.asarray(times)[order], [values[i] for i in order]


@pytest.fixture(scope="module")
def executed(tmp_path_factory: pytest.TempPathFactory):
    """A recorded execution: the robot drives to chair_00 and disinfects its back, one person
    walks about; the back is requested, the seat is tracked but not requested."""
    from gat_sim.executor import Executor, ExecutorConfig
    from gat_sim.scene import sample_scene
    from gat_sim.tasks import Op, Subtask

    scene = sample_scene(0, n_objects=12, n_bystanders=1)
    ex = Executor(scene, ExecutorConfig(), surfaces_tracked=("chair_00/back", "chair_00/seat"))
    path = tmp_path_factory.mktemp("rec") / "exec.rrd"
    rec = RolloutRecorder(ex.model, path)
    attach_recorder(rec, ex, requested=["chair_00/back"])
    rec.log_gat_history([{"k": 1, "L_am": 8.0}, {"k": 2, "L_am": 5.0, "violations": {"logic": 1}}])
    ex.run(
        [
            Subtask(Op.NAVIGATE, target="chair_00"),
            Subtask(Op.UVC_ON),
            Subtask(Op.DISINFECT, target="chair_00/back"),
            Subtask(Op.UVC_OFF),
        ]
    )
    rec.close()
    return ex, path, _read(path)


def test_the_base_pose_changes_over_sim_time_from_the_start_pose_to_the_chair(executed):
    ex, _, rows = executed
    times, translations = _temporal(rows["/world/bodies/base"], "Transform3D:translation")
    xy = np.array([t[0][:2] for t in translations])
    start = ex.scene.robot_start
    assert times[0] == 0.0 and np.all(np.diff(times) > 0)
    np.testing.assert_allclose(xy[0], [start.x, start.y], atol=1e-5)
    np.testing.assert_allclose(xy[-1], ex.robot_q()[:2], atol=1e-3)  # float32 in the file
    assert np.linalg.norm(xy[-1] - xy[0]) > 1.0  # it drove across the room


def test_every_body_has_a_transform_moving_ones_on_sim_time_fixed_ones_static(executed):
    ex, _, rows = executed
    m = ex.model
    for b in range(1, m.nbody):
        path = f"/world/bodies/{m.body(b).name}"
        chunks = [r for r in rows.get(path, []) if "Transform3D:translation" in r]
        assert chunks, f"{path} has no transform"
        moving = m.body_jntnum[b] > 0 or m.body_mocapid[b] >= 0 or m.body_parentid[b] > 0
        assert any(not r["static"] for r in chunks) == bool(moving), path


def test_the_recording_carries_one_blueprint(executed):
    from rerun.chunk import RrdReader

    _, path, _ = executed
    reader = RrdReader(path)
    assert len(reader.recordings()) == 1 and len(reader.blueprints()) == 1


def test_gat_curves_are_on_their_own_timeline_and_nothing_else_is(executed):
    _, _, rows = executed
    for path, chunks in rows.items():
        for r in chunks:
            if r["static"]:
                continue
            if path.startswith("/gat/"):
                assert r["timelines"] == {"gat_iteration"}, path
            else:
                assert "gat_iteration" not in r["timelines"], path
    (chunk,) = rows["/gat/L_am"]
    assert chunk["gat_iteration"].tolist() == [1, 2]
    assert chunk["Scalars:scalars"] == [[8.0], [5.0]]
    assert rows["/gat/violations/logic"][0]["gat_iteration"].tolist() == [2]


def test_surfaces_are_grey_unless_requested_and_the_requested_one_turns_green(executed):
    _, _, rows = executed
    _, colors = _temporal(rows["/world/surfaces"], "Boxes3D:colors")
    _, labels = _temporal(rows["/world/surfaces"], "Boxes3D:labels")
    seat = labels[0].index("chair_00/seat 0% (not requested)")
    back = 1 - seat
    assert all(c[seat] == GREY for c in colors)
    assert colors[0][back] == 0xFF0000FF and colors[-1][back] == GREEN
    assert labels[-1][back] == "chair_00/back 100%"


def test_the_driven_path_and_the_persons_track_are_segments_that_join_up(executed):
    ex, _, rows = executed
    for path in ("/world/paths/driven", "/world/tracks/person_0"):
        _, strips = _temporal(rows[path], "LineStrips3D:strips")
        segs = np.array([s[0] for s in strips])  # one 2-point strip per row
        assert len(segs) > 10, path
        np.testing.assert_allclose(segs[1:, 0], segs[:-1, 1], atol=1e-6)  # end meets start
    _, strips = _temporal(rows["/world/paths/driven"], "LineStrips3D:strips")
    np.testing.assert_allclose(strips[-1][0][1][:2], ex.robot_q()[:2], atol=0.05)


def test_the_lamp_cone_is_drawn_exactly_while_the_lamp_is_on(executed):
    _, _, rows = executed
    on_t, on = _temporal(rows["/robot/lamp_on"], "Scalars:scalars")
    cone_t, _ = _temporal(rows["/world/bodies/lamp_house/beam/cone"], "LineStrips3D:strips")
    clear_t, _ = _temporal(rows["/world/bodies/lamp_house/beam/cone"], "Clear:is_recursive")
    steps = list(zip(on_t[1:], on[1:], on[:-1], strict=True))
    switched_on = [t for t, v, prev in steps if v[0] == 1 > prev[0]]
    switched_off = [t for t, v, prev in steps if v[0] == 0 < prev[0]]
    assert len(switched_on) >= 1
    np.testing.assert_allclose(cone_t, switched_on)
    np.testing.assert_allclose(clear_t[1:], switched_off)  # the first Clear: off at the start


def test_surfaces_ride_on_their_object_when_it_is_moved(tmp_path: Path):
    model = mujoco.MjModel.from_xml_string(
        "<mujoco><worldbody><body name='table' mocap='true' pos='1 0 0'>"
        "<geom type='box' size='.4 .4 .02' pos='0 0 .7'/></body></worldbody></mujoco>"
    )
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    path = tmp_path / "moved.rrd"
    with RolloutRecorder(model, path) as rec:
        rec.set_surfaces([_surface()], data=data)
        rec.log_state(data)
        data.time, data.mocap_pos[0] = 5.0, (3.0, 2.0, 0.0)  # the event moves the table
        mujoco.mj_kinematics(model, data)
        rec.log_state(data)
    times, centers = _temporal(_read(path)["/world/surfaces"], "Boxes3D:centers")
    assert times.tolist() == [0.0, 5.0]  # once declared, once moved (not at its first pose)
    np.testing.assert_allclose(centers[0][0], [1.0, 0.0, 0.723], atol=1e-6)  # lifted 3 mm
    np.testing.assert_allclose(centers[1][0], [3.0, 2.0, 0.723], atol=1e-6)


def test_what_perception_measured_is_drawn_from_the_end_of_perception(tmp_path: Path):
    from gat_sim.perception.perceiver import PerceivedObject
    from gat_sim.perception.planes import MeasuredPlane
    from gat_sim.recording_layout import PERCEIVED_RGBA

    x, z = np.eye(3)[0], np.eye(3)[2]
    top = MeasuredPlane(np.array([1.0, 0, 0.72]), z, x, 0.2, 0.1, "rect", 500, 0.001)
    disk = MeasuredPlane(np.array([1.0, 0, 0.9]), z, x, 0.1, 0.1, "disk", 300, 0.001)
    obj = PerceivedObject(3, "table", (top, disk), ("top", "plane_0"), (), 4, 800)
    path = tmp_path / "perceived.rrd"
    with RolloutRecorder(mujoco.MjModel.from_xml_string(XML), path) as rec:
        rec.log_perceived(12.5, [obj], {obj.id: np.full((7, 3), 0.5)})
    rows = _read(path)
    (planes,) = rows["/world/perceived/table_p03/planes"]
    assert not planes["static"] and planes["sim_time"].tolist() == [12_500_000_000]
    assert planes["LineStrips3D:labels"] == [["table_p03/top", "table_p03/plane_0"]]
    rect, circle = (np.asarray(s) for s in planes["LineStrips3D:strips"][0])
    # The rectangle's closed outline: its four corners, the first again at the end.
    np.testing.assert_allclose(rect[[0, 2]], [[0.8, -0.1, 0.72], [1.2, 0.1, 0.72]], atol=1e-6)
    np.testing.assert_allclose(rect[0], rect[-1])
    np.testing.assert_allclose(np.hypot(circle[:, 0] - 1.0, circle[:, 1]), 0.1, atol=1e-6)
    r, g, b, a = PERCEIVED_RGBA
    assert planes["LineStrips3D:colors"] == [[(r << 24) | (g << 16) | (b << 8) | a]]
    (points,) = rows["/world/perceived/table_p03/points"]
    np.testing.assert_allclose(points["Points3D:positions"][0], np.full((7, 3), 0.5))


def test_the_surfaces_the_planner_planned_on_are_drawn_under_their_object(tmp_path: Path):
    from gat_sim.perception.instances import COVERAGE_MARGIN_M, perceived_instance
    from gat_sim.perception.perceiver import PerceivedObject
    from gat_sim.perception.planes import MeasuredPlane
    from gat_sim.recording_layout import PLANNED_SURFACE_RGBA

    x = np.eye(3)[0]
    tilted = np.array([0.0, np.sin(0.2), np.cos(0.2)])  # a table top fitted 11.5 degrees off
    top = MeasuredPlane(np.array([1.0, 0, 0.72]), tilted, x, 0.2, 0.1, "rect", 500, 0.001)
    obj = PerceivedObject(3, "table", (top,), ("top",), (), 4, 800)
    instance = perceived_instance(obj)
    assert instance is not None
    path = tmp_path / "planned.rrd"
    with RolloutRecorder(mujoco.MjModel.from_xml_string(XML), path) as rec:
        rec.log_perceived(12.5, [obj], None, instance.surfaces())
    rows = _read(path)
    (surfaces,) = rows["/world/perceived/table_p03/surfaces"]
    assert surfaces["LineStrips3D:labels"] == [["table_p03/top"]]
    (outline,) = (np.asarray(s) for s in surfaces["LineStrips3D:strips"][0])
    # Levelled as a table's top is, and grown by the coverage margin on every side.
    margin = COVERAGE_MARGIN_M
    np.testing.assert_allclose(outline[:, 2], 0.72, atol=1e-6)
    np.testing.assert_allclose(np.ptp(outline[:, 0]), 0.4 + 2 * margin, atol=1e-6)
    r, g, b, a = PLANNED_SURFACE_RGBA
    assert surfaces["LineStrips3D:colors"] == [[(r << 24) | (g << 16) | (b << 8) | a]]
