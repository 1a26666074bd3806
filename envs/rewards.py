"""The reward of ``gat_sim/Disinfection-v0``: weighted terms that sum exactly to the reward.

One step's reward is the sum of five weighted terms (:class:`RewardConfig` holds the weights),
reported one by one in ``info["reward_terms"]`` under :data:`REWARD_TERMS`:

- ``dose_progress``: + the area fraction newly at Φ_target, summed over the requested surfaces;
- ``surface_done``: + per requested surface that became disinfected in the step;
- ``time``: - per minute of task time spent in the step (execution plus planning) [1/min];
- ``violations``: - per rule violation recorded in the step;
- ``success``: + at a successful end of the episode.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

from gat_sim.errors import InvalidArgumentError

if TYPE_CHECKING:
    from envs.episode import Episode
    from envs.ledger import DoseUpdate

__all__ = ["REWARD_TERMS", "RewardConfig", "reward_terms", "step_reward"]

#: The names of the reward terms, in the order ``info["reward_terms"]`` lists them.
REWARD_TERMS = ("dose_progress", "surface_done", "time", "violations", "success")


@dataclass(frozen=True)
class RewardConfig:
    """Weights of the reward terms (``info["reward_terms"]`` holds each weighted term).

    Attributes:
        dose_progress: Per requested surface, per unit of its area fraction newly at Φ_target.
        surface_done: Per requested surface that becomes disinfected.
        time_per_min: Penalty per minute of task time (execution plus planning) [1/min].
        violation: Penalty per rule violation.
        success: Bonus when the episode ends successfully.
    """

    dose_progress: float = 1.0
    surface_done: float = 1.0
    time_per_min: float = 0.05
    violation: float = 1.0
    success: float = 10.0

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
                raise InvalidArgumentError(
                    f"reward weight {f.name} must be finite and >= 0, got {v!r}"
                )


def reward_terms(
    config: RewardConfig,
    *,
    dose_progress: float,
    surfaces_done: int,
    task_time_spent_s: float,
    violations: int,
    success: bool,
) -> dict[str, float]:
    """The weighted terms of one step, keyed by :data:`REWARD_TERMS`.

    Args:
        config: The weights.
        dose_progress: Area fraction newly at Φ_target, summed over the requested surfaces.
        surfaces_done: Requested surfaces that became disinfected in the step.
        task_time_spent_s: Task time (execution plus planning) spent in the step [s].
        violations: Rule violations recorded in the step.
        success: The episode ended successfully in the step.
    """
    return {
        "dose_progress": config.dose_progress * dose_progress,
        "surface_done": config.surface_done * surfaces_done,
        "time": 0.0 - config.time_per_min * task_time_spent_s / 60.0,
        "violations": 0.0 - config.violation * violations,
        "success": config.success if success else 0.0,
    }


def step_reward(
    config: RewardConfig, ep: Episode, dose: DoseUpdate, n_viol: int, ended: bool
) -> tuple[float, dict[str, float]]:
    """One step's reward and its terms (:func:`reward_terms`; they sum to it), from the episode:
    its dose update ``dose``, the violations recorded since ``n_viol``, the task time since the
    last step (kept in ``ep.last_task_s``), and success when the step ``ended`` the episode."""
    task_s = ep.task_time_s()
    terms = reward_terms(
        config,
        dose_progress=dose.progress,
        surfaces_done=dose.newly_done,
        task_time_spent_s=task_s - ep.last_task_s,
        violations=len(ep.ledger.violations) - n_viol,
        success=ended and ep.ledger.success(ep.executor),
    )
    ep.last_task_s = task_s
    return float(sum(terms.values())), terms
