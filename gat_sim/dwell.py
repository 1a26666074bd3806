"""Analytic dwell time for the planner's temporal level: t_UVC ≥ Φ_target / E_eff(obj).

The paper (Sec. III, interaction level) gates each disinfection on t_UVC,i ≥ Φ_target /
E_eff(obj_i), with E_eff the effective irradiance, a function of the lamp-surface distance. Here
E_eff comes from the same lamp model and the same patch grid as the simulation
(:mod:`gat_sim.lamp`, :mod:`gat_sim.patches`): it is the irradiance of the limiting patch, i.e. the
smallest one among the patches that must reach Φ_target (all of them, or the best-lit
``area_fraction`` of the area). The model is free space (no occluders), the same as
:class:`gat_sim.dose.DoseIntegrator` with ``occlusion=False``; a simulation that reproduces the
pose and dwell therefore reaches Φ_target on every unshadowed patch.

Pose rules:

- one viewpoint on the normal (default): the lamp at ``center + standoff·normal``, its axis along
  ``-normal`` (:func:`lamp_pose_along_normal`);
- a set of viewpoints held one after the other, each for the same dwell (stop-and-go coverage of a
  large surface, e.g. from :func:`viewpoints_over_surface`): the patch irradiances of all
  viewpoints add, and the total time is the dwell times the number of viewpoints.
- tilted viewpoints (:func:`viewpoints_over_surface` with ``tilt_rad``): the lamp looks at the
  surface obliquely; nothing is approximated, the irradiance is the lamp model's at that pose.

One dwell for every viewpoint of a grid is the paper's rule applied per viewpoint, and it is
wasteful: the limiting patch sits at an edge, so the middle of the surface gets far more than
Φ_target. :func:`optimal_dwells` gives each viewpoint its own dwell, the least total time with
every patch at Φ_target: the linear program

    minimise  Σ_k t_k   subject to   Σ_k E_k(x_i) · t_k ≥ Φ_target for every patch i,  t_k ≥ 0,

with ``E_k(x_i)`` the lamp model's irradiance of patch i from viewpoint k (the same numbers
:func:`analytic_dwell` sums). It is the dwell-time optimisation of radiotherapy's treatment
planning (a fluence map under a minimum-dose constraint) applied to a UV lamp's stops; the
uniform dwell is one feasible point of it, so its optimum is never longer. Solved with SciPy's
HiGHS (``scipy.optimize.linprog``); a viewpoint the optimum gives no time is left out of the sweep.
It needs every patch lit (``area_fraction`` 1): "the best-lit fraction of the area" is no linear
constraint, so a criterion with a fraction below 1 keeps the uniform dwell.

Everything here takes and returns plain data (a :class:`SemanticSurface`, numbers, arrays), so the
planners can call it without MuJoCo.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from gat_sim.errors import InvalidArgumentError
from gat_sim.lamp import LampModel, frame_from_axis
from gat_sim.patches import DEFAULT_PATCH_SPACING_M, grid_surface
from gat_sim.surfaces import SemanticSurface

__all__ = [
    "DwellAllocation",
    "DwellResult",
    "analytic_dwell",
    "corner_patches",
    "dwell_time_s",
    "lamp_pose_along_normal",
    "optimal_dwells",
    "total_dwell_bound_s",
    "viewpoints_over_surface",
    "weak_duality_bound_s",
]

Viewpoint = tuple[ArrayLike, ArrayLike]  # (lamp position [m] (3,), unit optical axis (3,))


@dataclass(frozen=True, eq=False)
class DwellResult:
    """The analytic dwell of one surface.

    Attributes:
        dwell_s: Time [s] to hold each viewpoint (``inf`` when the required area cannot be lit).
        total_s: ``dwell_s`` times the number of viewpoints [s].
        effective_irradiance_mw_per_cm2: E_eff [mW/cm²]: the limiting patch's irradiance, summed
            over the viewpoints.
        target_mj_per_cm2: Φ_target [mJ/cm²] used.
        area_fraction: Fraction of the surface area required to reach Φ_target.
        lamp_positions_m: Viewpoint positions [m], shape (v, 3).
        lamp_axes: Viewpoint optical axes, shape (v, 3).
        patch_irradiance_mw_per_cm2: Summed irradiance per patch [mW/cm²], shape (n,).
        patch_areas_m2: Patch areas [m²], shape (n,).
    """

    dwell_s: float
    total_s: float
    effective_irradiance_mw_per_cm2: float
    target_mj_per_cm2: float
    area_fraction: float
    lamp_positions_m: np.ndarray
    lamp_axes: np.ndarray
    patch_irradiance_mw_per_cm2: np.ndarray
    patch_areas_m2: np.ndarray


@dataclass(frozen=True, eq=False)
class DwellAllocation:
    """Per-viewpoint dwells of one surface and the free-space dose they give.

    Attributes:
        dwells_s: Time [s] to hold each viewpoint, shape (v,) (0: the viewpoint is not needed).
        total_s: Their sum [s].
        patch_dose_mj_per_cm2: Free-space dose per patch [mJ/cm²], shape (n,): at least
            Φ_target on the required area.
    """

    dwells_s: np.ndarray
    total_s: float
    patch_dose_mj_per_cm2: np.ndarray

    @classmethod
    def uniform(cls, result: DwellResult) -> DwellAllocation:
        """The same dwell at every viewpoint (:func:`analytic_dwell`'s rule)."""
        n = len(result.lamp_positions_m)
        e, dwell = result.patch_irradiance_mw_per_cm2, result.dwell_s
        # An endless dwell: a dark patch still gets nothing (not 0 · inf).
        dose = e * dwell if math.isfinite(dwell) else np.where(e > 0, math.inf, 0.0)
        return cls(np.full(n, result.dwell_s), float(result.total_s), dose)


def lamp_pose_along_normal(
    surface: SemanticSurface, standoff_m: float
) -> tuple[np.ndarray, np.ndarray]:
    """Lamp position [m] ``standoff_m`` out along the surface normal from its centre, and the
    optical axis pointing back at the surface (``-normal``)."""
    _check_standoff(standoff_m)
    return surface.center + standoff_m * surface.normal, -surface.normal


def viewpoints_over_surface(
    surface: SemanticSurface,
    standoff_m: float,
    count_u: int,
    count_v: int,
    *,
    tilt_rad: float = 0.0,
    tilt_toward: ArrayLike | None = None,
) -> list[tuple[np.ndarray, np.ndarray]]:
    """A ``count_u × count_v`` grid of lamp viewpoints over the surface, each aimed at the centre
    of its cell of the surface's bounding rectangle from ``standoff_m`` [m] away.

    With ``tilt_rad = 0`` (default) the lamp sits on the normal through the cell centre and its
    axis is ``-normal``. A tilted viewpoint (``tilt_rad`` in [0, π/2) [rad]) moves the lamp along
    the direction ``d = cos(tilt)·normal + sin(tilt)·t``, ``t`` the unit in-plane direction
    ``tilt_toward`` (projected onto the surface plane), and aims it back along ``-d`` at the same
    cell centre: the lamp looks at the surface obliquely, e.g. into a rack shelf from its open
    front, where a lamp pointing straight down does not fit under the shelf above. The dose of a
    tilted viewpoint is not approximated here: :func:`analytic_dwell` evaluates the lamp model
    (Lambert cosine at the patch, beam profile at the lamp, 1/r²) at the true pose, so its dwell
    is longer (about ``1/cos(tilt)`` at the aimed patch).
    """
    _check_standoff(standoff_m)
    if count_u < 1 or count_v < 1:
        raise InvalidArgumentError(f"viewpoint counts must be >= 1, got {count_u}x{count_v}")
    if not (math.isfinite(tilt_rad) and 0.0 <= tilt_rad < math.pi / 2):
        raise InvalidArgumentError(f"tilt_rad must be in [0, pi/2), got {tilt_rad}")
    direction = surface.normal
    if tilt_rad > 0.0:
        if tilt_toward is None:
            raise InvalidArgumentError("a tilted viewpoint needs tilt_toward (in-plane direction)")
        t = np.asarray(tilt_toward, dtype=float).reshape(3)
        t = t - (t @ surface.normal) * surface.normal
        norm = float(np.linalg.norm(t))
        if not (math.isfinite(norm) and norm > 1e-9):
            raise InvalidArgumentError(
                f"tilt_toward must have a component in the surface plane, got {tilt_toward!r}"
            )
        direction = math.cos(tilt_rad) * surface.normal + math.sin(tilt_rad) * (t / norm)
    su = ((np.arange(count_u) + 0.5) / count_u * 2 - 1) * surface.half_u
    sv = ((np.arange(count_v) + 0.5) / count_v * 2 - 1) * surface.half_v
    u, v = surface.u_axis, surface.v_axis  # v_axis is a cross product: compute it once
    out = []
    for a in su:
        for b in sv:
            pos = surface.center + a * u + b * v
            out.append((pos + standoff_m * direction, -direction))
    return out


def analytic_dwell(
    surface: SemanticSurface,
    target_mj_per_cm2: float,
    standoff_m: float | None = None,
    lamp: LampModel | None = None,
    *,
    viewpoints: Sequence[Viewpoint] | None = None,
    spacing_m: float = DEFAULT_PATCH_SPACING_M,
    area_fraction: float = 1.0,
    memo: dict | None = None,
) -> DwellResult:
    """Minimum dwell so that the required area of ``surface`` reaches Φ_target.

    Args:
        surface: The surface to disinfect.
        target_mj_per_cm2: Φ_target [mJ/cm²] (e.g. ``gat_sim.pathogens.target_dose()``).
        standoff_m: Lamp distance [m] along the normal (the single-viewpoint rule); give either
            this or ``viewpoints``.
        lamp: Lamp model (default: the paper's lamp).
        viewpoints: (position [m], unit axis) pairs, each held for the returned dwell.
        spacing_m: Patch spacing [m] (use the simulation's, so the two agree patch by patch).
        area_fraction: Fraction of the area that must reach Φ_target, in (0, 1].
        memo: A dict the caller keeps for calls on the same surface, spacing and lamp (e.g. the
            grids of :func:`gat_sim.sweep_candidates.viewpoint_candidates`): the patches and each
            viewpoint's irradiance are computed once (the same numbers, summed in the same
            order, so the same result).

    Returns:
        The dwell and the quantities behind it; ``dwell_s`` is ``inf`` when the lamp cannot light
        the required area (e.g. every viewpoint behind the surface).
    """
    if not (math.isfinite(target_mj_per_cm2) and target_mj_per_cm2 > 0):
        raise InvalidArgumentError(f"target_mj_per_cm2 must be > 0, got {target_mj_per_cm2}")
    if not (0 < area_fraction <= 1):
        raise InvalidArgumentError(f"area_fraction must be in (0, 1], got {area_fraction}")
    if viewpoints is None:
        if standoff_m is None:
            raise InvalidArgumentError("give exactly one of standoff_m and viewpoints")
        viewpoints = [lamp_pose_along_normal(surface, standoff_m)]
    elif standoff_m is not None:
        raise InvalidArgumentError("give exactly one of standoff_m and viewpoints")
    lamp = lamp if lamp is not None else LampModel()
    if len(viewpoints) == 0:
        raise InvalidArgumentError("viewpoints must not be empty")
    memo = {} if memo is None else memo
    if "patches" not in memo:
        memo["patches"] = grid_surface(surface, spacing_m)
    centers, normals, areas = memo["patches"]
    positions = np.array([np.asarray(p, dtype=float).reshape(3) for p, _ in viewpoints])
    axes = np.array([np.asarray(a, dtype=float).reshape(3) for _, a in viewpoints])
    total = np.zeros(len(centers))
    frames: dict[tuple[float, ...], np.ndarray] = {}  # a grid's viewpoints share one axis
    for pos, axis in zip(positions, axes, strict=True):
        lit = (pos.tobytes(), axis.tobytes())
        if lit not in memo:
            key = tuple(axis)
            if key not in frames:
                frames[key] = frame_from_axis(axis / np.linalg.norm(axis))
            memo[lit] = lamp.irradiance_mw_per_cm2(
                pos, axis, centers, normals, lamp_rot=frames[key]
            )
        total += memo[lit]
    e_eff = _limiting_irradiance(total, areas, area_fraction)
    dwell = target_mj_per_cm2 / e_eff if e_eff > 0 else math.inf
    for array in (positions, axes, total, areas):
        array.setflags(write=False)
    return DwellResult(
        dwell_s=dwell,
        total_s=dwell * len(positions),
        effective_irradiance_mw_per_cm2=e_eff,
        target_mj_per_cm2=float(target_mj_per_cm2),
        area_fraction=float(area_fraction),
        lamp_positions_m=positions,
        lamp_axes=axes,
        patch_irradiance_mw_per_cm2=total,
        patch_areas_m2=areas,
    )


def optimal_dwells(
    surface: SemanticSurface,
    target_mj_per_cm2: float,
    viewpoints: Sequence[Viewpoint],
    lamp: LampModel | None = None,
    *,
    spacing_m: float = DEFAULT_PATCH_SPACING_M,
    memo: dict | None = None,
) -> DwellAllocation:
    """The per-viewpoint dwells of least total time that bring every patch of ``surface`` to
    ``target_mj_per_cm2`` (the linear program of the module docstring).

    Args:
        surface, target_mj_per_cm2, lamp, spacing_m, memo: As :func:`analytic_dwell` (pass the
            memo it filled and nothing is computed twice).
        viewpoints: (position [m], unit axis) pairs.

    Returns:
        The dwells; every one ``inf`` when some patch is lit by no viewpoint. The solver's
        tolerance is not trusted: the dwells are scaled up, by at most a few parts per million,
        until the least-dosed patch is at Φ_target exactly, and a dwell under a millionth of the
        longest is dropped (0) before that scaling.
    """
    from scipy.optimize import linprog  # here: a command that plans no sweep skips the import

    memo = {} if memo is None else memo
    result = analytic_dwell(
        surface, target_mj_per_cm2, lamp=lamp, viewpoints=viewpoints, spacing_m=spacing_m, memo=memo
    )
    n = len(result.lamp_positions_m)
    if not math.isfinite(result.dwell_s):
        return DwellAllocation(np.full(n, math.inf), math.inf, np.zeros(len(result.patch_areas_m2)))
    irradiance = _irradiance_matrix(result, memo)
    if result.total_s <= total_dwell_bound_s(surface, result, memo) * (1.0 + 1e-9):
        return DwellAllocation.uniform(result)  # the bound proves the uniform dwell optimal
    scale = target_mj_per_cm2 / result.dwell_s  # in units of the uniform dwell: well conditioned
    solved = linprog(
        np.ones(n),
        A_ub=-irradiance / scale,
        b_ub=-np.ones(len(irradiance)),
        bounds=(0.0, None),
        method="highs",
    )
    if solved.status != 0:  # the uniform dwell is feasible, so this is the solver's failure
        return DwellAllocation.uniform(result)
    dwells = np.asarray(solved.x, dtype=float) * result.dwell_s
    dwells[dwells < 1e-6 * dwells.max()] = 0.0
    dose = irradiance @ dwells
    dwells *= max(1.0, target_mj_per_cm2 / float(dose.min()))
    return DwellAllocation(dwells, float(dwells.sum()), irradiance @ dwells)


def total_dwell_bound_s(surface: SemanticSurface, result: DwellResult, memo: dict) -> float:
    """A lower bound [s] of :func:`optimal_dwells`' total for the viewpoints and patches of
    ``result`` (an :func:`analytic_dwell` result on ``surface`` whose ``memo`` is given), without
    solving it.

    Weak duality: for any patch weights y ≥ 0, ``Φ · Σ y / max_k Σ_i y_i E_k(x_i)`` is at most
    the least total dwell. Tried: each patch alone, the four corner patches, the four edge
    midpoints, both sets, every patch; the best of them. On the rectangles tested
    (``tests/test_dwell.py``) it reaches the uniform dwell's total for grids of up to two
    viewpoints along each axis, which proves the uniform dwell optimal there.
    """
    if not math.isfinite(result.dwell_s):
        return math.inf
    centers = memo["patches"][0]
    corners = corner_patches(surface, centers)
    rel = centers - surface.center
    a, b = rel @ surface.u_axis, rel @ surface.v_axis
    edges = np.unique([np.argmax(sg * c) for c in (a, b) for sg in (-1, 1)])
    sets = (np.arange(len(centers)), corners, edges, np.union1d(corners, edges))
    return weak_duality_bound_s(_irradiance_matrix(result, memo), result.target_mj_per_cm2, sets)


def corner_patches(surface: SemanticSurface, centers: np.ndarray) -> np.ndarray:
    """Indices of the patches (centres ``centers`` (n, 3) [m]) farthest out along ±u ± v of
    ``surface``: a rectangle's corners, each once."""
    rel = centers - surface.center
    a, b = rel @ surface.u_axis, rel @ surface.v_axis
    return np.unique([np.argmax(su * a + sv * b) for su in (-1, 1) for sv in (-1, 1)])


def weak_duality_bound_s(
    irradiance: np.ndarray, target_mj_per_cm2: float, patch_sets: Sequence[np.ndarray]
) -> float:
    """A lower bound [s] of the least total dwell that brings every patch (row of
    ``irradiance``, (patches, viewpoints) [mW/cm²]) to ``target_mj_per_cm2``: for patch weights
    y ≥ 0, ``Φ · Σ y / max_k Σ_i y_i E_k(x_i)``, the best of y on each patch alone and on each of
    ``patch_sets`` (index arrays)."""
    e = irradiance / target_mj_per_cm2
    best = float(np.max(1.0 / e.max(axis=1)))
    for chosen in patch_sets:
        y = np.zeros(len(e))
        y[chosen] = 1.0
        best = max(best, float(y.sum() / np.max(e.T @ y)))
    return best


def _irradiance_matrix(result: DwellResult, memo: dict) -> np.ndarray:
    """Each viewpoint's irradiance of each patch [mW/cm²], (patches, viewpoints), from the memo
    :func:`analytic_dwell` filled."""
    return np.stack(
        [
            memo[(p.tobytes(), a.tobytes())]
            for p, a in zip(result.lamp_positions_m, result.lamp_axes, strict=True)
        ],
        axis=1,
    )


def dwell_time_s(
    surface: SemanticSurface,
    target_mj_per_cm2: float,
    standoff_m: float,
    lamp: LampModel | None = None,
    *,
    spacing_m: float = DEFAULT_PATCH_SPACING_M,
    area_fraction: float = 1.0,
) -> float:
    """t_UVC [s] for one viewpoint on the normal at ``standoff_m`` [m].

    See :func:`analytic_dwell` for the arguments.
    """
    return analytic_dwell(
        surface,
        target_mj_per_cm2,
        standoff_m,
        lamp,
        spacing_m=spacing_m,
        area_fraction=area_fraction,
    ).dwell_s


def _limiting_irradiance(e: np.ndarray, areas: np.ndarray, fraction: float) -> float:
    """Largest E* such that the patches with E ≥ E* cover at least ``fraction`` of the area."""
    order = np.argsort(-e, kind="stable")
    covered = np.cumsum(areas[order])
    need = fraction * covered[-1] * (1.0 - 1e-12)
    idx = int(np.searchsorted(covered, need, side="left"))
    return float(e[order[min(idx, len(order) - 1)]])


def _check_standoff(standoff_m: float) -> None:
    if not (math.isfinite(standoff_m) and standoff_m > 0):
        raise InvalidArgumentError(f"standoff_m must be finite and > 0, got {standoff_m}")
