"""The env's side of executing one subtask: the executor call, its events, the env's rules.

:func:`execute` runs a decoded subtask through :meth:`gat_sim.executor.Executor.execute` on the
episode's true scene, unless the time budget is spent or the subtask's object was removed since
the prior map (``known_target``, not executed; a PERCEIVE of it runs and finds it gone: the
knowledge marks it absent and ``object_missing`` is reported, no violation). It copies the FSM's violations into the ledger,
turns the FSM's reported transitions into ``info["events"]``, and checks the env's rules on the
result (:class:`gat_sim.rules.Rule`: ``each_surface_once``, ``target_reachable``,
``dwell_meets_dose``; and ``time_budget``). A PERCEIVE updates the knowledge view with the true
pose (the ground-truth stand-in for perception) in ``with_prior``; in ``no_prior`` and
``zero_shot`` the vision system's results (:func:`envs.perceived.absorb_perception`), and the
perceived objects' ids are targets like the true ones (their surfaces are the measured planes).
A with-prior PERCEIVE of a candidate region reveals the object the map lacks there
(:func:`envs.discovered.absorb_discovery`).

A plan's DISINFECT ``dwell_s`` is made on an estimate's viewpoints
(:func:`envs.planner_inputs.sweep_estimates`: the believed room, no people, from the object's
approach pose), whose lamp-on time is the surface's dwell basis (``Episode.dwell_basis_s``: the
last estimate the planner was given, or a plan file's ``dwell_basis_s``). The sweep the executor
plans from where the robot stands may pick other viewpoints (another stand-off or grid: a
candidate the estimate found free collides here, or the knowledge changed since the plan), so
the dwell is scaled by the two lamp-on times (:func:`retimed`) and what the plan meant (its dose,
short or not) is what executes. Seed 12's ``hand_trainer_00/grip_bar`` ended at 66.7 % of its
dose from ``gat-sim plan`` then ``rollout``: the plan's 0.15 m sweep (21.9 s) had become a
0.20 m one (30.0 s) in both the rollout's estimate and its execution.
"""

from __future__ import annotations

import dataclasses
from typing import Any

from envs import planner_inputs
from envs.discovered import absorb_discovery
from envs.episode import Episode
from envs.perceived import absorb_perception
from gat_sim.errors import PhysicsError, UnknownNameError, UnreachableError
from gat_sim.executor import ExecutorConfig, SubtaskResult
from gat_sim.fsm import ExecEvent
from gat_sim.rules import Rule
from gat_sim.tasks import Op, Subtask, object_of

__all__ = ["REPORTED_FSM_EVENTS", "execute", "retimed", "scene_events"]

#: FSM events reported in ``info["events"]`` (the others are progress within a subtask).
REPORTED_FSM_EVENTS = frozenset(
    {
        ExecEvent.BYSTANDER_ENTERED,
        ExecEvent.BYSTANDER_CLEARED,
        ExecEvent.PATH_BLOCKED,
        ExecEvent.OBJECT_MOVED,
        ExecEvent.IK_FAILED,
        ExecEvent.TIME_BUDGET_EXCEEDED,
        ExecEvent.PHYSICS_ERROR,
    }
)
_NOT_FAILURES = (ExecEvent.BYSTANDER_ENTERED, ExecEvent.BYSTANDER_CLEARED)


def execute(
    ep: Episode, config: ExecutorConfig, subtask: Subtask, events: list[dict[str, Any]]
) -> tuple[SubtaskResult | None, bool]:
    """Run ``subtask`` in the episode (see the module docstring).

    Args:
        ep: The episode (its step counter is the subtask's position).
        config: The executor's configuration (its time budget is set to what remains).
        subtask: The decoded subtask.
        events: ``info["events"]`` of the step, appended to.

    Returns:
        ``(result, truncated)``: the executor's result (None when the subtask was not run) and
        whether the time budget ran out.
    """
    ex, ledger, step = ep.executor, ep.ledger, ep.steps
    if ledger.over_budget(ex):
        return None, True
    if (
        subtask.object_id is not None
        and subtask.object_id not in ep.scene.object_ids
        and subtask.object_id not in _measured_objects(ep)
        and subtask.op is not Op.PERCEIVE  # looking for it is how the robot finds it gone
    ):
        _refuse_missing(ep, subtask, events)
        return None, False
    target = str(subtask.target)
    if (
        subtask.op is Op.DISINFECT
        and target in ledger.swept
        and ledger.disinfected.get(target, False)
    ):
        # A repeat: its own earlier DISINFECT ran and it is at Φ_target. A surface a
        # neighbour's sweep happened to dose fully is not one (plan → rollout seed 3 at the
        # open-loop reserve: hand_trainer_02/top's 132 s sweep brought its grip_bar to 72
        # mJ/cm² before the grip_bar's own 22 s DISINFECT, which then ran as planned).
        ledger.record(
            Rule.EACH_SURFACE_ONCE.value,
            step,
            f"DISINFECT {subtask.target}: the surface was already disinfected by an earlier "
            f"DISINFECT of it",
            ex.time_s,
        )
    remaining = ledger.time_budget_s - ledger.planning_s
    ex.config = dataclasses.replace(config, time_budget_s=max(remaining, 1e-9))
    n_hist = len(ex.fsm.history)
    try:
        result = ex.execute(retimed(ep, config, subtask), step)
    except PhysicsError as err:
        events.append(
            {
                "kind": ExecEvent.PHYSICS_ERROR.value,
                "source": "fsm",
                "time_s": ex.time_s,
                "step": step,
                "target": subtask.target,
                "message": str(err),
            }
        )
        ledger.failed = True
        ledger.absorb_fsm(ex.fsm)
        return None, False
    ledger.absorb_fsm(ex.fsm)
    if subtask.op is Op.DISINFECT:
        ledger.swept.add(target)
    if subtask.op is Op.PERCEIVE and ep.perception is not None:
        absorb_perception(ep)
    elif (
        subtask.op is Op.PERCEIVE
        and ExecEvent.PERCEIVED in result.events
        and str(subtask.target) in ep.knowledge.region_ids
    ):
        absorb_discovery(ep, str(subtask.target), events)  # a with-prior candidate
    for tr in ex.fsm.history[n_hist:]:
        if tr.event in REPORTED_FSM_EVENTS:
            events.append(
                {
                    "kind": tr.event.value,
                    "source": "fsm",
                    "time_s": tr.time_s,
                    "step": step,
                    "target": subtask.target,
                    "message": result.message if tr.event not in _NOT_FAILURES else "",
                }
            )
    return result, _judge(ep, subtask, result, events)


def _measured_objects(ep: Episode) -> set[str]:
    """Ids of the perceived objects the executor has measured surfaces of."""
    return {object_of(s) for s in ep.executor.measured_surfaces}


def scene_events(ep: Episode) -> list[dict[str, Any]]:
    """Scene events (objects moved) that came due since the last report."""
    due = [e for e in ep.scene.events if e.time_s <= ep.executor.time_s]
    new = [{"kind": "object_moved", "source": "scene", **e.to_json()} for e in due]
    ep.reported_events, new = len(due), new[ep.reported_events :]
    return new


def _refuse_missing(ep: Episode, subtask: Subtask, events: list[dict[str, Any]]) -> None:
    """A subtask on an object removed since the prior: ``known_target``, not executed."""
    oid, t = str(subtask.object_id), ep.executor.time_s
    ep.ledger.record(
        Rule.KNOWN_TARGET.value,
        ep.steps,
        f"{subtask.op.value} {subtask.target}: {oid} is not in the room (removed "
        f"since the prior map was made)",
        t,
    )
    events.append({"kind": "object_missing", "source": "env", "object_id": oid, "time_s": t})
    if oid in ep.knowledge.object_ids:
        ep.knowledge = ep.knowledge.perceived(oid, None, t)


def retimed(ep: Episode, config: ExecutorConfig, subtask: Subtask) -> Subtask:
    """``subtask`` with its ``dwell_s`` scaled from the sweep its plan was made on (its surface's
    ``ep.dwell_basis_s``, else a fresh estimate) to the sweep from where the robot stands
    (module docstring); unchanged when there is no sweep from here."""
    if subtask.op is not Op.DISINFECT or subtask.dwell_s is None:
        return subtask
    sid = str(subtask.target)
    try:
        here = ep.executor.sweeps.plan(sid)
        basis = ep.dwell_basis_s.get(sid)
        if basis is None:
            est = planner_inputs.sweep_estimates(ep, config, [sid])[sid]
            basis = float(est["dwell_s"]) if est["reachable"] else None
    except (UnreachableError, UnknownNameError):
        return subtask  # no sweep from here (the executor looks elsewhere) or not known
    if basis is None or not basis > 0 or here.irradiation_time_s == basis:
        return subtask
    return dataclasses.replace(subtask, dwell_s=subtask.dwell_s * here.irradiation_time_s / basis)


def _judge(
    ep: Episode, subtask: Subtask, result: SubtaskResult, events: list[dict[str, Any]]
) -> bool:
    """The env's rules on an executed subtask; whether it ran out of the time budget."""
    ex, ledger, step = ep.executor, ep.ledger, ep.steps
    truncated = False
    for ev in result.events:
        if ev in (ExecEvent.PATH_BLOCKED, ExecEvent.IK_FAILED):
            ledger.record(
                Rule.TARGET_REACHABLE.value,
                step,
                f"{subtask.op.value} {subtask.target or subtask.pose}: {result.message}",
                ex.time_s,
            )
        if ev is ExecEvent.TIME_BUDGET_EXCEEDED:
            truncated = True
            ledger.record(
                Rule.TIME_BUDGET.value, step, result.message or "time budget exceeded", ex.time_s
            )
    if subtask.op is Op.PERCEIVE and ExecEvent.PERCEIVED in result.events:
        oid = str(subtask.object_id)
        if oid in ep.knowledge.object_ids and oid not in _measured_objects(ep):
            true = {o.id: o for o in ep.scene.objects_at(ex.time_s)}.get(oid)
            ep.knowledge = ep.knowledge.perceived(oid, true, ex.time_s)
            if true is None:
                events.append(
                    {
                        "kind": "object_missing",
                        "source": "env",
                        "object_id": oid,
                        "time_s": ex.time_s,
                    }
                )
    target = str(subtask.target)
    if (
        subtask.op is Op.DISINFECT
        and ExecEvent.DOSE_REACHED in result.events
        and target in ledger.fraction
    ):
        ex.dose.flush(ex.data)
        if not ex.dose.disinfected()[target]:
            frac = ex.dose.surface_dose_fraction()[target]
            ledger.record(
                Rule.DWELL_MEETS_DOSE.value,
                step,
                f"DISINFECT {target} ended with {100 * frac:.1f} % of its area at "
                f"{ledger.target_mj_per_cm2} mJ/cm²",
                ex.time_s,
            )
    return truncated
