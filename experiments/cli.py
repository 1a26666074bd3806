"""The ``gat-sim`` command line.

Each subcommand lives in its own module ``experiments.cmd_<name>`` exposing
``add_arguments(parser)`` and ``run(args) -> int``; a module is imported only when its command is
named (to run it, or for its ``--help``), so ``gat-sim --help`` stays fast. Bad arguments are a
one-line error and exit 2; ``gat-sim <command> --help`` lists the command's options with their
defaults.
"""

from __future__ import annotations

import argparse
import importlib
import logging
import os
import sys
from collections.abc import Sequence
from typing import Any, NoReturn

from gat_sim.errors import GatSimError

__all__ = ["COMMANDS", "build_parser", "main"]

#: Exit code when stdout's reader closes the pipe: 128 + SIGPIPE (13), what a shell reports for a
#: program killed by SIGPIPE.
EXIT_BROKEN_PIPE = 141

# name -> one-line help. Order is the order shown by --help.
COMMANDS: dict[str, str] = {
    "demo": "plan a disinfection with GAT, execute it in Disinfection-v0, record it (main job)",
    "rollout": "execute and record a given plan (PLAN.json) on a sampled scene",
    "scene": "sample a scene and write its JSON description and compiled MJCF",
    "ground": "ground an instruction on a sampled scene and write the surfaces it names",
    "grounding": "LLM grounding against the grammar on the E2 instruction set (replayed)",
    "plan": "plan a task sequence with GAT (Algorithm 1) and write it with its history",
    "view": "open a recorded rollout (.rrd) in the Rerun viewer",
    "e1": "experiment E1: patrol orderings by every arm (GAT, generators alone, AM, random)",
    "ablation": "E1's ablation: GAT vs the AM alone under a per-call move budget (to 1,000 waypoints)",
    "e2": "experiment E2: five methods on the instructions and scenarios (Table I, Fig. 5)",
    "transfer": "keep the NN fine-tuned over GAT runs, measure it alone on held-out patrols",
}


class _DefaultsFormatter(argparse.ArgumentDefaultsHelpFormatter):
    """Every option's default in ``--help``, once: an option whose help already says its default
    in words (``(default: the shipped fifteen)``, ``(default 2)``) or that has none to show
    (``None``: required, or worked out when it runs) gets no ``(default: ...)`` appended."""

    def _get_help_string(self, action: argparse.Action) -> str | None:
        text = action.help or ""
        if "(default" in text or action.default is None:
            return text
        return super()._get_help_string(action)


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors (``gat-sim demo: error: ...``, exit 2), as the README
    promises for every command, and every option's default shown in ``--help``
    (:class:`_DefaultsFormatter`)."""

    def __init__(self, **kwargs: Any) -> None:
        kwargs.setdefault("formatter_class", _DefaultsFormatter)
        super().__init__(**kwargs)

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def _command_of(argv: Sequence[str]) -> str | None:
    """The command named in ``argv`` (the first word that is not an option), or None."""
    for word in argv:
        if word == "--":
            return None
        if not word.startswith("-"):
            return word if word in COMMANDS else None
    return None


def build_parser(commands: Sequence[str] | None = None) -> argparse.ArgumentParser:
    """The ``gat-sim`` parser; the commands in ``commands`` (default: all) get their options.

    A command's module is imported only to add its options, so :func:`main` passes just the
    command being run and ``gat-sim --help`` imports none.
    """
    parser = _Parser(prog="gat-sim", description=__doc__.splitlines()[0])
    parser.add_argument("-v", "--verbose", action="store_true", help="log at DEBUG level")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    wanted = COMMANDS if commands is None else commands
    for name, help_text in COMMANDS.items():
        command_parser = sub.add_parser(name, help=help_text, description=help_text)
        # SUPPRESS: an absent command-level -v must not reset a top-level one (gat-sim -v demo).
        command_parser.add_argument(
            "-v",
            "--verbose",
            action="store_true",
            default=argparse.SUPPRESS,
            help="log at DEBUG level",
        )
        if name in wanted:
            importlib.import_module(f"experiments.cmd_{name}").add_arguments(command_parser)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the process exit code."""
    # Headless rendering on CPU: EGL (Mesa). Must be chosen before mujoco is imported.
    os.environ.setdefault("MUJOCO_GL", "egl")
    argv = list(sys.argv[1:] if argv is None else argv)
    command = _command_of(argv)
    parser = build_parser([] if command is None else [command])
    args = parser.parse_args(argv)
    module = importlib.import_module(f"experiments.cmd_{args.command}")
    # Everything logs at WARNING and above, the experiments (the commands' own progress) at INFO;
    # -v shows the library's INFO and DEBUG lines too (FSM transitions, violations as they happen).
    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    for package in ("gat_sim", "planners", "envs", "experiments"):
        level = logging.INFO if package == "experiments" else logging.WARNING
        logging.getLogger(package).setLevel(logging.DEBUG if args.verbose else level)
    try:
        code = int(module.run(args))
        sys.stdout.flush()  # here, not at exit, so a closed pipe is caught below
        return code
    except GatSimError as err:
        print(f"gat-sim {args.command}: error: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"gat-sim {args.command}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        # The reader went away (`gat-sim view FILE | head -1`): stop quietly, as a C tool killed
        # by SIGPIPE would, and point stdout at /dev/null so the exit flush cannot raise again.
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return EXIT_BROKEN_PIPE


if __name__ == "__main__":
    raise SystemExit(main())
