"""overview.png: the rollout from above, read back as an image."""

import time

import numpy as np
import pytest

from experiments.overview import overview_figure, write_overview
from gat_sim.scene import sample_scene


@pytest.fixture(scope="module")
def scene():
    return sample_scene(0, n_objects=6, n_bystanders=0)


def _summary(scene, fractions: dict[str, float]) -> dict:
    surfaces = [
        {
            "id": s.id,
            "requested": s.id in fractions,
            "dose_fraction": fractions.get(s.id, 0.0),
            "disinfected": fractions.get(s.id, 0.0) >= 1.0,
        }
        for s in scene.surfaces()
    ]
    return {
        "success": False,
        "task_time_min": 12.5,
        "rule_violation_count": 3,
        "seed": 0,
        "surfaces": surfaces,
        "metrics": {"surfaces": surfaces},
    }


def _pixel(fig, xy) -> np.ndarray:
    """RGB (0-255) of the figure at a point in data coordinates [m] of the plan."""
    fig.canvas.draw()
    image = np.asarray(fig.canvas.buffer_rgba())[:, :, :3]
    px, py = fig.axes[0].transData.transform(xy)
    return image[image.shape[0] - 1 - round(py), round(px)].astype(int)


def _flat_surfaces(scene):
    """Horizontal surfaces of some size (seats, table tops)."""
    return [s for s in scene.surfaces() if s.normal[2] > 0.9 and s.half_u > 0.1]


def test_surfaces_are_coloured_by_their_final_dose_fraction_and_grey_when_not_requested(scene):
    flat = _flat_surfaces(scene)
    assert len(flat) >= 3
    done, untouched, ignored = flat[0], flat[1], flat[2]
    fig = overview_figure(scene, _summary(scene, {done.id: 1.0, untouched.id: 0.0}))
    # Off the centre, where the object's name is written.
    green, red, grey = (
        _pixel(fig, (s.center + 0.6 * s.half_u * s.u_axis)[:2]) for s in (done, untouched, ignored)
    )
    assert green[1] > 200 and green[0] < 60 and green[2] < 60, green
    assert red[0] > 200 and red[1] < 60 and red[2] < 60, red
    assert abs(grey[0] - grey[1]) < 12 and abs(grey[1] - grey[2]) < 12 and 120 < grey[0] < 190


def test_the_title_gives_the_runs_figures(scene):
    flat = _flat_surfaces(scene)
    fig = overview_figure(scene, _summary(scene, {flat[0].id: 1.0, flat[1].id: 0.4}))
    title = fig._suptitle.get_text()
    assert "success: False" in title and "task time: 12.5 min" in title
    assert "surfaces disinfected: 1/2 requested" in title and "RVC (rule violations): 3" in title


@pytest.mark.slow
def test_the_driven_path_is_drawn_where_the_robot_went(scene, tmp_path):
    import mujoco

    from gat_sim.tracks import Tracks

    model = scene.compile()
    data = mujoco.MjData(model)
    tracks = Tracks(model, period_s=1.0)
    start = scene.robot_start
    for k in range(5):  # the base slides 2 m along -y (base_x/base_y joints, robot.xml)
        data.time = float(k)
        data.qpos[1] = start.y - 0.5 * k
        data.qpos[0] = start.x
        mujoco.mj_kinematics(model, data)
        tracks.sample(data)
    fig = overview_figure(scene, _summary(scene, {}), tracks=tracks)
    mid = _pixel(fig, (start.x, start.y - 1.25))
    np.testing.assert_allclose(mid, [255, 140, 0], atol=30)  # the driven path's orange
    t0 = time.perf_counter()
    path = write_overview(tmp_path / "overview.png", scene, _summary(scene, {}), tracks=tracks)
    print(f"write_overview: {time.perf_counter() - t0:.2f} s")
    from PIL import Image

    with Image.open(path) as im:
        assert (
            im.size == (1210, 704)
            and len(np.unique(np.asarray(im.convert("RGB")).reshape(-1, 3), axis=0)) > 50
        )
