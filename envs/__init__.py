"""Gymnasium environments over gat_sim.

Importing this package registers (string entry points, nothing is built at import time):

- ``gat_sim/Disinfection-v0``: :class:`envs.disinfection.DisinfectionEnv`, one action per
  subtask of a disinfection task sequence;
- ``gat_sim/Patrol-v0``: :class:`envs.patrol.PatrolEnv`, waypoint patrolling (experiment E1).

Use ``gymnasium.make("gat_sim/Patrol-v0", n_waypoints=125)`` after ``import envs``.
"""

from gymnasium.envs.registration import register, registry

__all__ = ["DISINFECTION_ID", "PATROL_ID"]

DISINFECTION_ID = "gat_sim/Disinfection-v0"
PATROL_ID = "gat_sim/Patrol-v0"

if DISINFECTION_ID not in registry:
    register(id=DISINFECTION_ID, entry_point="envs.disinfection:DisinfectionEnv")
if PATROL_ID not in registry:
    register(id=PATROL_ID, entry_point="envs.patrol:PatrolEnv")
