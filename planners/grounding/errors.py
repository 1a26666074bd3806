"""The grounding's error type."""

from __future__ import annotations

from gat_sim.errors import PlanningError

__all__ = ["GroundingError"]


class GroundingError(PlanningError):
    """The instruction cannot be grounded: it names nothing known, selects no surface, only
    excludes, or asks for something other than disinfecting."""
