"""GAT and its baselines: pure planning on plain data, never an environment.

The planner's public names are re-exported here lazily (importing ``planners`` stays cheap, and
the spatial modules, which import ``planners.tour``, do not pull in the whole planner)::

    from planners import PlanningProblem, NNGenerator, run_gat
"""

from __future__ import annotations

import importlib
from typing import Any

__all__ = [
    "AnalyticalModel",
    "Feedback",
    "GATConfig",
    "Generator",
    "NNGenerator",
    "PlanningProblem",
    "SurfaceTask",
    "TargetObject",
    "repair",
    "run_gat",
    "run_generator_only",
    "verify",
]

_WHERE = {
    "AnalyticalModel": "planners.analytical_model",
    "Feedback": "planners.generators.base",
    "GATConfig": "planners.gat",
    "Generator": "planners.generators.base",
    "NNGenerator": "planners.generators.nn",
    "PlanningProblem": "planners.problem",
    "SurfaceTask": "planners.problem",
    "TargetObject": "planners.problem",
    "repair": "planners.logic",
    "run_gat": "planners.gat",
    "run_generator_only": "planners.gat",
    "verify": "planners.logic",
}


def __getattr__(name: str) -> Any:
    if name in _WHERE:
        return getattr(importlib.import_module(_WHERE[name]), name)
    raise AttributeError(f"module 'planners' has no attribute {name!r}")
