"""UV dose per surface patch, integrated over simulated time: D = ∫ E_eff dt.

This is what makes "disinfected" a measured quantity: the lamp model (:mod:`gat_sim.lamp`) gives
free-space irradiance at every patch (:mod:`gat_sim.patches`), ray casting against the MuJoCo scene
removes what is shadowed, and the result is integrated only while the lamp is on.

Time integration: samples of the per-patch irradiance are taken at ``DoseConfig.rate_hz`` (and
at every lamp switch), and the dose between consecutive samples is the trapezoid
(E_prev + E_now) / 2 · Δt. Switching the lamp on takes a sample at the switch time; switching it
off takes a final sample and closes the interval, so a lamp held on over [t_on, t_off] at
constant irradiance gives exactly E · (t_off - t_on), and the lamp off accumulates nothing.

Occlusion: one batched ``mujoco.mj_multiRay`` per point emitter, from the emitter to every patch
that the emitter lights in free space. A patch lies on the face of its own geom, so the ray targets
a point ``ray_offset_m`` out along the patch normal; the patch is lit by that emitter when the ray
hits nothing closer than that target. The ray then meets the patch's own geom at
ray_offset / cos(incidence) beyond the target, never before it. Rays ignore the lamp house body
(``bodyexclude``), so the lamp's own housing does not shadow. Occluding geom groups default to
:data:`gat_sim.catalog.SEEN_GROUPS` (0-2): the visual geoms (group 2) and group 0/1 where scene
elements without a class live (bystanders' geoms occlude like everything else). The collision
geoms (group 3) are twins of the visual ones, so they shadow the same patches; casting them too
tested every surface twice for the same first hit (the same irradiance bit for bit,
``tests/test_dose.py``, in a third less time a sample). A model whose occluders are only in
group 3 casts no shadow by default: pass ``occluder_groups``. Geoms with zero alpha are
invisible to MuJoCo's ray casting and do not occlude. Assumption: a semantic surface lies on (or within
``ray_offset_m`` outside) its object's geoms; a surface buried deeper inside a part is reported
as shadowed.

Not modelled (stated, not hidden): reflections from walls and objects (UVC reflectance of most
indoor materials is a few percent), air absorption (negligible over metres), lamp warm-up and
ageing, and the spectral weighting between the lamp's 270 nm and a preset's measurement
wavelength (see :mod:`gat_sim.pathogens`).
"""

from __future__ import annotations

import logging
import math
from collections.abc import Sequence
from dataclasses import dataclass

import mujoco
import numpy as np
from numpy.typing import ArrayLike

from gat_sim.catalog import SEEN_GROUPS
from gat_sim.dwell import (
    DwellResult,
    analytic_dwell,
    dwell_time_s,
    lamp_pose_along_normal,
    viewpoints_over_surface,
)
from gat_sim.errors import InvalidArgumentError, UnknownNameError
from gat_sim.lamp import BeamProfile, LampModel
from gat_sim.patches import SurfacePatches
from gat_sim.pathogens import DoseCriterion
from gat_sim.raycast import RayCaster
from gat_sim.tasks import object_of

__all__ = [
    "BeamProfile",
    "DoseConfig",
    "DoseIntegrator",
    "DwellResult",
    "LampModel",
    "analytic_dwell",
    "dwell_time_s",
    "lamp_pose_along_normal",
    "viewpoints_over_surface",
]

logger = logging.getLogger(__name__)

# Comparisons "dose >= target" forgive float rounding of a sum of trapezoids (relative).
_DOSE_RTOL = 1e-9
_N_GEOM_GROUPS = 6  # mjNGROUP


@dataclass(frozen=True)
class DoseConfig:
    """Settings of the dose integration.

    Attributes:
        rate_hz: Irradiance sampling rate [Hz] while the lamp is on (trapezoidal rule between
            samples). 20 Hz resolves a lamp sweeping at 0.25 m/s in 1.25 cm steps, finer than the
            5 cm patches.
        occlusion: Cast rays for shadows (False: free space, as the analytic dwell model).
        ray_offset_m: Distance [m] along the patch normal of the ray target above the patch.
        occluder_groups: Geom groups (0-5) that block UV light.
    """

    rate_hz: float = 20.0
    occlusion: bool = True
    ray_offset_m: float = 0.005
    occluder_groups: tuple[int, ...] = SEEN_GROUPS

    def __post_init__(self) -> None:
        if not (math.isfinite(self.rate_hz) and self.rate_hz > 0):
            raise InvalidArgumentError(f"rate_hz must be finite and > 0, got {self.rate_hz}")
        if not (math.isfinite(self.ray_offset_m) and self.ray_offset_m > 0):
            raise InvalidArgumentError(f"ray_offset_m must be > 0, got {self.ray_offset_m}")
        bad = [g for g in self.occluder_groups if g not in range(_N_GEOM_GROUPS)]
        if bad:
            raise InvalidArgumentError(f"occluder_groups must be in 0..5, got {bad}")

    def geomgroup(self) -> np.ndarray:
        """The ``geomgroup`` mask of ``mj_multiRay`` (6 uint8)."""
        mask = np.zeros(_N_GEOM_GROUPS, dtype=np.uint8)
        mask[list(self.occluder_groups)] = 1
        return mask


class DoseIntegrator:
    """Accumulates UV dose [mJ/cm²] on surface patches from the lamp at ``lamp_site``.

    Two ways to drive it:

    - Physics: call :meth:`set_lamp` at each switch and :meth:`step` after every ``mj_step``; the
      lamp pose is read from ``data.site_xpos/xmat`` of the lamp site.
    - Kinematic (no physics stepping): :meth:`integrate_lamp_poses` with lamp poses at given times,
      or :meth:`integrate_qpos` with a joint trajectory (``mj_kinematics`` per sample).

    Patches are fixed in the world frame unless :meth:`track_bodies` attaches them to their
    objects' bodies (needed when objects move during an episode).

    Args:
        model: The compiled scene.
        patches: Patches of the surfaces to track.
        lamp: The lamp model (default: the paper's lamp).
        lamp_site_id: Id of the lamp site (its +z is the optical axis).
        lamp_body_id: Id of the lamp house body, excluded from occlusion rays (-1: none).
        config: Integration settings.
        criterion: When a surface counts as disinfected (Φ_target, area fraction).
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        patches: SurfacePatches,
        lamp: LampModel | None = None,
        *,
        lamp_site_id: int,
        lamp_body_id: int,
        config: DoseConfig | None = None,
        criterion: DoseCriterion | None = None,
    ) -> None:
        if not 0 <= lamp_site_id < model.nsite:
            raise InvalidArgumentError(f"lamp_site_id {lamp_site_id} not in [0, {model.nsite})")
        if not -1 <= lamp_body_id < model.nbody:
            raise InvalidArgumentError(f"lamp_body_id {lamp_body_id} not in [-1, {model.nbody})")
        self.model = model
        self.patches = patches
        self.lamp = lamp if lamp is not None else LampModel()
        self.config = config if config is not None else DoseConfig()
        self.criterion = criterion if criterion is not None else DoseCriterion()
        self.lamp_site_id = int(lamp_site_id)
        self.lamp_body_id = int(lamp_body_id)
        self._geomgroup = self.config.geomgroup()
        self._period_s = 1.0 / self.config.rate_hz
        self._patch_body: np.ndarray | None = None
        self._patch_bodies = np.zeros(0, dtype=np.intp)
        #: The patch bodies' poses (xpos, xmat) and the patches' world (centres, normals) then.
        self._patch_cache: (
            tuple[tuple[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]] | None
        ) = None
        self._local_centers = np.empty((0, 3))
        self._local_normals = np.empty((0, 3))
        n = len(patches)
        self._geomid = np.empty(n, dtype=np.int32)
        self._dist = np.empty(n, dtype=np.float64)
        self._rays = RayCaster(model)
        self.reset()

    @classmethod
    def from_names(
        cls,
        model: mujoco.MjModel,
        patches: SurfacePatches,
        lamp: LampModel | None = None,
        *,
        lamp_site: str = "lamp_site",
        lamp_body: str | None = "lamp_house",
        config: DoseConfig | None = None,
        criterion: DoseCriterion | None = None,
    ) -> DoseIntegrator:
        """Resolve the lamp site and lamp house body by name (the robot's names by default).

        Raises:
            UnknownNameError: the site or body does not exist; the message lists those that do.
        """
        site_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, lamp_site)
        if site_id < 0:
            names = [model.site(i).name for i in range(model.nsite)]
            raise UnknownNameError("site", lamp_site, names)
        body_id = -1
        if lamp_body is not None:
            body_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, lamp_body)
            if body_id < 0:
                names = [model.body(i).name for i in range(model.nbody)]
                raise UnknownNameError("body", lamp_body, names)
        return cls(
            model,
            patches,
            lamp,
            lamp_site_id=site_id,
            lamp_body_id=body_id,
            config=config,
            criterion=criterion,
        )

    # ------------------------------------------------------------------ state
    def reset(self) -> None:
        """Zero the dose and switch the lamp off."""
        self._dose = np.zeros(len(self.patches))
        self._lamp_on = False
        self._last_t: float | None = None
        self._last_e: np.ndarray | None = None
        self.lamp_on_time_s = 0.0

    @property
    def lamp_on(self) -> bool:
        return self._lamp_on

    @property
    def dose_mj_per_cm2(self) -> np.ndarray:
        """Accumulated dose per patch [mJ/cm²], shape (n,) (a copy)."""
        return self._dose.copy()

    def surface_dose_fraction(self, target_mj_per_cm2: float | None = None) -> dict[str, float]:
        """Per surface id, the fraction of its area at or above Φ_target (the criterion's by
        default)."""
        target = (
            self.criterion.target_mj_per_cm2 if target_mj_per_cm2 is None else target_mj_per_cm2
        )
        reached = self._dose >= target * (1.0 - _DOSE_RTOL)
        fractions = self.patches.area_fraction(reached)
        return dict(zip(self.patches.surface_ids, fractions.tolist(), strict=True))

    def disinfected(self, target_mj_per_cm2: float | None = None) -> dict[str, bool]:
        """Per surface id: has at least the criterion's area fraction reached Φ_target."""
        threshold = self.criterion.area_fraction
        return {
            sid: frac >= threshold - 1e-12
            for sid, frac in self.surface_dose_fraction(target_mj_per_cm2).items()
        }

    def surface_min_dose_mj_per_cm2(self) -> dict[str, float]:
        """Per surface id, the lowest patch dose [mJ/cm²]."""
        mins = np.full(len(self.patches.surface_ids), np.inf)
        np.minimum.at(mins, self.patches.surface_index, self._dose)
        return dict(zip(self.patches.surface_ids, mins.tolist(), strict=True))

    # ------------------------------------------------------------- irradiance
    def irradiance_at_pose_mw_per_cm2(
        self, data: mujoco.MjData, lamp_pos: ArrayLike, lamp_rot: ArrayLike
    ) -> np.ndarray:
        """Irradiance [mW/cm²] per patch, shape (n,), for the lamp at a given pose, with occlusion
        against the scene as it is in ``data`` (geom poses must be current: mj_kinematics or
        mj_forward).

        Args:
            data: Scene state used for the occlusion rays.
            lamp_pos: Lamp site position [m], world frame, (3,).
            lamp_rot: Lamp site rotation, 3×3 (columns = site axes; z = optical axis).
        """
        pos = np.asarray(lamp_pos, dtype=float).reshape(3)
        rot = np.asarray(lamp_rot, dtype=float).reshape(3, 3)
        axis = rot[:, 2]
        emitters = self.lamp.emitter_positions_m(pos, rot)
        centers, normals = self.patch_geometry(data)
        per = self.lamp.per_emitter_irradiance_mw_per_cm2(emitters, axis, centers, normals)
        if self.config.occlusion:
            # Ray targets sit slightly above each patch (see the module docstring).
            targets = centers + self.config.ray_offset_m * normals
            for k in range(len(emitters)):
                lit = np.flatnonzero(per[k] > 0.0)
                if lit.size:
                    per[k, lit] *= self._visible(data, emitters[k], targets[lit])
        return per.sum(axis=0)

    def patch_geometry(self, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
        """Patch centres [m] (n, 3) and unit normals (n, 3) in the world frame now: fixed, or
        following their bodies after :meth:`track_bodies`."""
        if self._patch_body is None:
            return self.patches.centers_m, self.patches.normals
        # Kept while the patches' bodies stand where they stood (objects move only at events):
        # the same arrays the transform gives, without it at every dose sample. Read-only.
        bodies = self._patch_bodies
        pose = (data.xpos[bodies], data.xmat[bodies])
        cached = self._patch_cache
        if (
            cached is not None
            and np.array_equal(pose[0], cached[0][0])
            and np.array_equal(pose[1], cached[0][1])
        ):
            return cached[1]
        rot = data.xmat[self._patch_body].reshape(-1, 3, 3)
        centers = data.xpos[self._patch_body] + np.einsum("nij,nj->ni", rot, self._local_centers)
        normals = np.einsum("nij,nj->ni", rot, self._local_normals)
        centers.flags.writeable = normals.flags.writeable = False
        self._patch_cache = ((pose[0].copy(), pose[1].copy()), (centers, normals))
        return centers, normals

    def track_bodies(self, data: mujoco.MjData, body_ids: Sequence[int] | None = None) -> None:
        """Make each surface's patches move with a body (an object moved during the episode
        keeps the dose it has received, on the same patches).

        The patches' current world poses (as given in :attr:`patches`) are expressed in the
        frames of the bodies as they are in ``data`` now (body poses must be current).

        Args:
            data: State in which the patches' world poses hold.
            body_ids: Body id per surface, in :attr:`SurfacePatches.surface_ids` order; default:
                the body named by each surface's object id (``chair_03`` for ``chair_03/seat``),
                the scene's naming rule.

        Raises:
            UnknownNameError: a surface's object has no body of that name.
            InvalidArgumentError: ``body_ids`` has the wrong length or an id out of range.
        """
        ids = self.patches.surface_ids
        if body_ids is None:
            resolved = []
            for sid in ids:
                name = object_of(sid)
                bid = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_BODY, name)
                if bid < 0:
                    names = [self.model.body(i).name for i in range(self.model.nbody)]
                    raise UnknownNameError("body", name, names)
                resolved.append(bid)
            body_ids = resolved
        bodies = np.asarray(body_ids, dtype=np.intp).reshape(-1)
        if bodies.shape != (len(ids),) or np.any((bodies < 0) | (bodies >= self.model.nbody)):
            raise InvalidArgumentError(
                f"body_ids must be {len(ids)} ids in [0, {self.model.nbody}), got {body_ids!r}"
            )
        patch_body = bodies[self.patches.surface_index]
        rot = data.xmat[patch_body].reshape(-1, 3, 3)
        rel = self.patches.centers_m - data.xpos[patch_body]
        self._local_centers = np.einsum("nji,nj->ni", rot, rel)
        self._local_normals = np.einsum("nji,nj->ni", rot, self.patches.normals)
        self._patch_body = patch_body
        self._patch_bodies = np.unique(patch_body)
        self._patch_cache = None

    def irradiance_mw_per_cm2(self, data: mujoco.MjData) -> np.ndarray:
        """Irradiance [mW/cm²] per patch now, from the lamp site's pose in ``data`` (lamp on or
        not: this is what the patches would receive)."""
        return self.irradiance_at_pose_mw_per_cm2(
            data, data.site_xpos[self.lamp_site_id], data.site_xmat[self.lamp_site_id]
        )

    def _visible(self, data: mujoco.MjData, origin: np.ndarray, targets: np.ndarray) -> np.ndarray:
        """1.0 where the ray from ``origin`` reaches each target point (m, 3), else 0.0."""
        vec = targets - origin
        length = np.linalg.norm(vec, axis=1)
        vec /= length[:, None]
        m = len(targets)
        geomid = self._geomid[:m]
        dist = self._dist[:m]
        self._rays.cast(  # split over the cores when there are many patches
            data,
            origin,
            vec.ravel(),
            self._geomgroup,
            True,
            self.lamp_body_id,
            geomid,
            dist,
            float(length.max()) + 1.0,
        )
        blocked = (geomid >= 0) & (dist < length)
        return (~blocked).astype(float)

    # ----------------------------------------------------------- integration
    def _accumulate(self, t: float, e_now: np.ndarray) -> None:
        if self._last_t is not None and self._last_e is not None:
            dt = t - self._last_t
            if dt < 0:
                raise InvalidArgumentError(
                    f"time went backwards: {t} s after {self._last_t} s; call reset() first"
                )
            self._dose += 0.5 * (self._last_e + e_now) * dt
            self.lamp_on_time_s += dt
        self._last_t = t
        self._last_e = e_now

    def set_lamp(self, data: mujoco.MjData, on: bool) -> None:
        """Switch the lamp at ``data.time``; takes a sample at the switch."""
        on = bool(on)
        if on == self._lamp_on:
            return
        if on:
            self._lamp_on = True
            self._last_t, self._last_e = None, None
            self._accumulate(float(data.time), self.irradiance_mw_per_cm2(data))
        else:
            self._accumulate(float(data.time), self.irradiance_mw_per_cm2(data))
            self._lamp_on = False
            self._last_t, self._last_e = None, None

    def step(self, data: mujoco.MjData) -> bool:
        """Call after each physics step: samples when the lamp is on and a sample period has
        passed since the last sample. Returns whether it sampled.

        After ``mj_step`` the geom and site poses in ``data`` are those computed at the start of
        that step (MuJoCo integrates after computing kinematics), so the sampled pose lags
        ``data.time`` by one physics timestep; negligible at 2 ms.
        """
        if not self._lamp_on or self._last_t is None:
            return False
        if float(data.time) - self._last_t < self._period_s * (1.0 - 1e-9):
            return False
        self._accumulate(float(data.time), self.irradiance_mw_per_cm2(data))
        return True

    def flush(self, data: mujoco.MjData) -> None:
        """Integrate up to ``data.time`` now (before reading the dose mid-way, e.g. at the end of
        a subtask), whatever the sampling rate."""
        if self._lamp_on and self._last_t is not None and float(data.time) > self._last_t:
            self._accumulate(float(data.time), self.irradiance_mw_per_cm2(data))

    def integrate_lamp_poses(
        self,
        data: mujoco.MjData,
        times_s: ArrayLike,
        lamp_positions: ArrayLike,
        lamp_rotations: ArrayLike,
        lamp_on: Sequence[bool] | np.ndarray | None = None,
    ) -> None:
        """Kinematic mode: integrate dose over given lamp poses, trapezoidal between samples.

        The scene in ``data`` (objects, bystanders, robot links) stays where it is; only the lamp
        moves. The interval between two samples counts when the lamp is on at both. The physics
        lamp state (:meth:`set_lamp`) is neither used nor changed.

        Args:
            data: Scene state for occlusion (geom poses must be current).
            times_s: Increasing sample times [s], shape (T,).
            lamp_positions: Lamp site positions [m], shape (T, 3).
            lamp_rotations: Lamp site rotations, shape (T, 3, 3) (or (T, 9), MuJoCo's xmat).
            lamp_on: Lamp state at each sample (default: on throughout).
        """
        times = np.asarray(times_s, dtype=float).reshape(-1)
        pos = np.asarray(lamp_positions, dtype=float).reshape(len(times), 3)
        rot = np.asarray(lamp_rotations, dtype=float).reshape(len(times), 3, 3)
        on = self._on_mask(lamp_on, len(times))
        self._check_times(times)
        prev_e: np.ndarray | None = None
        for i, t in enumerate(times):
            e = self.irradiance_at_pose_mw_per_cm2(data, pos[i], rot[i]) if on[i] else None
            if e is not None and prev_e is not None:
                dt = t - times[i - 1]
                self._dose += 0.5 * (prev_e + e) * dt
                self.lamp_on_time_s += dt
            prev_e = e

    def integrate_qpos(
        self,
        data: mujoco.MjData,
        times_s: ArrayLike,
        qpos: ArrayLike,
        lamp_on: Sequence[bool] | np.ndarray | None = None,
    ) -> None:
        """Kinematic mode over a joint trajectory: for each sample, set ``data.qpos``, run
        ``mj_kinematics``, and take the lamp pose and the occluders from the result. Leaves
        ``data`` at the last sample.

        Args:
            data: Scene state; its ``qpos`` is overwritten.
            times_s: Increasing sample times [s], shape (T,).
            qpos: Joint positions, shape (T, nq).
            lamp_on: Lamp state at each sample (default: on throughout).
        """
        times = np.asarray(times_s, dtype=float).reshape(-1)
        q = np.asarray(qpos, dtype=float)
        if q.shape != (len(times), self.model.nq):
            raise InvalidArgumentError(
                f"qpos must be (T={len(times)}, nq={self.model.nq}), got {q.shape}"
            )
        on = self._on_mask(lamp_on, len(times))
        self._check_times(times)
        prev_e: np.ndarray | None = None
        for i, t in enumerate(times):
            data.qpos[:] = q[i]
            mujoco.mj_kinematics(self.model, data)
            e = self.irradiance_mw_per_cm2(data) if on[i] else None
            if e is not None and prev_e is not None:
                dt = t - times[i - 1]
                self._dose += 0.5 * (prev_e + e) * dt
                self.lamp_on_time_s += dt
            prev_e = e

    @staticmethod
    def _on_mask(lamp_on: Sequence[bool] | np.ndarray | None, n: int) -> np.ndarray:
        if lamp_on is None:
            return np.ones(n, dtype=bool)
        mask = np.asarray(lamp_on, dtype=bool).reshape(-1)
        if mask.shape != (n,):
            raise InvalidArgumentError(
                f"lamp_on must have one entry per sample ({n}), got {mask.shape}"
            )
        return mask

    @staticmethod
    def _check_times(times: np.ndarray) -> None:
        bad = ~np.isfinite(times)
        bad[1:] |= np.diff(times) < 0
        if np.any(bad):
            k = int(np.argmax(bad))
            raise InvalidArgumentError(
                f"times_s must be finite and non-decreasing, got {times[k]} at index {k}"
            )
