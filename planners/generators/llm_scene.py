"""Adapters from the GAT loop's objects to the LLM prompt's plain data.

:func:`prompt_scene` views a :class:`planners.problem.PlanningProblem` as a
:class:`~planners.generators.llm_prompt.PromptScene`; :func:`prompt_feedback` views the loop's
:class:`~planners.generators.base.Feedback` as a
:class:`~planners.generators.llm_prompt.PromptFeedback`.
"""

from __future__ import annotations

from collections import Counter
from typing import TYPE_CHECKING

import numpy as np

from planners.generators.llm_prompt import PromptFeedback, PromptScene, SceneTarget

__all__ = ["prompt_feedback", "prompt_scene"]

if TYPE_CHECKING:
    from planners.generators.base import Feedback
    from planners.problem import PlanningProblem


# Violation lines quoted per prompt: enough to show the model where it went wrong, few enough to
# keep a 125-target prompt compact (the per-rule counts carry the rest).
_MAX_VIOLATION_NOTES = 12
_NOTES_PER_RULE = 2


def prompt_scene(problem: PlanningProblem, instruction: str | None = None) -> PromptScene:
    """The prompt's view of a :class:`planners.problem.PlanningProblem`.

    Approach poses become (x, y) positions, surfaces keep their dose-model dwell times, ``G`` is
    passed unchanged (node 0 the start), and unknown objects are flagged.
    """
    targets = tuple(
        SceneTarget(
            id=t.object_id,
            position_xy_m=(float(t.approach_pose[0]), float(t.approach_pose[1])),
            surfaces=tuple((s.surface_id, float(s.dwell_s)) for s in t.surfaces),
            known=bool(t.known),
        )
        for t in problem.targets
    )
    return PromptScene(
        start_xy_m=(float(problem.start_pose[0]), float(problem.start_pose[1])),
        targets=targets,
        distances_m=np.asarray(problem.distance_m, dtype=float),
        closed=bool(problem.closed),
        time_budget_s=problem.time_budget_s,
        instruction=instruction,
    )


def prompt_feedback(feedback: Feedback) -> PromptFeedback | None:
    """The prompt's view of the GAT loop's :class:`planners.generators.base.Feedback`.

    None before the first AM evaluation (nothing to report yet). Violations are counted by rule
    and the first two of each rule quoted with their positions; the temporal gradient (overrun in [s]) and the
    dropped targets are passed on.
    """
    if feedback.iteration == 0 and not feedback.last_sequence and not feedback.last_violations:
        return None
    counts = Counter(v.rule for v in feedback.last_violations)
    # Quote a few of each rule rather than the first few overall: one forgotten-target rule can
    # produce fifty identical lines that would hide a single lamp error.
    quoted: list[str] = []
    for rule in counts:
        of_rule = [v for v in feedback.last_violations if v.rule == rule]
        for v in of_rule[:_NOTES_PER_RULE]:
            where = f"position {v.position}: " if v.position is not None else ""
            quoted.append(f"{rule}: {where}{v.message}")
        if len(of_rule) > _NOTES_PER_RULE:
            quoted.append(f"{rule}: ... and {len(of_rule) - _NOTES_PER_RULE} more")
    notes = tuple(quoted[:_MAX_VIOLATION_NOTES])
    over = feedback.gradients.get("temporal")
    return PromptFeedback(
        iteration=feedback.iteration,
        proposal_length_m=feedback.last_length_m,
        violations=dict(counts),
        violation_notes=notes,
        time_over_budget_s=float(over) if over else None,
        dropped_targets=tuple(f"{oid} ({why})" for oid, why in feedback.dropped.items()),
    )
