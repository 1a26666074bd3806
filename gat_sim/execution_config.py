"""The executor's settings (:class:`ExecutorConfig`, :class:`MapSource`) and what one subtask
returns (:class:`SubtaskResult`); :mod:`gat_sim.executor` runs with them."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import Enum

from gat_sim.budget import check_time_budget_s
from gat_sim.control import ExecutionMode
from gat_sim.dose import DoseConfig
from gat_sim.errors import InvalidArgumentError
from gat_sim.fsm import ExecEvent, ExecState, Violation
from gat_sim.navigation import DEFAULT_GRID_RESOLUTION_M
from gat_sim.pathogens import DoseCriterion
from gat_sim.safety import SafetyConfig
from gat_sim.sensors import LidarConfig
from gat_sim.sweep import SweepConfig, SweepPlan
from gat_sim.tasks import Subtask

__all__ = ["ExecutorConfig", "MapSource", "SubtaskResult"]


class MapSource(str, Enum):
    """What the navigation grid is built from.

    TRUE: the true objects as they are now (what a LiDAR-updated map converges to).
    PRIOR: the prior map the planner was given (moved or added objects are not in it).
    PRIOR_AND_LIDAR: the prior map, plus the obstacles a LiDAR scan sees before every drive
    (bystanders filtered out: they move).
    """

    TRUE = "true"
    PRIOR = "prior"
    PRIOR_AND_LIDAR = "prior_and_lidar"


@dataclass(frozen=True)
class ExecutorConfig:
    """Settings of the executor.

    Attributes:
        mode: Physics or kinematic.
        map_source: What the navigation grid is built from (see :class:`MapSource`).
        control_dt_s: Control period in physics mode [s]; a whole multiple of the timestep.
        kinematic_dt_s: Sampling period of motions in kinematic mode [s].
        base_gain_per_s: Proportional gain of the base's position correction [1/s].
        safety: The interlock's settings.
        sweep: How sweeps are planned.
        dose: Dose integration settings (rate, occlusion).
        lidar: The robot's LiDAR (:class:`gat_sim.sensors.LidarConfig`; one per episode).
        criterion: When a surface counts as disinfected (Φ_target, area fraction): the one value
            sweep planning plans the dwell for and the dose integrator judges by.
        approach_standoff_m: Stand-off used to place approach poses [m].
        approach_reach_m: Horizontal distance from the base center to the lamp with the arm
            forward [m] (0.65 m upper arm + 0.2 m lamp house of the MJCF, rounded up).
        grid_resolution_m: Occupancy grid cell [m].
        perceive_s: Duration of a PERCEIVE [s] (assumption: one 10 Hz LiDAR revolution plus a
            camera frame and the vision pipeline, about 1 s).
        time_budget_s: Episode time budget [s]; None: no budget (:mod:`gat_sim.budget`).
        max_pause_s: Longest safety pause per subtask before it gives up with
            ``TIME_BUDGET_EXCEEDED`` [s].
        hold_dose_period_s: Physics mode: dose sampling period [s] while the robot holds a
            viewpoint (the servos keep the lamp within a fraction of a millimetre, so its
            irradiance is constant; moves are sampled at the dose integrator's own rate).
        record_trace: Keep :attr:`Executor.trace`, one (time [s], lamp on, nearest bystander
            [m], base speed [m/s]) row per control step (for tests and plots).
    """

    mode: ExecutionMode = ExecutionMode.KINEMATIC
    map_source: MapSource = MapSource.TRUE
    control_dt_s: float = 0.01
    kinematic_dt_s: float = 0.05
    base_gain_per_s: float = 4.0
    safety: SafetyConfig = field(default_factory=SafetyConfig)
    sweep: SweepConfig = field(default_factory=SweepConfig)
    dose: DoseConfig = field(default_factory=DoseConfig)
    criterion: DoseCriterion = field(default_factory=DoseCriterion)
    lidar: LidarConfig = field(default_factory=LidarConfig)
    approach_standoff_m: float = 0.2
    approach_reach_m: float = 0.9
    grid_resolution_m: float = DEFAULT_GRID_RESOLUTION_M
    perceive_s: float = 1.0
    time_budget_s: float | None = None
    max_pause_s: float = 600.0
    record_trace: bool = False
    hold_dose_period_s: float = 1.0

    def __post_init__(self) -> None:
        if not isinstance(self.mode, ExecutionMode):
            valid = [m.value for m in ExecutionMode]
            raise InvalidArgumentError(
                f"mode must be an ExecutionMode ({valid}), got {self.mode!r}"
            )
        for name in ("control_dt_s", "kinematic_dt_s", "perceive_s", "max_pause_s"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise InvalidArgumentError(f"{name} must be finite and > 0, got {v}")
        check_time_budget_s(self.time_budget_s)


@dataclass
class SubtaskResult:
    """What one subtask did.

    Attributes:
        step: Index in the sequence.
        subtask: The subtask.
        accepted: False when the FSM rejected it (a violation says why).
        state: FSM state after it.
        start_time_s / end_time_s: Simulation time [s].
        planned_time_s: The motion's planned duration [s] (0 for instant subtasks).
        events: FSM events fired, in order.
        violations: Violations recorded during it.
        lamp_on_s: Time the physical lamp was on [s].
        paused_s: Time spent paused for safety [s].
        sweep: The sweep plan of a DISINFECT (None otherwise).
        message: A note on a failure.
    """

    step: int
    subtask: Subtask
    accepted: bool
    state: ExecState
    start_time_s: float
    end_time_s: float
    planned_time_s: float = 0.0
    events: list[ExecEvent] = field(default_factory=list)
    violations: list[Violation] = field(default_factory=list)
    lamp_on_s: float = 0.0
    paused_s: float = 0.0
    sweep: SweepPlan | None = None
    message: str = ""

    @property
    def duration_s(self) -> float:
        return self.end_time_s - self.start_time_s

    def to_json(self) -> dict[str, object]:
        """A JSON-ready summary (for the env's ``info`` and the results log)."""
        out: dict[str, object] = {
            "step": self.step,
            "subtask": self.subtask.to_json(),
            "accepted": self.accepted,
            "state": self.state.value,
            "start_time_s": round(self.start_time_s, 6),
            "end_time_s": round(self.end_time_s, 6),
            "planned_time_s": round(self.planned_time_s, 6),
            "events": [e.value for e in self.events],
            "violations": [v.to_json() for v in self.violations],
            "lamp_on_s": round(self.lamp_on_s, 6),
            "paused_s": round(self.paused_s, 6),
            "message": self.message,
        }
        if self.sweep is not None:
            out["sweep"] = {
                "surface_id": self.sweep.surface_id,
                "standoff_m": self.sweep.standoff_m,
                "grid": list(self.sweep.grid),
                "viewpoints": len(self.sweep.viewpoints),
                "dwells_s": [round(v.dwell_s, 6) for v in self.sweep.viewpoints],
                "planned_time_s": round(self.sweep.planned_time_s, 6),
                "irradiation_time_s": round(self.sweep.irradiation_time_s, 6),
            }
        return out
