"""The exception hierarchy of gat-sim.

Every error the project raises on purpose derives from :class:`GatSimError`, so a caller can catch
the whole family; the subclasses say which part of the system refused the input. Messages name the
bad value and the valid ones.
"""

from __future__ import annotations

__all__ = [
    "CellFailedError",
    "GatSimError",
    "InvalidArgumentError",
    "ModelError",
    "PhysicsError",
    "PlanningError",
    "SamplingError",
    "SequenceFormatError",
    "UnknownNameError",
    "UnreachableError",
]


class GatSimError(Exception):
    """Root of every error raised by gat-sim on purpose."""


class InvalidArgumentError(GatSimError, ValueError):
    """An argument is out of its valid range or of the wrong kind."""


class UnknownNameError(GatSimError, KeyError):
    """A name (object, surface, site, preset, scenario...) that does not exist.

    The message lists the names that do exist.
    """

    def __init__(self, kind: str, name: object, valid: list[str] | tuple[str, ...]) -> None:
        self.kind = kind
        self.name = name
        self.valid = tuple(valid)
        shown = ", ".join(self.valid[:40]) + (" ..." if len(self.valid) > 40 else "")
        super().__init__(f"unknown {kind} {name!r}; valid: {shown}")

    def __str__(self) -> str:  # KeyError would repr() the message otherwise.
        return str(self.args[0])


class ModelError(GatSimError):
    """An MJCF model cannot be built or compiled, or lacks a required element."""


class SamplingError(GatSimError):
    """A seeded sampler gave up after its capped number of attempts."""


class PhysicsError(GatSimError):
    """The simulation diverged (NaN or Inf in the state) or MuJoCo raised a warning."""


class PlanningError(GatSimError):
    """A planner cannot produce a valid plan for the given problem."""


class UnreachableError(PlanningError):
    """A navigation goal or a lamp pose cannot be reached."""


class SequenceFormatError(GatSimError, ValueError):
    """A task sequence (JSON from a file or an LLM reply) is malformed."""


class CellFailedError(GatSimError):
    """A cell of a suite (one trial) raised: the suite stops, keeping every cell finished."""
