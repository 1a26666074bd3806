"""The generator interface: the "NN" of GAT, implemented by the neural and the LLM generators.

In Algorithm 1 the generator is called as ``S_nn ← NN(G, S_c, L_c)``: it sees the problem (G and
the targets) and the current solution S_c with its length L_c, and proposes a candidate sequence.
After the analytical model has answered, the AM's sequence is handed back to the generator
("expert knowledge transfer"): the neural generator fine-tunes on it, an LLM generator keeps it
for its next prompt (in-context) and reports no loss.

A generator implements two methods:

``propose(problem, feedback, rng) -> list[Subtask]``
    A candidate sequence for ``problem``. It may be wrong in any way (unknown targets, missing
    surfaces, lamp errors, long detours): the AM verifies and repairs it. ``feedback`` carries what
    the AM said about the previous candidate (:class:`Feedback`); ``rng`` is the only source of
    randomness (sampling temperature, retries).

``learn(problem, target) -> float | None``
    Learn from the AM's sequence ``target`` (logic-valid, spatially optimized). Returns the
    imitation loss measured on ``target`` before the update (mean cross-entropy per step for the
    neural generator), or None when the generator does not learn by gradient (an LLM).

Generators are stateful (weights, conversation) and belong to one run: build a fresh one per
problem (``NNGenerator.pretrained()``).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np

from gat_sim.tasks import Subtask
from planners.logic import Violation
from planners.problem import PlanningProblem

__all__ = ["Feedback", "Generator"]


@dataclass(frozen=True)
class Feedback:
    """What the generator is told before a proposal.

    Attributes:
        iteration: K, the number of AM evaluations so far (0 before the first).
        best_sequence: S_c, the current solution (the random permutation S_0 at K = 0, then the
            AM's sequence); empty when there is none.
        best_length_m: L_c, its path length in [m] (None when there is none).
        last_sequence: The generator's previous candidate S_nn (empty at K = 0).
        last_length_m: L_nn of that candidate in [m] (None at K = 0).
        last_violations: The AM's logic violations of that candidate.
        gradients: The last penalty gradients by level (``"logic"`` count, ``"spatial"`` ε_K in
            [m], ``"temporal"`` overrun in [s]); empty at K = 0.
        dropped: Ids of targets the temporal level removed so far, with the reason.
    """

    iteration: int = 0
    best_sequence: tuple[Subtask, ...] = ()
    best_length_m: float | None = None
    last_sequence: tuple[Subtask, ...] = ()
    last_length_m: float | None = None
    last_violations: tuple[Violation, ...] = ()
    gradients: Mapping[str, float] = field(default_factory=dict)
    dropped: Mapping[str, str] = field(default_factory=dict)


@runtime_checkable
class Generator(Protocol):
    """A candidate generator (see the module docstring)."""

    name: str

    def propose(
        self, problem: PlanningProblem, feedback: Feedback, rng: np.random.Generator
    ) -> list[Subtask]:
        """A candidate sequence for ``problem``."""
        ...

    def learn(self, problem: PlanningProblem, target: list[Subtask]) -> float | None:
        """Learn from the AM's sequence; the loss before the update, or None."""
        ...
