"""The GAT loop (the paper's Algorithm 1) and the generator-only baseline.

Algorithm 1, as implemented by :func:`run_gat` (line numbers of the paper)::

    3:  L_approx ← Christofides(G), λ_K ← 1
    4:  S_0 ← RandomPermutation(G)            (the targets in random order, as a valid sequence)
    5:  L_0 ← PathLength(S_0)
    6:  S_c ← S_0, L_c ← L_0
    7:  K ← 0
    8:  loop
    9:    S_nn ← NN(G, S_c, L_c)               generator.propose(problem, Feedback(S_c, L_c, ...))
    10:   S_am, ∇ ← AM(G, S_nn, L_nn)          AnalyticalModel.evaluate (Algorithms 2 and 3);
                                              then generator.learn(problem, S_am) (fine-tuning)
    11:   ∇L_logic, ∇L_temporal ← ∇
    12:   L_am ← PathLength(S_am)
    13:   S_c ← S_am, L_c ← L_am
    14:   K ← K + 1
    15:   ε_K ← L_nn − λ_K L_approx
    17:   λ_K ← min{λ_K − θ_K, 1}
    18:   ∇L_spatial ← ε_K
    19:   ∇L_GAT ← α ∇L_logic + β ∇L_spatial + γ ∇L_temporal
    20:   stop if (ε_K ≤ ε_min and ∇L_GAT ≤ ∇L_min) or K > K_max
    24: return S_c, L_c

Choices the paper leaves open (each a field of :class:`GATConfig`):

- L_nn is the path length of the generator's candidate *after logic repair* (its own object
  order, forgotten targets inserted where they cost least, duplicates removed): a candidate that
  skips targets would otherwise look short. Its logic errors are counted in ∇L_logic instead.
- λ_K and θ_K. With θ_K ∈ [0, 1), ``min{λ_K − θ_K, 1}`` can only lower λ_K from 1, so ε_K asks the
  generator for a path ever shorter than Christofides': λ_K L_approx is a target that tightens
  from Christofides' length towards the optimum (which is at least L_approx / 1.5 in a metric
  space and, in practice, 0-15 % below Christofides). We use θ_K = min(θ, λ_K − λ_floor): λ_K
  falls by θ per iteration to the floor λ_floor = max(λ_min, L_c / L_approx) and stays there. The
  floor keeps the target reachable: it never asks for less than λ_min L_approx, nor for less
  than the AM's best path L_c (Algorithm 2 never returns more than L_approx, so L_c / L_approx ≤
  1); on a small problem where Christofides is already optimal the target stays at L_approx.
  θ_K is negative (and the min{·, 1} of line 17 matters) only when the floor rises above λ_K,
  which happens when a temporal drop changes L_approx.
- ε_min is relative to L_approx (ε_min = ``epsilon_min_rel`` · L_approx, in [m]), so one default
  serves a 10 m room and a 300 m patrol.
- The three terms of ∇L_GAT have different units (a count, metres, seconds). β multiplies ε_K /
  L_approx (dimensionless), γ is per second: ∇L_GAT is then in "violations": with the defaults
  one logic violation, a path 100 % over target or a minute over T_max each weigh 1.
- "∇L_GAT ≤ ∇L_min" with ∇L_min = 0.5 then means: no logic violation (one would already weigh
  1), and the spatial and temporal terms together under half a violation.
- K > K_max is checked after the increment, as written: at most K_max + 1 iterations.
"""

from __future__ import annotations

import logging
import math
import time as _time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from gat_sim.errors import InvalidArgumentError
from gat_sim.tasks import Subtask, sequence_to_json
from gat_sim.validation import check_int, check_real, check_seed
from planners.analytical_model import AMConfig, AnalyticalModel, SpatialSolver
from planners.generators.base import Feedback, Generator
from planners.logic import (
    Violation,
    repair,
    sequence_for_order,
    sequence_path_length_m,
    verify,
)
from planners.problem import PlanningProblem
from planners.temporal import DroppedTarget, TimeBreakdown, sequence_time

__all__ = [
    "BaselineResult",
    "GATConfig",
    "GATResult",
    "IterationRecord",
    "random_permutation_sequence",
    "run_gat",
    "run_generator_only",
    "warm_start_sequence",
]

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class GATConfig:
    """Constants of Algorithm 1 (the paper gives no values; each choice is explained).

    Attributes:
        k_max: K_max, an integer >= 0. The paper's Fig. 4 converges within 10-15 iterations and
            keeps going; 40 leaves room for a 125-target problem.
        theta: θ, the step by which λ_K falls per iteration (see the module docstring), in [0, 1).
        lambda_min: Lowest floor of λ_K, in (0, 1]: 0.95 asks for a path up to 5 % shorter than
            Christofides', about what local search gains on it on random Euclidean instances of
            50-125 nodes (measured: 5-11 %); the floor is raised to L_c / L_approx when the AM's
            best is longer than that.
        epsilon_min_rel: ε_min / L_approx, >= 0. 0.02: converge once the generator's own path is
            within 2 % of the target λ_K L_approx.
        alpha: α, weight of ∇L_logic [1/violation], >= 0.
        beta: β, weight of ε_K / L_approx [-], >= 0.
        gamma: γ, weight of ∇L_temporal [1/s], >= 0: one minute over T_max weighs one violation.
        grad_min: ∇L_min, any number but NaN: 0.5, i.e. no logic violation left and the spatial
            and temporal terms together under half a violation (see the module docstring).
            ∇L_GAT is never below −β (ε_K ≥ −λ_K L_approx), so a value below that (−inf, as the
            ablation uses) switches the criterion off and the loop runs K_max + 1 iterations.
        learn: Fine-tune the generator on the AM's sequence each iteration (expert-knowledge
            transfer). False gives the ablation "AM without feedback to the NN".
        seed: Seed of S_0 and of the generator's sampling, an integer >= 0.
        am: The analytical model's configuration (logic options, I_max and the usage prior,
            local-search kicks per AM call).
    """

    k_max: int = 40
    theta: float = 0.01
    lambda_min: float = 0.95
    epsilon_min_rel: float = 0.02
    alpha: float = 1.0
    beta: float = 1.0
    gamma: float = 1.0 / 60.0
    grad_min: float = 0.5
    learn: bool = True
    seed: int = 0
    am: AMConfig = field(default_factory=AMConfig)

    def __post_init__(self) -> None:
        check_int("k_max", self.k_max, 0)
        check_real("theta (as in Algorithm 1)", self.theta, 0.0, 1.0, hi_open=True)
        check_real("lambda_min", self.lambda_min, 0.0, 1.0, lo_open=True)
        for name in ("epsilon_min_rel", "alpha", "beta", "gamma"):
            check_real(name, getattr(self, name), 0.0)
        check_real("grad_min", self.grad_min, -math.inf, math.inf, finite=False)
        if not isinstance(self.learn, bool):
            raise InvalidArgumentError(f"learn must be a bool, got {self.learn!r}")
        check_seed("seed", self.seed)
        if not isinstance(self.am, AMConfig):
            raise InvalidArgumentError(f"am must be an AMConfig, got {type(self.am).__name__}")


@dataclass(frozen=True)
class IterationRecord:
    """One iteration of Algorithm 1.

    Attributes:
        k: K after the increment (1 for the first iteration).
        L_nn: The generator's path length (after logic repair) in [m].
        L_am: The AM's path length in [m].
        lambda_k: λ_K used in ε_K (before its update).
        epsilon_k: ε_K = L_nn − λ_K L_approx in [m] (= ∇L_spatial).
        grad_gat: ∇L_GAT.
        violations: ``{"logic": count, "spatial": ε_K [m], "temporal": overrun [s]}``.
        logic_by_rule: Logic violations of the candidate per rule.
        nn_loss: The generator's imitation loss on S_am before its update (None if it does not
            learn).
        time_s: Wall time of the iteration in [s].
        dropped: Targets dropped by the temporal level in this iteration.
    """

    k: int
    L_nn: float
    L_am: float
    lambda_k: float
    epsilon_k: float
    grad_gat: float
    violations: dict[str, float]
    logic_by_rule: dict[str, int]
    nn_loss: float | None
    time_s: float
    dropped: tuple[str, ...] = ()

    def to_json(self) -> dict[str, Any]:
        """The history entry of ``gat-sim plan --json``."""
        return {
            "k": self.k,
            "L_nn": self.L_nn,
            "L_am": self.L_am,
            "lambda_k": self.lambda_k,
            "epsilon_k": self.epsilon_k,
            "grad_gat": self.grad_gat,
            "violations": dict(self.violations),
            "logic_by_rule": dict(self.logic_by_rule),
            "nn_loss": self.nn_loss,
            "time_s": self.time_s,
            "dropped": list(self.dropped),
        }


@dataclass(frozen=True)
class GATResult:
    """Outcome of :func:`run_gat`.

    Attributes:
        sequence: S_c, the final sequence.
        path_length_m: L_c in [m].
        time: Its time breakdown (``time.total_s`` is the planned time).
        history: One record per iteration.
        converged: True when the ε/∇ criterion stopped the loop (False: K > K_max).
        problem: The problem after temporal drops.
        dropped: Every target the temporal level dropped, with the reason.
        L_approx: Christofides' length of the final problem in [m].
        L_0: Length of the random permutation S_0 in [m].
        generator_calls: How many times the generator proposed.
    """

    sequence: list[Subtask]
    path_length_m: float
    time: TimeBreakdown
    history: list[IterationRecord]
    converged: bool
    problem: PlanningProblem
    dropped: tuple[DroppedTarget, ...]
    L_approx: float
    L_0: float
    generator_calls: int

    def to_json(self) -> dict[str, Any]:
        """The ``gat-sim plan --json`` document."""
        return {
            "sequence": sequence_to_json(self.sequence),
            "path_length_m": self.path_length_m,
            "planned_time_s": self.time.total_s,
            "converged": self.converged,
            "L_approx": self.L_approx,
            "L_0": self.L_0,
            "dropped": [{"target": d.object_id, "reason": d.reason} for d in self.dropped],
            "history": [h.to_json() for h in self.history],
        }


def random_permutation_sequence(
    problem: PlanningProblem, rng: np.random.Generator
) -> list[Subtask]:
    """S_0: every target once, in a random order, as a logic-valid sequence."""
    order = [problem.target_ids[i] for i in rng.permutation(problem.n_targets)]
    return sequence_for_order(problem, order)


def warm_start_sequence(
    problem: PlanningProblem, plan: Sequence[Subtask], rng: np.random.Generator
) -> list[Subtask]:
    """S_0 of a re-plan: the problem's targets in ``plan``'s object order, then those it lacks
    (in a random order), as a logic-valid sequence."""
    wanted = set(problem.target_ids)
    order = [o for o in dict.fromkeys(s.object_id for s in plan) if o in wanted]
    rest = [t for t in problem.target_ids if t not in set(order)]
    order += [rest[i] for i in rng.permutation(len(rest))]
    return sequence_for_order(problem, [str(o) for o in order])


def run_gat(
    problem: PlanningProblem,
    generator: Generator,
    config: GATConfig | None = None,
    *,
    solver: SpatialSolver | None = None,
    warm_start: Sequence[Subtask] = (),
    on_iteration: Callable[[IterationRecord], None] | None = None,
) -> GATResult:
    """Algorithm 1 (see the module docstring).

    ``warm_start``: a re-plan's current plan; S_0 (line 4) visits the problem's targets in its
    object order (those it lacks last, in random order) instead of a random permutation.
    ``on_iteration``: called with each iteration's record as the iteration ends (at most
    ``config.k_max + 1`` times; a progress bar), which it must not change.
    """
    config = config or GATConfig()
    rng = np.random.default_rng(config.seed)
    am = AnalyticalModel(problem, config.am, solver)
    lam = 1.0
    s0 = (
        warm_start_sequence(problem, warm_start, rng)
        if warm_start
        else random_permutation_sequence(problem, rng)
    )
    L0 = sequence_path_length_m(s0, problem)
    s_c, L_c = s0, L0
    k = 0
    history: list[IterationRecord] = []
    dropped: list[DroppedTarget] = []
    last_seq: tuple[Subtask, ...] = ()
    last_len: float | None = None
    last_viol: tuple[Violation, ...] = ()
    grads: dict[str, float] = {}
    converged = False
    while True:
        t0 = _time.perf_counter()
        fb = Feedback(
            iteration=k,
            best_sequence=tuple(s_c),
            best_length_m=L_c,
            last_sequence=last_seq,
            last_length_m=last_len,
            last_violations=last_viol,
            gradients=dict(grads),
            dropped={d.object_id: d.reason for d in dropped},
        )
        s_nn = generator.propose(am.problem, fb, rng)
        learn_problem = am.problem
        res = am.evaluate(s_nn, seed=k)
        L_nn = res.candidate_length_m
        nn_loss = generator.learn(learn_problem, res.sequence) if config.learn else None
        if res.dropped:
            dropped.extend(res.dropped)
            # The AM's sequence is of the reduced problem; the generator learns it there.
            if config.learn and learn_problem is not res.problem:
                nn_loss = generator.learn(res.problem, res.sequence)
        s_c, L_c = res.sequence, res.path_length_m
        k += 1
        l_approx = am.l_approx if am.l_approx > 0 else 1.0
        eps = L_nn - lam * am.l_approx
        lam_used = lam
        # θ_K: a step of θ down to the floor (see the module docstring); negative only when the
        # floor rose above λ_K (after a temporal drop changed L_approx).
        floor = max(config.lambda_min, min(1.0, L_c / l_approx))
        theta_k = min(config.theta, lam - floor)
        lam = min(lam - theta_k, 1.0)
        g_logic = float(res.logic_gradient)
        g_temporal = res.temporal_gradient_s
        grad = config.alpha * g_logic + config.beta * eps / l_approx + config.gamma * g_temporal
        violations = {"logic": g_logic, "spatial": eps, "temporal": g_temporal}
        elapsed = _time.perf_counter() - t0
        history.append(
            IterationRecord(
                k=k,
                L_nn=L_nn,
                L_am=L_c,
                lambda_k=lam_used,
                epsilon_k=eps,
                grad_gat=grad,
                violations=violations,
                logic_by_rule=res.logic_by_rule,
                nn_loss=nn_loss,
                time_s=elapsed,
                dropped=tuple(d.object_id for d in res.dropped),
            )
        )
        if on_iteration is not None:
            on_iteration(history[-1])
        log.debug(
            "GAT k=%d L_nn=%.2f L_am=%.2f eps=%.2f grad=%.3f loss=%s",
            k,
            L_nn,
            L_c,
            eps,
            grad,
            nn_loss,
        )
        last_seq, last_len, last_viol = tuple(s_nn), L_nn, res.violations
        grads = dict(violations)
        if eps <= config.epsilon_min_rel * am.l_approx and grad <= config.grad_min:
            converged = True
            break
        if k > config.k_max:
            break
    final_problem = am.problem
    return GATResult(
        sequence=list(s_c),
        path_length_m=L_c,
        time=sequence_time(s_c, final_problem),
        history=history,
        converged=converged,
        problem=final_problem,
        dropped=tuple(dropped),
        L_approx=am.l_approx,
        L_0=L0,
        generator_calls=k,
    )


@dataclass(frozen=True)
class BaselineResult:
    """Outcome of :func:`run_generator_only`.

    Attributes:
        sequence: The best candidate after logic repair.
        path_length_m: Its path length in [m].
        raw_violations: Logic violations of the best candidate as the generator wrote it.
        lengths_m: Path length (after logic repair) of every call's candidate, in [m].
        violations_per_call: Logic violation count of every call's raw candidate.
        L_0: Length of S_0 in [m].
    """

    sequence: list[Subtask]
    path_length_m: float
    raw_violations: int
    lengths_m: list[float]
    violations_per_call: list[int]
    L_0: float


def run_generator_only(
    problem: PlanningProblem, generator: Generator, n_calls: int, *, seed: int = 0
) -> BaselineResult:
    """The paper's "LLM only" baseline, for any generator.

    The generator is called ``n_calls`` times (use the GAT run's ``generator_calls``), each time
    shown its own best candidate so far and its length as S_c and L_c (starting from the same
    random permutation S_0 as GAT with the same seed), and keeps its best. There is no spatial
    optimization, no temporal level and no learning. The only AM piece used is logic repair, so
    that a candidate that forgets targets is measured over the same targets as GAT's (the
    forgotten ones inserted where they cost least; the generator's own order is kept); its raw
    violations are reported.
    """
    check_int("n_calls", n_calls, 1)
    check_seed("seed", seed)
    rng = np.random.default_rng(seed)
    s0 = random_permutation_sequence(problem, rng)
    L0 = sequence_path_length_m(s0, problem)
    best, best_len = s0, L0
    best_raw = 0
    lengths: list[float] = []
    viols: list[int] = []
    for k in range(n_calls):
        fb = Feedback(iteration=k, best_sequence=tuple(best), best_length_m=best_len)
        cand = generator.propose(problem, fb, rng)
        n_viol = len(verify(cand, problem))
        fixed = repair(cand, problem)
        length = sequence_path_length_m(fixed, problem)
        lengths.append(length)
        viols.append(n_viol)
        if length < best_len:
            best, best_len, best_raw = fixed, length, n_viol
    return BaselineResult(best, best_len, best_raw, lengths, viols, L0)
