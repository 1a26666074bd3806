import numpy as np
import pytest

from gat_sim import units


def test_one_mj_per_cm2_is_ten_j_per_m2_and_back():
    assert units.mj_per_cm2_to_j_per_m2(1.0) == pytest.approx(10.0)
    assert units.j_per_m2_to_mj_per_cm2(10.0) == pytest.approx(1.0)
    values = np.array([0.0, 3.7, 25.0, 1e4])
    np.testing.assert_allclose(
        units.j_per_m2_to_mj_per_cm2(units.mj_per_cm2_to_j_per_m2(values)), values
    )


def test_one_mw_per_cm2_is_ten_w_per_m2_and_back():
    # 11.2 mW/cm² = 11.2e-3 W / 1e-4 m² = 112 W/m².
    assert units.mw_per_cm2_to_w_per_m2(11.2) == pytest.approx(112.0)
    assert units.w_per_m2_to_mw_per_cm2(112.0) == pytest.approx(11.2)


def test_irradiance_times_time_is_dose_in_matching_units():
    # 11.2 mW/cm² for 2 s is 22.4 mJ/cm², which is 224 J/m² = 112 W/m² · 2 s.
    dose = units.dose_mj_per_cm2(11.2, 2.0)
    assert dose == pytest.approx(22.4)
    assert units.mj_per_cm2_to_j_per_m2(dose) == pytest.approx(
        units.mw_per_cm2_to_w_per_m2(11.2) * 2
    )


def test_microwatt_seconds_per_cm2_from_old_tables_convert_to_mj_per_cm2():
    assert units.uws_per_cm2_to_mj_per_cm2(45_903) == pytest.approx(45.903)
