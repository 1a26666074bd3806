"""The detector's error model: probabilities, misses, confusion, false positives."""

import mujoco
import numpy as np
import pytest

from gat_sim.errors import InvalidArgumentError
from gat_sim.perception.detection import SIMILAR, Detector, DetectorConfig
from gat_sim.perception.sensing import DepthNoiseModel, DepthSensor
from tests.test_perception_sensing import XML


@pytest.fixture(scope="module")
def frame():
    model = mujoco.MjModel.from_xml_string(XML)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    sensor = DepthSensor(
        model,
        np.random.default_rng(0),
        width=56,
        height=43,
        noise=DepthNoiseModel(relative_std=0.0, dropout_prob=0.0),
    )
    f = sensor.capture(data)
    sensor.close()
    return model, f


def test_probability_is_half_of_p_max_at_f50_and_falls_with_distance():
    cfg = DetectorConfig()
    assert cfg.probability(cfg.f50, 1.0) == pytest.approx(cfg.p_max / 2)
    assert cfg.probability(0.2, 1.0) > cfg.probability(0.01, 1.0) > cfg.probability(0.001, 1.0)
    near = cfg.probability(0.05, cfg.d_full_m)
    assert cfg.probability(0.05, cfg.d_full_m + cfg.d_decay_m) == pytest.approx(near / np.e)
    assert cfg.probability(0.0, 1.0) == 0.0


def test_config_rejects_probabilities_outside_0_1():
    with pytest.raises(InvalidArgumentError, match="p_max"):
        DetectorConfig(p_max=1.5)


def test_a_sure_detector_reports_the_true_mask_and_label(frame):
    model, f = frame
    cfg = DetectorConfig(p_max=1.0, f50=1e-9, p_confuse=0.0, fp_rate_per_frame=0.0)
    det = Detector(model, {"box_00": "table"}, np.random.default_rng(0), cfg)
    (d,) = det.detect(f)
    assert d.label == "table" and d.truth_id == "box_00"
    np.testing.assert_array_equal(d.mask, f.segmentation == model.geom("box_00/body").id)


def test_confusion_reports_a_similar_category(frame):
    model, f = frame
    cfg = DetectorConfig(p_max=1.0, f50=1e-9, p_confuse=1.0, fp_rate_per_frame=0.0)
    det = Detector(model, {"box_00": "table"}, np.random.default_rng(0), cfg)
    labels = {det.detect(f)[0].label for _ in range(20)}
    assert labels <= set(SIMILAR["table"]) and labels


def test_misses_follow_the_detection_probability(frame):
    model, f = frame
    cfg = DetectorConfig(p_max=0.5, f50=1e-9, p_confuse=0.0, fp_rate_per_frame=0.0)
    det = Detector(model, {"box_00": "table"}, np.random.default_rng(3), cfg)
    hits = sum(len(det.detect(f)) for _ in range(400))
    assert 160 < hits < 240


def test_false_positives_come_from_clutter_with_no_truth(frame):
    model, f = frame
    cfg = DetectorConfig(p_max=0.0, fp_rate_per_frame=3.0)
    det = Detector(model, {"box_00": "table"}, np.random.default_rng(0), cfg)
    fps = [d for _ in range(5) for d in det.detect(f)]
    assert fps and all(d.truth_id is None for d in fps)
    floor = model.geom("floor").id
    assert all(np.all(f.segmentation[d.mask] == floor) for d in fps)
    assert all(d.label in det.vocabulary for d in fps)
