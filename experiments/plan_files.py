"""Plan files: what ``gat-sim plan --json`` writes and ``gat-sim rollout --plan`` reads.

A plan file is the subtask JSON list of a planner, or the whole output of ``gat-sim plan``
(:func:`load_plan`). The latter records the scene it was planned on (:data:`PLAN_SCENE_KEYS`,
written by :func:`plan_scene`), so a rollout on another scene is refused (:func:`check_plan_scene`),
and may list the surfaces it requests (:func:`requested_by_plan`). Both sides of each check live
here, so the keys have one owner.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING, Any

from gat_sim.errors import InvalidArgumentError, SequenceFormatError
from gat_sim.knowledge import PERCEPTION_SCENARIOS, Scenario
from gat_sim.tasks import Op, Subtask, sequence_from_json

if TYPE_CHECKING:
    from experiments.rollout import RolloutOptions

__all__ = ["PLAN_SCENE_KEYS", "check_plan_scene", "load_plan", "plan_scene", "requested_by_plan"]


# The scene-dynamics fields that change the prior map (the map a plan is made on).
_PRIOR_MAP_KEYS = ("prior_moved", "prior_added", "prior_removed")
#: What a plan file records of the scene it was planned on: ``gat-sim plan --json`` on a sampled
#: scene writes them (:func:`plan_scene`), ``rollout --plan`` refuses a plan whose values differ
#: from its own (:func:`check_plan_scene`). The scene seed and the scenario name the room and what
#: the planner knew of it, the pathogen its Φ_target (so the dwell times), the prior map's changes
#: the map the plan was made on. Not the moves during the episode: a plan cannot depend on them.
#: Each is also the ``rollout`` flag that sets it (``prior_moved`` → ``--prior-moved``).
PLAN_SCENE_KEYS = ("seed", "scenario", "pathogen", *_PRIOR_MAP_KEYS)


def plan_scene(source: Any) -> dict[str, Any]:
    """The record of :data:`PLAN_SCENE_KEYS` for a plan file.

    Args:
        source: Anything with those attributes: ``gat-sim plan``'s arguments, or the
            :class:`~experiments.rollout.RolloutOptions` of a rollout. In the perception scenarios the
            room is static (the prior map's changes are 0 whatever the flags say), as
            :func:`experiments.rollout.run_rollout` runs it.
    """
    static = Scenario(source.scenario) in PERCEPTION_SCENARIOS
    record: dict[str, Any] = {
        "seed": int(source.seed),
        "scenario": str(source.scenario),
        "pathogen": str(source.pathogen),
    }
    for key in _PRIOR_MAP_KEYS:
        record[key] = 0 if static else int(getattr(source, key))
    return record


def check_plan_scene(plan_file: dict[str, Any], options: RolloutOptions, plan_path: Path) -> None:
    """Refuse a plan file planned on another scene than this rollout's.

    A key of :data:`PLAN_SCENE_KEYS` the file lacks is not checked: a bare subtask list, a
    hand-written plan, or a plan written before ``gat-sim plan`` recorded its scene is accepted
    as it is.

    Raises:
        SequenceFormatError: a recorded value of the wrong type.
        InvalidArgumentError: a recorded value that differs from the rollout's; the message names
            both values and the flag to pass.
    """
    ours = plan_scene(options)
    for key in PLAN_SCENE_KEYS:
        if key not in plan_file:
            continue
        planned, here = plan_file[key], ours[key]
        if type(planned) is not type(here):  # bool is no int here
            what = "an integer" if isinstance(here, int) else "a string"
            raise SequenceFormatError(f"{plan_path}: {key!r} must be {what}, got {planned!r}")
        if planned != here:
            flag = "--" + key.replace("_", "-")
            raise InvalidArgumentError(
                f"{plan_path} was planned with {flag} {planned}, this rollout has {flag} {here}: "
                f"pass {flag} {planned} (or plan again)"
            )


def load_plan(path: Path) -> tuple[list[Subtask], dict[str, Any]]:
    """A plan file: the subtask JSON list, or the whole output of ``gat-sim plan``.

    Returns the sequence and the rest of the file (``{}`` for a bare list).

    Raises:
        InvalidArgumentError: the file cannot be read.
        SequenceFormatError: not UTF-8 JSON, not a sequence, or an empty one.
    """
    try:
        raw = Path(path).read_bytes()
    except OSError as err:
        raise InvalidArgumentError(f"cannot read plan {path}: {err.strerror or err}") from None
    try:
        data = json.loads(raw.decode("utf-8"))
    except UnicodeDecodeError as err:
        raise SequenceFormatError(
            f"{path}: not UTF-8 text (byte {err.start}: {raw[err.start : err.start + 1]!r})"
        ) from None
    except (json.JSONDecodeError, RecursionError) as err:
        raise SequenceFormatError(f"{path}: not valid JSON: {err}") from None
    try:
        sequence = sequence_from_json(data)
    except SequenceFormatError as err:
        raise SequenceFormatError(f"{path}: {err}") from None
    if not sequence:
        raise SequenceFormatError(f"{path}: the plan has no subtasks; nothing to execute")
    return sequence, (dict(data) if isinstance(data, dict) else {})


def requested_by_plan(
    plan_file: dict[str, Any], sequence: list[Subtask], knowledge: Any, plan_path: Path
) -> list[str]:
    """The surfaces a plan file requests: its ``requested`` list, else its known DISINFECT
    targets. Refuses a plan that requests none (its success would be vacuous)."""
    listed = plan_file.get("requested")
    if listed is not None:
        if not isinstance(listed, list) or not all(isinstance(x, str) for x in listed):
            raise SequenceFormatError(f"{plan_path}: 'requested' must be a list of surface ids")
        requested = list(listed)
    else:
        requested = _disinfect_targets(sequence, knowledge)
    if not requested:
        why = (
            "its 'requested' list is empty"
            if listed is not None
            else "no 'requested' list and no DISINFECT of a known surface"
        )
        raise SequenceFormatError(
            f"{plan_path}: the plan requests no surface of this scene ({why}), so its success "
            "would be vacuous; nothing was run"
        )
    return requested


def _disinfect_targets(sequence: list[Subtask], knowledge: Any) -> list[str]:
    known = set(knowledge.surface_ids())
    return list(
        dict.fromkeys(
            s.target
            for s in sequence
            if s.op is Op.DISINFECT and s.target is not None and s.target in known
        )
    )
