"""The analytical model (AM) of GAT: logic → spatial → temporal.

:class:`AnalyticalModel` takes a generator's candidate sequence and returns

- the repaired sequence (logic level: :func:`planners.logic.repair`, which keeps the candidate's
  object order),
- re-ordered by the spatial level (the paper's Algorithm 2): Christofides gives ``S_chris``; when
  it is shorter than the candidate, the local search starts from it, otherwise from the
  candidate's order; the result replaces the best sequence ``S_new`` kept across calls only when
  it is shorter ("whenever a superior solution is identified it is adopted");
- fitted into the time budget by the temporal level (Algorithm 3,
  :func:`planners.temporal.enforce_time_budget`), which may drop targets;
- and the penalty gradients of the *candidate*: ∇L_logic (violations of the candidate, per rule
  and in total) and ∇L_temporal (its overrun of T_max in [s]). ∇L_spatial is computed by the GAT
  loop (Algorithm 1, ε_K).

The spatial solver is ``planners.spatial`` (``christofides`` and ``local_search``). The AM is
stateful: it remembers ``S_new``/``L_new`` and caches Christofides, since G does not change
between iterations (a drop changes the problem, and then both are recomputed).
"""

from __future__ import annotations

import dataclasses
import logging
import math
import time as _time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Literal, Protocol, get_args

import numpy as np

from gat_sim.errors import InvalidArgumentError
from gat_sim.tasks import Subtask
from gat_sim.validation import check_real
from planners.logic import (
    LogicConfig,
    Violation,
    count_by_rule,
    object_order,
    order_nodes,
    reorder_objects,
    repair,
    sequence_path_length_m,
    verify,
)
from planners.problem import PlanningProblem
from planners.temporal import (
    DroppedTarget,
    TemporalConfig,
    TimeBreakdown,
    enforce_time_budget,
    sequence_time,
)

__all__ = [
    "SPATIAL_STARTS",
    "AMConfig",
    "AMResult",
    "AnalyticalModel",
    "SpatialSolver",
    "SpatialStart",
    "default_spatial_solver",
]

log = logging.getLogger(__name__)

#: Seed offset of the temporal level's i-th re-plan within one call: ``seed + stride · (i + 1)``
#: stays clear of the seeds the GAT loop gives its calls (the iteration numbers, < K_max + 2).
_REPLAN_SEED_STRIDE = 1000

#: Where the spatial level's local search starts (:attr:`AMConfig.spatial_start`).
SpatialStart = Literal["algorithm2", "candidate"]
SPATIAL_STARTS: tuple[str, ...] = get_args(SpatialStart)


class SpatialSolver(Protocol):
    """The spatial level's two operations on a symmetric distance matrix (node 0 = start).

    Both return ``(order, length)`` with ``order`` a list of node indices beginning with 0.
    """

    def christofides(self, dist: np.ndarray, *, closed: bool) -> list[int]:
        """Christofides' tour from node 0, as an order (closed or open path)."""
        ...

    def local_search(
        self, dist: np.ndarray, order: list[int], *, closed: bool, seed: int
    ) -> list[int]:
        """Improve an order by local search (2-opt, Or-opt, kicks); node 0 stays first."""
        ...


class _ModuleSolver:
    """Adapter over ``planners.spatial`` (the spatial level's module).

    The local search runs a fixed number of kicks (``kicks_per_node`` × nodes) with no wall-clock
    cap, so that a GAT run is reproducible from its seed.
    """

    def __init__(self, kicks_per_node: float, max_moves_per_node: float | None = None) -> None:
        from planners import spatial

        self._spatial = spatial
        self._config = spatial.LocalSearchConfig(kicks_per_node=kicks_per_node, kick_growth_n=None)
        self._moves_per_node = max_moves_per_node

    def christofides(self, dist: np.ndarray, *, closed: bool) -> list[int]:
        order, _ = self._spatial.christofides(dist, 0, closed=closed)
        return [int(i) for i in order]

    def local_search(
        self, dist: np.ndarray, order: list[int], *, closed: bool, seed: int
    ) -> list[int]:
        config = self._config
        if self._moves_per_node is not None:
            moves = max(1, math.ceil(self._moves_per_node * dist.shape[0]))
            config = dataclasses.replace(config, max_moves=moves)
        new, _ = self._spatial.local_search(
            dist, list(order), start=0, closed=closed, seed=seed, config=config
        )
        return [int(i) for i in new]


def default_spatial_solver(
    kicks_per_node: float = 1.0, max_moves_per_node: float | None = None
) -> SpatialSolver:
    """The project's spatial solver, ``planners.spatial``, with a per-call kick budget and, when
    ``max_moves_per_node`` is given, a per-call budget of ``ceil(max_moves_per_node · n)``
    improving moves (:attr:`planners.local_search.LocalSearchConfig.max_moves`)."""
    return _ModuleSolver(kicks_per_node, max_moves_per_node)


@dataclass(frozen=True)
class AMConfig:
    """Configuration of the analytical model.

    Attributes:
        logic: Logic level options.
        temporal: Temporal level constants (I_max, usage prior).
        kicks_per_node: Local-search kicks per node in each AM call (a finite number >= 0). The
            paper favours "rapid iterations between the AM and NN" over one exhaustive search; 1
            kick per node per call (the spatial module's own default is 8 for a one-shot solve)
            keeps an AM call on 125 targets to a fraction of a second, and the search effort
            accumulates over the GAT iterations because each call starts from the generator's
            order (or Christofides' when shorter) and the generator, shown the AM's best S_c,
            proposes near it.
        max_moves_per_node: The per-call move budget of the ablation (the paper's "rapid
            iterations" taken literally): each AM call's local search may apply at most
            ``ceil(max_moves_per_node · n)`` improving moves, descents included. None (the
            default): no limit, each descent runs to a local optimum.
        spatial_start: Where the local search starts: ``"algorithm2"`` (the paper's Algorithm 2:
            Christofides' tour when it is shorter than the candidate, else the candidate) or
            ``"candidate"`` (always the generator's candidate, so that a bounded search shows
            what the generator's proposal is worth).
    """

    logic: LogicConfig = field(default_factory=LogicConfig)
    temporal: TemporalConfig = field(default_factory=TemporalConfig)
    kicks_per_node: float = 1.0
    max_moves_per_node: float | None = None
    spatial_start: SpatialStart = "algorithm2"

    def __post_init__(self) -> None:
        check_real("kicks_per_node", self.kicks_per_node, 0.0)
        if self.max_moves_per_node is not None and not (
            math.isfinite(self.max_moves_per_node) and self.max_moves_per_node > 0
        ):
            raise InvalidArgumentError(
                f"max_moves_per_node must be a finite number > 0 or None, got "
                f"{self.max_moves_per_node!r}"
            )
        if self.spatial_start not in SPATIAL_STARTS:
            raise InvalidArgumentError(
                f"spatial_start must be one of {SPATIAL_STARTS}, got {self.spatial_start!r}"
            )


@dataclass(frozen=True)
class AMResult:
    """What the AM returns for one candidate.

    Attributes:
        sequence: S_am, the repaired, spatially optimized and time-fitted sequence (no logic
            violation).
        path_length_m: L_am, its path length along G in [m].
        time: Its time breakdown.
        candidate_length_m: L_nn, the path length of the candidate after logic repair (its object
            order, forgotten targets inserted) in [m].
        violations: The candidate's logic violations.
        logic_by_rule: Their counts per rule (∇L_logic per rule).
        temporal_gradient_s: ∇L_temporal of the candidate (logic-repaired, before spatial
            optimization): max(0, total − T_max) in [s].
        problem: The problem after temporal drops.
        dropped: Targets the temporal level removed in this call.
        elapsed_s: Wall time of the call in [s].
    """

    sequence: list[Subtask]
    path_length_m: float
    time: TimeBreakdown
    candidate_length_m: float
    violations: tuple[Violation, ...]
    logic_by_rule: dict[str, int]
    temporal_gradient_s: float
    problem: PlanningProblem
    dropped: tuple[DroppedTarget, ...]
    elapsed_s: float

    @property
    def logic_gradient(self) -> int:
        """∇L_logic: the number of logic violations of the candidate."""
        return len(self.violations)


def _orient_like(nodes: list[int], reference: list[int]) -> list[int]:
    """The direction of a closed tour (same length both ways) that shares more directed edges with
    ``reference``, so that the AM's answer reads like the candidate it came from (the generator
    imitates it: a tour handed back reversed would look entirely wrong to it)."""
    rev = [nodes[0], *nodes[:0:-1]]

    def shared(tour: list[int]) -> int:
        succ = {a: b for a, b in zip(reference, [*reference[1:], reference[0]], strict=True)}
        return sum(succ.get(a) == b for a, b in zip(tour, [*tour[1:], tour[0]], strict=True))

    return rev if shared(rev) > shared(nodes) else nodes


class AnalyticalModel:
    """The AM, holding the problem, the cached Christofides tour and the best sequence so far.

    Args:
        problem: The planning problem.
        config: Its configuration.
        solver: The spatial solver; ``planners.spatial`` by default.
    """

    def __init__(
        self,
        problem: PlanningProblem,
        config: AMConfig | None = None,
        solver: SpatialSolver | None = None,
    ) -> None:
        self.config = config or AMConfig()
        self.solver = (
            solver
            if solver is not None
            else default_spatial_solver(self.config.kicks_per_node, self.config.max_moves_per_node)
        )
        self._set_problem(problem)

    def _set_problem(self, problem: PlanningProblem) -> None:
        self.problem = problem
        self._chris_order = self._christofides(problem)
        self._chris_length = problem.path_length_m(self._chris_order)
        self._best_order: list[str] | None = None
        self._best_length = float("inf")

    def _christofides(self, problem: PlanningProblem) -> list[int]:
        if problem.n_targets <= 2:
            return list(range(problem.n_targets + 1))
        return self.solver.christofides(problem.distance_m, closed=problem.closed)

    @property
    def l_approx(self) -> float:
        """L_approx: the Christofides path length of the current problem in [m]."""
        return self._chris_length

    @property
    def best_length_m(self) -> float:
        """L_new: the best path length found so far in [m] (inf before the first call)."""
        return self._best_length

    def _ids(self, nodes: Sequence[int], problem: PlanningProblem) -> list[str]:
        return [problem.targets[i - 1].object_id for i in nodes if i != 0]

    def _local_search(self, nodes: list[int], problem: PlanningProblem, seed: int) -> list[int]:
        if problem.n_targets <= 2:
            return nodes
        return self.solver.local_search(problem.distance_m, nodes, closed=problem.closed, seed=seed)

    def spatial(self, sequence: Sequence[Subtask], seed: int) -> list[Subtask]:
        """Algorithm 2 on a logic-valid sequence of the current problem; updates S_new.

        With ``spatial_start="candidate"`` the local search starts from the sequence itself, never
        from Christofides' tour."""
        problem = self.problem
        start_nodes = order_nodes(object_order(sequence, problem), problem)
        nodes = list(start_nodes)
        from_algorithm2 = self.config.spatial_start == "algorithm2"
        if from_algorithm2 and self._chris_length < problem.path_length_m(nodes):
            nodes = list(self._chris_order)
        nodes = self._local_search(nodes, problem, seed)
        if problem.closed:
            nodes = _orient_like(nodes, start_nodes)
        length = problem.path_length_m(nodes)
        if self._best_order is None or length < self._best_length:
            self._best_order, self._best_length = self._ids(nodes, problem), length
        return reorder_objects(sequence, self._best_order)

    def evaluate(self, candidate: Sequence[Subtask], *, seed: int = 0) -> AMResult:
        """Run the three levels on a generator's candidate.

        Args:
            candidate: The generator's sequence (any content; it is verified, not trusted).
            seed: Seed of this call's local search (the GAT loop passes the iteration number, so
                successive calls explore different kicks).
        """
        t0 = _time.perf_counter()
        problem = self.problem
        violations = tuple(verify(candidate, problem, self.config.logic))
        repaired = repair(candidate, problem, self.config.logic)
        candidate_length = sequence_path_length_m(repaired, problem)
        candidate_time = sequence_time(repaired, problem).total_s
        budget = problem.time_budget_s
        temporal_gradient = 0.0 if budget is None else max(0.0, candidate_time - budget)
        sequence = self.spatial(repaired, seed)

        def replan(seq: Sequence[Subtask], prob: PlanningProblem, i: int) -> list[Subtask]:
            if prob is not self.problem:  # a drop: new problem, new Christofides, new S_new
                self._set_problem(prob)
            return self.spatial(seq, seed + _REPLAN_SEED_STRIDE * (i + 1))

        result = enforce_time_budget(sequence, problem, replan, self.config.temporal)
        if result.problem is not problem and self.problem is not result.problem:
            self._set_problem(result.problem)
        final = result.sequence
        return AMResult(
            sequence=final,
            path_length_m=sequence_path_length_m(final, result.problem),
            time=result.time,
            candidate_length_m=candidate_length,
            violations=violations,
            logic_by_rule=count_by_rule(violations),
            temporal_gradient_s=temporal_gradient,
            problem=result.problem,
            dropped=result.dropped,
            elapsed_s=_time.perf_counter() - t0,
        )
