"""UV unit conversions, in one place.

The project keeps SI everywhere except UV quantities, which follow the germicidal-UV literature:
irradiance in [mW/cm²] and dose (fluence) in [mJ/cm²]. The factors follow from
1 cm² = 1e-4 m² and 1 mW = 1e-3 W:

- 1 mW/cm² = 1e-3 W / 1e-4 m² = 10 W/m²
- 1 mJ/cm² = 10 J/m²
- irradiance [mW/cm²] × time [s] = dose [mJ/cm²] (1 mW·s = 1 mJ)
- 1 µW·s/cm² (the unit of older tables) = 1e-3 mJ/cm²
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

__all__ = [
    "MJ_PER_CM2_IN_J_PER_M2",
    "MW_PER_CM2_IN_W_PER_M2",
    "UWS_PER_CM2_IN_MJ_PER_CM2",
    "dose_mj_per_cm2",
    "j_per_m2_to_mj_per_cm2",
    "mj_per_cm2_to_j_per_m2",
    "mw_per_cm2_to_w_per_m2",
    "uws_per_cm2_to_mj_per_cm2",
    "w_per_m2_to_mw_per_cm2",
]

MW_PER_CM2_IN_W_PER_M2 = 10.0
"""1 mW/cm² expressed in W/m²."""
MJ_PER_CM2_IN_J_PER_M2 = 10.0
"""1 mJ/cm² expressed in J/m²."""
UWS_PER_CM2_IN_MJ_PER_CM2 = 1e-3
"""1 µW·s/cm² expressed in mJ/cm²."""


def mw_per_cm2_to_w_per_m2(value: ArrayLike) -> np.ndarray | float:
    """Irradiance [mW/cm²] to [W/m²]."""
    return np.asarray(value, dtype=float) * MW_PER_CM2_IN_W_PER_M2


def w_per_m2_to_mw_per_cm2(value: ArrayLike) -> np.ndarray | float:
    """Irradiance [W/m²] to [mW/cm²]."""
    return np.asarray(value, dtype=float) / MW_PER_CM2_IN_W_PER_M2


def mj_per_cm2_to_j_per_m2(value: ArrayLike) -> np.ndarray | float:
    """Dose [mJ/cm²] to [J/m²]."""
    return np.asarray(value, dtype=float) * MJ_PER_CM2_IN_J_PER_M2


def j_per_m2_to_mj_per_cm2(value: ArrayLike) -> np.ndarray | float:
    """Dose [J/m²] to [mJ/cm²]."""
    return np.asarray(value, dtype=float) / MJ_PER_CM2_IN_J_PER_M2


def uws_per_cm2_to_mj_per_cm2(value: ArrayLike) -> np.ndarray | float:
    """Dose [µW·s/cm²] (older UVGI tables) to [mJ/cm²]."""
    return np.asarray(value, dtype=float) * UWS_PER_CM2_IN_MJ_PER_CM2


def dose_mj_per_cm2(irradiance_mw_per_cm2: ArrayLike, duration_s: ArrayLike) -> np.ndarray | float:
    """Dose [mJ/cm²] of a constant irradiance [mW/cm²] held for ``duration_s`` [s]."""
    return np.asarray(irradiance_mw_per_cm2, dtype=float) * np.asarray(duration_s, dtype=float)
