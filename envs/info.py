"""The ``info`` dict of ``gat_sim/Disinfection-v0``: one schema at reset and at every step.

Every ``info``, the reset's included, has the keys of :data:`INFO_KEYS`, each always of the same
type, so vector envs can batch a reset beside a step (Gymnasium's ``_add_info`` builds its
arrays from the first env's value; a ``None`` beside a dict breaks it). Only ``metrics`` is
added, on the step that ends the episode.

- ``step`` (int): steps taken so far (0 at reset).
- ``subtask`` (dict): the step's subtask as JSON (:meth:`gat_sim.tasks.Subtask.to_json`);
  ``{}`` at reset, on END and for an action that did not decode.
- ``accepted`` (bool): the FSM accepted the subtask (True on END; False at reset).
- ``fsm_state`` (str), ``fsm_events`` (list of str): the FSM's state after the step and the
  events the subtask fired.
- ``violations`` (list of dict: rule, level, step, message, time_s): this step's;
  ``violations_by_rule`` and ``violations_by_level`` (dict of int, every rule / level present)
  and ``rule_violation_count`` (int): so far. The interlock's stops
  (:data:`gat_sim.rules.INTERLOCK_STOP_RULES`) are not violations: ``safety_stops`` (int) counts
  them so far, ``lamp_exposure_s`` (float) is the lamp-on time with a person inside the safety
  radius beyond the interlock's reaction time (:class:`gat_sim.safety.ExposureMeter`).
- ``events`` (list of dict, each with ``kind``, ``source`` and ``time_s``): this step's:
  ``object_moved`` from the scene's schedule; ``bystander_entered`` / ``bystander_cleared``,
  ``path_blocked``, ``ik_failed``, ``object_moved`` (the target moved during its subtask),
  ``time_budget_exceeded``, ``physics_error`` from the FSM; ``object_missing`` from the env,
  and ``object_added`` / ``candidate_dropped`` (with ``region``, ``xy``; the latter a
  ``reason``) after a with-prior PERCEIVE of a candidate region (:mod:`envs.discovered`).
- ``dose_map`` (dict by surface id): per requested or tracked surface ``fraction`` at
  Φ_target, ``min_mj_per_cm2`` [mJ/cm²], ``disinfected``.
- ``subtask_result`` (dict of :data:`SUBTASK_RESULT_KEYS`): ``executed`` (bool: the executor
  ran the subtask), ``start_time_s``, ``end_time_s``, ``planned_time_s``, ``lamp_on_s``,
  ``paused_s`` [s] (float), ``state`` (str), ``message`` (str). When nothing was executed
  (reset, END, a refused action) both times are the current time, the durations 0 and the
  state the FSM's.
- ``execution_time_s``, ``planning_time_s`` [s], ``task_time_min`` [min] (float).
- ``reward_terms`` (dict of float, every term of :data:`envs.rewards.REWARD_TERMS`; all 0 at
  reset): they sum exactly to the reward.
- ``knowledge`` (dict): the knowledge view now, as JSON (changes with PERCEIVE).
- ``target_table``, ``requested`` (list of str), ``instruction`` (str), ``scenario`` (str),
  ``scene_seed`` (int): fixed for the episode (the seed is for logs: a planner must read
  ``knowledge`` only, since the seed regenerates the hidden scene).
- ``metrics`` (dict, the final step only): see the env's ``Episode End``; its
  ``requested_missing`` lists the requested surfaces of objects no longer in the room.

``info`` is the evaluator's view and holds ground truth (scene events with the new poses,
doses); the planner's view is ``knowledge`` (plus what the robot itself observes: the FSM's
events and the observation).
"""

from __future__ import annotations

from typing import Any

from envs.episode import Episode
from envs.rewards import REWARD_TERMS
from gat_sim.executor import SubtaskResult
from gat_sim.tasks import Subtask

__all__ = ["INFO_KEYS", "SUBTASK_RESULT_KEYS", "episode_info"]

#: The keys of every ``info`` (reset and step; ``metrics`` is added at the end).
INFO_KEYS = (
    "step",
    "subtask",
    "accepted",
    "fsm_state",
    "fsm_events",
    "violations",
    "violations_by_rule",
    "violations_by_level",
    "rule_violation_count",
    "safety_stops",
    "lamp_exposure_s",
    "events",
    "dose_map",
    "subtask_result",
    "execution_time_s",
    "planning_time_s",
    "task_time_min",
    "reward_terms",
    "knowledge",
    "target_table",
    "requested",
    "instruction",
    "scenario",
    "scene_seed",
)
#: The keys of ``info["subtask_result"]``.
SUBTASK_RESULT_KEYS = (
    "executed",
    "start_time_s",
    "end_time_s",
    "planned_time_s",
    "lamp_on_s",
    "paused_s",
    "state",
    "message",
)


def episode_info(
    ep: Episode,
    *,
    subtask: Subtask | None = None,
    result: SubtaskResult | None = None,
    events: list[dict[str, Any]] | None = None,
    violations: list[dict[str, Any]] | None = None,
    terms: dict[str, float] | None = None,
    accepted: bool = False,
) -> dict[str, Any]:
    """The ``info`` of a reset (no arguments but ``ep``) or of a step (see the module docstring).

    Args:
        ep: The episode.
        subtask: The step's decoded subtask (None: none).
        result: The executor's result (None: nothing was executed).
        events: The step's events.
        violations: The step's violations.
        terms: The step's reward terms (default: every term 0).
        accepted: The FSM accepted the subtask, or the action was END.
    """
    ex, ledger = ep.executor, ep.ledger
    by_rule, by_level = ledger.counts()
    return {
        "step": int(ep.steps),
        "subtask": {} if subtask is None else subtask.to_json(),
        "accepted": bool(accepted),
        "fsm_state": ex.fsm.state.value,
        "fsm_events": [] if result is None else [e.value for e in result.events],
        "violations": [dict(v) for v in violations or ()],
        "violations_by_rule": by_rule,
        "violations_by_level": by_level,
        "rule_violation_count": len(ledger.violations),
        "safety_stops": len(ledger.safety_stops),
        "lamp_exposure_s": float(ex.control.exposure.exposure_s),
        "events": [dict(e) for e in events or ()],
        "dose_map": ledger.dose_map(ex),
        "subtask_result": _result_info(ep, result),
        "execution_time_s": float(ex.time_s),
        "planning_time_s": float(ledger.planning_s),
        "task_time_min": ep.task_time_s() / 60.0,
        "reward_terms": {k: float((terms or {}).get(k, 0.0)) for k in REWARD_TERMS},
        "knowledge": ep.knowledge_json(),
        "target_table": list(ep.table.ids),
        "requested": list(ep.requested),
        "instruction": ep.instruction,
        "scenario": ep.scenario.value,
        "scene_seed": int(ep.scene_seed),
    }


def _result_info(ep: Episode, result: SubtaskResult | None) -> dict[str, Any]:
    if result is None:
        now = float(ep.executor.time_s)
        return {
            "executed": False,
            "start_time_s": now,
            "end_time_s": now,
            "planned_time_s": 0.0,
            "lamp_on_s": 0.0,
            "paused_s": 0.0,
            "state": ep.executor.fsm.state.value,
            "message": "",
        }
    return {
        "executed": True,
        "start_time_s": float(result.start_time_s),
        "end_time_s": float(result.end_time_s),
        "planned_time_s": float(result.planned_time_s),
        "lamp_on_s": float(result.lamp_on_s),
        "paused_s": float(result.paused_s),
        "state": result.state.value,
        "message": result.message,
    }
