"""Semantic surfaces: the planar parts of objects that are disinfected."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from gat_sim.errors import InvalidArgumentError
from gat_sim.tasks import object_of

__all__ = ["PlanarShape", "SemanticSurface", "shape_polygon"]

_UNIT_TOL = 1e-6


class PlanarShape:
    """The geometry a rectangle or disk in 3-D shares, whatever holds it (a catalog surface, a
    measured plane): its second in-plane axis and its area, from ``normal``, ``u_axis``,
    ``half_u``, ``half_v`` [m] and ``shape`` (``"rect"`` or ``"disk"``: radius ``half_u``)."""

    normal: np.ndarray
    u_axis: np.ndarray
    half_u: float
    half_v: float
    shape: str

    @property
    def v_axis(self) -> np.ndarray:
        """The second in-plane axis, ``normal × u_axis``."""
        return np.cross(self.normal, self.u_axis)

    @property
    def area_m2(self) -> float:
        """Area in [m²]."""
        if self.shape == "disk":
            return float(np.pi * self.half_u**2)
        return float(4.0 * self.half_u * self.half_v)


def shape_polygon(shape: PlanarShape, center: np.ndarray, sides: int = 64) -> np.ndarray:
    """The boundary of a rectangle or disk centred at ``center`` [m]: the rectangle's four
    corners in cyclic order, or ``sides`` points on the circle, shape (K, 3) (not closed)."""
    u, v = shape.u_axis, shape.v_axis
    if shape.shape == "disk":
        t = np.linspace(0, 2 * np.pi, sides, endpoint=False)
        return (
            center + shape.half_u * np.cos(t)[:, None] * u + shape.half_u * np.sin(t)[:, None] * v
        )
    corners = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]], dtype=float)
    return center + (corners[:, :1] * shape.half_u) * u + (corners[:, 1:] * shape.half_v) * v


@dataclass(frozen=True, eq=False)
class SemanticSurface(PlanarShape):
    """A planar surface patch of an object, in the world frame.

    The surface is a rectangle (``shape="rect"``: ``center ± half_u·u_axis ± half_v·v_axis``) or a
    disk (``shape="disk"``: radius ``half_u`` in the plane spanned by ``u_axis`` and ``v_axis``).
    ``normal`` points out of the object, towards where the lamp must be.

    Attributes:
        id: ``object_id/part``, e.g. ``"chair_03/back"``.
        part: The part name, e.g. ``"back"``, ``"seat"``, ``"top"``, ``"shelf_2"``.
        center: Center in [m], world frame, shape (3,).
        normal: Outward unit normal, shape (3,).
        u_axis: Unit in-plane axis, orthogonal to ``normal``, shape (3,).
        half_u: Half extent along ``u_axis`` in [m] (the radius for a disk).
        half_v: Half extent along ``v = normal × u_axis`` in [m] (equal to ``half_u`` for a disk).
        shape: ``"rect"`` or ``"disk"``.
    """

    id: str
    part: str
    center: np.ndarray
    normal: np.ndarray
    u_axis: np.ndarray
    half_u: float
    half_v: float
    shape: Literal["rect", "disk"] = "rect"

    def __post_init__(self) -> None:
        for name in ("center", "normal", "u_axis"):
            value = np.asarray(getattr(self, name), dtype=float)
            if value.shape != (3,) or not np.all(np.isfinite(value)):
                raise InvalidArgumentError(
                    f"{self.id}: {name} must be 3 finite numbers, got {value}"
                )
            value.setflags(write=False)
            object.__setattr__(self, name, value)
        if abs(np.linalg.norm(self.normal) - 1) > _UNIT_TOL:
            raise InvalidArgumentError(
                f"{self.id}: normal must be a unit vector, got {self.normal}"
            )
        if (
            abs(np.linalg.norm(self.u_axis) - 1) > _UNIT_TOL
            or abs(self.normal @ self.u_axis) > 1e-6
        ):
            raise InvalidArgumentError(
                f"{self.id}: u_axis must be a unit vector orthogonal to normal {self.normal}, "
                f"got {self.u_axis}"
            )
        if self.shape not in ("rect", "disk"):
            raise InvalidArgumentError(
                f"{self.id}: shape must be 'rect' or 'disk', got {self.shape!r}"
            )
        if not (self.half_u > 0 and self.half_v > 0):
            raise InvalidArgumentError(
                f"{self.id}: half extents must be > 0 m, got {self.half_u}, {self.half_v}"
            )

    @property
    def object_id(self) -> str:
        """The object the surface belongs to (:func:`gat_sim.tasks.object_of` of its id)."""
        return object_of(self.id)

    def to_json(self) -> dict[str, object]:
        return {
            "id": self.id,
            "part": self.part,
            "shape": self.shape,
            "center": [round(float(v), 6) for v in self.center],
            "normal": [round(float(v), 6) for v in self.normal],
            "u_axis": [round(float(v), 6) for v in self.u_axis],
            "half_extents_m": [round(self.half_u, 6), round(self.half_v, 6)],
            "area_m2": round(self.area_m2, 6),
        }
