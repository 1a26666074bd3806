"""Pathogen presets: the UV dose Φ_target [mJ/cm²] a surface must receive.

The paper takes Φ_target "as defined by disinfection standards" without a number. These presets
are published dose-response results for UVC near the lamp's 270 nm peak (254 nm mercury lamps or
265-280 nm LEDs; germicidal action at 270 nm is close to, and for DNA slightly above, 254 nm, so
254 nm figures are on the conservative side). Each preset states the log reduction it achieves,
the wavelength and the medium it was measured in, and its source. Surface soiling, shadowing in
surface roughness and humidity raise the required dose in practice; pick a preset with a matrix
close to the use case, or pass a number of your own.

Default: ``sars_cov_2`` (3-log = 99.9 % at 25 mJ/cm², 254 nm, virus in culture medium with
2 % serum, Freeman et al. 2022). The training room of the paper is an elderly-care space where
respiratory viruses are the target, and the medium with protein load is closer to dried droplets
on a surface than buffer, so it is the more conservative of that paper's two values.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from gat_sim.errors import InvalidArgumentError, UnknownNameError

__all__ = [
    "DEFAULT_PRESET",
    "PATHOGEN_PRESETS",
    "DoseCriterion",
    "PathogenPreset",
    "pathogen_preset",
    "target_dose",
]


@dataclass(frozen=True)
class PathogenPreset:
    """A published UV dose for a stated inactivation.

    Attributes:
        name: Registry key, e.g. ``"sars_cov_2"``.
        organism: The organism, in words.
        dose_mj_per_cm2: Φ_target in [mJ/cm²].
        log_reduction: log10 reduction achieved at that dose (3.0 = 99.9 %).
        wavelength_nm: Wavelength(s) of the measurement, in words ("254", "265-280").
        medium: What the organism was in or on when irradiated.
        source: Citation.
    """

    name: str
    organism: str
    dose_mj_per_cm2: float
    log_reduction: float
    wavelength_nm: str
    medium: str
    source: str


_FREEMAN_2022 = (
    "Freeman S. et al., Systematic evaluating and modeling of SARS-CoV-2 UVC "
    "disinfection, Sci. Rep. 12 (2022), doi:10.1038/s41598-022-09930-2"
)

PATHOGEN_PRESETS: dict[str, PathogenPreset] = {
    p.name: p
    for p in (
        PathogenPreset(
            name="sars_cov_2",
            organism="SARS-CoV-2",
            dose_mj_per_cm2=25.0,
            log_reduction=3.0,
            wavelength_nm="254",
            medium="EMEM culture medium with 2 % (v/v) FBS (protein load)",
            source=_FREEMAN_2022,
        ),
        PathogenPreset(
            name="sars_cov_2_buffer",
            organism="SARS-CoV-2",
            dose_mj_per_cm2=12.5,
            log_reduction=3.0,
            wavelength_nm="254",
            medium="phosphate-buffered saline (no protein load)",
            source=_FREEMAN_2022,
        ),
        PathogenPreset(
            name="s_aureus",
            organism="Staphylococcus aureus",
            dose_mj_per_cm2=6.0,
            log_reduction=4.0,
            wavelength_nm="254 (and 222)",
            medium="bacterial suspension",
            source=(
                "Narita K. et al., Ultraviolet C light with wavelength of 222 nm inactivates a "
                "wide spectrum of microbial pathogens, J. Hosp. Infect. 105(3) (2020) 459-467"
            ),
        ),
        PathogenPreset(
            name="e_coli",
            organism="Escherichia coli",
            dose_mj_per_cm2=6.0,
            log_reduction=6.0,
            wavelength_nm="265-280 (LED)",
            medium="surface-bound cells in a nutrient-rich environment",
            source=(
                "Low-irradiance inactivation kinetics of Escherichia coli during prolonged "
                "exposure to ultraviolet-C radiation, Environ. Sci.: Water Res. Technol. (2023), "
                "doi:10.1039/D2EW00886F (k' = 1.06 cm²/mJ; up to 6 log below 6.0 mJ/cm²)"
            ),
        ),
        PathogenPreset(
            name="c_difficile_spores",
            organism="Clostridioides difficile spores",
            dose_mj_per_cm2=45.9,
            log_reduction=3.4,
            wavelength_nm="254 (mercury room disinfector)",
            medium="spores on inoculated coupons, line of sight",
            source=(
                "Clostridium difficile Spore Inactivation Study Using Ultraviolet-C Energy, R-D "
                "Rapid Disinfector laboratory report, May 2012 (3.4-4.4 log at 45.9-159.7 "
                "mJ/cm²; a vendor report, not peer reviewed: lowest dose of the range taken)"
            ),
        ),
    )
}

DEFAULT_PRESET = "sars_cov_2"


def pathogen_preset(name: str = DEFAULT_PRESET) -> PathogenPreset:
    """The preset called ``name``.

    Raises:
        UnknownNameError: no such preset; the message lists the valid names.
    """
    try:
        return PATHOGEN_PRESETS[name]
    except KeyError:
        raise UnknownNameError("pathogen preset", name, sorted(PATHOGEN_PRESETS)) from None


def target_dose(name: str = DEFAULT_PRESET) -> float:
    """Φ_target [mJ/cm²] of the preset called ``name``."""
    return pathogen_preset(name).dose_mj_per_cm2


@dataclass(frozen=True)
class DoseCriterion:
    """When a surface counts as disinfected: the one owner of Φ_target and the area fraction.

    Sweep planning (the dwell it plans), the dose integrator (what it judges), the knowledge view
    (what the planner is told) and the planning problem's dwell estimates all read this one value;
    none of them has a default of its own.

    Attributes:
        target_mj_per_cm2: Φ_target [mJ/cm²]; default: the default pathogen preset's dose.
        area_fraction: Fraction of a surface's area that must reach Φ_target, in (0, 1]
            (1.0: every patch).
    """

    target_mj_per_cm2: float = field(default_factory=lambda: target_dose(DEFAULT_PRESET))
    area_fraction: float = 1.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.target_mj_per_cm2) and self.target_mj_per_cm2 > 0):
            raise InvalidArgumentError(
                f"target_mj_per_cm2 must be finite and > 0, got {self.target_mj_per_cm2}"
            )
        if not (0 < self.area_fraction <= 1):
            raise InvalidArgumentError(f"area_fraction must be in (0, 1], got {self.area_fraction}")

    @classmethod
    def for_pathogen(
        cls, name: str = DEFAULT_PRESET, *, area_fraction: float = 1.0
    ) -> DoseCriterion:
        """The criterion of the preset called ``name``.

        Raises:
            UnknownNameError: no such preset; the message lists the valid names.
        """
        return cls(target_dose(name), area_fraction)
