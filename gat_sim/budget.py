"""The task's time budget T_max: its default, its bound, and what "no budget" is.

One owner for the budget of a disinfection task, read by the executor, the knowledge view, the
environment, the planning problem's builder and the command line.

- **No budget is ``None``** everywhere (``gat_sim``, ``planners``, ``envs``, ``experiments``);
  ``math.inf`` never stands for it, so a budget survives a JSON round trip unchanged.
- The default, 60 min, is an assumption: the paper states a budget T_max but gives no number. A
  one-hour slot is what a cleaning round of an elderly-care training room gets between sessions,
  and on the default scene (seed 0) "disinfect everything" (45 surfaces) plans to about 57 min,
  so the default binds only on the largest tasks.
- The bound, 24 h, keeps a mistyped budget (minutes given as seconds) an error rather than an
  episode that never ends.
"""

from __future__ import annotations

import math

from gat_sim.errors import InvalidArgumentError

__all__ = [
    "DEFAULT_TIME_BUDGET_S",
    "MAX_TIME_BUDGET_S",
    "SECONDS_PER_MINUTE",
    "check_time_budget_s",
]

#: Default time budget T_max of a disinfection task [s] (60 min; see the module docstring).
DEFAULT_TIME_BUDGET_S = 3600.0
#: Largest time budget accepted [s] (24 h).
MAX_TIME_BUDGET_S = 86400.0
#: [s/min], for the budgets and task times the command line and the metrics state in minutes.
SECONDS_PER_MINUTE = 60.0


def check_time_budget_s(value: object, name: str = "time_budget_s") -> float | None:
    """``value`` as a time budget [s]: a finite number in (0, :data:`MAX_TIME_BUDGET_S`], or None
    for no budget.

    Raises:
        InvalidArgumentError: anything else (a bool, a string, NaN, inf, <= 0, too large); the
            message names ``name``, the value and the valid range.
    """
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise InvalidArgumentError(
            f"{name} must be a number of seconds in (0, {MAX_TIME_BUDGET_S:g}] or None, "
            f"got {value!r}"
        )
    v = float(value)
    if not (math.isfinite(v) and 0 < v <= MAX_TIME_BUDGET_S):
        raise InvalidArgumentError(
            f"{name} must be in (0, {MAX_TIME_BUDGET_S:g}] s or None (no budget), got {value!r}"
        )
    return v
