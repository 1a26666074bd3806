"""The planning problem: everything the GAT planner needs, as plain data.

A :class:`PlanningProblem` holds the targets (objects with the surfaces that must be disinfected,
or patrol waypoints), one approach pose per target, the distance matrix ``G`` between the robot's
start (node 0) and the approach poses (node ``i + 1`` is ``targets[i]``), the travel time of each
leg of ``G`` (or the robot's mean speed to turn lengths into times), the
fixed durations of arm motion, lamp switching and perception, the optional time budget
``T_max`` and the usage history the temporal level uses to decide what to drop.

The planner never measures anything itself: the caller (the scene adapter in
``experiments.problems``) fills ``G`` with geodesic lengths from the navigation grid, and the dwell
times from the dose model (``t_UVC >= Φ_target / E_eff``, the paper's interaction level).
:meth:`PlanningProblem.euclidean` is the fallback when no obstacle map is known: straight-line
distances between the poses' ``(x, y)``, which underestimate travel around furniture.

Node convention: an *order* is a list of node indices beginning with 0 (the start), then the
targets' nodes in visiting order; with ``closed=True`` the path returns to node 0 at the end.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from enum import Enum
from typing import Any

import numpy as np

from gat_sim.budget import MAX_TIME_BUDGET_S
from gat_sim.errors import InvalidArgumentError, UnknownNameError
from gat_sim.tasks import SURFACE_SEPARATOR, object_of
from gat_sim.validation import is_real

__all__ = [
    "DEFAULT_BASE_SPEED_M_PER_S",
    "DEFAULT_PERCEPTION_TIME_S",
    "PlanningProblem",
    "ProblemKind",
    "SurfaceTask",
    "TargetObject",
    "euclidean_distance_matrix",
    "problem_from_json",
    "problem_to_json",
]

# The paper gives no robot speed. 0.5 m/s is a conservative cruise speed for an indoor holonomic
# base among people (service robots in care homes are commonly limited to 0.3-1.0 m/s); the
# navigation helper's ruckig limits are what the executor really uses. An assumption.
DEFAULT_BASE_SPEED_M_PER_S = 0.5
# The paper gives no perception time. Its pipeline (YOLOv10 detection, SAM + point-cloud
# segmentation, RANSAC plane fitting, viewpoint selection) is taken as 5 s per object on the
# robot's NUC. An assumption.
DEFAULT_PERCEPTION_TIME_S = 5.0

_SYMMETRY_TOL_M = 1e-6
_SYMMETRY_TOL_S = 1e-6

log = logging.getLogger(__name__)


class ProblemKind(str, Enum):
    """DISINFECTION: objects with surfaces to irradiate. PATROL: waypoints only (experiment E1)."""

    DISINFECTION = "disinfection"
    PATROL = "patrol"


def _finite_nonneg(name: str, value: float) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise InvalidArgumentError(f"{name} must be a finite number, got {value!r}")
    if value < 0:
        raise InvalidArgumentError(f"{name} must be >= 0, got {value!r}")
    return float(value)


def _pose(name: str, pose: Sequence[float]) -> tuple[float, float, float]:
    try:
        values = tuple(float(v) for v in pose)
    except (TypeError, ValueError):
        raise InvalidArgumentError(
            f"{name} must be (x [m], y [m], yaw [rad]), got {pose!r}"
        ) from None
    if len(values) != 3 or not all(math.isfinite(v) for v in values):
        raise InvalidArgumentError(f"{name} must be three finite numbers (x, y, yaw), got {pose!r}")
    return (values[0], values[1], values[2])


@dataclass(frozen=True)
class SurfaceTask:
    """One surface to disinfect.

    Attributes:
        surface_id: ``object_id/part``.
        dwell_s: Required irradiation time in [s] from the dose model (``Φ_target / E_eff``), in
            (0, :data:`~gat_sim.budget.MAX_TIME_BUDGET_S`] like a DISINFECT's dwell
            (:class:`gat_sim.tasks.Subtask`): a longer dwell fits no time budget.
        arm_time_s: Time in [s] to bring the lamp to the surface and back to the travel pose
            (inverse kinematics + arm trajectory), excluding the dwell itself.
    """

    surface_id: str
    dwell_s: float
    arm_time_s: float = 0.0

    def __post_init__(self) -> None:
        if not isinstance(self.surface_id, str) or SURFACE_SEPARATOR not in self.surface_id:
            raise InvalidArgumentError(f"surface_id must be 'object/part', got {self.surface_id!r}")
        dwell = _finite_nonneg(f"{self.surface_id}: dwell_s", self.dwell_s)
        if dwell <= 0:
            raise InvalidArgumentError(f"{self.surface_id}: dwell_s must be > 0 s, got {dwell!r}")
        if dwell > MAX_TIME_BUDGET_S:
            raise InvalidArgumentError(
                f"{self.surface_id}: dwell_s must be at most {MAX_TIME_BUDGET_S:g} s, the longest "
                f"time budget (a longer dwell fits no plan), got {dwell!r}"
            )
        object.__setattr__(self, "dwell_s", dwell)
        object.__setattr__(
            self, "arm_time_s", _finite_nonneg(f"{self.surface_id}: arm_time_s", self.arm_time_s)
        )


@dataclass(frozen=True)
class TargetObject:
    """A target: an object to disinfect or a patrol waypoint.

    Attributes:
        object_id: Object id (``chair_03``) or waypoint id (``wp_007``); no ``/``.
        approach_pose: Where the base stops to work on it: (x [m], y [m], yaw [rad]), world frame.
        surfaces: The requested surfaces, in no particular order (empty for a waypoint).
        known: True when the object is in the prior map (its surfaces are known); False when it
            must be perceived before any of its surfaces is disinfected.
        usage_history: Uses per day over the past days (counts >= 0), oldest first; empty when
            there is no history (the temporal level then falls back on its prior).
    """

    object_id: str
    approach_pose: tuple[float, float, float]
    surfaces: tuple[SurfaceTask, ...] = ()
    known: bool = True
    usage_history: tuple[int, ...] = ()

    def __post_init__(self) -> None:
        oid = self.object_id
        if not isinstance(oid, str) or not oid or SURFACE_SEPARATOR in oid:
            raise InvalidArgumentError(f"object_id must be a non-empty id without '/', got {oid!r}")
        object.__setattr__(
            self, "approach_pose", _pose(f"{oid}: approach_pose", self.approach_pose)
        )
        surfaces = tuple(self.surfaces)
        ids = [s.surface_id for s in surfaces]
        for s in surfaces:
            if not isinstance(s, SurfaceTask):
                raise InvalidArgumentError(f"{oid}: surfaces must be SurfaceTask, got {s!r}")
            if object_of(s.surface_id) != oid:
                raise InvalidArgumentError(
                    f"{oid}: surface {s.surface_id!r} belongs to another object"
                )
        if len(set(ids)) != len(ids):
            raise InvalidArgumentError(f"{oid}: duplicate surfaces in {ids}")
        object.__setattr__(self, "surfaces", surfaces)
        history = tuple(self.usage_history)
        for c in history:
            if isinstance(c, bool) or not isinstance(c, (int, np.integer)) or c < 0:
                raise InvalidArgumentError(f"{oid}: usage_history must be counts >= 0, got {c!r}")
        object.__setattr__(self, "usage_history", tuple(int(c) for c in history))
        object.__setattr__(self, "known", bool(self.known))

    @property
    def surface_ids(self) -> tuple[str, ...]:
        """The requested surface ids."""
        return tuple(s.surface_id for s in self.surfaces)


def euclidean_distance_matrix(
    start_xy: Sequence[float], points_xy: Iterable[Sequence[float]]
) -> np.ndarray:
    """Straight-line distances in [m] between the start (node 0) and the points (nodes 1..n)."""
    pts = np.asarray([tuple(start_xy)[:2], *[tuple(p)[:2] for p in points_xy]], dtype=float)
    if pts.ndim != 2 or pts.shape[1] != 2 or not np.all(np.isfinite(pts)):
        raise InvalidArgumentError("points must be finite (x, y) pairs")
    diff = pts[:, None, :] - pts[None, :, :]
    return np.sqrt((diff**2).sum(axis=-1))


@dataclass(frozen=True, eq=False)
class PlanningProblem:
    """A disinfection (or patrol) planning problem.

    Attributes:
        targets: The targets, node ``i + 1`` of ``distance_m`` being ``targets[i]``.
        distance_m: Symmetric matrix (n+1, n+1) of travel distances in [m]; node 0 is the start.
            Geodesic (around obstacles) when the caller knows the map.
        start_pose: The robot's start (x [m], y [m], yaw [rad]).
        base_speed_m_per_s: Mean travel speed in [m/s] used to turn path length into time when
            ``travel_time_s`` is None.
        perception_time_s: Duration in [s] of one PERCEIVE.
        lamp_switch_time_s: Duration in [s] of one UVC_ON or UVC_OFF (lamp warm-up/shutter);
            0 unless the lamp model says otherwise.
        time_budget_s: T_max in [s], or None for no time limit.
        closed: True when the robot must return to its start (a patrol cycle); False for an
            open path ending at the last target.
        kind: Disinfection or patrol.
        travel_time_s: Symmetric matrix (n+1, n+1) of the duration in [s] of driving each leg of
            ``G`` (``gat_sim.approach.PlanningGraph.travel_time_s``: the base trajectory the
            executor drives, turns included), or None: ``distance_m / base_speed_m_per_s``.
    """

    targets: tuple[TargetObject, ...]
    distance_m: np.ndarray
    start_pose: tuple[float, float, float] = (0.0, 0.0, 0.0)
    base_speed_m_per_s: float = DEFAULT_BASE_SPEED_M_PER_S
    perception_time_s: float = DEFAULT_PERCEPTION_TIME_S
    lamp_switch_time_s: float = 0.0
    time_budget_s: float | None = None
    closed: bool = False
    kind: ProblemKind = ProblemKind.DISINFECTION
    travel_time_s: np.ndarray | None = None
    _index: Mapping[str, int] = field(init=False, repr=False)
    _surfaces: Mapping[str, SurfaceTask] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        targets = tuple(self.targets)
        for t in targets:
            if not isinstance(t, TargetObject):
                raise InvalidArgumentError(f"targets must be TargetObject, got {t!r}")
        object.__setattr__(self, "targets", targets)
        ids = [t.object_id for t in targets]
        if len(set(ids)) != len(ids):
            dup = sorted({i for i in ids if ids.count(i) > 1})
            raise InvalidArgumentError(f"duplicate target ids: {dup}")
        try:
            kind = ProblemKind(self.kind)
        except ValueError:
            raise InvalidArgumentError(
                f"kind must be one of {[k.value for k in ProblemKind]}, got {self.kind!r}"
            ) from None
        object.__setattr__(self, "kind", kind)
        for t in targets:
            if kind is ProblemKind.PATROL and t.surfaces:
                raise InvalidArgumentError(f"patrol waypoint {t.object_id!r} cannot have surfaces")
            if kind is ProblemKind.DISINFECTION and not t.surfaces:
                raise InvalidArgumentError(
                    f"disinfection target {t.object_id!r} has no requested surface"
                )
        n = len(targets) + 1
        dist = np.array(self.distance_m, dtype=float, copy=True)
        if dist.shape != (n, n):
            raise InvalidArgumentError(
                f"distance_m must be ({n}, {n}) for {n - 1} targets + start, got {dist.shape}"
            )
        if not np.all(np.isfinite(dist)) or np.any(dist < 0):
            raise InvalidArgumentError(
                "distance_m must be finite and >= 0 (unreachable targets "
                "must be removed by the caller, not given inf)"
            )
        if np.any(np.abs(np.diag(dist)) > _SYMMETRY_TOL_M):
            raise InvalidArgumentError("distance_m must have a zero diagonal")
        if np.max(np.abs(dist - dist.T), initial=0.0) > _SYMMETRY_TOL_M:
            raise InvalidArgumentError(
                "distance_m must be symmetric (the spatial level assumes it)"
            )
        dist = 0.5 * (dist + dist.T)
        dist.setflags(write=False)
        object.__setattr__(self, "distance_m", dist)
        if self.travel_time_s is not None:
            object.__setattr__(self, "travel_time_s", _travel_times(self.travel_time_s, n))
        object.__setattr__(self, "start_pose", _pose("start_pose", self.start_pose))
        speed = _finite_nonneg("base_speed_m_per_s", self.base_speed_m_per_s)
        if speed <= 0:
            raise InvalidArgumentError(f"base_speed_m_per_s must be > 0, got {speed!r}")
        object.__setattr__(self, "base_speed_m_per_s", speed)
        object.__setattr__(
            self, "perception_time_s", _finite_nonneg("perception_time_s", self.perception_time_s)
        )
        object.__setattr__(
            self,
            "lamp_switch_time_s",
            _finite_nonneg("lamp_switch_time_s", self.lamp_switch_time_s),
        )
        if self.time_budget_s is not None:
            budget = _finite_nonneg("time_budget_s", self.time_budget_s)
            if budget <= 0:
                raise InvalidArgumentError(f"time_budget_s must be > 0 s or None, got {budget!r}")
            object.__setattr__(self, "time_budget_s", budget)
        object.__setattr__(self, "closed", bool(self.closed))
        object.__setattr__(self, "_index", {oid: i for i, oid in enumerate(ids)})
        object.__setattr__(
            self, "_surfaces", {s.surface_id: s for t in targets for s in t.surfaces}
        )

    # --- constructors -------------------------------------------------------------------------

    @classmethod
    def euclidean(
        cls, targets: Sequence[TargetObject], start_pose: Sequence[float] = (0.0, 0.0, 0.0), **kw
    ) -> PlanningProblem:
        """A problem whose ``G`` is the straight-line distance between the poses' (x, y).

        The fallback when no obstacle map is known: it underestimates travel around furniture,
        so plans made with it are shorter on paper than when driven.
        """
        targets = tuple(targets)
        dist = euclidean_distance_matrix(start_pose, [t.approach_pose for t in targets])
        return cls(targets=targets, distance_m=dist, start_pose=tuple(start_pose), **kw)  # type: ignore[arg-type]

    @classmethod
    def patrol(
        cls,
        waypoints_xy: Sequence[Sequence[float]] | np.ndarray,
        *,
        start_pose: Sequence[float] = (0.0, 0.0, 0.0),
        distance_m: np.ndarray | None = None,
        closed: bool = True,
        prefix: str = "wp",
        base_speed_m_per_s: float = DEFAULT_BASE_SPEED_M_PER_S,
    ) -> PlanningProblem:
        """A patrol problem (experiment E1): visit every waypoint once, NAVIGATE-only.

        Args:
            waypoints_xy: Waypoint positions (x [m], y [m]); ids are ``{prefix}_{i:03d}``.
            start_pose: Robot start (x, y, yaw).
            distance_m: Geodesic matrix (n+1, n+1); Euclidean from the positions when None.
            closed: Return to the start at the end (a patrol cycle; the default).
            prefix: Waypoint id prefix.
            base_speed_m_per_s: Travel speed in [m/s].
        """
        targets = tuple(
            TargetObject(f"{prefix}_{i:03d}", (float(p[0]), float(p[1]), 0.0))
            for i, p in enumerate(waypoints_xy)
        )
        if distance_m is None:
            distance_m = euclidean_distance_matrix(start_pose, [t.approach_pose for t in targets])
        return cls(
            targets=targets,
            distance_m=distance_m,
            start_pose=tuple(start_pose),  # type: ignore[arg-type]
            base_speed_m_per_s=base_speed_m_per_s,
            perception_time_s=0.0,
            closed=closed,
            kind=ProblemKind.PATROL,
        )

    # --- queries ------------------------------------------------------------------------------

    @property
    def n_targets(self) -> int:
        """Number of targets (nodes 1..n)."""
        return len(self.targets)

    @property
    def target_ids(self) -> tuple[str, ...]:
        """Target ids in node order."""
        return tuple(t.object_id for t in self.targets)

    def has_target(self, object_id: str) -> bool:
        """Whether ``object_id`` is a target of this problem."""
        return object_id in self._index

    def surface_dwell_s(self) -> dict[str, float]:
        """Per requested surface id, its dwell [s] (the lamp-on time of the sweep it was
        estimated with: a plan's ``dwell_basis_s``)."""
        return {s.surface_id: s.dwell_s for t in self.targets for s in t.surfaces}

    def has_surface(self, surface_id: str) -> bool:
        """Whether ``surface_id`` is a requested surface of this problem."""
        return surface_id in self._surfaces

    def index_of(self, object_id: str) -> int:
        """Index of a target in ``targets`` (its node is this + 1)."""
        try:
            return self._index[object_id]
        except KeyError:
            raise UnknownNameError("target", object_id, self.target_ids) from None

    def node_of(self, object_id: str) -> int:
        """Node of a target in ``distance_m``."""
        return self.index_of(object_id) + 1

    def target(self, object_id: str) -> TargetObject:
        """The target with this id."""
        return self.targets[self.index_of(object_id)]

    def surface(self, surface_id: str) -> SurfaceTask:
        """The requested surface with this id."""
        try:
            return self._surfaces[surface_id]
        except KeyError:
            raise UnknownNameError("surface", surface_id, tuple(self._surfaces)) from None

    def _legs(self, order: Sequence[int]) -> tuple[np.ndarray, np.ndarray]:
        """The (from, to) nodes of a node order's legs (closed back to the start when
        ``closed``)."""
        nodes = list(order)
        if self.closed and len(nodes) > 1:
            nodes = [*nodes, nodes[0]]
        idx = np.asarray(nodes, dtype=int)
        return idx[:-1], idx[1:]

    def path_length_m(self, order: Sequence[int]) -> float:
        """Length in [m] of a node order (starting at 0; closed back to 0 when ``closed``)."""
        a, b = self._legs(order)
        return float(self.distance_m[a, b].sum())

    def path_time_s(self, order: Sequence[int]) -> float:
        """Travel time in [s] of a node order (as :meth:`path_length_m`): the sum of the legs'
        ``travel_time_s``, or the length over ``base_speed_m_per_s`` when there are none."""
        if self.travel_time_s is None:
            return self.path_length_m(order) / self.base_speed_m_per_s
        a, b = self._legs(order)
        return float(self.travel_time_s[a, b].sum())

    def without(self, object_ids: Iterable[str]) -> PlanningProblem:
        """The same problem with some targets removed (the temporal level's drop)."""
        drop = set(object_ids)
        for oid in drop:
            self.index_of(oid)
        keep = [i for i, t in enumerate(self.targets) if t.object_id not in drop]
        nodes = np.asarray([0, *[i + 1 for i in keep]], dtype=int)
        return replace(
            self,
            targets=tuple(self.targets[i] for i in keep),
            distance_m=self.distance_m[np.ix_(nodes, nodes)],
            travel_time_s=(
                None if self.travel_time_s is None else self.travel_time_s[np.ix_(nodes, nodes)]
            ),
        )


def _travel_times(value: np.ndarray, n: int) -> np.ndarray:
    """``travel_time_s`` checked (shape (n, n), finite, >= 0, zero diagonal, symmetric) and
    frozen."""
    times = np.array(value, dtype=float, copy=True)
    if times.shape != (n, n):
        raise InvalidArgumentError(f"travel_time_s must be ({n}, {n}), got {times.shape}")
    if not np.all(np.isfinite(times)) or np.any(times < 0):
        raise InvalidArgumentError(
            "travel_time_s must be finite and >= 0 [s] (unreachable targets must be removed by "
            "the caller, not given inf)"
        )
    if np.any(np.abs(np.diag(times)) > _SYMMETRY_TOL_S):
        raise InvalidArgumentError("travel_time_s must have a zero diagonal")
    asym = float(np.max(np.abs(times - times.T), initial=0.0))
    if asym > _SYMMETRY_TOL_S:
        raise InvalidArgumentError(
            f"travel_time_s must be symmetric within {_SYMMETRY_TOL_S} s, differs by {asym:.3g} s"
        )
    times = 0.5 * (times + times.T)
    times.setflags(write=False)
    return times


def problem_to_json(problem: PlanningProblem) -> dict[str, object]:
    """The plain-JSON form of a problem (read back by :func:`problem_from_json`)."""
    return {
        "kind": problem.kind.value,
        "start_pose": list(problem.start_pose),
        "closed": problem.closed,
        "base_speed_m_per_s": problem.base_speed_m_per_s,
        "perception_time_s": problem.perception_time_s,
        "lamp_switch_time_s": problem.lamp_switch_time_s,
        "time_budget_s": problem.time_budget_s,
        "targets": [
            {
                "id": t.object_id,
                "approach_pose": list(t.approach_pose),
                "known": t.known,
                "usage_history": list(t.usage_history),
                "surfaces": [
                    {"id": s.surface_id, "dwell_s": s.dwell_s, "arm_time_s": s.arm_time_s}
                    for s in t.surfaces
                ],
            }
            for t in problem.targets
        ],
        "distance_m": problem.distance_m.tolist(),
        **(
            {}
            if problem.travel_time_s is None
            else {"travel_time_s": problem.travel_time_s.tolist()}
        ),
    }


# The JSON schema of a problem (:func:`problem_to_json` writes it, :func:`problem_from_json` reads
# it): the keys of the problem, of each target and of each surface.
_PROBLEM_KEYS = {
    "kind", "start_pose", "closed", "base_speed_m_per_s", "perception_time_s",
    "lamp_switch_time_s", "time_budget_s", "targets", "distance_m", "travel_time_s",
}  # fmt: skip
_TARGET_KEYS = {"id", "approach_pose", "known", "usage_history", "surfaces"}
_SURFACE_KEYS = {"id", "dwell_s", "arm_time_s"}


def _brief(value: object) -> str:
    """``repr(value)``, cut to a readable length for an error message."""
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _json_object(where: str, value: object, keys: set[str]) -> dict[str, Any]:
    """``value`` checked to be a JSON object whose keys are among ``keys``."""
    if not isinstance(value, Mapping):
        raise InvalidArgumentError(
            f"{where} must be an object with keys {sorted(keys)}, got {_brief(value)}"
        )
    extra = set(value) - keys
    if extra:
        raise InvalidArgumentError(f"{where}: unknown keys {sorted(extra)}; valid: {sorted(keys)}")
    return dict(value)


def _json_id(where: str, value: object) -> str:
    if not isinstance(value, str):
        raise InvalidArgumentError(f"{where}: id must be a string, got {_brief(value)}")
    return value


def _json_bool(where: str, value: object) -> bool:
    if not isinstance(value, bool):
        raise InvalidArgumentError(
            f"{where} must be a JSON boolean (true or false), got {_brief(value)}"
        )
    return value


def _json_list(where: str, value: object, what: str) -> list[Any]:
    if not isinstance(value, list):
        raise InvalidArgumentError(f"{where} must be a list of {what}, got {_brief(value)}")
    return value


def _json_pose(where: str, value: object) -> tuple[float, float, float]:
    """A JSON pose: a list of three numbers (their finiteness is the dataclasses' check)."""
    if not isinstance(value, list) or len(value) != 3 or not all(is_real(v) for v in value):
        raise InvalidArgumentError(
            f"{where} must be a list of three numbers [x (m), y (m), yaw (rad)], got "
            f"{_brief(value)}"
        )
    return (float(value[0]), float(value[1]), float(value[2]))


def _json_matrix(name: str, value: object, n: int) -> np.ndarray:
    """A JSON ``n`` x ``n`` matrix: ``n`` lists of ``n`` finite numbers (node 0 the start)."""
    shape = f"{n} lists of {n} finite numbers ({n - 1} targets + the start)"
    if not isinstance(value, list):
        raise InvalidArgumentError(f"{name} must be {shape}, got {_brief(value)}")
    if len(value) != n:
        raise InvalidArgumentError(f"{name} must be {shape}, got {len(value)} rows")
    for i, row in enumerate(value):
        if not isinstance(row, list) or len(row) != n:
            got = f"{len(row)} numbers" if isinstance(row, list) else _brief(row)
            raise InvalidArgumentError(f"{name} must be {shape}; row {i} has {got}")
        for j, x in enumerate(row):
            if not is_real(x) or not math.isfinite(x):
                raise InvalidArgumentError(
                    f"{name}[{i}][{j}] must be a finite number, got {_brief(x)}"
                )
    return np.asarray(value, dtype=float)


def _label(where: str, data: object) -> str:
    """``where`` with the entry's id when it has a string one (``targets[2] 'chair_03'``)."""
    oid = data.get("id") if isinstance(data, Mapping) else None
    return f"{where} {oid!r}" if isinstance(oid, str) else where


def _within(where: str, oid: str, err: InvalidArgumentError) -> InvalidArgumentError:
    """A dataclass's error located at ``where`` (its own ``oid: `` prefix dropped)."""
    message = str(err).removeprefix(f"{oid}: ")
    return InvalidArgumentError(message if message.startswith(where) else f"{where}: {message}")


def _surface_from_json(where: str, data: object) -> SurfaceTask:
    where = _label(where, data)
    d = _json_object(where, data, _SURFACE_KEYS)
    if "id" not in d or "dwell_s" not in d:
        raise InvalidArgumentError(f"{where} needs 'id' and 'dwell_s', got keys {sorted(d)}")
    sid = _json_id(where, d["id"])
    try:
        return SurfaceTask(sid, d["dwell_s"], d.get("arm_time_s", 0.0))
    except InvalidArgumentError as err:
        raise _within(where, sid, err) from None


def _target_from_json(i: int, data: object) -> TargetObject:
    where = _label(f"targets[{i}]", data)
    d = _json_object(where, data, _TARGET_KEYS)
    if "id" not in d or "approach_pose" not in d:
        raise InvalidArgumentError(f"{where} needs 'id' and 'approach_pose', got keys {sorted(d)}")
    oid = _json_id(where, d["id"])
    surfaces = _json_list(f"{where}: surfaces", d.get("surfaces", []), "surface objects")
    history = _json_list(f"{where}: usage_history", d.get("usage_history", []), "counts >= 0")
    try:
        return TargetObject(
            oid,
            _json_pose(f"{where}: approach_pose", d["approach_pose"]),
            tuple(_surface_from_json(f"{where}: surfaces[{k}]", s) for k, s in enumerate(surfaces)),
            known=_json_bool(f"{where}: known", d.get("known", True)),
            usage_history=tuple(history),
        )
    except InvalidArgumentError as err:
        raise _within(where, oid, err) from None


def problem_from_json(data: Mapping[str, object]) -> PlanningProblem:
    """Parse :func:`problem_to_json`'s form. Without ``distance_m`` the Euclidean fallback is used
    (and logged as a warning: it ignores obstacles).

    Every field is checked as JSON: booleans must be ``true``/``false``, ids strings, poses lists
    of three numbers, ``distance_m`` and ``travel_time_s`` square lists of finite numbers of the
    size ``len(targets) + 1``; unknown keys are refused at every level (problem, target, surface).

    Raises:
        InvalidArgumentError: unknown keys, missing fields or bad values, naming the field (and
            the target's index and id), the value and what is valid.
    """
    if not isinstance(data, Mapping):
        raise InvalidArgumentError(f"a problem is a JSON object, got {type(data).__name__}")
    extra = set(data) - _PROBLEM_KEYS
    if extra:
        raise InvalidArgumentError(
            f"unknown problem keys {sorted(extra)}; valid: {sorted(_PROBLEM_KEYS)}"
        )
    d: dict[str, Any] = dict(data)
    if "targets" not in d:
        raise InvalidArgumentError("a problem needs 'targets' (a list of target objects)")
    entries = _json_list("targets", d["targets"], "target objects")
    targets = tuple(_target_from_json(i, t) for i, t in enumerate(entries))
    n = len(targets) + 1
    start = _pose("start_pose", _json_pose("start_pose", d.get("start_pose", [0.0, 0.0, 0.0])))
    kind = d.get("kind", ProblemKind.DISINFECTION.value)
    if not isinstance(kind, str):
        raise InvalidArgumentError(
            f"kind must be one of {[k.value for k in ProblemKind]}, got {_brief(kind)}"
        )
    dist = d.get("distance_m")
    if dist is None:
        log.warning("problem has no distance_m: using straight-line distances (ignores obstacles)")
        dist_m = euclidean_distance_matrix(start, [t.approach_pose for t in targets])
    else:
        dist_m = _json_matrix("distance_m", dist, n)
    travel = d.get("travel_time_s")
    return PlanningProblem(
        targets=targets,
        distance_m=dist_m,
        start_pose=start,
        base_speed_m_per_s=d.get("base_speed_m_per_s", DEFAULT_BASE_SPEED_M_PER_S),
        perception_time_s=d.get("perception_time_s", DEFAULT_PERCEPTION_TIME_S),
        lamp_switch_time_s=d.get("lamp_switch_time_s", 0.0),
        time_budget_s=d.get("time_budget_s"),
        closed=_json_bool("closed", d.get("closed", False)),
        kind=kind,  # type: ignore[arg-type]
        travel_time_s=None if travel is None else _json_matrix("travel_time_s", travel, n),
    )
