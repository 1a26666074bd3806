"""When a step of ``gat_sim/Disinfection-v0`` ends its episode, and the end-of-task checks.

:func:`step_end` decides after each step: *terminated* when the agent chose END, the execution
failed (the FSM is FAILED), or every requested surface is at Φ_target with the lamp off and the
robot idle; *truncated* when the time budget is spent (a ``time_budget`` violation, recorded once)
or the episode reached its most subtasks. At either end it runs the ledger's end-of-task checks,
whose violations count in that step.
"""

from __future__ import annotations

from envs.episode import Episode
from envs.ledger import DoseUpdate
from gat_sim.budget import SECONDS_PER_MINUTE
from gat_sim.fsm import ExecState
from gat_sim.rules import Rule

__all__ = ["step_end"]


def step_end(
    ep: Episode,
    step: int,
    n_viol: int,
    end: bool,
    truncated: bool,
    dose: DoseUpdate,
    max_subtasks: int,
) -> tuple[bool, bool]:
    """(terminated, truncated) after step ``step`` (``n_viol``: the violations recorded before
    it; ``end``: the agent chose END; ``truncated``: the execution ran past the budget; ``dose``:
    the step's dose update); runs the end-of-task checks at an end."""
    ex, ledger = ep.executor, ep.ledger
    if ex.fsm.state is ExecState.FAILED and not truncated:
        ledger.failed = True
    if ledger.over_budget(ex) and not ledger.failed:
        truncated = True
    if truncated and not any(
        v["rule"] == Rule.TIME_BUDGET.value for v in ledger.violations[n_viol:]
    ):
        ledger.record(
            Rule.TIME_BUDGET.value,
            step,
            f"task time {ep.task_time_s() / SECONDS_PER_MINUTE:.2f} min reached the budget "
            f"{ledger.time_budget_s / SECONDS_PER_MINUTE:.2f} min",
            ex.time_s,
        )
    terminated = (
        end
        or ledger.failed
        or (dose.all_done and not ex.fsm.lamp_on and ex.fsm.state is ExecState.IDLE)
    )
    if not terminated and not truncated and ep.steps >= max_subtasks:
        truncated = True
    if terminated or truncated:
        # End-of-sequence checks sit at position len(sequence), as in the planner's logic.
        ledger.finish(ex, ep.steps - 1 if end else ep.steps)
    return bool(terminated), bool(truncated)
