"""The local search's move budget, the AM's spatial start and the generators that know nothing."""

import itertools

import numpy as np
import pytest

from gat_sim.errors import InvalidArgumentError
from planners.analytical_model import AMConfig, AnalyticalModel
from planners.gat import GATConfig, random_permutation_sequence, run_gat
from planners.generators.base import Feedback
from planners.generators.baselines import CurrentGenerator, RandomGenerator
from planners.local_search import LocalSearchConfig, local_search
from planners.logic import object_order, sequence_path_length_m, verify
from planners.problem import PlanningProblem
from planners.tour import tour_length


def uniform(n, seed=0):
    xy = np.random.default_rng(seed).uniform(0.0, 10.0, (n, 2))
    return xy, np.linalg.norm(xy[:, None] - xy[None], axis=-1)


def patrol(n, seed=0):
    xy, d = uniform(n, seed)
    return PlanningProblem.patrol(xy[1:], start_pose=(xy[0, 0], xy[0, 1], 0.0), distance_m=d)


def test_a_larger_move_budget_never_gives_a_longer_tour_and_one_move_already_shortens_it():
    _, d = uniform(60)
    init = list(np.random.default_rng(1).permutation(60))
    init_len = tour_length(d, init, closed=True)
    lengths = [
        local_search(d, init, config=LocalSearchConfig(max_kicks=0, max_moves=m))[1]
        for m in (1, 2, 4, 8, 16, 64)
    ]
    assert lengths[0] < init_len
    assert all(b <= a for a, b in itertools.pairwise(lengths))
    free = local_search(d, init, config=LocalSearchConfig(max_kicks=0))[1]
    assert free < lengths[-1]  # a random 60-node tour needs more than 64 moves to a local optimum


def test_a_budget_that_is_never_reached_gives_exactly_the_unbounded_search():
    _, d = uniform(40)
    init = list(np.random.default_rng(2).permutation(40))
    free = local_search(d, init, seed=3, config=LocalSearchConfig(max_kicks=50))
    capped = local_search(d, init, seed=3, config=LocalSearchConfig(max_kicks=50, max_moves=10**9))
    assert capped == free


@pytest.mark.parametrize("bad", [0, -3, 2.5, True])
def test_a_bad_move_budget_is_refused_naming_the_value(bad):
    with pytest.raises(
        InvalidArgumentError, match=f"max_moves must be an integer >= 1 or None; got {bad!r}"
    ):
        LocalSearchConfig(max_moves=bad)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"max_moves_per_node": 0.0}, "max_moves_per_node must be a finite number > 0 or None"),
        ({"max_moves_per_node": float("inf")}, "max_moves_per_node must be a finite number > 0"),
        ({"spatial_start": "lkh"}, r"spatial_start must be one of \('algorithm2', 'candidate'\)"),
        ({"kicks_per_node": -1.0}, "kicks_per_node must be a finite number >= 0"),
        ({"kicks_per_node": float("inf")}, "kicks_per_node must be a finite number >= 0, got inf"),
    ],
)
def test_bad_am_budgets_and_starts_are_refused(kwargs, message):
    with pytest.raises(InvalidArgumentError, match=message):
        AMConfig(**kwargs)


@pytest.mark.slow
def test_from_the_candidate_a_bounded_am_keeps_a_random_candidates_mess_christofides_does_not():
    problem = patrol(40)
    cand = random_permutation_sequence(problem, np.random.default_rng(0))
    am_cfg = {"max_moves_per_node": 0.05, "kicks_per_node": 0.0}
    from_cand = AnalyticalModel(problem, AMConfig(spatial_start="candidate", **am_cfg))
    from_chris = AnalyticalModel(problem, AMConfig(spatial_start="algorithm2", **am_cfg))
    got_cand = from_cand.evaluate(cand).path_length_m
    got_chris = from_chris.evaluate(cand).path_length_m
    assert got_chris <= from_chris.l_approx  # Algorithm 2 starts from Christofides' tour
    assert got_cand > 2.0 * got_chris  # 2 moves cannot repair a random 40-node tour
    assert got_cand < sequence_path_length_m(cand, problem)  # but they shorten it


def test_the_current_generator_hands_back_s_c_and_the_random_one_a_valid_permutation():
    problem = patrol(15)
    rng = np.random.default_rng(0)
    s_c = random_permutation_sequence(problem, np.random.default_rng(5))
    assert CurrentGenerator().propose(problem, Feedback(best_sequence=tuple(s_c)), rng) == s_c
    a = RandomGenerator().propose(problem, Feedback(best_sequence=tuple(s_c)), rng)
    b = RandomGenerator().propose(problem, Feedback(), rng)
    for seq in (a, b):
        assert sorted(object_order(seq, problem)) == sorted(problem.target_ids)
        assert verify(seq, problem) == []
    assert object_order(a, problem) != object_order(b, problem)
    assert (
        CurrentGenerator().learn(problem, s_c) is None
        and RandomGenerator().learn(problem, s_c) is None
    )


def test_gat_with_the_current_generator_is_the_am_iterated_on_its_own_output():
    problem = patrol(30)
    am = AMConfig(max_moves_per_node=0.2, spatial_start="candidate")
    config = GATConfig(seed=0, k_max=5, grad_min=-np.inf, am=am)
    result = run_gat(problem, CurrentGenerator(), config)
    assert len(result.history) == 6
    # Each candidate is the previous S_am, so L_nn(K) = L_am(K-1): a chain of bounded searches.
    for before, after in zip(result.history, result.history[1:], strict=False):
        assert after.L_nn == pytest.approx(before.L_am)
        assert after.L_am <= before.L_am
    assert result.history[0].L_nn == pytest.approx(result.L_0)
