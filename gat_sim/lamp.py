"""The UVC lamp: free-space irradiance at surface points.

The paper's lamp has a 270 nm peak and 11.2 mW/cm² (Sec. IV-A, hardware system); it does not say at
which distance the 11.2 mW/cm² holds. Assumption: it is the on-axis irradiance on a surface facing
the lamp at ``reference_distance_m`` (default 0.10 m) from the emitting face. Change the reference
distance when a lamp datasheet says otherwise.

Model, for each point emitter k of the lamp (position p_k, common optical axis a) and a surface
point x with unit normal n, with v = x - p_k and r = |v|:

    E_k(x) = S · w_k · P(cos θ_e) · max(0, cos θ_p) / r²,
    cos θ_e = (a · v) / r        (angle off the optical axis, at the lamp),
    cos θ_p = -(n · v) / r       (incidence angle at the patch; Lambert's cosine law),

summed over the emitters. ``P`` is the relative angular beam profile (1 on axis). Points facing
away from an emitter (cos θ_p ≤ 0) and points outside the beam cut-off get nothing. The constant S
is chosen so that a point on the axis at ``reference_distance_m``, facing the lamp, receives exactly
``rated_irradiance_mw_per_cm2``, whatever the emitter layout.

Emitter model (decision): the default is ONE point emitter at the lamp site. Reasons: the paper
gives no lamp dimensions; with a point emitter the rated value, the 1/r² law and the cosine law
hold in closed form, which makes the planner's analytic dwell time and the simulation agree by
construction; and the singularity at r → 0 is not reachable, because the lamp house's collision
geometry keeps surfaces at least a few centimetres from the emitting face (the irradiance is also
evaluated at ``max(r, min_distance_m)`` as a guard). A finite emitter is available: any layout of
point emitters over the lamp face (:meth:`LampModel.ring` for a centre plus a ring), normalised the
same way. It softens shadow edges (each emitter casts its own occlusion rays) and departs from 1/r²
at short range: for a ring of radius a the on-axis irradiance is lower than a point source's by
about (1 + a²/d²)⁻² at distance d.

Beam profile (default): Lambertian, P = cos θ_e, cut off at 90°. The paper does not describe the
lamp's optics; a 270 nm peak points to UVC LEDs, whose bare surface-mount packages are typically
specified with a viewing angle (full angle at half intensity) of about 120°, which is the
Lambertian pattern (cos 60° = 0.5). This is an assumption; use
:meth:`BeamProfile.from_half_intensity_angle` for a lamp with a reflector or lens.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from gat_sim.errors import InvalidArgumentError

__all__ = [
    "DEFAULT_REFERENCE_DISTANCE_M",
    "PAPER_PEAK_WAVELENGTH_NM",
    "PAPER_RATED_IRRADIANCE_MW_PER_CM2",
    "BeamProfile",
    "LampModel",
    "frame_from_axis",
]

PAPER_RATED_IRRADIANCE_MW_PER_CM2 = 11.2  # GAT paper, Sec. IV-A (hardware system).
PAPER_PEAK_WAVELENGTH_NM = 270.0  # GAT paper, Sec. IV-A.
DEFAULT_REFERENCE_DISTANCE_M = 0.10  # Assumption: the paper does not state it.


@dataclass(frozen=True)
class BeamProfile:
    """Relative radiant intensity of the lamp versus the angle θ off its optical axis.

    P(θ) = cos(θ)^exponent for θ below ``cutoff_half_angle_rad``, 0 beyond; P(0) = 1.

    Attributes:
        exponent: Cosine power m (1 = Lambertian emitter). Must be ≥ 0.
        cutoff_half_angle_rad: Half-angle of the hard cut-off in [rad], in (0, π/2] (a reflector
            edge; π/2 = nothing behind the emitting face).
    """

    exponent: float = 1.0
    cutoff_half_angle_rad: float = math.pi / 2

    def __post_init__(self) -> None:
        if not (math.isfinite(self.exponent) and self.exponent >= 0):
            raise InvalidArgumentError(
                f"beam exponent must be finite and >= 0, got {self.exponent}"
            )
        if not (0 < self.cutoff_half_angle_rad <= math.pi / 2):
            raise InvalidArgumentError(
                f"beam cutoff_half_angle_rad must be in (0, pi/2], got {self.cutoff_half_angle_rad}"
            )

    @classmethod
    def from_half_intensity_angle(
        cls, half_angle_rad: float, cutoff_half_angle_rad: float = math.pi / 2
    ) -> BeamProfile:
        """The cosine-power profile whose intensity is 1/2 at ``half_angle_rad`` [rad].

        m = -ln 2 / ln cos(θ½); θ½ = 60° gives the Lambertian m = 1.
        """
        if not (0 < half_angle_rad < math.pi / 2):
            raise InvalidArgumentError(f"half_angle_rad must be in (0, pi/2), got {half_angle_rad}")
        return cls(-math.log(2.0) / math.log(math.cos(half_angle_rad)), cutoff_half_angle_rad)

    @property
    def half_intensity_angle_rad(self) -> float:
        """Where P(θ) falls to 1/2 [rad] (the cut-off for a flat profile, exponent 0): the
        inverse of :meth:`from_half_intensity_angle`."""
        if self.exponent <= 0:
            return self.cutoff_half_angle_rad
        return min(self.cutoff_half_angle_rad, math.acos(0.5 ** (1.0 / self.exponent)))

    def relative_intensity(self, cos_theta: ArrayLike) -> np.ndarray:
        """P for the given cos θ (array), in [0, 1]."""
        c = np.asarray(cos_theta, dtype=float)
        inside = c > max(math.cos(self.cutoff_half_angle_rad), 0.0)
        out = np.zeros_like(c)
        ci = c[inside]
        out[inside] = ci if self.exponent == 1.0 else ci**self.exponent
        return out


def frame_from_axis(axis: ArrayLike) -> np.ndarray:
    """A right-handed rotation (3×3, columns x, y, z) whose z column is the unit ``axis``.

    Used when only the optical axis is known; the roll about the axis is then arbitrary but
    deterministic (it matters only for emitter layouts that are not rotationally symmetric).
    """
    z = np.asarray(axis, dtype=float)
    helper = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = helper - (helper @ z) * z
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(z, x), z])


def _unit(vector: ArrayLike, name: str) -> np.ndarray:
    v = np.asarray(vector, dtype=float).reshape(-1)
    norm = float(np.linalg.norm(v)) if v.shape == (3,) else float("nan")
    if v.shape != (3,) or not math.isfinite(norm) or norm < 1e-9:
        raise InvalidArgumentError(f"{name} must be a non-zero finite 3-vector, got {vector!r}")
    return v / norm


@dataclass(frozen=True)
class LampModel:
    """The UVC lamp (defaults: the paper's lamp as one point emitter).

    Attributes:
        rated_irradiance_mw_per_cm2: On-axis irradiance [mW/cm²] at ``reference_distance_m`` on a
            surface facing the lamp (paper: 11.2 mW/cm²).
        reference_distance_m: Distance [m] from the emitting face at which the rated value holds
            (assumption, default 0.10 m; the paper does not say).
        peak_wavelength_nm: Peak wavelength [nm] (paper: 270 nm); informational, presets give the
            dose at their own wavelength.
        beam: Angular beam profile.
        emitter_offsets_m: Positions of the point emitters in the lamp face plane [m], as (x, y)
            in the lamp site frame (z is the optical axis); equal power each. Default: one at the
            site origin.
        min_distance_m: Distances below this [m] are evaluated at this distance (guard only; the
            lamp house keeps surfaces further away).
    """

    rated_irradiance_mw_per_cm2: float = PAPER_RATED_IRRADIANCE_MW_PER_CM2
    reference_distance_m: float = DEFAULT_REFERENCE_DISTANCE_M
    peak_wavelength_nm: float = PAPER_PEAK_WAVELENGTH_NM
    beam: BeamProfile = field(default_factory=BeamProfile)
    emitter_offsets_m: tuple[tuple[float, float], ...] = ((0.0, 0.0),)
    min_distance_m: float = 0.005
    _scale: float = field(init=False, repr=False, compare=False)
    _offsets: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        for name in ("rated_irradiance_mw_per_cm2", "reference_distance_m", "peak_wavelength_nm"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise InvalidArgumentError(f"{name} must be finite and > 0, got {value}")
        if not (0 < self.min_distance_m < self.reference_distance_m):
            raise InvalidArgumentError(
                f"min_distance_m must be in (0, reference_distance_m={self.reference_distance_m}), "
                f"got {self.min_distance_m}"
            )
        offsets = np.asarray(self.emitter_offsets_m, dtype=float)
        if offsets.ndim != 2 or offsets.shape[1] != 2 or len(offsets) == 0:
            raise InvalidArgumentError(
                f"emitter_offsets_m must be a non-empty list of (x, y) pairs, got {offsets.shape}"
            )
        if not np.all(np.isfinite(offsets)):
            raise InvalidArgumentError("emitter_offsets_m must be finite")
        offsets3 = np.column_stack([offsets, np.zeros(len(offsets))])
        offsets3.setflags(write=False)
        object.__setattr__(self, "_offsets", offsets3)
        object.__setattr__(self, "_scale", 1.0)
        # Normalise: on axis at the reference distance, facing the lamp, equals the rated value.
        raw = self._per_emitter(
            offsets3,
            np.array([0.0, 0.0, 1.0]),
            np.array([[0.0, 0.0, self.reference_distance_m]]),
            np.array([[0.0, 0.0, -1.0]]),
        ).sum()
        if not raw > 0:
            raise InvalidArgumentError(
                "the emitter layout puts no light on the axis at the reference distance"
            )
        object.__setattr__(self, "_scale", self.rated_irradiance_mw_per_cm2 / raw)

    @classmethod
    def ring(
        cls, face_radius_m: float, count: int = 6, *, center: bool = True, **kwargs: object
    ) -> LampModel:
        """A finite lamp face: ``count`` point emitters on a ring of ``face_radius_m`` [m] (plus
        one at the centre when ``center``), other fields as in the constructor."""
        if not (face_radius_m > 0 and math.isfinite(face_radius_m)):
            raise InvalidArgumentError(f"face_radius_m must be > 0, got {face_radius_m}")
        if count < 1:
            raise InvalidArgumentError(f"count must be >= 1, got {count}")
        angles = 2 * math.pi * np.arange(count) / count
        offsets = [(face_radius_m * math.cos(a), face_radius_m * math.sin(a)) for a in angles]
        if center:
            offsets.insert(0, (0.0, 0.0))
        return cls(emitter_offsets_m=tuple(offsets), **kwargs)  # type: ignore[arg-type]

    @property
    def emitter_count(self) -> int:
        return len(self._offsets)

    def emitter_positions_m(self, lamp_pos: np.ndarray, lamp_rot: np.ndarray) -> np.ndarray:
        """World positions [m] of the point emitters, shape (k, 3), for a lamp site at
        ``lamp_pos`` with rotation ``lamp_rot`` (3×3, columns = site axes, z = optical axis)."""
        return lamp_pos + self._offsets @ lamp_rot.T

    def irradiance_mw_per_cm2(
        self,
        lamp_pos: ArrayLike,
        lamp_axis: ArrayLike,
        points: ArrayLike,
        normals: ArrayLike,
        lamp_rot: ArrayLike | None = None,
    ) -> np.ndarray:
        """Free-space irradiance (no occlusion) [mW/cm²] at surface points, shape (n,).

        Args:
            lamp_pos: Lamp site position [m], world frame, shape (3,).
            lamp_axis: Optical axis (unit, normalised here), world frame, shape (3,).
            points: Surface points [m], world frame, shape (n, 3).
            normals: Unit outward normals at the points, shape (n, 3).
            lamp_rot: Optional full lamp orientation (3×3, columns x, y, z; z must be the axis);
                only needed for emitter layouts that are not rotationally symmetric.
        """
        pos = np.asarray(lamp_pos, dtype=float).reshape(-1)
        if pos.shape != (3,) or not np.all(np.isfinite(pos)):
            raise InvalidArgumentError(f"lamp_pos must be 3 finite numbers, got {lamp_pos!r}")
        axis = _unit(lamp_axis, "lamp_axis")
        pts = np.asarray(points, dtype=float)
        nrm = np.asarray(normals, dtype=float)
        if pts.ndim != 2 or pts.shape[1] != 3 or nrm.shape != pts.shape:
            raise InvalidArgumentError(
                f"points and normals must both be (n, 3), got {pts.shape} and {nrm.shape}"
            )
        rot = frame_from_axis(axis) if lamp_rot is None else np.asarray(lamp_rot, dtype=float)
        if rot.shape != (3, 3):
            raise InvalidArgumentError(f"lamp_rot must be 3x3, got {rot.shape}")
        return self.irradiance_from_positions_mw_per_cm2(pos[None], axis, pts, nrm, rot)[0]

    def per_emitter_irradiance_mw_per_cm2(
        self, emitters: np.ndarray, axis: np.ndarray, points: np.ndarray, normals: np.ndarray
    ) -> np.ndarray:
        """Free-space irradiance [mW/cm²] from each emitter separately, shape (k, n).

        No input checks (hot path of the dose integrator): ``emitters`` (k, 3) world positions from
        :meth:`emitter_positions_m`, ``axis`` a unit (3,), ``points``/``normals`` (n, 3).
        """
        return self._per_emitter(emitters, axis, points, normals)

    def irradiance_from_positions_mw_per_cm2(
        self,
        lamp_positions: np.ndarray,
        lamp_axis: np.ndarray,
        points: np.ndarray,
        normals: np.ndarray,
        lamp_rot: np.ndarray | None = None,
    ) -> np.ndarray:
        """:meth:`irradiance_mw_per_cm2` for the lamp at each of several positions with one axis
        and orientation (a grid of viewpoints), in one batch, shape (v, n) [mW/cm²].

        No input checks: ``lamp_positions`` (v, 3) [m], ``lamp_axis`` a unit (3,),
        ``points``/``normals`` (n, 3), ``lamp_rot`` as :meth:`irradiance_mw_per_cm2`'s."""
        rot = frame_from_axis(lamp_axis) if lamp_rot is None else lamp_rot
        offsets = self._offsets @ rot.T  # (k, 3)
        emitters = (np.asarray(lamp_positions)[:, None, :] + offsets[None]).reshape(-1, 3)
        per = self._per_emitter(emitters, lamp_axis, points, normals, self._scale / len(offsets))
        return per.reshape(len(lamp_positions), len(offsets), -1).sum(axis=1)

    def _per_emitter(
        self,
        emitters: np.ndarray,
        axis: np.ndarray,
        points: np.ndarray,
        normals: np.ndarray,
        weight: float | None = None,
    ) -> np.ndarray:
        """(k, n) irradiance of each emitter, each weighted ``weight`` (default: the lamp's
        scale shared by the ``k`` emitters given)."""
        v = points[None, :, :] - emitters[:, None, :]  # (k, n, 3): emitter -> point
        r = np.maximum(np.linalg.norm(v, axis=2), self.min_distance_m)
        cos_e = (v @ axis) / r
        cos_p = -np.einsum("knj,nj->kn", v, normals) / r
        weight = self._scale / len(emitters) if weight is None else weight
        return weight * self.beam.relative_intensity(cos_e) * np.maximum(cos_p, 0.0) / (r * r)
