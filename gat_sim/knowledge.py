"""What the planner may know: the scenario and the knowledge view of an episode.

The paper's E2 runs three scenarios (Sec. III-B): *with prior knowledge* (a map of the targets is
given, possibly out of date), *without prior knowledge* and *zero-shot* (the robot must perceive
the objects, in the zero-shot case of types it has never seen). A :class:`KnowledgeView` is what a
planner is allowed to see in the chosen scenario: the prior map and what has been perceived so
far, never the hidden true scene (true poses of moved objects, objects added since the map was
made, the bystanders' paths, the event schedule).

All three run. In ``no_prior`` and ``zero_shot`` the view starts with the room (walls, door,
fixed furniture) and no object; the vision system (:mod:`gat_sim.perception`, run by the
executor's PERCEIVE through :mod:`gat_sim.perception.driven`) fills it: a PERCEIVE of the room
gives candidate regions (:attr:`KnowledgeView.regions`, ids ``region_00``...), a PERCEIVE of a
region gives perceived objects (:meth:`KnowledgeView.with_perceived`): the detector's
open-vocabulary label and the measured planes as their surfaces
(:mod:`gat_sim.perception.instances`), never a catalog template. The dose is judged on the true
surfaces; which measured object is which true one is evaluation's business only. ``zero_shot``
scenes hold objects of categories the catalog has no template for
(:func:`gat_sim.catalog_zero_shot.with_zero_shot_objects`).

Perception in the with-prior scenario, as modelled here: a PERCEIVE of a known object reveals
the object's *true current* pose (or that it is gone), whatever the distance and line of sight.
That is a ground-truth stand-in for the vision pipeline, stated as such. Objects added since the
prior are discovered the same way: the LiDAR finds a static cluster off the believed map
(:mod:`experiments.discovery`), the agent PERCEIVEs it as a candidate region
(:mod:`envs.discovered`), and the true object whose footprint the cluster falls in is revealed
with its true pose and added to the view (source ``"perceived"``, no usage history); a candidate
no unknown object explains is dropped with the reason.

Usage histories (the data of the temporal level's Poisson prior) are known for the prior's
objects, as daily counts; the true rate the counts were drawn from is hidden (the view's
``rate_per_day`` is the counts' mean, and the JSON omits the true rate).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field, replace
from enum import Enum
from typing import Any

from gat_sim.approach import PlanningGraph, planning_graph
from gat_sim.budget import check_time_budget_s
from gat_sim.catalog import ObjectInstance, UsageHistory
from gat_sim.errors import UnknownNameError
from gat_sim.footprints import Footprint, Pose2D
from gat_sim.navigation import DEFAULT_GRID_RESOLUTION_M, OccupancyGrid, room_grid
from gat_sim.pathogens import DoseCriterion
from gat_sim.perception.viewpoints import Region
from gat_sim.room import Room
from gat_sim.scene import PriorMap, Scene
from gat_sim.surfaces import SemanticSurface

__all__ = [
    "PERCEPTION_SCENARIOS",
    "REGION_PREFIX",
    "ROOM_TARGET",
    "KnowledgeView",
    "KnownObject",
    "Scenario",
    "check_scenario",
    "knowledge_from_prior",
    "region_id",
]


class Scenario(str, Enum):
    """The paper's three E2 scenarios."""

    WITH_PRIOR = "with_prior"
    NO_PRIOR = "no_prior"
    ZERO_SHOT = "zero_shot"


#: Scenarios whose knowledge starts with no object and is filled by perception.
PERCEPTION_SCENARIOS: tuple[Scenario, ...] = (Scenario.NO_PRIOR, Scenario.ZERO_SHOT)
#: The target of a PERCEIVE of the whole room (exploration), and the prefix of region ids.
ROOM_TARGET = "room"
REGION_PREFIX = "region_"


def region_id(k: int) -> str:
    """The PERCEIVE target of the exploration's ``k``-th candidate region (``region_03``)."""
    return f"{REGION_PREFIX}{k:02d}"


def check_scenario(value: Scenario | str) -> Scenario:
    """The scenario named ``value``.

    Raises:
        UnknownNameError: no such scenario (lists the valid names).
    """
    try:
        return Scenario(value)
    except ValueError:
        raise UnknownNameError("scenario", value, [s.value for s in Scenario]) from None


@dataclass(frozen=True)
class KnownObject:
    """An object as the planner knows it.

    Attributes:
        instance: The object with the pose the planner believes (prior pose, or the perceived one).
        source: ``"prior"`` (from the prior map) or ``"perceived"`` (updated by a PERCEIVE).
        perceived_at_s: Episode time of the last PERCEIVE of it [s] (None: never).
        absent: A PERCEIVE found it gone (it was removed since the prior map was made).
    """

    instance: ObjectInstance
    source: str = "prior"
    perceived_at_s: float | None = None
    absent: bool = False

    @property
    def id(self) -> str:
        return self.instance.id

    def to_json(self) -> dict[str, Any]:
        out = self.instance.to_json()
        out.pop("usage_rate_true_per_day", None)  # ground truth, not planner knowledge
        return {
            **out,
            "source": self.source,
            "perceived_at_s": None
            if self.perceived_at_s is None
            else round(self.perceived_at_s, 6),
            "absent": self.absent,
        }


@dataclass(frozen=True)
class KnowledgeView:
    """Everything a planner may use in one episode (see the module docstring).

    Attributes:
        scenario: The scenario.
        room: The venue (walls, doors, fixed furniture: known in every scenario).
        robot_start: The robot's start pose.
        objects: Known objects, ordered by id.
        instruction: The user's instruction, as given (grounding is the planner's job).
        requested: Surface ids to disinfect, when the caller listed them (else empty: the
            instruction says what to do).
        time_budget_s: The time budget of the task [s]; None: no budget (:mod:`gat_sim.budget`).
        criterion: When a surface counts as disinfected (Φ_target, area fraction).
        regions: Candidate regions the room's exploration found (ids ``region_<kk>``, in order).
    """

    scenario: Scenario
    room: Room
    robot_start: Pose2D
    objects: tuple[KnownObject, ...]
    instruction: str = ""
    requested: tuple[str, ...] = ()
    time_budget_s: float | None = None
    criterion: DoseCriterion = field(default_factory=DoseCriterion)
    regions: tuple[Region, ...] = ()

    @property
    def region_ids(self) -> tuple[str, ...]:
        return tuple(region_id(k) for k in range(len(self.regions)))

    def region(self, region_id: str) -> Region:
        """The candidate region ``region_id``; :class:`UnknownNameError` lists the known ids."""
        ids = self.region_ids
        if region_id not in ids:
            raise UnknownNameError("region", region_id, ids)
        return self.regions[ids.index(region_id)]

    def with_regions(self, regions: Sequence[Region]) -> KnowledgeView:
        """The view after the room's exploration found ``regions``."""
        return replace(self, regions=tuple(regions))

    def with_perceived(
        self, objects: Sequence[ObjectInstance], time_s: float, *, replace_earlier: bool = True
    ) -> KnowledgeView:
        """The view whose perceived objects are ``objects`` (the vision system's latest
        results, which replace the earlier ones: tracks merge and labels settle as views add
        up), perceived at ``time_s`` [s]; objects from a prior map are kept.
        ``replace_earlier=False`` adds ``objects`` to the earlier perceived ones instead (an
        object of the same id is replaced): the with-prior discovery of an object the map
        lacks, where the earlier perceived objects are the prior's, verified by a PERCEIVE."""
        new_ids = {o.id for o in objects}
        kept = tuple(
            o
            for o in self.objects
            if (o.source != "perceived" or o.absent or not replace_earlier) and o.id not in new_ids
        )
        new = tuple(KnownObject(o, "perceived", float(time_s)) for o in objects)
        return replace(self, objects=tuple(sorted(kept + new, key=lambda o: o.id)))

    @property
    def object_ids(self) -> tuple[str, ...]:
        return tuple(o.id for o in self.objects)

    def object(self, object_id: str) -> KnownObject:
        """The known object ``object_id``; :class:`UnknownNameError` lists the known ids."""
        for o in self.objects:
            if o.id == object_id:
                return o
        raise UnknownNameError("known object", object_id, self.object_ids)

    def present_objects(self) -> tuple[ObjectInstance, ...]:
        """The known objects not found absent, with their believed poses."""
        return tuple(o.instance for o in self.objects if not o.absent)

    def surfaces(self) -> tuple[SemanticSurface, ...]:
        """The surfaces of the known, present objects (believed poses), world frame."""
        return tuple(s for o in self.present_objects() for s in o.surfaces())

    def surface_ids(self) -> tuple[str, ...]:
        return tuple(s.id for s in self.surfaces())

    def footprints(self, *, include_room: bool = True) -> tuple[Footprint, ...]:
        """Obstacle footprints as the planner believes them (for its navigation grid)."""
        out: list[Footprint] = list(self.room.footprints()) if include_room else []
        for o in self.present_objects():
            out.extend(o.footprints())
        return tuple(out)

    def grid(self, resolution_m: float = DEFAULT_GRID_RESOLUTION_M) -> OccupancyGrid:
        """The occupancy grid of the believed map (room plus known, present objects)."""
        return room_grid(self.room, self.footprints(), resolution_m=resolution_m)

    def planning_graph(
        self,
        start: Sequence[float],
        object_ids: Sequence[str],
        *,
        standoff_m: float,
        reach_m: float,
        resolution_m: float = DEFAULT_GRID_RESOLUTION_M,
    ) -> PlanningGraph:
        """The planner's graph G on the believed map (:func:`gat_sim.approach.planning_graph`):
        node 0 the robot at ``start`` (x, y[, yaw]), then the approach poses of the known,
        present objects ``object_ids``. Objects with only horizontal surfaces are approached from
        the side of the robot's start pose, as the executor does, so that the planner's nodes are
        the poses the robot will drive to.

        Raises:
            UnknownNameError: an id that is not a known, present object.
            UnreachableError: no free approach pose for an object (names it).
        """
        surfaces_of = {}
        for oid in object_ids:
            known = self.object(oid)
            if known.absent:
                present = [o.id for o in self.present_objects()]
                raise UnknownNameError("present object", oid, present)
            surfaces_of[oid] = known.instance.surfaces()
        return planning_graph(
            self.grid(resolution_m),
            start,
            surfaces_of,
            standoff_m=standoff_m,
            reach_m=reach_m,
            prefer_xy=(self.robot_start.x, self.robot_start.y),
        )

    def believed_scene(self, seed: int = 0) -> Scene:
        """The room as the planner believes it: the known, present objects at their believed
        poses, no people, no scheduled moves (for planning-time estimates such as sweep plans
        on a model that holds no hidden truth)."""
        objects = tuple(sorted(self.present_objects(), key=lambda o: o.id))
        days = max((len(o.usage.counts) for o in objects), default=1)
        return Scene(
            seed=int(seed),
            room=self.room,
            objects=objects,
            robot_start=self.robot_start,
            bystanders=(),
            prior=PriorMap(objects=objects),
            events=(),
            history_days=max(days, 1),
        )

    def perceived(
        self, object_id: str, true_object: ObjectInstance | None, time_s: float
    ) -> KnowledgeView:
        """The view after a PERCEIVE of ``object_id`` at ``time_s`` [s]: the object takes its
        true pose (``true_object``), or is marked absent when ``true_object`` is None."""
        known = self.object(object_id)
        if true_object is None:
            new = replace(known, source="perceived", perceived_at_s=float(time_s), absent=True)
        else:
            # Perception gives the pose; the usage history stays what the planner had.
            seen = ObjectInstance(
                true_object.id, true_object.geometry, true_object.pose, known.instance.usage
            )
            new = KnownObject(seen, "perceived", float(time_s), False)
        return replace(self, objects=tuple(new if o.id == object_id else o for o in self.objects))

    def to_json(self) -> dict[str, Any]:
        """A JSON-ready description (plain lists and numbers; a new object on every call)."""
        return {
            "format": "gat_sim.knowledge/1",
            "scenario": self.scenario.value,
            "instruction": self.instruction,
            "requested": list(self.requested),
            "time_budget_s": self.time_budget_s,
            "target_mj_per_cm2": self.criterion.target_mj_per_cm2,
            "area_fraction": self.criterion.area_fraction,
            "room": self.room.to_json(),
            "robot_start": self.robot_start.to_json(),
            "objects": [o.to_json() for o in self.objects],
            "regions": [
                {
                    "id": rid,
                    "center_xy": [round(v, 6) for v in r.center_xy],
                    "half_xy": [round(v, 6) for v in r.half_xy],
                    "yaw": round(r.yaw, 6),
                    "top_m": round(r.top_m, 6),
                }
                for rid, r in zip(self.region_ids, self.regions, strict=True)
            ],
        }


def _planner_copy(o: ObjectInstance) -> ObjectInstance:
    """The object with its true usage rate hidden: ``rate_per_day`` becomes the maximum-likelihood
    estimate from the counts (what a planner could compute itself); the counts are kept."""
    usage = UsageHistory(rate_per_day=o.usage.mean_per_day, counts=o.usage.counts)
    return ObjectInstance(o.id, o.geometry, o.pose, usage)


def knowledge_from_prior(
    scene: Scene,
    scenario: Scenario | str = Scenario.WITH_PRIOR,
    *,
    instruction: str = "",
    requested: Sequence[str] | Iterable[str] = (),
    time_budget_s: float | None = None,
    criterion: DoseCriterion | None = None,
) -> KnowledgeView:
    """The knowledge at the start of an episode: the scene's prior map (with-prior scenario),
    or no object at all (``no_prior``, ``zero_shot``: perception fills the view).

    Raises:
        UnknownNameError: see :func:`check_scenario`.
    """
    sc = check_scenario(scenario)
    prior = () if sc in PERCEPTION_SCENARIOS else scene.prior.objects
    objects = tuple(KnownObject(_planner_copy(o)) for o in sorted(prior, key=lambda o: o.id))
    return KnowledgeView(
        scenario=sc,
        room=scene.room,
        robot_start=scene.robot_start,
        objects=objects,
        instruction=str(instruction),
        requested=tuple(requested),
        time_budget_s=check_time_budget_s(time_budget_s),
        criterion=criterion if criterion is not None else DoseCriterion(),
    )
