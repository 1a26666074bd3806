"""Tests of experiments.e2_stats: the intervals and tests of Table I against known numbers."""

import math

import numpy as np
import pytest

from experiments.e2_stats import (
    bootstrap_mean_ci,
    holm,
    mcnemar_exact_p,
    paired_permutation_p,
    wilson_interval,
)
from gat_sim.errors import InvalidArgumentError


@pytest.mark.parametrize(
    ("k", "n", "lo", "hi"),
    [
        # Newcombe (1998), Statistics in Medicine 17:857, Table I, method 3 (Wilson score).
        (81, 263, 0.2553, 0.3662),
        (15, 148, 0.0624, 0.1605),
        (0, 20, 0.0, 0.1611),
        (1, 29, 0.0061, 0.1718),
    ],
)
def test_the_wilson_interval_matches_newcombes_table(k, n, lo, hi):
    got = wilson_interval(k, n)
    assert got == pytest.approx((lo, hi), abs=5e-5)


def test_the_wilson_intervals_of_93_and_80_percent_separate_only_with_many_trials():
    # The paper's 15 trials per cell overlap widely; at 100 per cell they still touch (a test of
    # the difference is needed there), at 200 they are apart.
    assert wilson_interval(14, 15)[0] < wilson_interval(12, 15)[1]
    assert wilson_interval(93, 100)[0] < wilson_interval(80, 100)[1]
    assert wilson_interval(186, 200)[0] > wilson_interval(160, 200)[1]
    assert wilson_interval(15, 15)[1] == 1.0 and wilson_interval(0, 15)[0] == 0.0


def test_bad_counts_are_refused_with_the_value():
    with pytest.raises(InvalidArgumentError, match=r"successes must be in \[0, 5\], got 6"):
        wilson_interval(6, 5)
    with pytest.raises(InvalidArgumentError, match="trials must be an int >= 1, got 0"):
        wilson_interval(0, 0)


def test_the_bootstrap_is_seeded_per_cell_and_brackets_the_mean():
    x = np.random.default_rng(0).normal(10.0, 2.0, size=60)
    a = bootstrap_mean_ci(x, sub=(1,))
    assert a == bootstrap_mean_ci(x, sub=(1,))  # the same stream: the same interval
    assert a != bootstrap_mean_ci(x, sub=(2,))
    assert a[0] < x.mean() < a[1]
    # About the normal interval mean +- 1.96 s / sqrt(n).
    half = 1.96 * x.std(ddof=1) / math.sqrt(x.size)
    assert (a[1] - a[0]) / 2 == pytest.approx(half, rel=0.1)
    assert bootstrap_mean_ci([3.0, 3.0, 3.0]) == (3.0, 3.0)
    with pytest.raises(InvalidArgumentError, match="finite"):
        bootstrap_mean_ci([1.0, float("nan")])


def test_the_sign_flip_test_is_exact_for_few_pairs():
    assert paired_permutation_p([1.0, 1.0]) == 0.5  # 2 of the 4 sign patterns are as extreme
    assert paired_permutation_p([1.0] * 10) == pytest.approx(2 / 1024)
    assert paired_permutation_p([0.0, 0.0]) == 1.0
    assert paired_permutation_p([1.0, -1.0]) == 1.0


def test_the_sign_flip_test_separates_a_real_shift_from_noise():
    rng = np.random.default_rng(1)
    assert paired_permutation_p(rng.normal(1.0, 1.0, 50)) < 0.001
    assert paired_permutation_p(rng.normal(0.0, 1.0, 50)) > 0.05


def test_mcnemar_is_the_binomial_test_of_the_discordant_pairs():
    assert mcnemar_exact_p(8, 1) == pytest.approx(2 * (1 + 9) / 2**9)
    assert mcnemar_exact_p(0, 0) == 1.0
    assert mcnemar_exact_p(3, 3) == 1.0


def test_holm_adjusts_step_down_and_keeps_the_order():
    assert holm([0.01, 0.04, 0.03, 0.5]) == pytest.approx([0.04, 0.09, 0.09, 0.5])
    assert holm([0.2, 0.9]) == pytest.approx([0.4, 0.9])
