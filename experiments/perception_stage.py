"""The agent's perception stages in ``no_prior`` and ``zero_shot`` (the paper's Fig. 3).

:func:`perceive_and_plan` runs the stages on a freshly reset ``gat_sim/Disinfection-v0``, each
through ``env.step`` (so every scan and view costs simulated time, is recorded and counts in the
task time):

1. **Perceive the scene**: ``PERCEIVE room``, the exploration (LiDAR scans from a grid of
   poses); the knowledge view gets the candidate regions.
2. **Perceive their surfaces**: ``PERCEIVE region_kk`` for every region, in nearest-neighbour
   order from where the robot stands (next-best views, detection, fusion, plane fitting; a
   region whose object no target can be is left after a glance, below); the knowledge view
   gets the perceived objects (label, measured planes).
3. **Select targets**: the instruction grounded on the perceived objects
   (:func:`ground_open_vocabulary`: the interaction level's grammar for the catalog's categories,
   and the detector's open-vocabulary label for a category the grammar has no word for).
4. **Disinfect**: GAT plans on the measured planes (:func:`experiments.agent.plan_surfaces`:
   sweeps and the graph G on the believed room the perception built); the caller executes it.

Stage 2 holds the paper's selection on a glance: before the first step the agent tells the
perception which detector labels the instruction can select objects of
(:func:`perception_interest`, ``env.set_perception_interest``). A region whose object is
confirmed (``min_views`` frames) with no wanted label among its detections is left after that
glance; its surfaces are not measured further. An instruction whose words may select any object
(“everything”, “the seats”, an id, an exclusion) wants every label, and every region is
perceived in full. The selection of stage 3 is then made on what was measured. Regions are
visited in nearest-neighbour order, not by GAT: their poses are only known once the exploration
ends, and their views are chosen at run time.

The evaluator's side (:func:`requested_true_surfaces`): the same instruction grounded on the
*true* scene gives the requested true surfaces the episode is judged on. The planner never sees
them (the env keeps them out of the knowledge view); which measured object is which true one is
never used by the agent.
"""

from __future__ import annotations

import math
import re
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

from envs.disinfection import DisinfectionEnv
from experiments.agent import PlannedEpisode, plan_surfaces
from experiments.problems import PAUSE_RESERVE_FRACTION, ground_on_objects
from gat_sim.catalog import ObjectInstance
from gat_sim.errors import PlanningError
from gat_sim.knowledge import ROOM_TARGET
from gat_sim.room import Room
from gat_sim.tasks import Op, Subtask
from planners.gat import GATConfig
from planners.generators.base import Generator
from planners.grounding.errors import GroundingError
from planners.grounding.references import named_categories
from planners.grounding.vocabulary import CATEGORY_WORDS
from planners.interaction import TaskSpec
from planners.planning_cost import PlanningCostModel
from planners.policies import PlanningMode

__all__ = [
    "PerceptionStage",
    "ground_open_vocabulary",
    "perceive_and_plan",
    "perception_interest",
    "requested_true_surfaces",
]

StepHook = Callable[[int, Subtask, dict[str, Any]], None]


@dataclass
class PerceptionStage:
    """What the perception stages did.

    Attributes:
        planned: GAT's plan on the perceived objects (None when nothing could be planned).
        steps: The PERCEIVE subtasks stepped, in order.
        region_order: Region ids in the order perceived.
        info: The last step's ``info``.
        spec: The instruction grounded on the perceived objects (None when it named none).
        message: Why nothing was planned (empty otherwise).
        ended: The episode ended during perception (budget).
    """

    planned: PlannedEpisode | None = None
    steps: list[Subtask] = field(default_factory=list)
    region_order: list[str] = field(default_factory=list)
    info: dict[str, Any] = field(default_factory=dict)
    spec: TaskSpec | None = None
    message: str = ""
    ended: bool = False


def _names(label: str) -> tuple[str, ...]:
    """The words naming a category label: ``bedside_cabinet`` -> bedside cabinet(s)."""
    base = label.replace("_", " ")
    return (base, base + "s", base + "es")


def _named_by_label(text: str, label: str) -> bool:
    """Whether the (lower-case) instruction names a category label the grammar has no word for
    (:func:`_names`)."""
    return label not in CATEGORY_WORDS and any(
        re.search(rf"\b{re.escape(w)}\b", text) for w in _names(label)
    )


def perception_interest(instruction: str | None) -> Callable[[str], bool] | None:
    """Which detector labels the instruction can select objects of, or None for any: the
    categories its words name (:func:`planners.grounding.references.named_categories`) and
    every label the grammar has no word for that it names (as :func:`ground_open_vocabulary`
    selects them)."""
    text = (instruction or "").lower()
    named = named_categories(text)
    if named is None:
        return None
    return lambda label: label in named or _named_by_label(text, label)


def ground_open_vocabulary(
    instruction: str | None, objects: Sequence[ObjectInstance], room: Room
) -> TaskSpec:
    """Ground ``instruction`` on objects of any category.

    The interaction level's grammar (:func:`experiments.problems.ground_on_objects`) grounds it
    on the objects; in addition, an object whose category the grammar has no word for
    (:data:`planners.grounding.vocabulary.CATEGORY_WORDS`: a zero-shot category, a label of
    the detector's open vocabulary) is selected whole, every surface, when the instruction
    names its category ("walker", "bedside cabinets"). The same rule serves the truth
    (:func:`requested_true_surfaces`) and the perceived objects.

    Raises:
        GroundingError: the instruction selects no surface of ``objects``.
    """
    text = (instruction or "").lower()
    extra: list[str] = []
    for o in objects:
        if _named_by_label(text, o.category.value):
            extra += [s.id for s in o.surfaces()]
    try:
        spec = ground_on_objects(instruction, objects, room)
    except GroundingError:
        if not extra:
            raise
        spec = TaskSpec(instruction or "", (), notes=("open-vocabulary categories only",))
    if not extra:
        return spec
    ids = tuple(dict.fromkeys((*spec.surface_ids, *extra)))
    note = f"named by open-vocabulary label: {sorted({s.split('/')[0] for s in extra})}"
    return TaskSpec(spec.instruction, ids, spec.time_budget_s, (*spec.notes, note), spec.priority)


def requested_true_surfaces(env: DisinfectionEnv, instruction: str | None) -> TaskSpec:
    """The evaluator's request: ``instruction`` grounded on the true scene (never shown to the
    planner)."""
    scene = env.scene
    if scene is None:
        raise PlanningError("reset the environment before grounding")
    return ground_open_vocabulary(instruction, scene.objects, scene.room)


def _nearest_order(
    start_xy: tuple[float, float], centres: dict[str, tuple[float, float]]
) -> list[str]:
    left = dict(centres)
    here = start_xy
    out: list[str] = []
    while left:
        rid = min(left, key=lambda r: (math.dist(here, left[r]), r))
        here = left.pop(rid)
        out.append(rid)
    return out


def perceive_and_plan(
    env: DisinfectionEnv,
    generator: Generator,
    *,
    instruction: str | None = None,
    config: GATConfig | None = None,
    cost_model: PlanningCostModel | None = None,
    on_step: StepHook | None = None,
    planning: PlanningMode = PlanningMode.GAT,
    retries: int = 0,
    pause_reserve: float = PAUSE_RESERVE_FRACTION,
) -> PerceptionStage:
    """Run the stages on a freshly reset env (module docstring); the plan is not executed.
    ``planning`` and ``retries`` say how the method plans (:mod:`planners.methods`; GAT by
    default), ``pause_reserve`` what share of the budget left it keeps free for people
    (:func:`experiments.problems.planning_budget_s`).

    The caller sets the evaluator's request first (:func:`requested_true_surfaces` and
    ``env.set_requested``: it must come before the first step).
    """
    stage = PerceptionStage()
    view = env.knowledge
    if view is None or env.executor is None:
        raise PlanningError("reset the environment before perceiving")
    text = instruction if instruction is not None else view.instruction
    env.set_perception_interest(perception_interest(text or None))

    def step(sub: Subtask) -> bool:
        _, _, terminated, truncated, info = env.step(sub)
        stage.steps.append(sub)
        stage.info = info
        if on_step is not None:
            on_step(len(stage.steps) - 1, sub, info)
        stage.ended = bool(terminated or truncated)
        return not stage.ended

    if not step(Subtask(Op.PERCEIVE, target=ROOM_TARGET)):
        stage.message = "the episode ended during the exploration"
        return stage
    view = env.knowledge
    assert view is not None
    centres = {rid: view.region(rid).center_xy for rid in view.region_ids}
    q = env.executor.robot_q()
    stage.region_order = _nearest_order((float(q[0]), float(q[1])), centres)
    for rid in stage.region_order:
        if not step(Subtask(Op.PERCEIVE, target=rid)):
            stage.message = f"the episode ended while perceiving {rid}"
            return stage
    t0 = time.perf_counter()
    view = env.knowledge
    assert view is not None
    try:
        spec = ground_open_vocabulary(text or None, view.present_objects(), view.room)
    except GroundingError as err:
        stage.message = f"the instruction names none of the perceived objects: {err}"
        return stage
    stage.spec = spec
    try:
        stage.planned = plan_surfaces(
            env,
            generator,
            spec,
            spec.surface_ids,
            config=config,
            cost_model=cost_model,
            started_s=t0,
            planning=planning,
            retries=retries,
            pause_reserve=pause_reserve,
        )
    except PlanningError as err:
        stage.message = str(err)
    return stage
