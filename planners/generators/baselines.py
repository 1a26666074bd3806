"""Two generators that know nothing, for the ablation of what the generator adds to GAT.

- :class:`RandomGenerator` proposes a fresh random permutation of the targets on every call (a
  generator that has learned nothing and ignores S_c).
- :class:`CurrentGenerator` proposes S_c itself, the AM's best sequence so far (the random start
  S_0 at K = 0). With it, Algorithm 1 is the AM alone iterated on its own output: "AM only" at the
  same number of AM calls and the same per-call budget as GAT with a real generator.

Neither learns (``learn`` returns None). Both implement
:class:`planners.generators.base.Generator`, so :func:`planners.gat.run_gat` runs them unchanged.
"""

from __future__ import annotations

import numpy as np

from gat_sim.tasks import Subtask
from planners.gat import random_permutation_sequence
from planners.generators.base import Feedback
from planners.problem import PlanningProblem

__all__ = ["CurrentGenerator", "RandomGenerator"]


class RandomGenerator:
    """A random permutation of the targets per call, as a logic-valid sequence."""

    name = "random"

    def propose(
        self, problem: PlanningProblem, feedback: Feedback, rng: np.random.Generator
    ) -> list[Subtask]:
        """Every target once in an order drawn from ``rng`` (``feedback`` is ignored)."""
        return random_permutation_sequence(problem, rng)

    def learn(self, problem: PlanningProblem, target: list[Subtask]) -> float | None:
        """Nothing to learn."""
        return None


class CurrentGenerator:
    """S_c handed back unchanged: GAT with this generator is the AM iterated alone."""

    name = "current"

    def propose(
        self, problem: PlanningProblem, feedback: Feedback, rng: np.random.Generator
    ) -> list[Subtask]:
        """``feedback.best_sequence`` (S_c), or a random permutation when there is none."""
        if feedback.best_sequence:
            return list(feedback.best_sequence)
        return random_permutation_sequence(problem, rng)

    def learn(self, problem: PlanningProblem, target: list[Subtask]) -> float | None:
        """Nothing to learn."""
        return None
