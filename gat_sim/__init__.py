"""gat-sim: the world of the testbed.

Model building, scenes, sensors, UV dose, motion, the execution FSM and recording. This package
imports neither ``envs`` nor ``planners``.
"""

from gat_sim.errors import GatSimError
from gat_sim.tasks import Op, Subtask

__all__ = ["GatSimError", "Op", "Subtask"]
__version__ = "0.1.0"
