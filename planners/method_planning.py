"""How each E2 method plans: GAT, the generator alone, the generator with feedback, or rules.

:func:`plan_problem` is the one dispatch the agent calls at its planning points (the first plan
and every re-plan) with the method's :class:`planners.methods.PlanningMode`. Every mode returns
a :class:`planners.gat.GATResult`, so the agent treats them alike; only GAT fills ``history``
(the cost model charges GAT iterations; a generator's own calls cost their recorded latency).

- ``GAT``: :func:`planners.gat.run_gat` (Algorithm 1).
- ``GENERATOR``: one proposal from the starting solution GAT's first iteration sees (S_0: the
  targets in random order, or a re-plan's current order), executed exactly as written: the
  generator's logic errors, missed surfaces and budget overruns reach the world, where the env
  counts them by level.
- ``GENERATOR_FEEDBACK``: the embodiment baseline. Each proposal is checked by the logic rules
  (:func:`planners.logic.verify`) and the planned time against the budget; when it fails, the
  errors are fed back (``Feedback.last_violations``, ``gradients``) and the generator retries.
  The candidate with the fewest errors (the shortest among equals) is executed as written: no
  repair, no spatial optimization, no temporal drop.
- ``RULES``: :func:`rule_based_sequence`.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from gat_sim.catalog import Category
from gat_sim.errors import InvalidArgumentError
from gat_sim.tasks import Op, Subtask
from planners.gat import (
    GATConfig,
    GATResult,
    random_permutation_sequence,
    run_gat,
    warm_start_sequence,
)
from planners.generators.base import Feedback, Generator
from planners.logic import Violation, sequence_path_length_m, verify
from planners.policies import PlanningMode
from planners.problem import PlanningProblem
from planners.temporal import sequence_time

__all__ = [
    "RULE_CATEGORY_ORDER",
    "RULE_DWELL_S",
    "category_of",
    "feedback_plan",
    "generator_plan",
    "plan_problem",
    "rule_based_sequence",
]

#: The rule-based baseline's fixed order of categories (the catalog's order: seating first,
#: then tables, racks and the training devices); objects of other categories (zero-shot) last.
RULE_CATEGORY_ORDER: tuple[str, ...] = tuple(c.value for c in Category)

#: The rule-based baseline's fixed dwell per surface by category [s]: the median of the dose
#: model's dwell (IK-checked sweep, default pathogen sars_cov_2, 25 mJ/cm²) over every reachable
#: surface of scene seeds 0-5 (chairs 96 surfaces, hand trainers 40, leg trainers 63, racks 50,
#: tables 16; measured with ``env.sweep_estimates``, this round). A fixed table is the rule; a
#: surface whose dose needs more is under-dosed, as a fixed-time procedure would leave it.
RULE_DWELL_S: dict[str, float] = {
    Category.CHAIR.value: 44.1,
    Category.TABLE.value: 390.4,
    Category.RACK.value: 110.9,
    Category.HAND_TRAINER.value: 17.5,
    Category.LEG_TRAINER.value: 10.1,
}
#: Dwell [s] of a surface of a category the table lacks (zero-shot objects): the table's median.
RULE_DWELL_OTHER_S = float(np.median(list(RULE_DWELL_S.values())))


def category_of(object_id: str) -> str:
    """The category of an object id ``<category>_<nn>`` (``hand_trainer_01`` -> ``hand_trainer``)."""
    head, sep, tail = object_id.rpartition("_")
    return head if sep and tail.isdigit() else object_id


def plan_problem(
    mode: PlanningMode,
    problem: PlanningProblem,
    generator: Generator,
    config: GATConfig | None = None,
    *,
    warm_start: Sequence[Subtask] = (),
    retries: int = 0,
) -> GATResult:
    """A plan for ``problem`` by the method's planning ``mode`` (module docstring)."""
    config = config or GATConfig()
    if mode is PlanningMode.GAT:
        return run_gat(problem, generator, config, warm_start=warm_start)
    if mode is PlanningMode.GENERATOR:
        return generator_plan(problem, generator, seed=config.seed, warm_start=warm_start)
    if mode is PlanningMode.GENERATOR_FEEDBACK:
        return feedback_plan(
            problem, generator, retries=retries, seed=config.seed, warm_start=warm_start
        )
    if mode is PlanningMode.RULES:
        return _result(problem, rule_based_sequence(problem), s0=(), calls=0)
    raise InvalidArgumentError(
        f"unknown planning mode {mode!r}; valid: {[m.value for m in PlanningMode]}"
    )


def _start(
    problem: PlanningProblem, rng: np.random.Generator, warm_start: Sequence[Subtask]
) -> list[Subtask]:
    if warm_start:
        return warm_start_sequence(problem, warm_start, rng)
    return random_permutation_sequence(problem, rng)


def _result(
    problem: PlanningProblem, sequence: list[Subtask], *, s0: Sequence[Subtask], calls: int
) -> GATResult:
    return GATResult(
        sequence=list(sequence),
        path_length_m=sequence_path_length_m(sequence, problem),
        time=sequence_time(sequence, problem),
        history=[],
        converged=False,
        problem=problem,
        dropped=(),
        L_approx=0.0,
        L_0=sequence_path_length_m(s0, problem),
        generator_calls=calls,
    )


def generator_plan(
    problem: PlanningProblem,
    generator: Generator,
    *,
    seed: int = 0,
    warm_start: Sequence[Subtask] = (),
) -> GATResult:
    """One proposal, shown S_0 as GAT's first iteration is, returned as written."""
    rng = np.random.default_rng(seed)
    s0 = _start(problem, rng, warm_start)
    fb = Feedback(
        iteration=0,
        best_sequence=tuple(s0),
        best_length_m=sequence_path_length_m(s0, problem),
    )
    return _result(problem, generator.propose(problem, fb, rng), s0=s0, calls=1)


def plan_errors(
    sequence: Sequence[Subtask], problem: PlanningProblem
) -> tuple[list[Violation], float]:
    """The logic violations of ``sequence`` and its planned overrun of the budget [s] (0 when
    within it or without a budget): what the embodiment baseline's feedback reports."""
    violations = verify(sequence, problem)
    over = 0.0
    if problem.time_budget_s is not None:
        over = max(0.0, sequence_time(sequence, problem).total_s - problem.time_budget_s)
    return violations, over


def feedback_plan(
    problem: PlanningProblem,
    generator: Generator,
    *,
    retries: int,
    seed: int = 0,
    warm_start: Sequence[Subtask] = (),
) -> GATResult:
    """Propose, check, feed the errors back and retry, up to ``1 + retries`` proposals; the
    candidate with the fewest errors (an overrun counts as one), shortest among equals, is
    returned as written (module docstring)."""
    if isinstance(retries, bool) or not isinstance(retries, int) or retries < 0:
        raise InvalidArgumentError(f"retries must be an int >= 0, got {retries!r}")
    rng = np.random.default_rng(seed)
    s0 = _start(problem, rng, warm_start)
    best: list[Subtask] | None = None
    best_key: tuple[int, float] = (0, 0.0)
    fb = Feedback(
        iteration=0, best_sequence=tuple(s0), best_length_m=sequence_path_length_m(s0, problem)
    )
    calls = 0
    for k in range(1 + retries):
        cand = generator.propose(problem, fb, rng)
        calls += 1
        violations, over = plan_errors(cand, problem)
        length = sequence_path_length_m(cand, problem)
        key = (len(violations) + (1 if over > 0 else 0), length)
        if best is None or key < best_key:
            best, best_key = cand, key
        if key[0] == 0:
            break
        fb = Feedback(
            iteration=k + 1,
            best_sequence=fb.best_sequence,
            best_length_m=fb.best_length_m,
            last_sequence=tuple(cand),
            last_length_m=length,
            last_violations=tuple(violations),
            gradients={"logic": float(len(violations)), "temporal": over},
        )
    assert best is not None  # at least one proposal was made
    return _result(problem, best, s0=s0, calls=calls)


def rule_based_sequence(
    problem: PlanningProblem, dwell_s: dict[str, float] | None = None
) -> list[Subtask]:
    """The rule-based baseline's plan: the categories in :data:`RULE_CATEGORY_ORDER` (others
    last), within a category the nearest object next (along G, from where the robot is), and
    per object NAVIGATE, UVC_ON, DISINFECT each requested surface for the table's dwell
    (``dwell_s``: category -> [s], default :data:`RULE_DWELL_S`), UVC_OFF. No budget, no
    re-planning: the rules do not change during the task."""
    table = RULE_DWELL_S if dwell_s is None else dwell_s
    rank = {c: i for i, c in enumerate(RULE_CATEGORY_ORDER)}
    groups: dict[int, list[str]] = {}
    for oid in problem.target_ids:
        groups.setdefault(rank.get(category_of(oid), len(rank)), []).append(oid)
    out: list[Subtask] = []
    node = 0
    for r in sorted(groups):
        left = list(groups[r])
        while left:
            nxt = min(left, key=lambda o: (problem.distance_m[node, problem.node_of(o)], o))
            left.remove(nxt)
            node = problem.node_of(nxt)
            target = problem.target(nxt)
            out.append(Subtask(Op.NAVIGATE, target=nxt))
            if not target.known:
                out.append(Subtask(Op.PERCEIVE, target=nxt))
            out.append(Subtask(Op.UVC_ON))
            dwell = table.get(category_of(nxt), RULE_DWELL_OTHER_S)
            out.extend(Subtask(Op.DISINFECT, target=s, dwell_s=dwell) for s in target.surface_ids)
            out.append(Subtask(Op.UVC_OFF))
    return out
