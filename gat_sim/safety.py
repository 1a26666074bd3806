"""The safety interlock: the lamp is off whenever a bystander is near, and while the base drives.

Whatever the plan says, every control step the executor asks :class:`SafetyInterlock` whether the
physical lamp may be on:

* if a bystander is within ``radius_m`` of the lamp (horizontal distance from ``lamp_site`` to the
  person's vertical axis), the lamp is forced off and execution pauses (the FSM gets
  ``BYSTANDER_ENTERED``); it resumes when every bystander is beyond ``radius_m + hysteresis_m``
  (``BYSTANDER_CLEARED``; the hysteresis stops the lamp chattering at the boundary). If the plan
  wants the lamp on during an intrusion, one ``lamp_off_near_bystander`` violation is recorded
  per intrusion. By default only subtasks that use the lamp pause (``PauseScope.LAMP_TASKS``):
  a NAVIGATE with the lamp off carries no UV hazard, and pausing it would deadlock the robot
  beside a person who lingers near its path (``PauseScope.ALWAYS`` gives the literal reading);
* unless ``allow_lamp_while_moving``, the lamp is forced off while the base moves (speed above
  ``moving_speed_m_s``); if the plan had it on, one ``lamp_off_while_navigating`` violation is
  recorded per subtask in which it happened (the interlock counts a plan's NAVIGATE with the lamp
  on; the executor's own repositioning inside a DISINFECT shutters the lamp and is no violation).

Default radius (:data:`DEFAULT_SAFETY_RADIUS_M` = 2.0 m), and why. The actinic UV exposure limit of
ICNIRP (2004, "Guidelines on limits of exposure to ultraviolet radiation of wavelengths between
180 nm and 400 nm", Health Phys. 87(2):171-186), identical to the ACGIH TLV and used by
IEC 62471:2006 (photobiological safety of lamps), is 30 J/m² = 3 mJ/cm² of *effective* radiant
exposure per 8 h; the spectral weighting S(λ) is 1.0 at 270 nm (the paper's lamp peak) and 0.5 at
254 nm (hence the often-quoted 6 mJ/cm² at 254 nm). The lamp (:mod:`gat_sim.lamp`) gives
11.2 mW/cm² on axis at 0.10 m and falls off as 1/r², so on the optical axis at 2.0 m the
irradiance is 11.2 · (0.10 / 2.0)² = 0.028 mW/cm² and the daily limit is reached after
3 / 0.028 ≈ 107 s of continuous on-axis exposure (:func:`time_to_limit_s`). A bystander who walks
past the boundary at 1 m/s is near it for a few seconds, a few percent of the daily limit in the
worst (on-axis) case.
The strict reading of the limit, an 8-hour stay on the axis, would need
:func:`exposure_limited_radius_m` (8 h) ≈ 33 m, larger than the room: that is why commercial UVC
robots clear the room; 2.0 m is a conservative *practice* value for a walk-through interlock, not a
substitute for that.

Reaction time. The interlock decides once per control step, from the people's positions at the
step's start, so a person who crosses the radius during a step can be inside it, lamp lit, for at
most that step: the reaction time is one control step (:func:`reaction_time_s`: 0.01 s in physics
mode, 0.05 s in kinematic mode, the ``gat_sim.execution_config.ExecutorConfig`` periods).
:class:`ExposureMeter` measures, independently of the interlock's decision, the time the lamp was
on with a person inside ``radius_m`` *beyond* that reaction time (``lamp_exposure_s``; 0 with a
working interlock).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from enum import Enum

import numpy as np

from gat_sim.errors import InvalidArgumentError
from gat_sim.fsm import ExecutionFSM
from gat_sim.lamp import DEFAULT_REFERENCE_DISTANCE_M, PAPER_RATED_IRRADIANCE_MW_PER_CM2
from gat_sim.rules import Rule

__all__ = [
    "DEFAULT_SAFETY_RADIUS_M",
    "INTERLOCK_REACTION_STEPS",
    "UV_EXPOSURE_LIMIT_270NM_MJ_PER_CM2",
    "ExposureMeter",
    "InterlockDecision",
    "PauseScope",
    "SafetyConfig",
    "SafetyInterlock",
    "exposure_limited_radius_m",
    "nearest_distance_m",
    "reaction_time_s",
    "time_to_limit_s",
]

#: ICNIRP (2004) / ACGIH TLV / IEC 62471 actinic UV limit at 270 nm (S = 1.0): 30 J/m² per 8 h.
UV_EXPOSURE_LIMIT_270NM_MJ_PER_CM2 = 3.0
#: The same limit at 254 nm (S = 0.5).
UV_EXPOSURE_LIMIT_254NM_MJ_PER_CM2 = 6.0
#: Conservative practice value; see the module docstring for the derivation.
DEFAULT_SAFETY_RADIUS_M = 2.0
#: The interlock's reaction time in control steps (it decides once per step; module docstring).
INTERLOCK_REACTION_STEPS = 1
#: Round-off tolerance of summed step lengths [s].
_ROUND_OFF_S = 1e-9


def reaction_time_s(control_dt_s: float) -> float:
    """The interlock's reaction time [s] at a control period of ``control_dt_s`` [s]."""
    if not (math.isfinite(control_dt_s) and control_dt_s > 0):
        raise InvalidArgumentError(f"control_dt_s must be finite and > 0 s, got {control_dt_s}")
    return INTERLOCK_REACTION_STEPS * control_dt_s


class ExposureMeter:
    """Time the lamp was on with a person inside the radius, beyond the reaction time [s].

    Fed once per control step with what the step *was* (the lamp on over it or not) and where the
    people are at its end; it does not look at the interlock's decision, so it catches an
    interlock that fails. Within one intrusion the first ``reaction_s`` lit seconds are the
    interlock's allowed reaction; every lit second after that counts in :attr:`exposure_s`.

    Args:
        radius_m: The safety radius [m].
        reaction_s: The interlock's reaction time [s] (:func:`reaction_time_s`).
    """

    def __init__(self, radius_m: float, reaction_s: float) -> None:
        if not (math.isfinite(radius_m) and radius_m > 0):
            raise InvalidArgumentError(f"radius_m must be > 0 m, got {radius_m}")
        if not (math.isfinite(reaction_s) and reaction_s >= 0):
            raise InvalidArgumentError(f"reaction_s must be >= 0 s, got {reaction_s}")
        self.radius_m = radius_m
        self.reaction_s = reaction_s
        #: Lamp-on time with a person inside the radius beyond the reaction time [s].
        self.exposure_s = 0.0
        self._lit_inside_s = 0.0

    def update(self, dt_s: float, *, lamp_was_on: bool, nearest_m: float) -> None:
        """Account one step of ``dt_s`` [s]; ``nearest_m``: the nearest person at its end [m]."""
        if lamp_was_on and nearest_m < self.radius_m and dt_s > 0:
            # Steps that land on segment ends are shorter than the period; their sum may exceed
            # the reaction time by float round-off only, which is no exposure.
            allowed = self.reaction_s + _ROUND_OFF_S
            before = max(0.0, self._lit_inside_s - allowed)
            self._lit_inside_s += dt_s
            self.exposure_s += max(0.0, self._lit_inside_s - allowed) - before
        else:
            self._lit_inside_s = 0.0


def nearest_distance_m(
    xy: Sequence[float] | np.ndarray, people_xy: np.ndarray | Sequence[tuple[float, float]]
) -> float:
    """Horizontal distance [m] from ``xy`` to the nearest of ``people_xy`` ((k, 2) [m]; ``inf``
    when k = 0). Plain floats: it runs every control step, where numpy's per-call cost is most of
    the time for a handful of people."""
    x, y = float(xy[0]), float(xy[1])
    nearest = math.inf
    # The control loop's list of float pairs is read as it is; anything else through numpy.
    pairs: Sequence[Sequence[float]] | np.ndarray = people_xy
    if not isinstance(pairs, list):
        pairs = np.asarray(people_xy, dtype=float).reshape(-1, 2).tolist()
    for px, py in pairs:
        dx, dy = float(px) - x, float(py) - y
        nearest = min(nearest, math.sqrt(dx * dx + dy * dy))
    return nearest


def exposure_limited_radius_m(
    exposure_s: float,
    limit_mj_per_cm2: float = UV_EXPOSURE_LIMIT_270NM_MJ_PER_CM2,
    rated_irradiance_mw_per_cm2: float = PAPER_RATED_IRRADIANCE_MW_PER_CM2,
    reference_distance_m: float = DEFAULT_REFERENCE_DISTANCE_M,
) -> float:
    """Distance [m] beyond which ``exposure_s`` [s] on the lamp's axis stays within the limit.

    From E(r) = E_ref · (r_ref / r)² and E(r) · t <= limit: r = r_ref · sqrt(E_ref · t / limit).
    """
    for name, v in (
        ("exposure_s", exposure_s),
        ("limit_mj_per_cm2", limit_mj_per_cm2),
        ("rated_irradiance_mw_per_cm2", rated_irradiance_mw_per_cm2),
        ("reference_distance_m", reference_distance_m),
    ):
        if not (math.isfinite(v) and v > 0):
            raise InvalidArgumentError(f"{name} must be finite and > 0, got {v}")
    return reference_distance_m * math.sqrt(
        rated_irradiance_mw_per_cm2 * exposure_s / limit_mj_per_cm2
    )


def time_to_limit_s(
    distance_m: float,
    limit_mj_per_cm2: float = UV_EXPOSURE_LIMIT_270NM_MJ_PER_CM2,
    rated_irradiance_mw_per_cm2: float = PAPER_RATED_IRRADIANCE_MW_PER_CM2,
    reference_distance_m: float = DEFAULT_REFERENCE_DISTANCE_M,
) -> float:
    """Time [s] of continuous on-axis exposure at ``distance_m`` [m] that reaches the limit."""
    if not (math.isfinite(distance_m) and distance_m > 0):
        raise InvalidArgumentError(f"distance_m must be finite and > 0, got {distance_m}")
    irradiance = rated_irradiance_mw_per_cm2 * (reference_distance_m / distance_m) ** 2
    return limit_mj_per_cm2 / irradiance


class PauseScope(str, Enum):
    """Which subtasks a near bystander pauses (see :class:`SafetyConfig`)."""

    LAMP_TASKS = "lamp_tasks"
    ALWAYS = "always"


@dataclass(frozen=True)
class SafetyConfig:
    """Configuration of the interlock.

    Attributes:
        radius_m: Keep-out radius around the lamp in [m] (see the module docstring).
        hysteresis_m: Extra distance [m] a bystander must go beyond ``radius_m`` to clear.
        allow_lamp_while_moving: Whether the lamp may stay on while the base drives.
        moving_speed_m_s: Base speed [m/s] above which the base counts as moving.
        pause_scope: When a near bystander pauses execution: ``LAMP_TASKS`` (default) pauses
            the subtasks that use the lamp (a DISINFECT, or any motion while the plan has the
            lamp on); ``ALWAYS`` pauses every motion. The lamp is forced off in both.
    """

    radius_m: float = DEFAULT_SAFETY_RADIUS_M
    hysteresis_m: float = 0.1
    allow_lamp_while_moving: bool = False
    moving_speed_m_s: float = 0.01
    pause_scope: PauseScope = PauseScope.LAMP_TASKS

    def __post_init__(self) -> None:
        if not (math.isfinite(self.radius_m) and self.radius_m > 0):
            raise InvalidArgumentError(f"radius_m must be > 0 m, got {self.radius_m}")
        if not (math.isfinite(self.hysteresis_m) and self.hysteresis_m >= 0):
            raise InvalidArgumentError(f"hysteresis_m must be >= 0 m, got {self.hysteresis_m}")
        if not (math.isfinite(self.moving_speed_m_s) and self.moving_speed_m_s >= 0):
            raise InvalidArgumentError(
                f"moving_speed_m_s must be >= 0, got {self.moving_speed_m_s}"
            )


@dataclass(frozen=True)
class InterlockDecision:
    """What the interlock decided for one control step.

    Attributes:
        lamp_allowed: Whether the physical lamp may be on (the lamp is on iff the plan has it on
            and this is True).
        pause: Whether execution must pause (a bystander is near).
        nearest_m: Horizontal distance to the nearest bystander in [m] (inf without bystanders).
        entered: A bystander entered the radius at this step (the FSM gets BYSTANDER_ENTERED).
        cleared: The last bystander left at this step (BYSTANDER_CLEARED).
    """

    lamp_allowed: bool
    pause: bool
    nearest_m: float
    entered: bool
    cleared: bool


class SafetyInterlock:
    """Stateful interlock (it remembers whether a bystander is inside, for the hysteresis)."""

    def __init__(self, config: SafetyConfig | None = None) -> None:
        self.config = config or SafetyConfig()
        self.bystander_near = False
        self._intrusion_recorded = False
        self._moving_violation_step: int | None = None

    def reset(self) -> None:
        self.bystander_near = False
        self._intrusion_recorded = False
        self._moving_violation_step = None

    def update(
        self,
        lamp_xy: Sequence[float] | np.ndarray,
        bystanders_xy: np.ndarray | Sequence[tuple[float, float]],
        *,
        plan_lamp_on: bool,
        base_speed_m_s: float,
        fsm: ExecutionFSM | None = None,
    ) -> InterlockDecision:
        """Decide for this control step; records violations on ``fsm`` when given.

        Args:
            lamp_xy: Lamp position (x, y) in [m], world frame.
            bystanders_xy: (k, 2) bystander positions in [m] (k may be 0).
            plan_lamp_on: Whether the plan has the lamp on.
            base_speed_m_s: Current base speed in [m/s].
            fsm: Where to record violations (its ``step`` and ``time_s`` are used).
        """
        cfg = self.config
        nearest = nearest_distance_m(lamp_xy, bystanders_xy)
        entered = cleared = False
        if not self.bystander_near and nearest < cfg.radius_m:
            self.bystander_near = entered = True
            self._intrusion_recorded = False
        elif self.bystander_near and nearest > cfg.radius_m + cfg.hysteresis_m:
            self.bystander_near = False
            cleared = True
        if (
            self.bystander_near
            and plan_lamp_on
            and not self._intrusion_recorded
            and fsm is not None
        ):
            # Once per intrusion, whenever in it the plan wants the lamp on.
            self._intrusion_recorded = True
            fsm.record(
                Rule.LAMP_OFF_NEAR_BYSTANDER,
                f"bystander at {nearest:.2f} m (< {cfg.radius_m} m), lamp on; forced off",
            )
        moving = base_speed_m_s > cfg.moving_speed_m_s
        lamp_allowed = not self.bystander_near and (cfg.allow_lamp_while_moving or not moving)
        if (
            plan_lamp_on
            and moving
            and not cfg.allow_lamp_while_moving
            and fsm is not None
            and self._moving_violation_step != fsm.step
        ):
            self._moving_violation_step = fsm.step
            fsm.record(
                Rule.LAMP_OFF_WHILE_NAVIGATING,
                f"lamp on while the base moves at {base_speed_m_s:.2f} m/s; forced off",
            )
        return InterlockDecision(lamp_allowed, self.bystander_near, nearest, entered, cleared)
