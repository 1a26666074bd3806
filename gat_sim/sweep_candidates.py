"""Candidate viewpoint grids of a sweep and their ranking (:mod:`gat_sim.sweep` tries them).

For each stand-off in :attr:`~gat_sim.sweep.SweepConfig.standoffs_m` and each grid of ``nu × nv``
viewpoints (1 to :attr:`~gat_sim.sweep.SweepConfig.max_grid` along each surface axis), on the
normal or tilted toward the robot (:func:`tilt_directions`), a :class:`SweepCandidate` holds
the viewpoints and their dwells (:attr:`~gat_sim.sweep.SweepConfig.dwell_allocation`: one dwell
for all, :func:`gat_sim.dwell.analytic_dwell`, or each its own,
:func:`gat_sim.dwell.optimal_dwells`). :func:`ranked_candidates` hands them out by estimated
time ``dwell + (n + 1) · move_estimate_s``, best first. Everything here depends on the surface,
the config and the tilt only, never on the robot or MuJoCo, so a caller may cache it
(:func:`gat_sim.sweep.sweep_geometry`'s ``candidate_cache``).
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from gat_sim.dwell import (
    DwellAllocation,
    analytic_dwell,
    corner_patches,
    optimal_dwells,
    viewpoints_over_surface,
    weak_duality_bound_s,
)
from gat_sim.patches import grid_surface
from gat_sim.pathogens import DoseCriterion
from gat_sim.surfaces import SemanticSurface

if TYPE_CHECKING:  # the config's module imports this one
    from gat_sim.sweep import SweepConfig

__all__ = ["SweepCandidate", "ranked_candidates", "tilt_directions", "viewpoint_candidates"]

#: A tilt direction is used when its cosine with the direction to the robot (or with +z, for the
#: "from above" direction) exceeds this: within ~70° (cos 70° ≈ 0.34).
_TILT_TOWARD_MIN_COS = 0.35
#: A surface whose normal's |z| is at least this is horizontal: no "from above" tilt direction.
_HORIZONTAL_MIN_NORMAL_Z = 0.9


@dataclass(eq=False)
class SweepCandidate:
    """One grid of viewpoints over a surface, ranked by its estimated time
    ``dwell + (n + 1) · move_estimate_s`` (n: the grid's viewpoints).

    Its dwells (:meth:`allocation`) are computed when first asked for (the patches' irradiance
    from every viewpoint, and for the optimal allocation a linear program); :attr:`bound_s` is
    known without them, a lower bound of :attr:`estimate_s` from the corner patches alone
    (:func:`viewpoint_candidates`), so :func:`ranked_candidates` computes only the grids that
    may rank before the one it returns.

    Attributes:
        standoff_m: Stand-off [m].
        grid: (nu, nv) viewpoints along the surface's u and v axes.
        viewpoints: (lamp position [m], lamp axis) per viewpoint, row-major.
        bound_s: A lower bound of :attr:`estimate_s` [s].
    """

    standoff_m: float
    grid: tuple[int, int]
    viewpoints: list[tuple[np.ndarray, np.ndarray]]
    bound_s: float
    _solve: Callable[[], DwellAllocation] = field(repr=False)
    _move_s: float = field(repr=False)
    _allocation: DwellAllocation | None = field(default=None, repr=False)

    @property
    def solved(self) -> bool:
        return self._allocation is not None

    def allocation(self) -> DwellAllocation:
        """The dwell of each viewpoint (solved once)."""
        if self._allocation is None:
            self._allocation = self._solve()
        return self._allocation

    @property
    def estimate_s(self) -> float:
        """Estimated time of the sweep [s]: its dwells and one move per viewpoint and back."""
        return self.allocation().total_s + (len(self.viewpoints) + 1) * self._move_s


def viewpoint_candidates(
    surface: SemanticSurface,
    config: SweepConfig,
    criterion: DoseCriterion,
    *,
    tilt_deg: float = 0.0,
    tilt_toward: ArrayLike | None = None,
) -> list[SweepCandidate]:
    """A surface's candidate grids for one tilt (``tilt_deg`` [deg] toward the in-plane direction
    ``tilt_toward``, see :func:`~gat_sim.dwell.viewpoints_over_surface`): every stand-off and
    grid of :attr:`SweepConfig`, unranked (:func:`ranked_candidates` ranks them, and leaves out
    a grid that cannot light every required patch). They depend only on the surface, the config
    and the tilt, not on the robot.

    A grid's dwells are computed when :func:`ranked_candidates` first needs them; its bound
    comes from the surface's corner patches alone (:func:`_corner_bound_s`), which is most of
    what makes a ranking cheap: the sweep planner usually takes the first candidate."""
    cfg = config
    target = criterion.target_mj_per_cm2
    optimal = cfg.dwell_allocation == "optimal" and criterion.area_fraction == 1.0
    memo: dict = {"patches": grid_surface(surface, cfg.patch_spacing_m)}  # shared by the grids
    grids = [
        (standoff, (nu, nv))
        for standoff in cfg.standoffs_m
        for nu in range(1, cfg.max_grid + 1)
        for nv in range(1, cfg.max_grid + 1)
    ]
    viewpoints = [
        viewpoints_over_surface(
            surface,
            standoff,
            nu,
            nv,
            tilt_rad=math.radians(tilt_deg),
            tilt_toward=tilt_toward if tilt_deg > 0 else None,
        )
        for standoff, (nu, nv) in grids
    ]
    # Every grid's irradiance of the corner patches in one batch (the grids share one axis).
    positions = np.array([p for vps in viewpoints for p, _ in vps])
    centers, normals, _ = memo["patches"]
    corners = corner_patches(surface, centers)
    corner_e = cfg.lamp.irradiance_from_positions_mw_per_cm2(
        positions, viewpoints[0][0][1], centers[corners], normals[corners]
    )  # (all viewpoints, corners)
    candidates = []
    start = 0
    for (standoff, grid), vps in zip(grids, viewpoints, strict=True):
        e = corner_e[start : start + len(vps)]
        start += len(vps)
        # With a fraction of the area below 1 no corner must be lit: nothing is bounded.
        bound = _corner_bound_s(e, target, optimal) if criterion.area_fraction == 1.0 else 0.0
        candidates.append(
            SweepCandidate(
                standoff,
                grid,
                vps,
                bound + (len(vps) + 1) * cfg.move_estimate_s,
                _solver(surface, criterion, vps, cfg, memo, optimal),
                cfg.move_estimate_s,
            )
        )
    return candidates


def _solver(
    surface: SemanticSurface,
    criterion: DoseCriterion,
    vps: list,
    cfg: SweepConfig,
    memo: dict,
    optimal: bool,
) -> Callable[[], DwellAllocation]:
    """The dwells of one grid, computed when called (on the memo its grids share)."""
    target = criterion.target_mj_per_cm2
    if optimal:
        return lambda: optimal_dwells(
            surface, target, vps, cfg.lamp, spacing_m=cfg.patch_spacing_m, memo=memo
        )
    return lambda: DwellAllocation.uniform(
        analytic_dwell(
            surface,
            target,
            lamp=cfg.lamp,
            viewpoints=vps,
            spacing_m=cfg.patch_spacing_m,
            area_fraction=criterion.area_fraction,
            memo=memo,
        )
    )


def _corner_bound_s(e: np.ndarray, target: float, optimal: bool) -> float:
    """A lower bound [s] of a grid's total dwell from each viewpoint's irradiance of the corner
    patches alone, ``e`` (viewpoints, corners) [mW/cm²] (every patch must reach ``target``, so
    these must): uniform, ``n · Φ / min`` over the corners of their summed irradiance; optimal,
    the weak-duality bound (:func:`~gat_sim.dwell.weak_duality_bound_s`) on the corners' rows.
    Shrunk by a relative 1e-9, so that computing the corners apart from the other patches cannot
    put it above the exact total; 0 when a corner is unlit (the exact dwell decides)."""
    if optimal:
        if not np.all(e.max(axis=0) > 0):
            return 0.0
        return weak_duality_bound_s(e.T, target, [np.arange(e.shape[1])]) * (1.0 - 1e-9)
    lit = float(np.min(e.sum(axis=0)))
    return len(e) * target / lit * (1.0 - 1e-9) if lit > 0 else 0.0


def ranked_candidates(
    groups: list[list[SweepCandidate]], max_per_group: int
) -> Iterator[SweepCandidate]:
    """The candidates of all ``groups`` (one per tilt and tilt direction) by estimated time,
    best first, at most ``max_per_group`` of each; at equal estimates, the earlier group, then
    the earlier candidate. Best first over the bounds: a candidate's dwells are solved only when
    its bound comes up, so a grid that cannot rank before the one returned is never solved."""
    heap = [
        (c.estimate_s if c.solved else c.bound_s, gi, ci)
        for gi, group in enumerate(groups)
        for ci, c in enumerate(group)
    ]
    heapq.heapify(heap)
    taken = [0] * len(groups)
    while heap:
        _, gi, ci = heapq.heappop(heap)
        candidate = groups[gi][ci]
        if not candidate.solved:
            heapq.heappush(heap, (candidate.estimate_s, gi, ci))
            continue
        if not math.isfinite(candidate.estimate_s):
            break  # every candidate left leaves some patch dark (an infinite estimate)
        if taken[gi] < max_per_group:
            taken[gi] += 1
            yield candidate


def tilt_directions(surface: SemanticSurface, base_xy: ArrayLike) -> list[np.ndarray]:
    """In-plane directions (among ±u, ±v of the surface) a tilted lamp may lean toward, for a
    robot whose base stands at ``base_xy`` [m]: those within ~70° of the horizontal direction from
    the surface to the base (the lamp leans toward the robot, so the arm reaches in from its own
    side), and, for a surface that is not horizontal, the one pointing most upward (the lamp
    above, looking down at it)."""
    axes = [surface.u_axis, -surface.u_axis, surface.v_axis, -surface.v_axis]
    to_base = np.zeros(3)
    to_base[:2] = np.asarray(base_xy, dtype=float)[:2] - surface.center[:2]
    to_base -= (to_base @ surface.normal) * surface.normal
    out: list[np.ndarray] = []
    norm = float(np.linalg.norm(to_base))
    if norm > 1e-6:
        w = to_base / norm
        ranked = sorted(axes, key=lambda t: -float(t @ w))
        out = [t for t in ranked if float(t @ w) > _TILT_TOWARD_MIN_COS]
    if abs(surface.normal[2]) < _HORIZONTAL_MIN_NORMAL_Z:
        up = max(axes, key=lambda t: float(t[2]))
        if up[2] > _TILT_TOWARD_MIN_COS and not any(np.allclose(up, t) for t in out):
            out.append(up)
    return [np.asarray(t, dtype=float) for t in out]
