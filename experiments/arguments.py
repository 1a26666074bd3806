"""Argument types and options the ``gat-sim`` commands share, and the pathogen's one route.

Each type raises :class:`argparse.ArgumentTypeError`, so a bad value is a one-line error
(``gat-sim <command>: error: argument --room: ...``, exit 2) before the command runs.

``--pathogen NAME`` (``demo``, ``rollout``, ``plan``) names a preset of :mod:`gat_sim.pathogens`.
:func:`pathogen_target_mj_per_cm2` is the one place in ``experiments`` that turns the name into
Φ_target; :func:`pathogen_env_kwargs` and :func:`pathogen_executor_config` are how the commands
hand it to the environment and to the executor, so the route can be re-pointed here alone.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
from typing import TYPE_CHECKING, Any

from gat_sim.errors import UnknownNameError
from gat_sim.pathogens import DEFAULT_PRESET, PATHOGEN_PRESETS, target_dose

if TYPE_CHECKING:
    from gat_sim.executor import ExecutorConfig

__all__ = [
    "add_pathogen_argument",
    "finite_positive_float",
    "instruction_text",
    "non_negative_int",
    "pathogen_env_kwargs",
    "pathogen_executor_config",
    "pathogen_name",
    "pathogen_target_mj_per_cm2",
]


def non_negative_int(text: str) -> int:
    """An integer >= 0 (seeds, counts)."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a non-negative integer, got {text!r}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"expected a non-negative integer, got {value}")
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
        pathogen_target_mj_per_cm2(text)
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


def pathogen_target_mj_per_cm2(name: str) -> float:
    """Φ_target [mJ/cm²] of the pathogen preset ``name``: the one conversion in ``experiments``.

    Raises:
        UnknownNameError: no such preset (the message lists the presets).
    """
    return target_dose(name)


def pathogen_env_kwargs(name: str) -> dict[str, Any]:
    """The ``gym.make`` keyword arguments that give ``gat_sim/Disinfection-v0`` the pathogen's
    Φ_target (the env owns the conversion from the name, :mod:`gat_sim.pathogens`)."""
    pathogen_target_mj_per_cm2(name)  # refuse an unknown name here, with the presets listed
    return {"pathogen": name}


def pathogen_executor_config(name: str, base: ExecutorConfig | None = None) -> ExecutorConfig:
    """An executor config whose sweeps are planned for the pathogen's Φ_target (the executor
    gives its dose integrator the sweep's target)."""
    from gat_sim.executor import ExecutorConfig

    cfg = base if base is not None else ExecutorConfig()
    phi = pathogen_target_mj_per_cm2(name)
    return dataclasses.replace(cfg, sweep=dataclasses.replace(cfg.sweep, target_mj_per_cm2=phi))
