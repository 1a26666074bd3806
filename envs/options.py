"""The reset options of ``gat_sim/Disinfection-v0``, checked once into one typed object.

See the ``Arguments`` section of :class:`envs.disinfection.DisinfectionEnv` for what each option
means. :meth:`ResetOptions.parse` refuses unknown names (listing the valid ones) and values of
the wrong kind (naming the bad value) with :class:`gat_sim.errors.InvalidArgumentError`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from gat_sim.budget import DEFAULT_TIME_BUDGET_S, MAX_TIME_BUDGET_S, SECONDS_PER_MINUTE
from gat_sim.errors import InvalidArgumentError
from gat_sim.knowledge import Scenario, check_scenario

__all__ = [
    "DEFAULT_TIME_BUDGET_MIN",
    "MAX_TIME_BUDGET_MIN",
    "MOVE_EVENT_SPAN_FRACTION",
    "RESET_OPTIONS",
    "ResetOptions",
    "check_seconds",
]

#: Default time budget [min]. The paper reports average task times of 37-63 min (Table I) and
#: no budget; one hour is used.
DEFAULT_TIME_BUDGET_MIN = DEFAULT_TIME_BUDGET_S / SECONDS_PER_MINUTE
#: Longest time budget an episode accepts [min] (one day); observations are bounded by twice it.
MAX_TIME_BUDGET_MIN = MAX_TIME_BUDGET_S / SECONDS_PER_MINUTE
#: Share of the time budget over which the move events (``n_events``) are drawn [-]: the
#: *expected task span*. Assumption, stated here where the scene's dynamics options are defined:
#: a task planned to fit its budget ends well before it (the default demo's tasks take 21-35 min
#: of the 60 min budget on seeds 0-9, issue 12), so events drawn over the whole budget would
#: mostly fire after the task is over; drawn over the first 40 % (24 min of 60) they land while
#: the robot still works. A shorter task can still end before its events.
MOVE_EVENT_SPAN_FRACTION = 0.4
#: The reset options' names.
RESET_OPTIONS = (
    "scenario",
    "scene_seed",
    "n_objects",
    "n_bystanders",
    "prior_moved",
    "prior_added",
    "prior_removed",
    "n_events",
    "instruction",
    "surfaces",
    "time_budget_min",
    "planning_time_s",
)


@dataclass(frozen=True)
class ResetOptions:
    """Checked reset options (None: the env's default; counts default to 0; ``instruction`` ""
    for none)."""

    scenario: Scenario
    scene_seed: int | None
    n_objects: int | None
    n_bystanders: int
    prior_moved: int
    prior_added: int
    prior_removed: int
    n_events: int
    instruction: str
    surfaces: Sequence[str] | None
    time_budget_min: float
    planning_time_s: float

    @classmethod
    def parse(cls, options: Mapping[str, Any] | None) -> ResetOptions:
        """Check ``options`` (a ``reset(options=...)`` dict; None for none).

        Raises:
            InvalidArgumentError: an unknown option, or a value of the wrong kind or range.
            UnknownNameError: an unknown scenario (lists the valid ones).
        """
        opts = dict(options or {})
        unknown = sorted(set(opts) - set(RESET_OPTIONS))
        if unknown:
            raise InvalidArgumentError(
                f"unknown reset options {unknown}; valid: {list(RESET_OPTIONS)}"
            )
        scenario = check_scenario(opts.get("scenario", Scenario.WITH_PRIOR))
        budget_min = opts.get("time_budget_min", DEFAULT_TIME_BUDGET_MIN)
        if not (
            isinstance(budget_min, (int, float))
            and not isinstance(budget_min, bool)
            and 0 < budget_min <= MAX_TIME_BUDGET_MIN
        ):
            raise InvalidArgumentError(
                f"options['time_budget_min'] must be in (0, {MAX_TIME_BUDGET_MIN}] min, "
                f"got {budget_min!r}"
            )
        planning_s = opts.get("planning_time_s", 0.0)
        check_seconds("options['planning_time_s']", planning_s)
        return cls(
            scenario=scenario,
            scene_seed=_seed(opts.get("scene_seed")),
            n_objects=opts.get("n_objects"),
            n_bystanders=_count(opts, "n_bystanders"),
            prior_moved=_count(opts, "prior_moved"),
            prior_added=_count(opts, "prior_added"),
            prior_removed=_count(opts, "prior_removed"),
            n_events=_count(opts, "n_events"),
            instruction=_instruction(opts.get("instruction")),
            surfaces=opts.get("surfaces"),
            time_budget_min=float(budget_min),
            planning_time_s=float(planning_s),
        )


def check_seconds(name: str, value: object) -> None:
    """Refuse ``value`` unless it is a finite number of seconds >= 0."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise InvalidArgumentError(f"{name} must be a number of seconds >= 0, got {value!r}")
    if not (math.isfinite(value) and value >= 0):
        raise InvalidArgumentError(f"{name} must be a number of seconds >= 0, got {value!r}")


def _seed(value: object) -> int | None:
    """A scene seed: None (drawn from the env's ``np_random``) or an integer (range checked by
    :func:`gat_sim.scene.sample_scene`); a float, even 2.0, is refused, not truncated."""
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise InvalidArgumentError(
            f"options['scene_seed'] must be a non-negative integer, got {value!r}"
        )
    return int(value)


def _instruction(value: object) -> str:
    """The instruction: "" for none (the default, also given as None or ""), else a string with
    a word in it; another type, or a string of blanks only, is refused, not stored as text."""
    if value is None or value == "":
        return ""
    if not isinstance(value, str) or not value.strip():
        raise InvalidArgumentError(
            "options['instruction'] must be a non-empty string (or None or '' for no "
            f"instruction), got {value!r}"
        )
    return value


def _count(options: Mapping[str, Any], name: str) -> int:
    v = options.get(name, 0)
    if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 0:
        raise InvalidArgumentError(f"options[{name!r}] must be a non-negative integer, got {v!r}")
    return int(v)
