"""The ``info`` dict of ``gat_sim/Disinfection-v0``.

``info`` every step: ``step`` (steps taken so far), ``subtask`` (its JSON, None for END or an
action that did not decode), ``accepted``, ``fsm_state``, ``fsm_events``, ``violations`` (this
step: rule, level, step, message, time_s), ``violations_by_rule`` and ``violations_by_level``
(so far, every rule / level present), ``rule_violation_count`` (so far), ``events`` (this step,
each with ``kind``, ``source`` and ``time_s``: ``object_moved`` from the scene's schedule;
``bystander_entered`` / ``bystander_cleared``, ``path_blocked``, ``ik_failed``, ``object_moved``
(the target moved during its subtask), ``time_budget_exceeded``, ``physics_error`` from the FSM;
``object_missing`` from the env), ``dose_map`` (per requested or tracked surface: fraction at
Φ_target, min dose [mJ/cm²], disinfected), ``subtask_result`` (start and end time, planned time,
lamp-on time, paused time [s], final state, message), ``execution_time_s``, ``planning_time_s``,
``task_time_min``, ``reward_terms``; at reset also ``knowledge`` (the knowledge view as JSON),
``target_table``, ``requested``, ``instruction``, ``scenario``, ``scene_seed`` (for logs: a
planner must read ``knowledge`` only, since the seed regenerates the hidden scene); at the end
``metrics`` (whose ``requested_missing`` lists the requested surfaces of objects no longer in
the room).

``info`` is the evaluator's view and holds ground truth (scene events with the new poses,
doses); the planner's view is ``knowledge`` (plus what the robot itself observes: the FSM's
events and the observation).
"""

from __future__ import annotations

from typing import Any

from envs.episode import Episode
from gat_sim.executor import SubtaskResult
from gat_sim.tasks import Subtask

__all__ = ["step_info"]


def step_info(
    ep: Episode,
    subtask: Subtask | None,
    result: SubtaskResult | None,
    events: list[dict[str, Any]],
    violations: list[dict[str, Any]],
    terms: dict[str, float],
    accepted: bool,
) -> dict[str, Any]:
    """The ``info`` of a step (see the module docstring)."""
    ex, ledger = ep.executor, ep.ledger
    by_rule, by_level = ledger.counts()
    return {
        "step": int(ep.steps),
        "subtask": None if subtask is None else subtask.to_json(),
        "accepted": bool(accepted),
        "fsm_state": ex.fsm.state.value,
        "fsm_events": [] if result is None else [e.value for e in result.events],
        "violations": [dict(v) for v in violations],
        "violations_by_rule": by_rule,
        "violations_by_level": by_level,
        "rule_violation_count": len(ledger.violations),
        "events": [dict(e) for e in events],
        "dose_map": ledger.dose_map(ex),
        "subtask_result": None
        if result is None
        else {
            "start_time_s": result.start_time_s,
            "end_time_s": result.end_time_s,
            "planned_time_s": result.planned_time_s,
            "lamp_on_s": result.lamp_on_s,
            "paused_s": result.paused_s,
            "state": result.state.value,
            "message": result.message,
        },
        "execution_time_s": ex.time_s,
        "planning_time_s": ledger.planning_s,
        "task_time_min": ep.task_time_s() / 60.0,
        "reward_terms": dict(terms),
    }
