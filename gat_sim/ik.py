"""Lamp positioning: inverse kinematics of the base (x, y, yaw) and arm (lift, shoulder, wrist).

Goal: put ``lamp_site`` at ``point + standoff · n`` with its +z axis (the optical axis) along
``-n``, ``n`` the surface's outward normal, within the joint limits and without collision.

Method. The arm moves in the vertical plane of the base heading (lift slides along z, shoulder and
wrist pitch about the base's y axis), so a target axis fixes the yaw (the heading is the axis's
horizontal direction; for a horizontal surface the heading is free and points from the current base
to the target) and the lamp pitch (shoulder + wrist). What is left is one redundant degree of
freedom: the shoulder angle, traded against the lift and the base's distance. :class:`LampIK`
scans the shoulder's range in closed form (geometry read from the compiled model, not hard coded),
keeps the candidates within the joint limits, ranks them by how far the base must move from where
it stands, and takes the best one that is collision free as the seed of a ``mink`` differential IK
(position ``FrameTask`` on ``lamp_site`` + ``AxisAlignTask`` on its z axis, which leaves the roll
about the optical axis free; ``ConfigurationLimit``; ``CollisionAvoidanceLimit`` between the
robot's collision geoms and the scene's; every non-robot DOF frozen, and optionally the base). The
result is checked, not trusted: position error, axis error and a contact check with
``mj_collision`` on the final configuration. A target that fails any of them raises
:class:`~gat_sim.errors.UnreachableError` with the errors found.

Assumptions: the robot is the project's MJCF (names in :mod:`gat_sim.robot`); robot geoms in group 3
are its collision geometry and every other geom with ``contype`` or ``conaffinity`` set is an
obstacle (the floor and the walls included).
"""

from __future__ import annotations

import logging
import math
from collections.abc import Sequence
from dataclasses import dataclass

import mink
import mujoco
import numpy as np
from numpy.typing import ArrayLike

from gat_sim.catalog import COLLISION_GROUP
from gat_sim.errors import InvalidArgumentError, ModelError, UnreachableError
from gat_sim.robot import RobotIndex

__all__ = ["IKConfig", "IKSolution", "LampIK", "lamp_target"]

logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class IKConfig:
    """Settings of :class:`LampIK`.

    Attributes:
        position_tol_m: Accepted lamp position error [m] (issue 5: 1 cm).
        angle_tol_deg: Accepted optical-axis error [deg] (issue 5: 2°).
        max_iterations: mink iterations at most.
        dt_s: Integration step of the differential IK [s] (a unitless step size in practice).
        shoulder_samples: Shoulder angles scanned for the closed-form seed.
        max_seeds_checked: Closed-form seeds (nearest first) checked for collision at most;
            neighbours in the ranking differ little, so many colliding seeds mean the target is
            boxed in.
        max_refines: Collision-free seeds refined and verified at most (a seed can still fail
            the clearance check).
        collision_margin_m: Minimum distance kept by mink's collision avoidance [m].
        contact_tolerance_m: Penetration [m] tolerated by the contact checks of seeds and moves.
        clearance_m: Minimum distance [m] between the robot and the obstacles at a solution
            (``mj_geomDistance``); a pose that grazes an object would be pushed off by contact
            forces in the physics mode (the servos hold a viewpoint to well under 1 mm).
        posture_cost: Weight of staying near the seed (regularises the redundancy).
    """

    position_tol_m: float = 0.01
    angle_tol_deg: float = 2.0
    max_iterations: int = 60
    dt_s: float = 0.5
    shoulder_samples: int = 25
    max_seeds_checked: int = 40
    max_refines: int = 12
    collision_margin_m: float = 0.01
    contact_tolerance_m: float = 1e-3
    clearance_m: float = 0.003
    posture_cost: float = 1e-3

    def __post_init__(self) -> None:
        for name in ("position_tol_m", "angle_tol_deg", "dt_s", "collision_margin_m"):
            if not getattr(self, name) > 0:
                raise InvalidArgumentError(f"{name} must be > 0, got {getattr(self, name)}")
        if self.max_iterations < 0:
            raise InvalidArgumentError(f"max_iterations must be >= 0, got {self.max_iterations}")
        if self.shoulder_samples < 2:
            raise InvalidArgumentError(
                f"shoulder_samples must be >= 2, got {self.shoulder_samples}"
            )


@dataclass(frozen=True)
class IKSolution:
    """A lamp pose reached.

    Attributes:
        q: Robot joints (base x [m], y [m], yaw [rad], lift [m], shoulder [rad], wrist [rad]).
        lamp_position: Reached lamp position in [m], world frame.
        lamp_axis: Reached optical axis (unit), world frame.
        position_error_m: Distance to the target position [m].
        angle_error_deg: Angle between the reached and the target axis [deg].
        iterations: mink iterations used.
    """

    q: np.ndarray
    lamp_position: np.ndarray
    lamp_axis: np.ndarray
    position_error_m: float
    angle_error_deg: float
    iterations: int


def lamp_target(
    point: Sequence[float], normal: Sequence[float], standoff_m: float
) -> tuple[np.ndarray, np.ndarray]:
    """The lamp position ``point + standoff·n`` [m] and optical axis ``-n`` for a surface point."""
    n = np.asarray(normal, dtype=float)
    norm = float(np.linalg.norm(n))
    if not (math.isfinite(norm) and norm > 1e-9):
        raise InvalidArgumentError(f"normal must be a non-zero vector, got {normal!r}")
    if not (math.isfinite(standoff_m) and standoff_m > 0):
        raise InvalidArgumentError(f"standoff_m must be > 0 m, got {standoff_m}")
    n = n / norm
    return np.asarray(point, dtype=float) + standoff_m * n, -n


def wrap_yaw(a: float) -> float:
    """Wrap an angle to [-π, π) [rad]."""
    return (a + math.pi) % (2 * math.pi) - math.pi


def _rot_xz(v: np.ndarray, pitch: float) -> np.ndarray:
    """Rotate (x, z) by ``pitch`` (positive raises +x towards +z)."""
    c, s = math.cos(pitch), math.sin(pitch)
    return np.array([c * v[0] - s * v[1], s * v[0] + c * v[1]])


class LampIK:
    """IK for the lamp on one compiled model (a scene with the robot).

    Args:
        model: The model (the robot alone or a scene with it).
        config: Settings.
        obstacle_geoms: Geom ids the robot must not touch; default: every collidable non-robot
            geom.
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        config: IKConfig | None = None,
        obstacle_geoms: Sequence[int] | None = None,
    ) -> None:
        self.model = model
        self.config = config or IKConfig()
        self.index = RobotIndex.from_model(model)
        self._data = mujoco.MjData(model)
        idx = self.index
        robot = set(int(g) for g in idx.robot_geom_ids)
        collidable = (model.geom_contype != 0) | (model.geom_conaffinity != 0)
        self.robot_collision_geoms = [
            g for g in sorted(robot) if collidable[g] and model.geom_group[g] == COLLISION_GROUP
        ]
        if obstacle_geoms is None:
            obstacle_geoms = [g for g in range(model.ngeom) if collidable[g] and g not in robot]
        self.obstacle_geoms = [int(g) for g in obstacle_geoms]
        self._robot_geom_set = robot
        self._robot_mask = np.zeros(model.ngeom, dtype=bool)
        self._robot_mask[list(robot)] = True
        self._obstacle_set = set(self.obstacle_geoms)
        self._obstacle_ids = np.asarray(self.obstacle_geoms, dtype=np.int64)
        self._measure_geometry()
        self._lamp_site = idx.site["lamp_site"]
        self._robot_dofs = [int(d) for d in idx.dof_adr]
        self._other_dofs = [d for d in range(model.nv) if d not in self._robot_dofs]
        self._configuration = mink.Configuration(model)
        self._position_task = mink.FrameTask(
            "lamp_site", "site", position_cost=1.0, orientation_cost=0.0, lm_damping=1e-3
        )
        self._axis_task = mink.AxisAlignTask("lamp_site", "site", axis=(0.0, 0.0, 1.0), cost=1.0)
        self._posture_task = mink.PostureTask(model, cost=self.config.posture_cost)
        limits: list[mink.Limit] = [mink.ConfigurationLimit(model)]
        if self.robot_collision_geoms and self.obstacle_geoms:
            limits.append(
                mink.CollisionAvoidanceLimit(
                    model,
                    [(self.robot_collision_geoms, self.obstacle_geoms)],
                    minimum_distance_from_collisions=self.config.collision_margin_m,
                    collision_detection_distance=self.config.collision_margin_m + 0.05,
                )
            )
        self._limits = limits

    # ------------------------------------------------------------------ geometry
    def _measure_geometry(self) -> None:
        """Read the planar arm geometry from the model at the zero configuration."""
        m, d, idx = self.model, self._data, self.index
        d.qpos[:] = m.qpos0
        d.qpos[idx.qpos_adr] = 0.0
        mujoco.mj_kinematics(m, d)
        base_body = idx.body["base"]
        origin = d.xpos[base_body].copy()
        j_sh, j_wr = int(idx.joint_ids[4]), int(idx.joint_ids[5])
        shoulder = d.xanchor[j_sh] - origin
        wrist = d.xanchor[j_wr] - origin
        lamp = d.site_xpos[idx.site["lamp_site"]] - origin
        axis = d.site_xmat[idx.site["lamp_site"]].reshape(3, 3)[:, 2].copy()
        for name, j in (("shoulder_joint", j_sh), ("wrist_joint", j_wr)):
            ax = d.xaxis[j]
            if abs(abs(ax[1]) - 1.0) > 1e-6:
                raise ModelError(f"{name} must pitch about the base's y axis, its axis is {ax}")
        for name, v in (
            ("shoulder", shoulder),
            ("wrist", wrist),
            ("lamp_site", lamp),
            ("axis", axis),
        ):
            if abs(v[1]) > 1e-6:
                raise ModelError(f"{name} must lie in the base's x-z plane at zero, got {v}")
        lift_axis = d.xaxis[int(idx.joint_ids[3])]
        if not np.allclose(lift_axis, [0.0, 0.0, 1.0], atol=1e-6):
            raise ModelError(f"lift_joint must slide along z, its axis is {lift_axis}")
        # Positive joint angle raises the arm when the axis is -y (right-hand rule).
        self._sign_sh = -float(np.sign(d.xaxis[j_sh][1]))
        self._sign_wr = -float(np.sign(d.xaxis[j_wr][1]))
        self._origin_z = float(origin[2])
        self._base_origin_local = origin.copy()
        self._shoulder_xz = np.array([shoulder[0], shoulder[2]])
        self._upper_xz = np.array([wrist[0] - shoulder[0], wrist[2] - shoulder[2]])
        self._lamp_xz = np.array([lamp[0] - wrist[0], lamp[2] - wrist[2]])
        self._axis_pitch0 = math.atan2(axis[2], axis[0])
        self._ranges = idx.joint_range.copy()

    @property
    def base_origin_xy(self) -> np.ndarray:
        """Where the base body's origin sits in the world at zero base joints [m], (x, y): add it
        to the base slides' values to get the base's position."""
        return self._base_origin_local[:2].copy()

    def sync_mocap(self, data: mujoco.MjData) -> None:
        """Copy the mocap poses (scene objects, bystanders) of a live ``data`` into the IK's own
        data, so collision checks see objects where they are now (e.g. after a move event)."""
        for d in (self._data, self._configuration.data):
            d.mocap_pos[:] = data.mocap_pos
            d.mocap_quat[:] = data.mocap_quat

    def lamp_pose(self, qpos: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Lamp position [m] and optical axis of a full ``qpos`` (forward kinematics)."""
        d = self._data
        d.qpos[:] = qpos
        mujoco.mj_kinematics(self.model, d)
        s = self._lamp_site
        return d.site_xpos[s].copy(), d.site_xmat[s].reshape(3, 3)[:, 2].copy()

    def _candidates(
        self, position: np.ndarray, axis: np.ndarray, base_xy: np.ndarray
    ) -> list[np.ndarray]:
        """Closed-form robot configurations reaching the target, least base motion first."""
        horiz = math.hypot(axis[0], axis[1])
        if horiz > 1e-3:
            yaws = [math.atan2(axis[1], axis[0])]
        else:
            # Horizontal surface: the lamp points down whatever the heading; face the target from
            # where the base stands, or from up to 90° either side of that.
            toward = math.atan2(position[1] - base_xy[1], position[0] - base_xy[0])
            yaws = [toward + math.radians(d) for d in (0, -30, 30, -60, 60, -90, 90)]
        pitch = math.atan2(axis[2], horiz)
        total = pitch - self._axis_pitch0  # shoulder + wrist pitch
        lamp_rel = _rot_xz(self._lamp_xz, total)
        (lo_l, hi_l), (lo_s, hi_s), (lo_w, hi_w) = self._ranges[3], self._ranges[4], self._ranges[5]
        theta_s = np.linspace(lo_s, hi_s, self.config.shoulder_samples)
        p_s = self._sign_sh * theta_s
        theta_w = (total - p_s) * self._sign_wr
        # Equivalent wrist angles differ by 2π; keep one in range where there is one.
        for shift in (-2 * math.pi, 2 * math.pi):
            fix = (theta_w < lo_w) | (theta_w > hi_w)
            alt = theta_w + shift
            theta_w = np.where(fix & (alt >= lo_w) & (alt <= hi_w), alt, theta_w)
        c, s = np.cos(p_s), np.sin(p_s)
        upper_x = c * self._upper_xz[0] - s * self._upper_xz[1]
        upper_z = s * self._upper_xz[0] + c * self._upper_xz[1]
        reach_x = self._shoulder_xz[0] + upper_x + lamp_rel[0]
        lift = position[2] - self._origin_z - (self._shoulder_xz[1] + upper_z + lamp_rel[1])
        ok = (theta_w >= lo_w) & (theta_w <= hi_w) & (lift >= lo_l) & (lift <= hi_l)
        if not ok.any():
            return []
        theta_s, theta_w, reach_x, lift = theta_s[ok], theta_w[ok], reach_x[ok], lift[ok]
        out: list[tuple[float, np.ndarray]] = []
        for yaw in yaws:
            heading = np.array([math.cos(yaw), math.sin(yaw)])
            xy = position[:2] - reach_x[:, None] * heading  # (k, 2)
            dist = np.linalg.norm(xy - base_xy, axis=1)
            for k in range(len(theta_s)):
                # The slides move the base body's origin away from where it sits at zero.
                q = np.array(
                    [
                        xy[k, 0] - self._base_origin_local[0],
                        xy[k, 1] - self._base_origin_local[1],
                        wrap_yaw(yaw),
                        lift[k],
                        theta_s[k],
                        theta_w[k],
                    ]
                )
                out.append((float(dist[k]), q))
        out.sort(key=lambda c: c[0])
        return [q for _, q in out]

    # ------------------------------------------------------------------ checks
    def _robot_contact_rows(self, qpos: np.ndarray) -> np.ndarray:
        """Indices of the contacts involving the robot deeper than the tolerance at ``qpos``."""
        m, d = self.model, self._data
        d.qpos[:] = qpos
        mujoco.mj_kinematics(m, d)
        mujoco.mj_collision(m, d)
        n = d.ncon
        if n == 0:
            return np.zeros(0, dtype=np.int64)
        geoms = d.contact.geom[:n]
        deep = d.contact.dist[:n] <= -self.config.contact_tolerance_m
        robot = self._robot_mask[geoms[:, 0]] | self._robot_mask[geoms[:, 1]]
        return np.flatnonzero(deep & robot)

    def clearance_m(self, qpos: np.ndarray, limit_m: float) -> float:
        """Smallest distance [m] between the robot's collision geoms and the obstacles at
        ``qpos``, exact (``mj_geomDistance``) below ``limit_m``; ``limit_m`` if all are farther.

        Pairs whose bounding spheres are farther apart than ``limit_m`` are skipped.
        """
        m, d = self.model, self._data
        d.qpos[:] = qpos
        mujoco.mj_kinematics(m, d)
        best = float(limit_m)
        obst = self._obstacle_ids
        if len(obst) == 0:
            return best
        for g in self.robot_collision_geoms:
            gap = (
                np.linalg.norm(d.geom_xpos[obst] - d.geom_xpos[g], axis=1)
                - m.geom_rbound[obst]
                - m.geom_rbound[g]
            )
            # Planes have rbound 0 (infinite extent): always check them.
            near = obst[(gap < best) | (m.geom_type[obst] == mujoco.mjtGeom.mjGEOM_PLANE)]
            for o in near:
                best = min(best, mujoco.mj_geomDistance(m, d, int(g), int(o), best, None))
        return best

    def collides(self, qpos: np.ndarray) -> bool:
        """Whether the robot touches anything (or itself) deeper than the tolerance at ``qpos``."""
        return len(self._robot_contact_rows(qpos)) > 0

    def contacts(self, qpos: np.ndarray) -> list[tuple[str, str, float]]:
        """Robot contacts (robot-obstacle and robot-robot) deeper than the tolerance at ``qpos``.

        Returns (geom name, geom name, distance [m]) for each.
        """
        rows = self._robot_contact_rows(qpos)
        m, d = self.model, self._data
        out = []
        for r in rows:
            g1, g2 = (int(g) for g in d.contact.geom[r])
            n1 = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, g1) or str(g1)
            n2 = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, g2) or str(g2)
            out.append((n1, n2, float(d.contact.dist[r])))
        return out

    def _errors(
        self, qpos: np.ndarray, position: np.ndarray, axis: np.ndarray
    ) -> tuple[float, float]:
        p, a = self.lamp_pose(qpos)
        cosang = float(np.clip(a @ axis, -1.0, 1.0))
        return float(np.linalg.norm(p - position)), math.degrees(math.acos(cosang))

    # ------------------------------------------------------------------ solve
    def solve(
        self,
        qpos: np.ndarray,
        position: ArrayLike,
        axis: ArrayLike,
        *,
        freeze_base: bool = False,
        name: str = "target",
    ) -> IKSolution:
        """Reach a lamp pose from the full configuration ``qpos`` (not modified).

        Args:
            qpos: Current full ``qpos`` of the model (the base's pose there is the reference the
                candidates stay close to; other DOFs are held).
            position: Target lamp position [m], world frame.
            axis: Target optical axis (unit or not), world frame.
            freeze_base: Keep the base where it is (only the arm moves).
            name: What the target is (a surface id), for the error message.

        Raises:
            UnreachableError: no configuration within the tolerances, limits and free of
                collision; the message gives the best position and angle errors found.
        """
        cfg = self.config
        target_p = np.asarray(position, dtype=float).reshape(3)
        target_a = np.asarray(axis, dtype=float).reshape(3)
        target_a = target_a / np.linalg.norm(target_a)
        qpos = np.asarray(qpos, dtype=float)
        base_adr = self.index.base_qpos_adr
        base_xy = qpos[base_adr[:2]] + self._base_origin_local[:2]
        seeds = [] if freeze_base else self._candidates(target_p, target_a, base_xy)
        best: tuple[float, float, str] = (math.inf, math.inf, "no closed-form seed within limits")
        tried = 0
        for q_robot in seeds[: cfg.max_seeds_checked]:
            q_seed = qpos.copy()
            q_seed[self.index.qpos_adr] = q_robot
            if self.collides(q_seed):
                continue
            tried += 1
            sol = self._refine(q_seed, target_p, target_a, freeze_base=False)
            if isinstance(sol, IKSolution):
                return sol
            best = min(best, sol)
            if tried >= cfg.max_refines:
                break
        if freeze_base or not seeds:
            sol = self._refine(qpos.copy(), target_p, target_a, freeze_base=freeze_base)
            if isinstance(sol, IKSolution):
                return sol
            if not seeds and not freeze_base:
                sol = (
                    sol[0],
                    sol[1],
                    "no configuration within the joint ranges reaches it "
                    "(closed form), and mink from the current pose did not converge",
                )
            best = min(best, sol)
        if tried == 0 and seeds:
            n_checked = min(len(seeds), cfg.max_seeds_checked)
            best = (best[0], best[1], f"the {n_checked} nearest closed-form seeds collide")
        raise UnreachableError(
            f"lamp pose for {name} is unreachable: best position error {best[0] * 100:.1f} cm, "
            f"axis error {best[1]:.1f} deg (tolerances {cfg.position_tol_m * 100:.1f} cm, "
            f"{cfg.angle_tol_deg:.1f} deg); {best[2]}"
        )

    def _refine(
        self, q_start: np.ndarray, position: np.ndarray, axis: np.ndarray, *, freeze_base: bool
    ) -> IKSolution | tuple[float, float, str]:
        cfg = self.config
        conf = self._configuration
        conf.update(q_start)
        self._position_task.set_target(mink.SE3.from_translation(position))
        self._axis_task.set_target(axis)
        self._posture_task.set_target(q_start)
        frozen = list(self._other_dofs)
        if freeze_base:
            frozen += [int(d) for d in self.index.base_dof_adr]
        constraints = [mink.DofFreezingTask(self.model, frozen)] if frozen else None
        tasks = [self._position_task, self._axis_task, self._posture_task]
        it = 0
        for it in range(cfg.max_iterations + 1):
            pe, ae = self._errors(conf.q, position, axis)
            if pe <= 0.5 * cfg.position_tol_m and ae <= 0.5 * cfg.angle_tol_deg:
                break
            if it == cfg.max_iterations:
                break
            try:
                vel = mink.solve_ik(
                    conf,
                    tasks,
                    cfg.dt_s,
                    "daqp",
                    damping=1e-3,
                    limits=self._limits,
                    constraints=constraints,
                )
            except mink.NoSolutionFound:
                break
            conf.integrate_inplace(vel, cfg.dt_s)
        q = conf.q.copy()
        pe, ae = self._errors(q, position, axis)
        if pe > cfg.position_tol_m or ae > cfg.angle_tol_deg:
            return (pe, ae, "mink did not converge")
        lo, hi = self._ranges[:, 0], self._ranges[:, 1]
        qr = q[self.index.qpos_adr]
        if np.any(qr < lo - 1e-6) or np.any(qr > hi + 1e-6):
            return (pe, ae, "joint limits exceeded")
        hits = self.contacts(q)
        if hits:
            a, b, dist = hits[0]
            return (pe, ae, f"collision {a} / {b} ({dist * 1000:.1f} mm)")
        gap = self.clearance_m(q, cfg.clearance_m)
        if gap < cfg.clearance_m:
            # A grazing pose: the physics would push the lamp off its pose by the contact.
            return (pe, ae, f"clearance {gap * 1000:.1f} mm < {cfg.clearance_m * 1000:.0f} mm")
        p, a_vec = self.lamp_pose(q)
        return IKSolution(qr.copy(), p, a_vec, pe, ae, it)
