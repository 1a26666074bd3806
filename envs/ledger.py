"""The ledger of one ``gat_sim/Disinfection-v0`` episode: violations, dose, task time, metrics.

:class:`EpisodeLedger` is the evaluator's book of an episode. It records every rule violation
(the FSM's and the interlock's, copied from :class:`gat_sim.fsm.ExecutionFSM`, and the env's own,
with its level from :data:`gat_sim.rules.RULE_LEVELS`) apart from the interlock's safety stops
(:data:`gat_sim.rules.INTERLOCK_STOP_RULES`: counted as ``safety_stops``, not in the RVC), keeps the dose bookkeeping of the
tracked surfaces (the area fraction at Φ_target and whether each is disinfected, updated once per
step from the executor's dose integrator), counts the task time (the executor's simulated time
plus the planning time, against the budget) and derives the episode's metrics from them
(``info["metrics"]``, the fields of the demo's ``summary.json``).

:class:`RequestedSurfaces` is what the ledger judges: the requested surface ids, those that
exist in the true scene, those that do not (objects removed since the prior map), and the
surfaces whose dose is integrated.
"""

from __future__ import annotations

import dataclasses
import logging
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from envs.actions import TARGET_SLOTS, TargetTable
from gat_sim.errors import InvalidArgumentError, UnknownNameError
from gat_sim.executor import Executor
from gat_sim.fsm import ExecState, ExecutionFSM
from gat_sim.knowledge import PERCEPTION_SCENARIOS, KnowledgeView
from gat_sim.rules import INTERLOCK_STOP_RULES, REPORTED_LEVELS, RULE_LEVELS, SAFETY_RULES
from gat_sim.scene import Scene

__all__ = ["DoseUpdate", "EpisodeLedger", "RequestedSurfaces"]

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class RequestedSurfaces:
    """The surfaces an episode is asked to disinfect, split by what the true scene holds.

    Attributes:
        ids: Requested surface ids (known to the knowledge view), in request order.
        existing: Those that exist in the true scene.
        missing: Those whose object is no longer in the room (removed since the prior map).
        tracked: Surfaces whose dose is integrated (``existing``, or every true surface).
        mask: (TARGET_SLOTS,) int8, 1 at the target slot of each requested surface.
    """

    ids: tuple[str, ...]
    existing: tuple[str, ...]
    missing: tuple[str, ...]
    tracked: tuple[str, ...]
    mask: np.ndarray

    @classmethod
    def select(
        cls,
        surfaces: Sequence[str] | None,
        *,
        knowledge: KnowledgeView,
        scene: Scene,
        table: TargetTable,
        track_all: bool,
    ) -> RequestedSurfaces:
        """Check and split a request (None: every known surface).

        In the perception scenarios the request is the evaluator's: true surface ids (the
        instruction grounded on the true scene, None: every true surface), checked against the
        true scene; the planner never sees it (its mask is empty: the target table holds only
        what was perceived). In ``with_prior`` the request may also name surfaces of true objects
        the prior map lacks (added since it was made): the evaluator's part of the request, the
        instruction grounded on the true scene (:func:`experiments.discovery.added_requested`),
        so that a method that never discovers them is judged on them too. The planner sees only
        the ids in the target table (:meth:`visible`; a discovered object's surfaces join it).

        Raises:
            InvalidArgumentError: ``surfaces`` is a string, or empty (a request of no surface
                would be met before the first step: success would be vacuous).
            UnknownNameError: a surface not in the knowledge view (lists the known ones).
        """
        on_truth = knowledge.scenario in PERCEPTION_SCENARIOS
        if on_truth:
            known = tuple(s.id for s in scene.surfaces())
        else:
            lacks = [o for o in scene.objects if o.id not in knowledge.object_ids]
            known = (*knowledge.surface_ids(), *(s.id for o in lacks for s in o.surfaces()))
        if surfaces is None:
            ids = tuple(known)
        else:
            if isinstance(surfaces, str):
                raise InvalidArgumentError("surfaces must be a list of surface ids, not a string")
            ids = tuple(dict.fromkeys(str(s) for s in surfaces))
            if not ids:
                raise InvalidArgumentError(
                    f"surfaces {surfaces!r} is empty: a request needs at least one surface (an "
                    "empty one would succeed at once, vacuously); None requests every known surface"
                )
            for s in ids:
                if s not in known:
                    raise UnknownNameError("surface", s, known)
        true_ids = {s.id for s in scene.surfaces()}
        existing = tuple(s for s in ids if s in true_ids)
        tracked = tuple(s.id for s in scene.surfaces()) if track_all else existing
        mask = np.zeros(TARGET_SLOTS, dtype=np.int8)
        for s in () if on_truth else ids:
            if s in table.ids:
                mask[table.slot_of(s)] = 1
        return cls(
            ids=ids,
            existing=existing,
            missing=tuple(s for s in ids if s not in true_ids),
            tracked=tracked,
            mask=mask,
        )

    def visible(self, table: TargetTable) -> tuple[str, ...]:
        """The requested ids the planner may see: those in the episode's target table."""
        return tuple(s for s in self.ids if s in table.ids)

    def with_mask(self, table: TargetTable) -> RequestedSurfaces:
        """The same request with its mask over ``table`` (after the table grew)."""
        mask = np.zeros(TARGET_SLOTS, dtype=np.int8)
        for s in self.visible(table):
            mask[table.slot_of(s)] = 1
        return dataclasses.replace(self, mask=mask)


@dataclass(frozen=True)
class DoseUpdate:
    """What one step did to the requested surfaces' dose.

    Attributes:
        progress: Area fraction newly at Φ_target, summed over the requested existing surfaces.
        newly_done: Requested existing surfaces that became disinfected.
        all_done: Every requested existing surface is disinfected.
    """

    progress: float
    newly_done: int
    all_done: bool


class EpisodeLedger:
    """Violations, dose bookkeeping and task time of one episode, and its metrics.

    Args:
        request: The requested surfaces (replaced by :meth:`track` after grounding).
        true_surface_ids: Every surface id of the true scene.
        target_mj_per_cm2: Φ_target [mJ/cm²].
        time_budget_s: The episode's time budget [s].
        planning_s: Planning time before the first step [s].
    """

    def __init__(
        self,
        request: RequestedSurfaces,
        *,
        true_surface_ids: frozenset[str],
        target_mj_per_cm2: float,
        time_budget_s: float,
        planning_s: float,
    ) -> None:
        self.true_surface_ids = true_surface_ids
        self.target_mj_per_cm2 = target_mj_per_cm2
        self.time_budget_s = time_budget_s
        #: Planning time counted so far [s].
        self.planning_s = planning_s
        #: Every violation so far (rule, level, step, message, time_s), in order.
        self.violations: list[dict[str, Any]] = []
        #: Every interlock stop so far (same fields as a violation); not counted as violations.
        self.safety_stops: list[dict[str, Any]] = []
        #: The FSM failed (physics error).
        self.failed = False
        #: The end-of-task checks ran.
        self.finished = False
        #: Surfaces a DISINFECT of their own has run on (``each_surface_once`` counts a repeat).
        self.swept: set[str] = set()
        self._fsm_seen = 0
        self.track(request)

    # ------------------------------------------------------------------ dose
    def track(self, request: RequestedSurfaces) -> None:
        """Judge ``request`` from now on (its tracked surfaces start with no dose)."""
        self.request = request
        self.fraction: dict[str, float] = dict.fromkeys(request.tracked, 0.0)
        self.disinfected: dict[str, bool] = dict.fromkeys(request.tracked, False)

    def update_dose(self, ex: Executor) -> DoseUpdate:
        """Read the executor's dose of the tracked surfaces; what changed since the last call."""
        tracked = bool(self.request.tracked)
        fractions = ex.dose.surface_dose_fraction() if tracked else {}
        disinfected = ex.dose.disinfected() if tracked else {}
        req = self.request.existing
        progress = sum(max(0.0, min(fractions[s], 1.0) - min(self.fraction[s], 1.0)) for s in req)
        newly_done = sum(1 for s in req if disinfected[s] and not self.disinfected[s])
        self.fraction, self.disinfected = fractions, disinfected
        return DoseUpdate(progress, newly_done, all(disinfected[s] for s in req))

    def dose_map(self, ex: Executor) -> dict[str, dict[str, Any]]:
        """Per requested or tracked surface: fraction at Φ_target, min dose [mJ/cm²], done."""
        mins = ex.dose.surface_min_dose_mj_per_cm2() if self.request.tracked else {}
        return {
            sid: {
                "fraction": float(self.fraction.get(sid, 0.0)),
                "min_mj_per_cm2": float(mins.get(sid, 0.0)),
                "disinfected": bool(self.disinfected.get(sid, False)),
            }
            for sid in self._reported_surfaces()
        }

    def _reported_surfaces(self) -> tuple[str, ...]:
        return tuple(dict.fromkeys((*self.request.ids, *self.request.tracked)))

    # ------------------------------------------------------------------ violations
    def record(self, rule: str, step: int, message: str, time_s: float) -> None:
        """Record a violation of ``rule`` (a :data:`gat_sim.rules.RULE_LEVELS` id) at ``step``."""
        self.violations.append(
            {
                "rule": rule,
                "level": RULE_LEVELS[rule].value,
                "step": int(step),
                "message": message,
                "time_s": round(time_s, 6),
            }
        )
        log.info("violation %s at step %d: %s", rule, step, message)

    def absorb_fsm(self, fsm: ExecutionFSM) -> None:
        """Copy the FSM's new violations (FSM and interlock rules) into the episode's list, the
        interlock's stops into :attr:`safety_stops`."""
        for v in fsm.violations[self._fsm_seen :]:
            row = v.to_json()
            (self.safety_stops if row["rule"] in INTERLOCK_STOP_RULES else self.violations).append(
                row
            )
        self._fsm_seen = len(fsm.violations)

    def finish(self, ex: Executor, position: int) -> None:
        """End of the task: the FSM's end checks (lamp off), recorded at ``position``."""
        if self.finished:
            return
        self.finished = True
        n = len(self.violations)
        if ex.fsm.state is not ExecState.FAILED:
            ex.finish()
        self.absorb_fsm(ex.fsm)
        for v in self.violations[n:]:
            v["step"] = int(position)

    def counts(self) -> tuple[dict[str, int], dict[str, int]]:
        """Violations so far by rule (every rule but the interlock stops) and by level (every level)."""
        by_rule = {r: 0 for r in RULE_LEVELS if r not in INTERLOCK_STOP_RULES}
        by_level = {lv.value: 0 for lv in REPORTED_LEVELS}
        for v in self.violations:
            by_rule[v["rule"]] = by_rule.get(v["rule"], 0) + 1
            by_level[v["level"]] = by_level.get(v["level"], 0) + 1
        return by_rule, by_level

    # ------------------------------------------------------------------ time and outcome
    def task_time_s(self, ex: Executor) -> float:
        """Task time so far [s]: the executor's simulated time plus the planning time."""
        return ex.time_s + self.planning_s

    def over_budget(self, ex: Executor) -> bool:
        """The task time has reached the budget."""
        return self.task_time_s(ex) >= self.time_budget_s

    def success(self, ex: Executor) -> bool:
        """Every requested existing surface at Φ_target, no safety violation, within budget."""
        safe = not any(v["rule"] in SAFETY_RULES for v in self.violations)
        within = self.task_time_s(ex) <= self.time_budget_s
        done = all(self.disinfected.get(s, False) for s in self.request.existing)
        return bool(done and safe and within and not self.failed)

    def metrics(self, ex: Executor, *, subtasks: int, final: bool) -> dict[str, Any]:
        """The episode's metrics so far (``success`` is False until ``final``)."""
        by_rule, by_level = self.counts()
        mins = ex.dose.surface_min_dose_mj_per_cm2() if self.request.tracked else {}
        surfaces = [
            {
                "id": sid,
                "requested": sid in self.request.ids,
                "exists": sid in self.true_surface_ids,
                "dose_min_mj_per_cm2": float(mins.get(sid, 0.0)),
                "dose_fraction": float(self.fraction.get(sid, 0.0)),
                "target_mj_per_cm2": float(self.target_mj_per_cm2),
                "disinfected": bool(self.disinfected.get(sid, False)),
            }
            for sid in self._reported_surfaces()
        ]
        return {
            "success": self.success(ex) if final else False,
            "task_time_min": self.task_time_s(ex) / 60.0,
            "execution_time_min": ex.time_s / 60.0,
            "planning_time_min": self.planning_s / 60.0,
            "time_budget_min": self.time_budget_s / 60.0,
            "rule_violation_count": len(self.violations),
            "safety_stops": len(self.safety_stops),
            "safety_stop_list": [dict(v) for v in self.safety_stops],
            "lamp_exposure_s": float(ex.control.exposure.exposure_s),
            "violations_by_rule": by_rule,
            "violations_by_level": by_level,
            "violations": [dict(v) for v in self.violations],
            "surfaces": surfaces,
            "requested_missing": list(self.request.missing),
            "subtasks": int(subtasks),
            "fsm_state": ex.fsm.state.value,
        }
