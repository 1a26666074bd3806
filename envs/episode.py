"""The state of one ``gat_sim/Disinfection-v0`` episode, created whole by ``reset``.

:class:`Episode` holds everything a reset builds and a step changes: the hidden truth (the sampled
scene and the executor that simulates it), the planner's view (the knowledge view and the
episode's target table with its action codec), the sensors bound to the executor's model, the
ledger (:class:`envs.ledger.EpisodeLedger`), and the step counters. The env holds one episode or
none, so no attribute is half set between two resets.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from envs.actions import ActionCodec, TargetTable
from envs.ledger import EpisodeLedger
from gat_sim.executor import Executor
from gat_sim.knowledge import KnowledgeView, Scenario
from gat_sim.perception.driven import DrivenPerception
from gat_sim.scene import Scene
from gat_sim.sensors import Cameras, Lidar

__all__ = ["BelievedRoom", "Episode"]


@dataclass(frozen=True)
class BelievedRoom:
    """An executor on the room as a knowledge view believes it (no hidden truth, no people).

    Attributes:
        view: The knowledge view it was built from (rebuilt when the view changes).
        executor: The executor on :meth:`KnowledgeView.believed_scene`.
    """

    view: KnowledgeView
    executor: Executor


@dataclass(eq=False)
class Episode:
    """One episode's state (see the module docstring).

    Attributes:
        scene: The true scene (hidden from planners).
        scenario: The knowledge scenario of the reset.
        scene_seed: The seed the scene was sampled from.
        instruction: The instruction text of the reset options.
        knowledge: The planner's view: the prior map and what was perceived.
        table: The episode's target table (action slots).
        codec: Subtask <-> action for ``table``.
        executor: The executor on the true scene (rebuilt when the tracked surfaces change).
        ledger: Violations, dose, task time and metrics.
        lidar: The LiDAR on the executor's model (None without LiDAR observations).
        cameras: The observation cameras on the executor's model (None without cameras).
        steps: Steps taken so far.
        ended: The episode terminated or was truncated.
        reported_events: Scene events already reported in ``info["events"]``.
        last_task_s: Task time at the end of the previous step [s] (for the time term).
        believed: The executor on the believed room (built on demand by ``sweep_estimates``).
        perception: The vision system run by the executor's PERCEIVE (``no_prior`` and
            ``zero_shot``; :mod:`envs.perceived`), None in ``with_prior``.
        perception_interest: Whether the agent needs the surfaces of an object of a category
            label (``DisinfectionEnv.set_perception_interest``); None: all of them.
        dwell_basis_s: Per surface id, the lamp-on time [s] of the sweep estimate the plan's
            DISINFECT dwell was made on (:func:`envs.execution.retimed` scales the dwell by the
            sweep that executes against it): every estimate the planner is given
            (``DisinfectionEnv.sweep_estimates``), or a plan file's (``set_dwell_basis``).
    """

    scene: Scene
    scenario: Scenario
    scene_seed: int
    instruction: str
    knowledge: KnowledgeView
    table: TargetTable
    codec: ActionCodec
    executor: Executor
    ledger: EpisodeLedger
    lidar: Lidar | None = None
    #: World-frame returns [m] (N, 3) of the LiDAR scan of the last observation.
    last_lidar_world_m: np.ndarray | None = None
    cameras: Cameras | None = None
    steps: int = 0
    ended: bool = False
    reported_events: int = 0
    last_task_s: float = 0.0
    believed: BelievedRoom | None = None
    perception: DrivenPerception | None = None
    perception_interest: Callable[[str], bool] | None = None
    dwell_basis_s: dict[str, float] = field(default_factory=dict)
    _knowledge_json: tuple[KnowledgeView, str] | None = field(default=None, repr=False)

    @property
    def requested(self) -> tuple[str, ...]:
        """The requested surface ids."""
        return self.ledger.request.ids

    def knowledge_json(self) -> dict[str, Any]:
        """A fresh copy of ``knowledge.to_json()`` (serialised once per view: a step's
        ``to_json`` of a 13-object view costs about 10 ms, its copy about 0.1 ms)."""
        if self._knowledge_json is None or self._knowledge_json[0] is not self.knowledge:
            self._knowledge_json = (self.knowledge, json.dumps(self.knowledge.to_json()))
        out: dict[str, Any] = json.loads(self._knowledge_json[1])
        return out

    def task_time_s(self) -> float:
        """Task time so far [s] (execution plus planning)."""
        return self.ledger.task_time_s(self.executor)

    def close(self) -> None:
        """Free the cameras' and the perception's renderers."""
        if self.perception is not None:
            self.perception.close()
            self.perception = None
        if self.cameras is not None:
            self.cameras.close()
            self.cameras = None
