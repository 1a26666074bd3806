"""The robot's names, limits and sensor specs as data, and an index resolving names to ids once.

The MJCF is ``assets/mjcf/robot/robot.xml`` (its README gives the source of every number). Motion
code reads limits from here (:data:`LIMITS`, :meth:`RobotIndex.joint_range`) instead of
hard-coding them, and uses :class:`RobotIndex` for integer addresses in hot loops.

Joint layout: ``base_x_joint``, ``base_y_joint`` (slides along world x/y), ``base_yaw_joint``
(hinge about z), ``lift_joint`` (slide z; 0 puts the shoulder axis 0.40 m above the floor),
``shoulder_joint`` and ``wrist_joint`` (pitch hinges about the base's -y axis: **positive angles
raise** the arm / the lamp). With shoulder = wrist = 0 the arm points forward and the lamp's
optical axis is horizontal along the base heading; lamp pitch = shoulder + wrist, so
``wrist = -π/2 - shoulder`` points the lamp straight down.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType

import mujoco
import numpy as np

from gat_sim.errors import ModelError, UnknownNameError
from gat_sim.paths import mjcf_path
from gat_sim.trajectory import BaseLimits, JointLimits

__all__ = [
    "ARM",
    "ARM_JOINTS",
    "BASE",
    "BASE_JOINTS",
    "BASE_XY",
    "CAMERAS",
    "CAMERA_NAMES",
    "DEPTH_CAMERA",
    "DEPTH_RANGE_M",
    "JOINTS",
    "LIDAR",
    "LIMITS",
    "STOWED_ARM",
    "TRAVEL_LIFT_MAX_M",
    "YAW",
    "CameraSpec",
    "LidarSpec",
    "RobotIndex",
    "RobotLimits",
    "base_limits_of",
    "fovy_deg_from_sensor",
    "robot_joint_limits",
    "robot_xml_path",
]

BASE_JOINTS = ("base_x_joint", "base_y_joint", "base_yaw_joint")
ARM_JOINTS = ("lift_joint", "shoulder_joint", "wrist_joint")
JOINTS = BASE_JOINTS + ARM_JOINTS
ACTUATORS = tuple(j.removesuffix("_joint") for j in JOINTS)
SITES = ("base_site", "lidar_site", "lamp_site")
#: Bodies of the robot, base first.
BODIES = ("base", "lift_link", "upper_arm", "lamp_house")


def fovy_deg_from_sensor(sensor_height_m: float, focal_length_m: float) -> float:
    """Vertical field of view of a pinhole camera: ``2·atan(h / (2 f))`` [deg]."""
    return math.degrees(2.0 * math.atan(sensor_height_m / (2.0 * focal_length_m)))


# Top and lamp RGB cameras: 1920×1080 with a 2.7 mm lens (paper, Sec. III-A). The sensor is not
# named; a 2.7 mm M12 lens at 1080p is the usual pairing with 1/2.7" sensors such as the
# OmniVision OV2710 (3.0 µm pixels, so the 1920×1080 array is 5.760 × 3.240 mm). Assumed:
_RGB_SENSOR_W_M = 1920 * 3.0e-6
_RGB_SENSOR_H_M = 1080 * 3.0e-6
_RGB_FOCAL_M = 2.7e-3
RGB_FOVY_DEG = fovy_deg_from_sensor(_RGB_SENSOR_H_M, _RGB_FOCAL_M)  # 61.93°
RGB_FOVX_DEG = fovy_deg_from_sensor(_RGB_SENSOR_W_M, _RGB_FOCAL_M)  # 93.7°


@dataclass(frozen=True)
class CameraSpec:
    """A camera of the robot.

    Attributes:
        name: MJCF camera name.
        kind: ``rgb`` or ``depth``.
        width, height: Native resolution [px] (render smaller in tests).
        fovy_deg: Vertical field of view [deg] (the MJCF ``fovy``).
        fovx_deg: Horizontal field of view at the native aspect ratio [deg].
        range_m: Valid depth range (min, max) [m] for depth cameras, else None.
        source: Where the numbers come from.
    """

    name: str
    kind: str
    width: int
    height: int
    fovy_deg: float
    fovx_deg: float
    range_m: tuple[float, float] | None
    source: str

    def to_json(self) -> dict[str, object]:
        return {
            "name": self.name,
            "kind": self.kind,
            "resolution": [self.width, self.height],
            "fovy_deg": round(self.fovy_deg, 3),
            "fovx_deg": round(self.fovx_deg, 3),
            "range_m": list(self.range_m) if self.range_m else None,
            "source": self.source,
        }


#: The pmd flexx2's depth measurement range (min, max) [m] (datasheet: 0.1-4 m).
DEPTH_RANGE_M: tuple[float, float] = (0.1, 4.0)
_RGB_SOURCE = (
    'paper Sec. III-A (1920x1080, 2.7 mm); assumed 1/2.7" sensor, 3.0 um pixels (OV2710): '
    "fovy = 2 atan(3.24 mm / (2 * 2.7 mm))"
)
CAMERAS: tuple[CameraSpec, ...] = (
    CameraSpec("top_camera", "rgb", 1920, 1080, RGB_FOVY_DEG, RGB_FOVX_DEG, None, _RGB_SOURCE),
    CameraSpec("lamp_rgb_camera", "rgb", 1920, 1080, RGB_FOVY_DEG, RGB_FOVX_DEG, None, _RGB_SOURCE),
    # pmd flexx2 datasheet: 224 x 172 px, FoV 56° x 44° (H x V), range 0.1-4 m.
    CameraSpec(
        "lamp_depth_camera",
        "depth",
        224,
        172,
        44.0,
        56.0,
        DEPTH_RANGE_M,
        "pmd flexx2 datasheet: 224x172 px, 56 x 44 deg, 0.1-4 m",
    ),
)
#: The robot's camera names (MJCF), in the order of :data:`CAMERAS`.
CAMERA_NAMES: tuple[str, ...] = tuple(c.name for c in CAMERAS)
#: The lamp head's depth camera (the pmd flexx2).
DEPTH_CAMERA: CameraSpec = next(c for c in CAMERAS if c.kind == "depth")


@dataclass(frozen=True)
class LidarSpec:
    """The 16-line LiDAR (Velodyne VLP-16 datasheet geometry).

    Attributes:
        site: Origin site (z up).
        channels: Number of laser lines.
        elevation_deg: Elevation of each line [deg], -15° to +15° in 2° steps.
        horizontal_fov_deg: Horizontal field of view [deg].
        horizontal_resolution_deg: Azimuth step [deg] (0.2° at 10 Hz per the datasheet; the
            simulator may use a coarser step).
        rate_hz: Rotation rate [Hz].
        range_m: (min, max) range [m]; 100 m per the datasheet, indoors everything is nearer.
    """

    site: str = "lidar_site"
    channels: int = 16
    elevation_deg: tuple[float, ...] = field(
        default_factory=lambda: tuple(float(e) for e in range(-15, 16, 2))
    )
    horizontal_fov_deg: float = 360.0
    horizontal_resolution_deg: float = 0.2
    rate_hz: float = 10.0
    range_m: tuple[float, float] = (0.1, 100.0)

    def to_json(self) -> dict[str, object]:
        return {
            "site": self.site,
            "channels": self.channels,
            "elevation_deg": list(self.elevation_deg),
            "horizontal_fov_deg": self.horizontal_fov_deg,
            "horizontal_resolution_deg": self.horizontal_resolution_deg,
            "rate_hz": self.rate_hz,
            "range_m": list(self.range_m),
            "source": "Velodyne VLP-16 datasheet",
        }


LIDAR = LidarSpec()


@dataclass(frozen=True)
class RobotLimits:
    """Motion limits not expressible in MJCF (joint ranges live in the model: use
    :meth:`RobotIndex.joint_range`). All are assumptions (the paper gives none); README.md in
    ``assets/mjcf/robot`` explains each.

    Attributes:
        footprint_radius_m: Radius of the circle enclosing the base and, in the ``home`` pose,
            the whole robot [m].
        height_m: Height of the robot (top of the mast) [m].
        base_speed_mps: Max planar speed of the base [m/s] (the actuators' ctrlrange).
        base_accel_mps2: Max planar acceleration [m/s²].
        base_jerk_mps3: Max planar jerk [m/s³].
        yaw_rate_radps: Max yaw rate [rad/s].
        yaw_accel_radps2: Max yaw acceleration [rad/s²].
        yaw_jerk_radps3: Max yaw jerk [rad/s³].
        arm_velocity: Max speed per arm joint [m/s or rad/s].
        arm_accel: Max acceleration per arm joint [m/s² or rad/s²].
        arm_jerk: Max jerk per arm joint [m/s³ or rad/s³].
    """

    footprint_radius_m: float = 0.30
    height_m: float = 1.81
    base_speed_mps: float = 0.8
    base_accel_mps2: float = 0.5
    base_jerk_mps3: float = 2.0
    yaw_rate_radps: float = 1.2
    yaw_accel_radps2: float = 1.5
    yaw_jerk_radps3: float = 5.0
    arm_velocity: Mapping[str, float] = field(
        default_factory=lambda: MappingProxyType(
            {"lift_joint": 0.15, "shoulder_joint": 1.0, "wrist_joint": 1.5}
        )
    )
    arm_accel: Mapping[str, float] = field(
        default_factory=lambda: MappingProxyType(
            {"lift_joint": 0.3, "shoulder_joint": 2.0, "wrist_joint": 3.0}
        )
    )
    arm_jerk: Mapping[str, float] = field(
        default_factory=lambda: MappingProxyType(
            {"lift_joint": 1.5, "shoulder_joint": 10.0, "wrist_joint": 15.0}
        )
    )

    def arm_array(self, kind: str) -> np.ndarray:
        """Arm limits as an array ordered lift, shoulder, wrist; ``kind`` is ``velocity``,
        ``accel`` or ``jerk``."""
        table = {"velocity": self.arm_velocity, "accel": self.arm_accel, "jerk": self.arm_jerk}
        if kind not in table:
            raise UnknownNameError("limit kind", kind, list(table))
        return np.array([table[kind][j] for j in ARM_JOINTS])

    def to_json(self) -> dict[str, object]:
        return {
            "footprint_radius_m": self.footprint_radius_m,
            "height_m": self.height_m,
            "base_speed_mps": self.base_speed_mps,
            "base_accel_mps2": self.base_accel_mps2,
            "base_jerk_mps3": self.base_jerk_mps3,
            "yaw_rate_radps": self.yaw_rate_radps,
            "yaw_accel_radps2": self.yaw_accel_radps2,
            "yaw_jerk_radps3": self.yaw_jerk_radps3,
            "arm_velocity": dict(self.arm_velocity),
            "arm_accel": dict(self.arm_accel),
            "arm_jerk": dict(self.arm_jerk),
        }


LIMITS = RobotLimits()

#: The ``home`` keyframe's arm configuration (stowed; lamp level, inside the footprint).
HOME_ARM: Mapping[str, float] = MappingProxyType(
    {"lift_joint": 0.1, "shoulder_joint": 1.45, "wrist_joint": -1.45}
)

#: The robot's joint vector, ``q`` = (x, y, yaw, lift, shoulder, wrist) in :data:`JOINTS` order,
#: sliced by name: its base part (x [m], y [m], yaw [rad]), the base's position (x, y), the yaw's
#: index, and its
#: arm part (lift [m], shoulder [rad], wrist [rad]). Use these instead of ``q[:3]`` / ``q[3:]``.
BASE = slice(0, len(BASE_JOINTS))
BASE_XY = slice(0, 2)
YAW = BASE_JOINTS.index("base_yaw_joint")
ARM = slice(len(BASE_JOINTS), len(JOINTS))

#: The stowed arm (lift, shoulder, wrist): the ``home`` keyframe, inside the base footprint.
STOWED_ARM = tuple(float(HOME_ARM[j]) for j in ARM_JOINTS)
#: The highest lift [m] the base drives with, the shoulder and wrist folded as in
#: :data:`STOWED_ARM` (:meth:`gat_sim.executor.Executor` drives between PERCEIVE's views): the
#: folded arm stays inside the footprint at any lift, and up to this lift also below the mast's
#: top (:attr:`RobotLimits.height_m`, bounding spheres of the arm's geoms; checked by
#: ``tests/test_robot.py``), so the robot is no taller than it is stowed (the door heads are
#: 2.1 m, :data:`gat_sim.room.DOOR_H`).
TRAVEL_LIFT_MAX_M = 0.6


def base_limits_of(limits: RobotLimits = LIMITS) -> BaseLimits:
    """The base's :class:`BaseLimits` from the robot's limits (:data:`gat_sim.robot.LIMITS`)."""
    return BaseLimits(
        limits.base_speed_mps,
        limits.base_accel_mps2,
        limits.base_jerk_mps3,
        limits.yaw_rate_radps,
        limits.yaw_accel_radps2,
        limits.yaw_jerk_radps3,
    )


def robot_joint_limits(
    joint_range: np.ndarray, limits: RobotLimits = LIMITS
) -> tuple[BaseLimits, JointLimits]:
    """Base limits and the arm's :class:`JointLimits` (ranges from the model's ``joint_range``)."""
    arm = JointLimits(
        tuple(limits.arm_velocity[j] for j in ARM_JOINTS),
        tuple(limits.arm_accel[j] for j in ARM_JOINTS),
        tuple(limits.arm_jerk[j] for j in ARM_JOINTS),
        tuple(float(v) for v in joint_range[ARM, 0]),
        tuple(float(v) for v in joint_range[ARM, 1]),
        ARM_JOINTS,
    )
    return base_limits_of(limits), arm


def robot_xml_path() -> str:
    """Path of ``robot.xml``."""
    return str(mjcf_path("robot/robot.xml"))


def _id(model: mujoco.MjModel, obj: mujoco.mjtObj, name: str, kind: str, valid: tuple) -> int:
    i = mujoco.mj_name2id(model, obj, name)
    if i < 0:
        raise UnknownNameError(kind, name, valid)
    return int(i)


@dataclass(frozen=True, eq=False)
class RobotIndex:
    """Integer ids and addresses of the robot's elements in one compiled model.

    Build once per model with :meth:`from_model`; hot loops index ``data.qpos[index.qpos_adr]``
    etc. Arrays are ordered as :data:`JOINTS` (base x, y, yaw, lift, shoulder, wrist).

    Attributes:
        joint_ids: Joint ids, shape (6,).
        qpos_adr: ``data.qpos`` addresses, shape (6,).
        dof_adr: ``data.qvel`` addresses, shape (6,).
        actuator_ids: Actuator ids (``base_x`` ... ``wrist``), shape (6,).
        base_qpos_adr / arm_qpos_adr: Slices of ``qpos_adr`` for the base and the arm, shape (3,).
        base_dof_adr / arm_dof_adr: The same for ``qvel``.
        base_actuator_ids / arm_actuator_ids: The same for ``ctrl``.
        site: Site ids by name (``base_site``, ``lidar_site``, ``lamp_site``).
        camera: Camera ids by name.
        body: Body ids by name (``base``, ``lift_link``, ``upper_arm``, ``lamp_house``).
        lamp_house_body_id: Id of ``lamp_house``.
        lamp_geom_ids: Geoms of ``lamp_house`` (exclude them from dose occlusion rays).
        robot_geom_ids: All geoms of the robot's bodies.
        joint_range: Lower/upper limit per joint, shape (6, 2) [m or rad]; the base's x/y/yaw
            are unlimited (±inf).
        ctrl_range: Lower/upper control per actuator, shape (6, 2) [m/s, rad/s, m, rad].
    """

    joint_ids: np.ndarray
    qpos_adr: np.ndarray
    dof_adr: np.ndarray
    actuator_ids: np.ndarray
    site: dict[str, int]
    camera: dict[str, int]
    body: dict[str, int]
    lamp_geom_ids: np.ndarray
    robot_geom_ids: np.ndarray
    joint_range: np.ndarray
    ctrl_range: np.ndarray

    @classmethod
    def from_model(cls, model: mujoco.MjModel) -> RobotIndex:
        """Resolve every robot name in ``model``.

        Raises:
            ModelError: the model lacks one of the robot's elements.
        """
        try:
            jids = [_id(model, mujoco.mjtObj.mjOBJ_JOINT, n, "joint", JOINTS) for n in JOINTS]
            aids = [
                _id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, n, "actuator", ACTUATORS)
                for n in ACTUATORS
            ]
            sites = {n: _id(model, mujoco.mjtObj.mjOBJ_SITE, n, "site", SITES) for n in SITES}
            cams = {
                n: _id(model, mujoco.mjtObj.mjOBJ_CAMERA, n, "camera", CAMERA_NAMES)
                for n in CAMERA_NAMES
            }
            bodies = {n: _id(model, mujoco.mjtObj.mjOBJ_BODY, n, "body", BODIES) for n in BODIES}
        except UnknownNameError as err:
            raise ModelError(f"the model is not the GAT robot: {err}") from err
        jids_a = np.array(jids, dtype=np.int64)
        body_ids = np.array(list(bodies.values()))
        robot_geoms = np.flatnonzero(np.isin(model.geom_bodyid, body_ids))
        lamp_geoms = np.flatnonzero(model.geom_bodyid == bodies["lamp_house"])
        jrange = np.array(model.jnt_range[jids_a], dtype=float)
        limited = np.array(model.jnt_limited[jids_a], dtype=bool)
        jrange[~limited] = (-np.inf, np.inf)
        index = cls(
            joint_ids=jids_a,
            qpos_adr=np.array(model.jnt_qposadr[jids_a], dtype=np.int64),
            dof_adr=np.array(model.jnt_dofadr[jids_a], dtype=np.int64),
            actuator_ids=np.array(aids, dtype=np.int64),
            site=sites,
            camera=cams,
            body=bodies,
            lamp_geom_ids=lamp_geoms,
            robot_geom_ids=robot_geoms,
            joint_range=jrange,
            ctrl_range=np.array(model.actuator_ctrlrange[aids], dtype=float),
        )
        for arr in (
            index.joint_ids,
            index.qpos_adr,
            index.dof_adr,
            index.actuator_ids,
            index.lamp_geom_ids,
            index.robot_geom_ids,
            index.joint_range,
            index.ctrl_range,
        ):
            arr.setflags(write=False)
        return index

    @property
    def base_qpos_adr(self) -> np.ndarray:
        return self.qpos_adr[BASE]

    @property
    def arm_qpos_adr(self) -> np.ndarray:
        return self.qpos_adr[ARM]

    @property
    def base_dof_adr(self) -> np.ndarray:
        return self.dof_adr[BASE]

    @property
    def arm_dof_adr(self) -> np.ndarray:
        return self.dof_adr[ARM]

    @property
    def base_actuator_ids(self) -> np.ndarray:
        return self.actuator_ids[BASE]

    @property
    def arm_actuator_ids(self) -> np.ndarray:
        return self.actuator_ids[ARM]

    @property
    def lamp_house_body_id(self) -> int:
        return self.body["lamp_house"]

    @property
    def lidar_exclude_body_id(self) -> int:
        """Body to pass as ``bodyexclude`` to ``mj_ray``/``mj_multiRay`` from ``lidar_site``.

        The LiDAR's own housing (a collision geom of ``base``) encloses ``lidar_site``; without
        excluding ``base`` every ray would stop at 5 cm. The arm links stay visible to the rays
        (real self-occlusion).
        """
        return self.body["base"]

    def range_of(self, joint: str) -> tuple[float, float]:
        """(lower, upper) limit of a joint by name [m or rad]."""
        if joint not in JOINTS:
            raise UnknownNameError("joint", joint, JOINTS)
        lo, hi = self.joint_range[JOINTS.index(joint)]
        return float(lo), float(hi)

    def base_pose(self, data: mujoco.MjData) -> tuple[float, float, float]:
        """(x [m], y [m], yaw [rad]) of the base."""
        q = data.qpos[self.base_qpos_adr]
        return float(q[0]), float(q[1]), float(q[2])
