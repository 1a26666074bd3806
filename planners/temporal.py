"""The temporal level of the analytical model (the paper's Algorithm 3).

The total time of a sequence is

    travel (the legs' driving times along G, ``PlanningProblem.travel_time_s``; path length / base
    speed when the problem has none) + arm motion (per DISINFECT) + dwell (per
    DISINFECT) + perception (per PERCEIVE) + lamp switching (per UVC_ON/UVC_OFF),

all in [s]. When it exceeds the budget T_max, the penalty gradient is ∇L_temporal = total − T_max
and the spatial level is asked to re-plan, up to I_max times; after that the least-used target is
dropped, the logic level repairs the shortened sequence and the spatial level re-optimizes it, until
the sequence fits.

"Least used" needs a model of usage the paper only names ("a Poisson prior from historical
data"). We take each object's daily use count as Poisson with rate r, put a Gamma(a0, b0) prior on
r (shape a0, rate b0 [1/day]) and update it with the history (counts c_1..c_d over d days):
r | data ~ Gamma(a0 + Σc, b0 + d). The object dropped first is the one least likely to be used
on the next day under the posterior predictive (a negative binomial):
P(N ≥ 1) = 1 − ((b0 + d) / (b0 + d + 1))^(a0 + Σc). Ties (equal histories, or no history at all)
drop the target whose removal saves the most time, then by id, so the result is deterministic.

Assumptions the paper leaves open, written down:

- After a drop, the spatial level re-optimizes once and time is checked again; if still over, the
  next target is dropped at once (the I_max re-plans are spent before the first drop only, since
  re-planning the same targets again cannot shorten the dwell that dominates the overrun).
- Travel times are those of the jerk-limited base trajectory over each leg's path, from yaw to
  yaw (``gat_sim.approach.leg_time_s``); only a problem without them (plain data, patrols) falls
  back to length / mean speed, which models neither the acceleration phases nor the turns.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

from gat_sim.errors import InvalidArgumentError
from gat_sim.tasks import Op, Subtask, object_of
from planners.logic import remove_objects, repair, sequence_nodes
from planners.problem import PlanningProblem, TargetObject

__all__ = [
    "DroppedTarget",
    "TemporalConfig",
    "TemporalResult",
    "TimeBreakdown",
    "enforce_time_budget",
    "sequence_time",
    "usage_posterior",
]

log = logging.getLogger(__name__)

Replan = Callable[[Sequence[Subtask], PlanningProblem, int], list[Subtask]]


@dataclass(frozen=True)
class TemporalConfig:
    """Constants of the temporal level.

    Attributes:
        max_spatial_replans: I_max, how many times the spatial level may re-plan before a target
            is dropped. The paper gives no value; 2 (the first re-plan uses new local-search kicks,
            the second confirms the plateau).
        prior_shape: a0 of the Gamma prior on the daily use rate. 1 with ``prior_rate_per_day`` 1
            is an exponential prior of mean one use per day: weak, so a few days of history
            dominate it. An assumption.
        prior_rate_per_day: b0 of the Gamma prior in [day] (pseudo-days of observation).
    """

    max_spatial_replans: int = 2
    prior_shape: float = 1.0
    prior_rate_per_day: float = 1.0

    def __post_init__(self) -> None:
        if not isinstance(self.max_spatial_replans, int) or self.max_spatial_replans < 0:
            raise InvalidArgumentError(
                f"max_spatial_replans must be an int >= 0, got {self.max_spatial_replans!r}"
            )
        for name in ("prior_shape", "prior_rate_per_day"):
            v = getattr(self, name)
            if not isinstance(v, (int, float)) or not math.isfinite(v) or v <= 0:
                raise InvalidArgumentError(f"{name} must be a finite number > 0, got {v!r}")


@dataclass(frozen=True)
class TimeBreakdown:
    """Planned duration of a sequence, all in [s] (path in [m])."""

    path_length_m: float
    travel_s: float
    arm_s: float
    dwell_s: float
    perception_s: float
    lamp_s: float

    @property
    def total_s(self) -> float:
        """The total planned time in [s]."""
        return self.travel_s + self.arm_s + self.dwell_s + self.perception_s + self.lamp_s


@dataclass(frozen=True)
class DroppedTarget:
    """A target the temporal level removed.

    Attributes:
        object_id: The target.
        p_used: Posterior predictive probability that it is used on the next day.
        rate_per_day: Posterior mean of its daily use rate.
        overrun_s: How far over T_max the sequence was when it was dropped, in [s].
        reason: A sentence for the report.
    """

    object_id: str
    p_used: float
    rate_per_day: float
    overrun_s: float
    reason: str


@dataclass(frozen=True)
class TemporalResult:
    """Outcome of the temporal level.

    Attributes:
        sequence: The adjusted sequence (the input when it fits).
        problem: The problem after the drops (the input problem when nothing was dropped).
        gradient_s: ∇L_temporal of the *input* sequence: max(0, total − T_max) in [s].
        time: Time breakdown of the adjusted sequence.
        dropped: Targets removed, in order.
        spatial_replans: How many re-plans the spatial level was asked for.
        feasible: Whether the adjusted sequence fits T_max (always True without a budget).
    """

    sequence: list[Subtask]
    problem: PlanningProblem
    gradient_s: float
    time: TimeBreakdown
    dropped: tuple[DroppedTarget, ...]
    spatial_replans: int
    feasible: bool


def sequence_time(sequence: Sequence[Subtask], problem: PlanningProblem) -> TimeBreakdown:
    """Planned duration of a sequence on a problem (unknown targets cost nothing but travel)."""
    arm = dwell = perceive = lamp = 0.0
    for step in sequence:
        if step.op is Op.DISINFECT and problem.has_surface(str(step.target)):
            surf = problem.surface(str(step.target))
            arm += surf.arm_time_s
            dwell += surf.dwell_s if step.dwell_s is None else step.dwell_s
        elif step.op is Op.PERCEIVE:
            perceive += problem.perception_time_s
        elif step.op in (Op.UVC_ON, Op.UVC_OFF):
            lamp += problem.lamp_switch_time_s
    nodes = sequence_nodes(sequence, problem)
    return TimeBreakdown(
        path_length_m=problem.path_length_m(nodes),
        travel_s=problem.path_time_s(nodes),
        arm_s=arm,
        dwell_s=dwell,
        perception_s=perceive,
        lamp_s=lamp,
    )


def usage_posterior(
    target: TargetObject, config: TemporalConfig | None = None
) -> tuple[float, float]:
    """(P(used at least once on the next day), posterior mean daily rate) of a target."""
    config = config or TemporalConfig()
    shape = config.prior_shape + sum(target.usage_history)
    rate = config.prior_rate_per_day + len(target.usage_history)
    p_used = 1.0 - (rate / (rate + 1.0)) ** shape
    return p_used, shape / rate


def _service_time_s(sequence: Sequence[Subtask], problem: PlanningProblem, oid: str) -> float:
    """Time saved in [s] by removing one object's steps (travel saving included)."""
    before = sequence_time(sequence, problem).total_s
    after = sequence_time(remove_objects(sequence, [oid]), problem).total_s
    return before - after


def _least_used(
    sequence: Sequence[Subtask], problem: PlanningProblem, config: TemporalConfig
) -> tuple[tuple[float, float, str], TargetObject, float, float] | None:
    """(sort key, target, P(used), rate) of the target to drop first, or None when none is left."""
    present = {object_of(s.target) for s in sequence if s.target is not None}
    best: tuple[tuple[float, float, str], TargetObject, float, float] | None = None
    for t in problem.targets:
        if t.object_id not in present:
            continue
        p_used, rate = usage_posterior(t, config)
        key = (p_used, -_service_time_s(sequence, problem, t.object_id), t.object_id)
        if best is None or key < best[0]:
            best = (key, t, p_used, rate)
    return best


def enforce_time_budget(
    sequence: Sequence[Subtask],
    problem: PlanningProblem,
    replan: Replan,
    config: TemporalConfig | None = None,
) -> TemporalResult:
    """Algorithm 3: fit a logic-valid sequence into T_max.

    Args:
        sequence: A logic-valid sequence (the spatial level's output).
        problem: Its problem; ``time_budget_s`` None means no constraint.
        replan: The spatial level: ``replan(sequence, problem, i)`` returns a logic-valid,
            re-optimized sequence for re-plan number ``i`` (0-based).
        config: I_max and the usage prior.
    """
    config = config or TemporalConfig()
    seq = list(sequence)
    time = sequence_time(seq, problem)
    budget = problem.time_budget_s
    if budget is None or time.total_s <= budget:
        return TemporalResult(seq, problem, 0.0, time, (), 0, True)
    gradient = time.total_s - budget
    replans = 0
    dropped: list[DroppedTarget] = []
    while time.total_s > budget:
        if replans < config.max_spatial_replans and not dropped:
            seq = replan(seq, problem, replans)
            replans += 1
        else:
            pick = _least_used(seq, problem, config)
            if pick is None:  # nothing left to drop; cannot happen with budget > 0
                break
            _, target, p_used, rate = pick
            overrun = time.total_s - budget
            reason = (
                f"plan {time.total_s:.1f} s exceeds T_max {budget:.1f} s by {overrun:.1f} s after "
                f"{replans} spatial re-plans; {target.object_id!r} is the least likely used "
                f"(P(use tomorrow) = {p_used:.3f}, rate {rate:.2f}/day)"
            )
            log.info("temporal: dropping %s: %s", target.object_id, reason)
            dropped.append(DroppedTarget(target.object_id, p_used, rate, overrun, reason))
            problem = problem.without([target.object_id])
            seq = repair(
                remove_objects(seq, [target.object_id]), problem
            )  # back to the logic level
            seq = replan(seq, problem, replans)  # re-enter the spatial level
            replans += 1
        time = sequence_time(seq, problem)
    return TemporalResult(
        seq, problem, gradient, time, tuple(dropped), replans, time.total_s <= budget
    )
