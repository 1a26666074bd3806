"""``gat-sim scene``: sample a scene, describe it, write its JSON description and MJCF."""

from __future__ import annotations

import argparse
import json
import logging
import sys
from pathlib import Path

from experiments.arguments import (
    add_scenario_argument,
    bounded_int,
    non_negative_int,
    seed_value,
    writes_to_stdout,
)
from experiments.results import write_atomic
from gat_sim.catalog_zero_shot import with_zero_shot_objects
from gat_sim.errors import InvalidArgumentError
from gat_sim.knowledge import Scenario
from gat_sim.scene import (
    MAX_BYSTANDERS,
    MAX_MOVE_EVENTS,
    MAX_OBJECTS,
    MAX_PRIOR_REMOVED,
    sample_scene,
)

__all__ = ["add_arguments", "run"]

log = logging.getLogger(__name__)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--seed", type=seed_value, required=True, help="scene seed (>= 0)")
    parser.add_argument(
        "--objects",
        type=bounded_int(1, MAX_OBJECTS),
        default=None,
        metavar="N",
        help=f"number of objects, 1-{MAX_OBJECTS} (default: drawn from 10-16)",
    )
    parser.add_argument(
        "--bystanders",
        type=bounded_int(0, MAX_BYSTANDERS),
        default=2,
        metavar="N",
        help=f"people walking around, 0-{MAX_BYSTANDERS} (default 2)",
    )
    parser.add_argument(
        "--prior-moved",
        type=non_negative_int,
        default=0,
        metavar="N",
        help="objects whose pose in the prior map is outdated",
    )
    parser.add_argument(
        "--prior-added",
        type=non_negative_int,
        default=0,
        metavar="N",
        help="true objects missing from the prior map",
    )
    parser.add_argument(
        "--prior-removed",
        type=bounded_int(0, MAX_PRIOR_REMOVED),
        default=0,
        metavar="N",
        help=f"prior-map objects that no longer exist, 0-{MAX_PRIOR_REMOVED}",
    )
    parser.add_argument(
        "--events",
        "--move-events",
        dest="events",
        type=bounded_int(0, MAX_MOVE_EVENTS),
        default=0,
        metavar="N",
        help=f"objects moving during the episode, 0-{MAX_MOVE_EVENTS}",
    )
    add_scenario_argument(parser)
    parser.add_argument(
        "--json",
        type=Path,
        default=None,
        metavar="PATH",
        help="write the scene description as JSON ('-' for stdout)",
    )
    parser.add_argument(
        "--xml",
        type=Path,
        default=None,
        metavar="PATH",
        help="write the compiled scene as MJCF ('-' for stdout)",
    )


def _check_writable(path: Path, flag: str) -> None:
    if path.exists() and path.is_dir():
        raise InvalidArgumentError(f"{flag} {path}: is a directory, give a file path")
    if not path.parent.exists():
        raise InvalidArgumentError(f"{flag} {path}: directory {path.parent} does not exist")


def run(args: argparse.Namespace) -> int:
    json_to_stdout, xml_to_stdout = writes_to_stdout(args.json), writes_to_stdout(args.xml)
    if json_to_stdout and xml_to_stdout:
        raise InvalidArgumentError("--json - and --xml - both write to stdout: give one a file")
    if args.json is not None and not json_to_stdout:
        _check_writable(args.json, "--json")
    if args.xml is not None and not xml_to_stdout:
        _check_writable(args.xml, "--xml")
    scene = sample_scene(
        args.seed,
        n_objects=args.objects,
        n_bystanders=args.bystanders,
        prior_moved=args.prior_moved,
        prior_added=args.prior_added,
        prior_removed=args.prior_removed,
        n_events=args.events,
    )
    if args.scenario == Scenario.ZERO_SHOT.value:
        # The zero-shot scenario's scene: a walker and a bedside cabinet in place of larger objects.
        scene = with_zero_shot_objects(scene)
    model = scene.compile()
    if json_to_stdout:
        json.dump(scene.to_json(), sys.stdout, indent=1)
        sys.stdout.write("\n")
    elif xml_to_stdout:
        sys.stdout.write(scene.to_xml())
    else:
        print(scene.describe())
        print(
            f"model: {model.nbody} bodies, {model.ngeom} geoms, {model.nq} qpos, "
            f"{model.nu} actuators, {model.nmocap} mocap bodies"
        )
    if args.json is not None and not json_to_stdout:
        write_atomic(args.json, json.dumps(scene.to_json(), indent=1) + "\n")
        log.info("wrote %s", args.json)
    if args.xml is not None and not xml_to_stdout:
        write_atomic(args.xml, scene.to_xml())
        log.info("wrote %s", args.xml)
    return 0
