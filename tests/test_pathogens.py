import pytest

from gat_sim.errors import UnknownNameError
from gat_sim.pathogens import DEFAULT_PRESET, PATHOGEN_PRESETS, pathogen_preset, target_dose


def test_the_default_preset_is_sars_cov_2_three_log_at_25_mj_per_cm2():
    preset = pathogen_preset()
    assert preset.name == DEFAULT_PRESET == "sars_cov_2"
    assert preset.dose_mj_per_cm2 == 25.0
    assert preset.log_reduction == 3.0
    assert target_dose() == 25.0


def test_the_issue_pathogens_are_all_there_with_sources_and_log_levels():
    for name in ("sars_cov_2", "s_aureus", "e_coli", "c_difficile_spores"):
        preset = PATHOGEN_PRESETS[name]
        assert preset.dose_mj_per_cm2 > 0
        assert preset.log_reduction > 0
        assert len(preset.source) > 20
        assert preset.wavelength_nm


def test_spores_need_more_dose_than_vegetative_bacteria():
    assert target_dose("c_difficile_spores") > target_dose("s_aureus")
    assert target_dose("c_difficile_spores") > target_dose("e_coli")


def test_an_unknown_preset_lists_the_valid_ones():
    with pytest.raises(
        UnknownNameError, match=r"unknown pathogen preset 'ebola'; valid: .*sars_cov_2"
    ):
        pathogen_preset("ebola")
