"""The statistics of Table I: Wilson intervals, seeded bootstrap intervals, paired tests.

- Success rate: the Wilson score interval (Wilson 1927; Newcombe 1998, method 3), which keeps
  its coverage at 0 % and 100 % and with few trials, where the normal interval does not.
- Means (task time, violations per trial): the percentile bootstrap of the mean
  (:data:`BOOTSTRAP_RESAMPLES` resamples from :data:`gat_sim.streams.Stream.BOOTSTRAP`, so a
  table is the same on every run).
- Differences from GAT: the trials are paired (the same scene, instruction, people and events
  for every method), so success is compared with the exact McNemar test (a two-sided binomial
  test on the discordant pairs) and means with the sign-flip randomization test of the mean
  paired difference (:func:`paired_permutation_p`). Within a scenario and metric the
  baselines' p-values are Holm-adjusted (four comparisons with GAT).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from scipy import stats

from gat_sim.errors import InvalidArgumentError
from gat_sim.streams import Stream, stream_rng

__all__ = [
    "BOOTSTRAP_RESAMPLES",
    "CONFIDENCE",
    "bootstrap_mean_ci",
    "holm",
    "mcnemar_exact_p",
    "paired_permutation_p",
    "wilson_interval",
]

#: Confidence level of every interval [-].
CONFIDENCE = 0.95
#: Bootstrap resamples per interval (the percentile interval's Monte Carlo error at 95 % is
#: about 0.5 % of its width at 4000).
BOOTSTRAP_RESAMPLES = 4000


def _z(confidence: float) -> float:
    if not 0.0 < confidence < 1.0:
        raise InvalidArgumentError(f"confidence must be in (0, 1), got {confidence!r}")
    return float(stats.norm.ppf(0.5 + confidence / 2.0))


def wilson_interval(
    successes: int, trials: int, confidence: float = CONFIDENCE
) -> tuple[float, float]:
    """The Wilson score interval of a proportion, as fractions in [0, 1].

    Raises:
        InvalidArgumentError: ``trials`` < 1 or ``successes`` outside [0, trials].
    """
    if isinstance(trials, bool) or not isinstance(trials, int) or trials < 1:
        raise InvalidArgumentError(f"trials must be an int >= 1, got {trials!r}")
    if isinstance(successes, bool) or not isinstance(successes, int):
        raise InvalidArgumentError(f"successes must be an int, got {successes!r}")
    if not 0 <= successes <= trials:
        raise InvalidArgumentError(f"successes must be in [0, {trials}], got {successes}")
    z = _z(confidence)
    p = successes / trials
    denom = 1.0 + z * z / trials
    centre = (p + z * z / (2 * trials)) / denom
    half = z * math.sqrt(p * (1 - p) / trials + z * z / (4 * trials * trials)) / denom
    lo, hi = max(0.0, centre - half), min(1.0, centre + half)
    # Exact at the ends (the formula gives them up to rounding).
    return (0.0 if successes == 0 else lo, 1.0 if successes == trials else hi)


def _rng(seed: int, *sub: int) -> np.random.Generator:
    return stream_rng(seed, Stream.BOOTSTRAP, *sub)


def bootstrap_mean_ci(
    values: Sequence[float],
    *,
    seed: int = 0,
    sub: Sequence[int] = (),
    resamples: int = BOOTSTRAP_RESAMPLES,
    confidence: float = CONFIDENCE,
) -> tuple[float, float]:
    """The percentile bootstrap interval of the mean of ``values``.

    ``seed`` and ``sub`` pick the bootstrap stream (``stream_rng(seed, BOOTSTRAP, *sub)``), so
    each cell of a table has its own, fixed resamples.

    Raises:
        InvalidArgumentError: no values, a non-finite value, or ``resamples`` < 1.
    """
    x = np.asarray(values, dtype=float)
    if x.size == 0 or not np.all(np.isfinite(x)):
        raise InvalidArgumentError(f"need at least one finite value, got {list(values)!r}")
    if isinstance(resamples, bool) or not isinstance(resamples, int) or resamples < 1:
        raise InvalidArgumentError(f"resamples must be an int >= 1, got {resamples!r}")
    _z(confidence)
    idx = _rng(seed, *sub).integers(0, x.size, size=(resamples, x.size))
    means = x[idx].mean(axis=1)
    a = (1.0 - confidence) / 2.0
    return float(np.quantile(means, a)), float(np.quantile(means, 1.0 - a))


def paired_permutation_p(
    differences: Sequence[float],
    *,
    seed: int = 0,
    sub: Sequence[int] = (),
    resamples: int = BOOTSTRAP_RESAMPLES,
) -> float:
    """Two-sided p-value that paired ``differences`` are symmetric about 0 (the sign-flip
    randomization test of their mean): exact over all 2^n sign patterns when there are at most
    ``resamples`` of them, else Monte Carlo with ``resamples`` patterns (the observed one
    included); 1 when every difference is 0. Valid at any n (with 2 pairs it cannot go below
    0.5), unlike a bootstrap p-value."""
    d = np.asarray(differences, dtype=float)
    if d.size == 0 or not np.all(np.isfinite(d)):
        raise InvalidArgumentError(
            f"need at least one finite difference, got {list(differences)!r}"
        )
    if isinstance(resamples, bool) or not isinstance(resamples, int) or resamples < 1:
        raise InvalidArgumentError(f"resamples must be an int >= 1, got {resamples!r}")
    if np.all(d == 0):
        return 1.0
    observed = abs(float(d.mean()))
    tol = 1e-12 * max(1.0, observed)
    if d.size <= math.log2(resamples):
        bits = (np.arange(2**d.size)[:, None] >> np.arange(d.size)) & 1
        signs = 1.0 - 2.0 * bits
        means = np.abs((signs * d).mean(axis=1))
        return float(np.mean(means >= observed - tol))
    signs = _rng(seed, *sub).choice(np.array([-1.0, 1.0]), size=(resamples - 1, d.size))
    means = np.abs((signs * d).mean(axis=1))
    return float((1 + np.sum(means >= observed - tol)) / resamples)


def mcnemar_exact_p(only_a: int, only_b: int) -> float:
    """The exact McNemar test's two-sided p-value: ``only_a`` pairs where A alone succeeded,
    ``only_b`` where B alone did (1 when there are no discordant pairs)."""
    for name, v in (("only_a", only_a), ("only_b", only_b)):
        if isinstance(v, bool) or not isinstance(v, int) or v < 0:
            raise InvalidArgumentError(f"{name} must be an int >= 0, got {v!r}")
    n = only_a + only_b
    if n == 0:
        return 1.0
    return float(stats.binomtest(only_a, n, 0.5).pvalue)


def holm(p_values: Sequence[float]) -> list[float]:
    """Holm's step-down adjusted p-values (same order as given)."""
    p = np.asarray(p_values, dtype=float)
    m = p.size
    order = np.argsort(p, kind="stable")
    adjusted = np.empty(m)
    running = 0.0
    for rank, i in enumerate(order):
        running = max(running, min(1.0, (m - rank) * p[i]))
        adjusted[i] = running
    return [float(v) for v in adjusted]
