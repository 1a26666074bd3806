"""The grounding's error type."""

from __future__ import annotations

from gat_sim.errors import PlanningError

__all__ = ["GroundingError"]


class GroundingError(PlanningError):
    """The instruction cannot be grounded: it names nothing known, selects no surface, only
    excludes, asks for something other than disinfecting, or gives a number it cannot mean (a
    negative or non-finite distance, a count that is no whole number >= 1, a time budget that is
    not positive, finite and within the bound)."""
