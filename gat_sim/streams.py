"""Named random streams: every random draw of the world comes from one of these.

A stream is ``np.random.default_rng([seed, stream, *sub])``: the scene's seed, the stream's
number, and optional sub-indices (an attempt counter, say). Streams are independent of one another
(NumPy's ``SeedSequence`` spawns them from the whole key), so drawing more from one (another
object, a finer LiDAR) changes nothing in the others. The numbers are part of the reproducibility
contract: changing one changes every scene or scan drawn from it.
"""

from __future__ import annotations

from enum import IntEnum

import numpy as np

__all__ = ["MAX_SEED", "Stream", "stream_rng"]

#: Largest scene seed: a design bound, not NumPy's (its streams take any integer >= 0), so that a
#: seed fits the signed 64-bit integers of the tools that read the summaries and result logs.
MAX_SEED = 2**63 - 1


class Stream(IntEnum):
    """The world's random streams and their numbers."""

    #: Object categories, variants and poses of the true scene.
    OBJECTS = 0
    #: Usage histories of the objects (the temporal level's Poisson prior).
    USAGE = 1
    #: Bystanders: routes, speeds, start times.
    BYSTANDERS = 2
    #: How the prior map differs from the truth (moved, added, removed objects).
    PRIOR = 3
    #: Objects moved during the episode.
    EVENTS = 4
    #: The range noise of the robot's LiDAR.
    LIDAR = 101
    #: The depth camera's noise and dropouts (:mod:`gat_sim.perception.sensing`).
    DEPTH = 102
    #: The detector's error model: misses, label confusion, false positives
    #: (:mod:`gat_sim.perception.detection`).
    DETECTOR = 103
    #: The E2 report's bootstrap resampling of trials (:mod:`experiments.e2_report`; seed 0).
    BOOTSTRAP = 201


def stream_rng(seed: int, stream: Stream, *sub: int) -> np.random.Generator:
    """The generator of ``stream`` for the scene seed ``seed`` (and sub-indices ``sub``)."""
    return np.random.default_rng([int(seed), int(stream), *(int(s) for s in sub)])
