"""The planning cost model: how much task time planning costs, the same on every machine.

The paper's average task time runs "from command input to the completion of the last subtask", so
planning counts in it. Counting the planner's *measured* wall time would make the same seed pass or
fail its budget depending on the machine's load; instead an episode counts the cost this model
assigns to the work the planner did, and reports the measured wall time apart
(``planning_wall_s``).

What it counts, and the stated cost of each unit (measured on the 2-core development machine,
``gat-sim demo`` seeds 0 and 3, 29-31 surfaces of 13 objects, rounded up):

- one IK-checked sweep plan of a surface (the temporal level's dwell input):
  :data:`SWEEP_PLAN_S` = 0.35 s (measured 0.15-0.33 s per surface);
- one target of the geodesic planning graph G (A* paths to every other node):
  :data:`GRAPH_NODE_S` = 0.06 s (measured 0.05 s per node);
- one GAT iteration (a generator proposal and one analytical-model call: logic, spatial,
  temporal; Algorithm 1 lines 9-19): :data:`GAT_ITERATION_S` = 0.40 s (measured 0.18-0.36 s);
- a generator that calls a model service (the LLM generator) adds each call's *recorded* latency
  (``total_latency_s``; the paper reports 5-12 s of API latency per call), so a run replayed from
  the record/replay cache costs what the live run cost.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from gat_sim.errors import InvalidArgumentError

__all__ = [
    "GAT_ITERATION_S",
    "GRAPH_NODE_S",
    "SWEEP_PLAN_S",
    "PlanningCostModel",
    "PlanningWork",
]

#: Cost of one IK-checked sweep plan [s] (module docstring).
SWEEP_PLAN_S = 0.35
#: Cost of one target of the geodesic planning graph [s].
GRAPH_NODE_S = 0.06
#: Cost of one GAT iteration (generator proposal + analytical-model call) [s].
GAT_ITERATION_S = 0.40


@dataclass(frozen=True)
class PlanningWork:
    """What one planning call did.

    Attributes:
        sweeps: Surfaces whose sweep was planned (IK-checked).
        graph_nodes: Targets of the planning graph (the robot's node excluded).
        gat_iterations: GAT iterations (Algorithm 1; one AM call each).
        recorded_latency_s: Recorded latency of the generator's model-service calls [s].
    """

    sweeps: int = 0
    graph_nodes: int = 0
    gat_iterations: int = 0
    recorded_latency_s: float = 0.0

    def __post_init__(self) -> None:
        for name in ("sweeps", "graph_nodes", "gat_iterations"):
            v = getattr(self, name)
            if not isinstance(v, int) or v < 0:
                raise InvalidArgumentError(f"{name} must be an int >= 0, got {v!r}")
        if not (math.isfinite(self.recorded_latency_s) and self.recorded_latency_s >= 0):
            raise InvalidArgumentError(
                f"recorded_latency_s must be finite and >= 0 s, got {self.recorded_latency_s}"
            )

    def to_json(self) -> dict[str, float | int]:
        return {
            "sweeps": self.sweeps,
            "graph_nodes": self.graph_nodes,
            "gat_iterations": self.gat_iterations,
            "recorded_latency_s": self.recorded_latency_s,
        }


@dataclass(frozen=True)
class PlanningCostModel:
    """Task time per unit of planning work [s] (defaults: the module docstring's figures).

    Attributes:
        sweep_plan_s: Per IK-checked sweep plan [s].
        graph_node_s: Per target of the planning graph [s].
        gat_iteration_s: Per GAT iteration [s].
    """

    sweep_plan_s: float = SWEEP_PLAN_S
    graph_node_s: float = GRAPH_NODE_S
    gat_iteration_s: float = GAT_ITERATION_S

    def __post_init__(self) -> None:
        for name in ("sweep_plan_s", "graph_node_s", "gat_iteration_s"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0):
                raise InvalidArgumentError(f"{name} must be finite and >= 0 s, got {v!r}")

    def cost_s(self, work: PlanningWork) -> float:
        """The task time [s] ``work`` costs: its units at their stated cost, plus the recorded
        model-service latency."""
        return (
            work.sweeps * self.sweep_plan_s
            + work.graph_nodes * self.graph_node_s
            + work.gat_iterations * self.gat_iteration_s
            + work.recorded_latency_s
        )
