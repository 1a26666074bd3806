"""Surface patches: every semantic surface as a grid of small planar cells.

Dose is integrated per patch (centre, normal, area), so "disinfected" is a statement about area:
the fraction of a surface's area whose patches have reached Φ_target.

Gridding: a rectangle becomes ``ceil(2·half_u / spacing) × ceil(2·half_v / spacing)`` equal cells,
with the patch at each cell centre. A disk becomes equal-width rings (``ceil(radius / spacing)``
of them); the innermost is one central cell, ring i is cut into ``round(2π r_mid / spacing)``
equal sectors, and each patch sits at the sector's mid-angle on the ring's equal-area radius
sqrt((r_in² + r_out²) / 2). In both cases the cell areas sum exactly to the surface area.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from gat_sim.errors import InvalidArgumentError, UnknownNameError
from gat_sim.surfaces import SemanticSurface

__all__ = ["DEFAULT_PATCH_SPACING_M", "SurfacePatches", "grid_surface"]

DEFAULT_PATCH_SPACING_M = 0.05


def _check_spacing(spacing_m: float) -> None:
    if not (math.isfinite(spacing_m) and spacing_m > 0):
        raise InvalidArgumentError(f"patch spacing_m must be finite and > 0, got {spacing_m}")


def grid_surface(
    surface: SemanticSurface, spacing_m: float = DEFAULT_PATCH_SPACING_M
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Patches of one surface: centres [m] (n, 3), unit normals (n, 3), areas [m²] (n,).

    Args:
        surface: The surface to grid.
        spacing_m: Target patch size [m] (cells are at most this wide along each direction of a
            rectangle, and rings this wide on a disk).
    """
    _check_spacing(spacing_m)
    u, v = surface.u_axis, surface.v_axis
    if surface.shape == "rect":
        nu = max(1, math.ceil(2 * surface.half_u / spacing_m - 1e-9))
        nv = max(1, math.ceil(2 * surface.half_v / spacing_m - 1e-9))
        su = (np.arange(nu) + 0.5) / nu * 2 * surface.half_u - surface.half_u
        sv = (np.arange(nv) + 0.5) / nv * 2 * surface.half_v - surface.half_v
        gu, gv = np.meshgrid(su, sv, indexing="ij")
        coords = np.column_stack([gu.ravel(), gv.ravel()])
        areas = np.full(nu * nv, surface.area_m2 / (nu * nv))
    else:
        radius = surface.half_u
        rings = max(1, math.ceil(radius / spacing_m - 1e-9))
        edges = np.linspace(0.0, radius, rings + 1)
        coords_list = [np.zeros((1, 2))]
        area_list = [np.array([math.pi * edges[1] ** 2])]
        for i in range(1, rings):
            r_in, r_out = edges[i], edges[i + 1]
            sectors = max(1, round(2 * math.pi * 0.5 * (r_in + r_out) / spacing_m))
            r_c = math.sqrt(0.5 * (r_in**2 + r_out**2))
            ang = 2 * math.pi * (np.arange(sectors) + 0.5) / sectors
            coords_list.append(np.column_stack([r_c * np.cos(ang), r_c * np.sin(ang)]))
            area_list.append(np.full(sectors, math.pi * (r_out**2 - r_in**2) / sectors))
        coords = np.vstack(coords_list)
        areas = np.concatenate(area_list)
    centers = surface.center + coords[:, :1] * u + coords[:, 1:] * v
    normals = np.tile(surface.normal, (len(centers), 1))
    return centers, normals, areas


@dataclass(frozen=True, eq=False)
class SurfacePatches:
    """All patches of a set of surfaces, as flat arrays (world frame).

    Attributes:
        surface_ids: Surface ids in order, e.g. ``("chair_03/seat", "chair_03/back")``.
        centers_m: Patch centres [m], shape (n, 3).
        normals: Outward unit normals, shape (n, 3).
        areas_m2: Patch areas [m²], shape (n,).
        surface_index: Index into ``surface_ids`` of each patch, shape (n,).
        surface_areas_m2: Area of each surface [m²], shape (s,) (the sum of its patch areas).
        spacing_m: The spacing the grid was built with [m].
    """

    surface_ids: tuple[str, ...]
    centers_m: np.ndarray
    normals: np.ndarray
    areas_m2: np.ndarray
    surface_index: np.ndarray
    surface_areas_m2: np.ndarray
    spacing_m: float

    @classmethod
    def from_surfaces(
        cls, surfaces: Sequence[SemanticSurface], spacing_m: float = DEFAULT_PATCH_SPACING_M
    ) -> SurfacePatches:
        """Grid every surface (see the module docstring) and concatenate the patches.

        Raises:
            InvalidArgumentError: no surfaces, a duplicate surface id, or a bad spacing.
        """
        _check_spacing(spacing_m)
        if len(surfaces) == 0:
            raise InvalidArgumentError("need at least one surface to build patches")
        ids = tuple(s.id for s in surfaces)
        if len(set(ids)) != len(ids):
            dup = sorted({i for i in ids if ids.count(i) > 1})
            raise InvalidArgumentError(f"duplicate surface ids: {dup}")
        parts = [grid_surface(s, spacing_m) for s in surfaces]
        centers = np.vstack([p[0] for p in parts])
        normals = np.vstack([p[1] for p in parts])
        areas = np.concatenate([p[2] for p in parts])
        index = np.concatenate([np.full(len(p[2]), i, dtype=np.intp) for i, p in enumerate(parts)])
        surface_areas = np.bincount(index, weights=areas, minlength=len(ids))
        for array in (centers, normals, areas, index, surface_areas):
            array.setflags(write=False)
        return cls(ids, centers, normals, areas, index, surface_areas, float(spacing_m))

    def __len__(self) -> int:
        return len(self.areas_m2)

    def index_of(self, surface_id: str) -> int:
        """Position of ``surface_id`` in :attr:`surface_ids`.

        Raises:
            UnknownNameError: not one of these surfaces; the message lists them.
        """
        try:
            return self.surface_ids.index(surface_id)
        except ValueError:
            raise UnknownNameError("surface", surface_id, self.surface_ids) from None

    def mask(self, surface_id: str) -> np.ndarray:
        """Boolean mask (n,) of the patches of ``surface_id``."""
        return self.surface_index == self.index_of(surface_id)

    def area_fraction(self, patch_flags: np.ndarray) -> np.ndarray:
        """Per surface, the fraction of its area whose patches are flagged, shape (s,)."""
        flagged = np.bincount(
            self.surface_index,
            weights=self.areas_m2 * np.asarray(patch_flags, dtype=bool),
            minlength=len(self.surface_ids),
        )
        return np.minimum(flagged / self.surface_areas_m2, 1.0)
