import math

import numpy as np
import pytest

from gat_sim.dose import LampModel
from gat_sim.errors import InvalidArgumentError
from gat_sim.lamp import BeamProfile, frame_from_axis

ORIGIN = np.zeros(3)
UP = np.array([0.0, 0.0, 1.0])


def on_axis(lamp: LampModel, distances):
    d = np.asarray(distances, dtype=float)
    points = np.column_stack([np.zeros_like(d), np.zeros_like(d), d])
    normals = np.tile(-UP, (len(d), 1))
    return lamp.irradiance_mw_per_cm2(ORIGIN, UP, points, normals)


def test_the_default_lamp_is_the_papers_lamp():
    lamp = LampModel()
    assert lamp.rated_irradiance_mw_per_cm2 == 11.2
    assert lamp.peak_wavelength_nm == 270.0
    assert lamp.reference_distance_m == 0.10
    assert lamp.emitter_count == 1


def test_on_axis_irradiance_at_the_reference_distance_is_the_rated_value():
    lamp = LampModel()
    assert on_axis(lamp, [lamp.reference_distance_m])[0] == pytest.approx(11.2, rel=1e-12)


def test_the_reference_distance_is_configurable_and_keeps_the_rated_value():
    lamp = LampModel(reference_distance_m=0.25)
    assert on_axis(lamp, [0.25])[0] == pytest.approx(11.2, rel=1e-12)
    assert on_axis(lamp, [0.5])[0] == pytest.approx(11.2 / 4, rel=1e-12)


def test_irradiance_falls_as_inverse_square_at_two_and_three_times_the_distance():
    e1, e2, e3 = on_axis(LampModel(), [0.1, 0.2, 0.3])
    assert e2 == pytest.approx(e1 / 4, rel=0.01)
    assert e3 == pytest.approx(e1 / 9, rel=0.01)


def test_a_patch_tilted_by_60_degrees_receives_half():
    lamp = LampModel()
    tilt = math.radians(60)
    normal = np.array([[math.sin(tilt), 0.0, -math.cos(tilt)]])
    e = lamp.irradiance_mw_per_cm2(ORIGIN, UP, [[0.0, 0.0, 0.1]], normal)
    assert e[0] == pytest.approx(11.2 / 2, rel=1e-9)


def test_a_patch_facing_away_and_a_patch_behind_the_lamp_receive_zero():
    lamp = LampModel()
    e = lamp.irradiance_mw_per_cm2(
        ORIGIN, UP, [[0.0, 0.0, 0.1], [0.0, 0.0, -0.1]], [[0.0, 0.0, 1.0], [0.0, 0.0, 1.0]]
    )
    np.testing.assert_array_equal(e, [0.0, 0.0])


def test_the_lambertian_beam_gives_cos_theta_off_axis():
    # A patch 30 degrees off the axis at the reference distance, facing the lamp.
    lamp = LampModel()
    theta = math.radians(30)
    point = 0.1 * np.array([math.sin(theta), 0.0, math.cos(theta)])
    e = lamp.irradiance_mw_per_cm2(ORIGIN, UP, [point], [-point / 0.1])
    assert e[0] == pytest.approx(11.2 * math.cos(theta), rel=1e-9)


def test_a_narrower_beam_halves_at_its_half_intensity_angle_and_cuts_off():
    beam = BeamProfile.from_half_intensity_angle(math.radians(20), math.radians(40))
    assert beam.relative_intensity([1.0])[0] == pytest.approx(1.0)
    assert beam.relative_intensity([math.cos(math.radians(20))])[0] == pytest.approx(0.5)
    assert beam.relative_intensity([math.cos(math.radians(41))])[0] == 0.0
    assert BeamProfile.from_half_intensity_angle(math.radians(60)).exponent == pytest.approx(1.0)


def test_the_lamp_axis_may_point_anywhere():
    lamp = LampModel()
    axis = np.array([1.0, 1.0, 0.0]) / math.sqrt(2)
    pos = np.array([0.5, -0.2, 0.8])
    point = pos + 0.2 * axis
    e = lamp.irradiance_mw_per_cm2(pos, axis, [point], [-axis])
    assert e[0] == pytest.approx(2.8, rel=1e-9)


def test_a_ring_emitter_is_normalised_to_the_rated_value_and_follows_its_closed_form():
    a = 0.03
    ring = LampModel.ring(a, count=8, center=False)
    assert ring.emitter_count == 8
    d = np.array([0.1, 0.2, 0.4])
    e = on_axis(ring, d)
    assert e[0] == pytest.approx(11.2, rel=1e-12)
    # Lambertian ring of radius a, on axis: E(d) ∝ d² / (d² + a²)².
    shape = d**2 / (d**2 + a**2) ** 2
    np.testing.assert_allclose(e, 11.2 * shape / shape[0], rtol=1e-9)
    # ... which is not 1/r² at short range: the finite face is a real difference.
    assert e[1] > 1.05 * e[0] / 4


def test_a_ring_emitter_is_not_singular_at_the_lamp_face():
    ring = LampModel.ring(0.03, count=6, center=False)
    e = on_axis(ring, [1e-4, 1e-3])
    assert np.all(np.isfinite(e))
    assert np.all(e < 11.2 * 20)


def test_bad_lamp_parameters_are_refused_with_the_bad_value():
    with pytest.raises(InvalidArgumentError, match="reference_distance_m"):
        LampModel(reference_distance_m=0.0)
    with pytest.raises(InvalidArgumentError, match="lamp_axis"):
        LampModel().irradiance_mw_per_cm2(ORIGIN, [0, 0, 0], [[0, 0, 1]], [[0, 0, -1]])
    with pytest.raises(InvalidArgumentError, match=r"\(n, 3\)"):
        LampModel().irradiance_mw_per_cm2(ORIGIN, UP, [[0, 0, 1]], [[0, 0, -1], [0, 0, -1]])
    with pytest.raises(InvalidArgumentError, match="cutoff"):
        BeamProfile(cutoff_half_angle_rad=2.0)


def test_frame_from_axis_is_a_rotation_with_the_axis_as_z():
    for axis in ([0, 0, 1.0], [1.0, 0, 0], [0.6, 0, -0.8]):
        rot = frame_from_axis(axis)
        np.testing.assert_allclose(rot.T @ rot, np.eye(3), atol=1e-12)
        assert np.linalg.det(rot) == pytest.approx(1.0)
        np.testing.assert_allclose(rot[:, 2], axis)


@pytest.mark.parametrize("lamp", [LampModel(), LampModel.ring(0.03, count=6)])
def test_a_batch_of_lamp_positions_lights_points_as_each_position_alone(lamp):
    rng = np.random.default_rng(3)
    positions = rng.uniform(-0.3, 0.3, (5, 3)) + np.array([0.0, 0.0, 0.4])
    axis = np.array([0.2, -0.1, -1.0]) / np.linalg.norm([0.2, -0.1, -1.0])
    points = np.column_stack([rng.uniform(-0.4, 0.4, (7, 2)), np.zeros(7)])
    normals = np.tile([0.0, 0.0, 1.0], (7, 1))
    batch = lamp.irradiance_from_positions_mw_per_cm2(positions, axis, points, normals)
    alone = [lamp.irradiance_mw_per_cm2(p, axis, points, normals) for p in positions]
    np.testing.assert_allclose(batch, alone, rtol=1e-12)
    assert batch.shape == (5, 7) and batch.max() > 0
