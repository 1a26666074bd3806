"""The ``gat-sim`` command line.

Each subcommand lives in its own module ``experiments.cmd_<name>`` exposing
``add_arguments(parser)`` and ``run(args) -> int``; modules are imported only when their command
runs, so ``gat-sim --help`` stays fast.
"""

from __future__ import annotations

import argparse
import importlib
import logging
import os
import sys
from collections.abc import Sequence

from gat_sim.errors import GatSimError

__all__ = ["main"]

# name -> one-line help. Order is the order shown by --help.
COMMANDS: dict[str, str] = {
    "demo": "plan a disinfection with GAT, execute it in Disinfection-v0, record it (main job)",
    "rollout": "execute and record a given plan (PLAN.json) on a sampled scene",
    "scene": "sample a scene and write its JSON description and compiled MJCF",
    "plan": "plan a task sequence with GAT (Algorithm 1) and write it with its history",
    "view": "open a recorded rollout (.rrd) in the Rerun viewer",
    "e1": "experiment E1: patrol orderings by every arm (GAT, generators alone, AM, random)",
    "transfer": "keep the NN fine-tuned over GAT runs, measure it alone on held-out patrols",
}


def _build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="gat-sim", description=__doc__.splitlines()[0])
    parser.add_argument("-v", "--verbose", action="store_true", help="log at DEBUG level")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for name, help_text in COMMANDS.items():
        sub.add_parser(name, help=help_text, description=help_text)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the process exit code."""
    # Headless rendering on CPU: EGL (Mesa). Must be chosen before mujoco is imported.
    os.environ.setdefault("MUJOCO_GL", "egl")
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = _build_parser()
    # Parse once for the command name, then let the command's module add its own arguments.
    known, _ = parser.parse_known_args(argv)
    module = importlib.import_module(f"experiments.cmd_{known.command}")
    command_parser = argparse.ArgumentParser(
        prog=f"gat-sim {known.command}", description=COMMANDS[known.command]
    )
    command_parser.add_argument("-v", "--verbose", action="store_true", help="log at DEBUG level")
    module.add_arguments(command_parser)
    command_index = argv.index(known.command)
    args = command_parser.parse_args(argv[command_index + 1 :])
    # Everything logs at WARNING and above, the experiments (the commands' own progress) at INFO;
    # -v shows the library's INFO and DEBUG lines too (FSM transitions, violations as they happen).
    verbose = args.verbose or known.verbose
    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    for package in ("gat_sim", "planners", "envs", "experiments"):
        level = logging.INFO if package == "experiments" else logging.WARNING
        logging.getLogger(package).setLevel(logging.DEBUG if verbose else level)
    try:
        return int(module.run(args))
    except GatSimError as err:
        print(f"gat-sim {known.command}: error: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"gat-sim {known.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    raise SystemExit(main())
