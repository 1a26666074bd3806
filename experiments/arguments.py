"""Argument types and options the ``gat-sim`` commands share, and the pathogen's one route.

Each type raises :class:`argparse.ArgumentTypeError`, so a bad value is a one-line error
(``gat-sim <command>: error: argument --room: ...``, exit 2) before the command runs.

``--pathogen NAME`` (``demo``, ``rollout``, ``plan``) names a preset of :mod:`gat_sim.pathogens`.
:func:`pathogen_criterion` is the one place in ``experiments`` that turns the name into the
criterion (:class:`gat_sim.pathogens.DoseCriterion`); :func:`pathogen_env_kwargs` and :func:`pathogen_executor_config` are how the commands
hand it to the environment and to the executor, so the route can be re-pointed here alone.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

from gat_sim.budget import MAX_TIME_BUDGET_S, SECONDS_PER_MINUTE
from gat_sim.errors import InvalidArgumentError, UnknownNameError
from gat_sim.pathogens import DEFAULT_PRESET, PATHOGEN_PRESETS, DoseCriterion
from gat_sim.streams import MAX_SEED

if TYPE_CHECKING:
    from gat_sim.executor import ExecutorConfig

__all__ = [
    "MAX_TIME_BUDGET_MINUTES",
    "STDOUT",
    "add_llm_threads_argument",
    "add_pathogen_argument",
    "add_progress_argument",
    "add_scenario_argument",
    "bounded_int",
    "finite_positive_float",
    "instruction_text",
    "non_negative_int",
    "pathogen_criterion",
    "pathogen_env_kwargs",
    "pathogen_executor_config",
    "pathogen_name",
    "positive_int",
    "scenario_name",
    "seed_value",
    "time_budget_minutes",
    "writes_to_stdout",
]


#: The output path that means standard output (``--json -``, ``--xml -``).
STDOUT = "-"


def writes_to_stdout(path: object) -> bool:
    """Whether an output option names standard output (:data:`STDOUT`) rather than a file."""
    return path is not None and str(path) == STDOUT


def non_negative_int(text: str) -> int:
    """An integer >= 0 (seeds, counts)."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a non-negative integer, got {text!r}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"expected a non-negative integer, got {value}")
    return value


def bounded_int(low: int, high: int) -> Callable[[str], int]:
    """An argparse type: an integer in [low, high] (a count with a limit, a seed)."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(
                f"expected an integer in [{low}, {high}], got {text!r}"
            ) from None
        if not low <= value <= high:
            raise argparse.ArgumentTypeError(f"expected an integer in [{low}, {high}], got {value}")
        return value

    return parse


#: A scene seed: an integer in [0, :data:`gat_sim.streams.MAX_SEED`].
seed_value = bounded_int(0, MAX_SEED)


def positive_int(text: str) -> int:
    """An integer >= 1 (threads, sizes, repeats)."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer >= 1, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected an integer >= 1, got {value}")
    return value


def finite_positive_float(text: str) -> float:
    """A finite number > 0 (a length [m], a duration [min] or [s]); nan and inf are refused."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"expected a finite number > 0, got {text!r}")
    return value


#: The longest time budget a command takes [min] (:data:`gat_sim.budget.MAX_TIME_BUDGET_S`).
MAX_TIME_BUDGET_MINUTES = MAX_TIME_BUDGET_S / SECONDS_PER_MINUTE


def time_budget_minutes(text: str) -> float:
    """A time budget [min]: a finite number in (0, :data:`MAX_TIME_BUDGET_MINUTES`]."""
    value = finite_positive_float(text)
    if value > MAX_TIME_BUDGET_MINUTES:
        raise argparse.ArgumentTypeError(
            f"expected at most {MAX_TIME_BUDGET_MINUTES:g} min, got {text!r}"
        )
    return value


def pause_reserve_fraction(text: str) -> float:
    """A share of the time budget kept free for people, in [0, 1)
    (:func:`experiments.problems.check_pause_reserve`)."""
    from experiments.problems import check_pause_reserve

    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    try:
        return check_pause_reserve(value)
    except InvalidArgumentError as err:
        raise argparse.ArgumentTypeError(str(err)) from None


def instruction_text(text: str) -> str:
    """An instruction: blank text is refused (it would silently mean "every surface")."""
    if not text.strip():
        raise argparse.ArgumentTypeError(
            "the instruction is empty; say what to disinfect (e.g. 'disinfect everything'), "
            "or leave --instruction out for the command's default"
        )
    return text


def pathogen_name(text: str) -> str:
    """A pathogen preset name (:data:`gat_sim.pathogens.PATHOGEN_PRESETS`)."""
    try:
        pathogen_criterion(text)
    except UnknownNameError as err:
        raise argparse.ArgumentTypeError(str(err)) from None
    return text


def add_pathogen_argument(parser: argparse.ArgumentParser) -> None:
    """``--pathogen NAME`` with the presets listed in its help."""
    parser.add_argument(
        "--pathogen",
        type=pathogen_name,
        default=DEFAULT_PRESET,
        metavar="NAME",
        help=f"pathogen preset giving the target dose: {', '.join(sorted(PATHOGEN_PRESETS))}",
    )


def add_progress_argument(parser: argparse.ArgumentParser) -> None:
    """``--no-progress``: no progress bars (``args.no_progress``; bars go to stderr)."""
    parser.add_argument("--no-progress", action="store_true", help="no progress bars")


def add_llm_threads_argument(parser: argparse.ArgumentParser, *, records_with: str) -> None:
    """``--llm-threads N``: the CPU threads of the local model (default: llama.cpp's choice), for
    a command that records replies with it when given ``records_with`` (the flag, for the
    help)."""
    parser.add_argument(
        "--llm-threads",
        type=positive_int,
        default=None,
        help=f"CPU threads of the local model with {records_with} (None: llama.cpp's choice)",
    )


def scenario_name(text: str) -> str:
    """A scenario name (:class:`gat_sim.knowledge.Scenario`, the one owner of the choices)."""
    from gat_sim.knowledge import Scenario

    names = [s.value for s in Scenario]
    if text not in names:
        raise argparse.ArgumentTypeError(f"unknown scenario {text!r}; valid: {', '.join(names)}")
    return text


def add_scenario_argument(parser: argparse.ArgumentParser) -> None:
    """``--scenario NAME``: what the planner knows (``with_prior``: the prior map; ``no_prior``:
    the room only, objects from perception; ``zero_shot``: the same, with objects of categories
    the catalog has no template for)."""
    from gat_sim.knowledge import Scenario

    parser.add_argument(
        "--scenario",
        type=scenario_name,
        default=Scenario.WITH_PRIOR.value,
        metavar="NAME",
        help="what the planner knows: with_prior (the prior map), no_prior (the room only; "
        "objects from perception), zero_shot (no_prior with objects of categories the catalog "
        "has no template for)",
    )


def pathogen_criterion(name: str) -> DoseCriterion:
    """The disinfection criterion (Φ_target, area fraction) of the pathogen preset ``name``.

    Raises:
        UnknownNameError: no such preset (the message lists the presets).
    """
    return DoseCriterion.for_pathogen(name)


def pathogen_env_kwargs(name: str) -> dict[str, Any]:
    """The ``gym.make`` keyword arguments that give ``gat_sim/Disinfection-v0`` the pathogen's
    criterion (the env owns the conversion from the name, :mod:`gat_sim.pathogens`)."""
    pathogen_criterion(name)  # refuse an unknown name here, with the presets listed
    return {"pathogen": name}


def pathogen_executor_config(name: str, base: ExecutorConfig | None = None) -> ExecutorConfig:
    """An executor config with the pathogen's criterion: the one value its sweeps are planned
    for and its dose integrator judges by."""
    from gat_sim.executor import ExecutorConfig

    cfg = base if base is not None else ExecutorConfig()
    return dataclasses.replace(cfg, criterion=pathogen_criterion(name))
