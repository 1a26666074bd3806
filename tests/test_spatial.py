"""Tests of the spatial level: solve_tour, Christofides, the matching and the local search."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from gat_sim.errors import InvalidArgumentError, PlanningError
from planners import local_search as ls_module
from planners.christofides import (
    EXACT_MATCHING_MAX_N,
    greedy_perfect_matching,
    min_weight_perfect_matching,
)
from planners.spatial import (
    LocalSearchConfig,
    christofides,
    improve_tour,
    local_search,
    solve_tour,
    tour_length,
)

FAST = LocalSearchConfig(kicks_per_node=2.0)


def euclidean(points: np.ndarray) -> np.ndarray:
    return np.sqrt(((points[:, None, :] - points[None, :, :]) ** 2).sum(-1))


def random_matrix(n: int, seed: int, *, duplicates: bool = False) -> np.ndarray:
    rng = np.random.default_rng(seed)
    pts = rng.uniform(0.0, 100.0, size=(n, 2))
    if duplicates and n >= 4:
        pts[n // 2 :] = pts[: n - n // 2]  # Every point twice (or so): zero distances.
    return euclidean(pts)


def brute_force(d: np.ndarray, start: int, closed: bool) -> float:
    others = [v for v in range(len(d)) if v != start]
    best = np.inf
    for perm in itertools.permutations(others):
        best = min(best, tour_length(d, [start, *perm], closed=closed))
    return float(best)


def assert_valid(order: list[int], length: float, d: np.ndarray, start: int, closed: bool) -> None:
    assert order[0] == start
    assert sorted(order) == list(range(len(d)))
    assert length == pytest.approx(tour_length(d, order, closed=closed), rel=1e-12, abs=1e-9)


problems = st.tuples(
    st.integers(min_value=1, max_value=40),
    st.integers(min_value=0, max_value=10_000),
    st.booleans(),
    st.booleans(),
)


@settings(max_examples=25, deadline=None)
@given(problems)
def test_solve_tour_returns_a_permutation_from_start_whose_length_matches_the_matrix(p):
    n, seed, closed, duplicates = p
    d = random_matrix(n, seed, duplicates=duplicates)
    start = seed % n
    order, length = solve_tour(d, start=start, closed=closed, seed=seed, config=FAST)
    assert_valid(order, length, d, start, closed)


@settings(max_examples=20, deadline=None)
@given(problems)
def test_solve_tour_is_never_longer_than_christofides(p):
    n, seed, closed, duplicates = p
    d = random_matrix(n, seed, duplicates=duplicates)
    start = seed % n
    chris_order, chris_len = christofides(d, start, closed=closed)
    assert_valid(chris_order, chris_len, d, start, closed)
    _, length = solve_tour(d, start=start, closed=closed, seed=seed, config=FAST)
    assert length <= chris_len + 1e-9


@pytest.mark.parametrize("closed", [True, False])
@pytest.mark.parametrize("n", [1, 2, 3, 5, 8])
def test_solve_tour_is_optimal_on_tiny_instances(n, closed):
    for seed in range(3):
        d = random_matrix(n, seed)
        start = seed % n
        order, length = solve_tour(d, start=start, closed=closed)
        assert_valid(order, length, d, start, closed)
        assert length == pytest.approx(brute_force(d, start, closed), abs=1e-9)


@pytest.mark.parametrize("closed", [True, False])
def test_local_search_alone_finds_the_optimum_of_small_instances(closed):
    # n = 9 > 8 brute force is still cheap (8! = 40 320 paths); the local search is run directly
    # from a bad (identity) order so that the exact small-n solver is not involved.
    for seed in (1, 2):
        d = random_matrix(9, seed)
        order, length = local_search(
            d,
            list(range(9)),
            start=0,
            closed=closed,
            seed=seed,
            config=LocalSearchConfig(max_kicks=200),
        )
        assert_valid(order, length, d, 0, closed)
        assert length == pytest.approx(brute_force(d, 0, closed), abs=1e-9)


def test_local_search_improves_a_random_order_on_a_grid_to_the_known_optimum():
    # 6×6 unit grid: an optimal closed tour has length 36 (even grid, boustrophedon cycle).
    xs, ys = np.meshgrid(np.arange(6.0), np.arange(6.0))
    d = euclidean(np.column_stack([xs.ravel(), ys.ravel()]))
    rng = np.random.default_rng(0)
    init = [int(v) for v in rng.permutation(36)]
    order, length = local_search(d, init, start=init[3], closed=True, seed=0)
    assert_valid(order, length, d, init[3], True)
    assert length == pytest.approx(36.0)


def test_open_path_on_a_line_from_an_end_walks_the_line():
    pts = np.column_stack([np.arange(12.0), np.zeros(12)])
    d = euclidean(pts)
    order, length = solve_tour(d, start=0, closed=False)
    assert order == list(range(12))
    assert length == pytest.approx(11.0)
    # From the middle: go to the nearer end first, then across: 5 + 11 from node 5.
    order, length = solve_tour(d, start=5, closed=False)
    assert length == pytest.approx(5.0 + 11.0)


def test_same_seed_and_kick_budget_give_the_same_tour():
    d = random_matrix(60, 7)
    cfg = LocalSearchConfig(max_kicks=150)
    a = solve_tour(d, start=3, closed=False, seed=11, config=cfg)
    b = solve_tour(d, start=3, closed=False, seed=11, config=cfg)
    assert a == b


def test_improve_tour_is_no_longer_than_the_given_sequence_nor_christofides():
    d = random_matrix(30, 3)
    given_order = list(range(30))
    order, length = improve_tour(d, given_order, start=0, closed=False, config=FAST)
    assert_valid(order, length, d, 0, False)
    assert length <= tour_length(d, given_order, closed=False)
    assert length <= christofides(d, 0, closed=False)[1] + 1e-9


def brute_force_matching(d: np.ndarray, nodes: list[int]) -> float:
    if not nodes:
        return 0.0
    a, rest = nodes[0], nodes[1:]
    return min(d[a, b] + brute_force_matching(d, [v for v in rest if v != b]) for b in rest)


@pytest.mark.parametrize("seed", range(6))
def test_matching_is_the_minimum_weight_perfect_matching(seed):
    d = random_matrix(12, seed)
    nodes = np.arange(10)
    pairs = min_weight_perfect_matching(d, nodes)
    assert sorted(v for p in pairs for v in p) == list(range(10))
    assert sum(d[u, v] for u, v in pairs) == pytest.approx(brute_force_matching(d, list(range(10))))


def test_christofides_is_within_three_halves_of_the_optimum_on_metric_instances():
    for seed in range(4):
        d = random_matrix(8, seed)
        _, length = christofides(d, 0)
        assert length <= 1.5 * brute_force(d, 0, True) + 1e-9


@pytest.mark.parametrize(
    ("dist", "match"),
    [
        (np.zeros((2, 3)), "square"),
        (np.zeros((0, 0)), "at least one node"),
        (np.array([[0.0, np.nan], [np.nan, 0.0]]), "finite"),
        (np.array([[0.0, -1.0], [-1.0, 0.0]]), "non-negative"),
        (np.array([[1.0, 1.0], [1.0, 0.0]]), "zero diagonal"),
        (np.array([[0.0, 1.0], [2.0, 0.0]]), "symmetric"),
        ([["a", "b"], ["c", "d"]], "numeric"),
    ],
)
def test_bad_matrices_raise_an_error_naming_the_problem(dist, match):
    with pytest.raises(InvalidArgumentError, match=match):
        solve_tour(dist)


def test_bad_start_and_order_raise_typed_errors():
    d = random_matrix(5, 0)
    with pytest.raises(InvalidArgumentError, match=r"range\(0, 5\)"):
        solve_tour(d, start=5)
    with pytest.raises(InvalidArgumentError, match="integer"):
        solve_tour(d, start=1.5)
    with pytest.raises(InvalidArgumentError, match="permutation"):
        local_search(d, [0, 1, 2, 2, 4], start=0)
    with pytest.raises(InvalidArgumentError, match="must begin at start"):
        local_search(d, [1, 0, 2, 3, 4], start=0, closed=False)
    with pytest.raises(InvalidArgumentError, match="max_kicks"):
        LocalSearchConfig(max_kicks=-1)


def _off_diagonal(n: int, value: float) -> np.ndarray:
    d = np.full((n, n), value)
    np.fill_diagonal(d, 0.0)
    return d


@pytest.mark.parametrize(
    ("n", "value"),
    [(3, 1e308), (20, 1e307)],  # Held-Karp returned ([0], 0.0); the matching LP failed (status 4)
)
def test_a_matrix_whose_entries_sum_past_the_largest_float_is_refused(n, value):
    with pytest.raises(InvalidArgumentError) as err:
        solve_tour(_off_diagonal(n, value))
    assert str(err.value) == (
        "distance matrix entries must have a finite sum (tour lengths, the matching and the local "
        f"search's gains are sums of them); they overflow float64, the largest entry [0, 1] is "
        f"{value:g}"
    )
    with pytest.raises(InvalidArgumentError, match="finite sum"):
        local_search(_off_diagonal(n, value), list(range(n)))


def test_a_matrix_of_large_entries_with_a_finite_sum_is_solved():
    order, length = solve_tour(_off_diagonal(3, 1e307))
    assert sorted(order) == [0, 1, 2] and length == 3e307


@pytest.mark.parametrize("seed", [-1, "x", 1.5, True, None])
def test_a_seed_that_is_no_integer_at_least_zero_is_refused_by_every_entry_point(seed):
    d = random_matrix(12, 0)  # above Held-Karp's size: the local search draws kicks
    message = f"seed must be an int >= 0, got {seed!r}"
    for call in (
        lambda: solve_tour(d, seed=seed),
        lambda: solve_tour(d[:4, :4], seed=seed),  # Held-Karp: the same rule
        lambda: improve_tour(d, list(range(12)), seed=seed),
        lambda: local_search(d, list(range(12)), seed=seed),
    ):
        with pytest.raises(InvalidArgumentError) as err:
            call()
        assert str(err.value) == message
    assert solve_tour(d, seed=np.int64(3), config=FAST) == solve_tour(d, seed=3, config=FAST)


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        ("max_kicks", 1.5, "max_kicks must be an int >= 0 or None, got 1.5"),
        ("max_kicks", True, "max_kicks must be an int >= 0 or None, got True"),
        ("max_kicks", -1, "max_kicks must be an int >= 0 or None, got -1"),
        ("kicks_per_node", float("nan"), "kicks_per_node must be a finite number >= 0, got nan"),
        ("kicks_per_node", float("inf"), "kicks_per_node must be a finite number >= 0, got inf"),
        ("kicks_per_node", "6", "kicks_per_node must be a finite number >= 0, got '6'"),
        ("kick_growth_n", 0.0, "kick_growth_n must be a finite number > 0 or None, got 0.0"),
        (
            "kick_growth_n",
            float("inf"),
            "kick_growth_n must be a finite number > 0 or None, got inf",
        ),
        ("neighbours", 2.5, "neighbours must be an int >= 1, got 2.5"),
        ("neighbours", 0, "neighbours must be an int >= 1, got 0"),
        ("max_segment", 11, "max_segment must be an int in [1, 10], got 11"),
        ("max_segment", 2.0, "max_segment must be an int in [1, 10], got 2.0"),
        ("kick_window", float("nan"), "kick_window must be an int >= 4, got nan"),
        ("kick_window", 3, "kick_window must be an int >= 4, got 3"),
        (
            "backend",
            ["python"],
            "backend must be one of ('auto', 'python', 'numba'); got ['python']",
        ),
    ],
)
def test_every_local_search_field_is_checked_at_construction(field, value, message):
    with pytest.raises(InvalidArgumentError) as err:
        LocalSearchConfig(**{field: value})
    assert str(err.value) == message


def test_local_search_fields_accept_numpy_numbers_and_none_where_documented():
    cfg = LocalSearchConfig(
        max_kicks=np.int64(2), kicks_per_node=np.float64(1.0), neighbours=np.int32(4)
    )
    assert cfg.kick_budget(10) == 2
    assert LocalSearchConfig(kick_growth_n=None).kick_budget(10) == 60


@settings(max_examples=30, deadline=None)
@given(problems)
def test_local_search_from_a_random_order_returns_a_valid_no_longer_tour(p):
    n, seed, closed, duplicates = p
    d = random_matrix(n, seed, duplicates=duplicates)
    start = seed % n
    rng = np.random.default_rng(seed)
    rest = [int(v) for v in rng.permutation(n) if v != start]
    init = [start, *rest]
    order, length = local_search(
        d, init, start=start, closed=closed, seed=seed, config=LocalSearchConfig(max_kicks=30)
    )
    assert_valid(order, length, d, start, closed)
    assert length <= tour_length(d, init, closed=closed) + 1e-9


def test_all_points_coincident_gives_a_zero_length_tour():
    d = np.zeros((15, 15))
    for closed in (True, False):
        order, length = solve_tour(d, start=4, closed=closed)
        assert_valid(order, length, d, 4, closed)
        assert length == 0.0


def test_greedy_matching_takes_the_shortest_pair_first_and_is_not_always_optimal():
    # Points on a line at 0, 2, 3, 5: greedy pairs (2, 3) then (0, 5), weight 1 + 5 = 6; the
    # minimum matching is (0, 2) + (3, 5) = 4.
    xs = np.array([0.0, 2.0, 3.0, 5.0])
    d = np.abs(xs[:, None] - xs[None, :])
    nodes = np.arange(4)
    greedy = greedy_perfect_matching(d, nodes)
    assert sorted(tuple(sorted(p)) for p in greedy) == [(0, 3), (1, 2)]
    exact = min_weight_perfect_matching(d, nodes)
    assert sum(d[u, v] for u, v in exact) == pytest.approx(4.0)


def test_greedy_matching_is_a_perfect_matching_of_the_given_nodes():
    d = random_matrix(40, 5)
    nodes = np.arange(3, 33)
    pairs = greedy_perfect_matching(d, nodes)
    assert sorted(v for p in pairs for v in p) == list(range(3, 33))
    with pytest.raises(PlanningError, match="even"):
        greedy_perfect_matching(d, np.arange(3))


@pytest.mark.slow
def test_christofides_above_the_exact_matching_size_returns_a_valid_tour():
    n = EXACT_MATCHING_MAX_N + 20
    d = random_matrix(n, 2)
    for closed in (True, False):
        order, length = christofides(d, 7, closed=closed)
        assert_valid(order, length, d, 7, closed)
        _, improved = solve_tour(d, start=7, closed=closed, config=FAST)
        assert improved <= length + 1e-9


@pytest.mark.parametrize("duplicates", [False, True])
def test_neighbour_lists_are_the_k_nearest_with_ties_broken_by_index(duplicates):
    d = np.round(random_matrix(50, 4, duplicates=duplicates), 0)  # Rounding makes ties.
    got = ls_module._neighbour_lists(d, 10)
    masked = d + np.diag(np.full(50, np.inf))
    assert np.array_equal(got, np.argsort(masked, axis=1, kind="stable")[:, :10])


def test_the_local_search_has_no_wall_clock_cap():
    with pytest.raises(TypeError):
        LocalSearchConfig(time_budget_s=5.0)  # type: ignore[call-arg]


def test_backend_names_are_checked_and_numba_is_optional(monkeypatch):
    with pytest.raises(InvalidArgumentError, match="backend must be one of"):
        LocalSearchConfig(backend="cuda")
    monkeypatch.setattr(ls_module, "numba_available", lambda: False)
    assert ls_module.resolve_backend("auto") == "python"
    with pytest.raises(InvalidArgumentError, match="needs numba"):
        solve_tour(random_matrix(20, 0), config=LocalSearchConfig(backend="numba"))


@pytest.mark.slow
@pytest.mark.skipif(not ls_module.numba_available(), reason="numba (the 'fast' extra) missing")
@pytest.mark.parametrize("closed", [True, False])
@pytest.mark.parametrize(("n", "seed"), [(12, 1), (60, 2), (150, 3)])
def test_numba_and_python_backends_give_the_same_tour(n, seed, closed):
    d = random_matrix(n, seed, duplicates=seed == 2)
    start = seed % n
    init = [start, *(v for v in range(n) if v != start)]
    results = [
        local_search(
            d,
            init,
            start=start,
            closed=closed,
            seed=seed,
            config=LocalSearchConfig(kicks_per_node=4.0, backend=backend),
        )
        for backend in ("python", "numba")
    ]
    assert results[0] == results[1]
    assert_valid(*results[0], d, start, closed)


@pytest.mark.parametrize("seed", range(3))
def test_matching_by_column_generation_equals_the_full_integer_programme(seed):
    # 30 nodes, 435 pairs: far more than the LP starts from, so pricing must bring some in.
    from scipy.optimize import Bounds, LinearConstraint, milp
    from scipy.sparse import coo_array

    d = np.round(random_matrix(30, seed), 1)  # Rounded: ties, several optimal matchings.
    k = 30
    iu, ju = np.triu_indices(k, 1)
    cols = np.arange(iu.size)
    a = coo_array((np.ones(2 * iu.size), (np.r_[iu, ju], np.r_[cols, cols])), shape=(k, iu.size))
    full = milp(
        c=d[iu, ju],
        constraints=LinearConstraint(a.tocsr(), lb=np.ones(k), ub=np.ones(k)),
        integrality=np.ones(iu.size),
        bounds=Bounds(0.0, 1.0),
        options={"mip_rel_gap": 0.0},
    )
    pairs = min_weight_perfect_matching(d, np.arange(k))
    assert sorted(v for p in pairs for v in p) == list(range(k))
    assert sum(d[u, v] for u, v in pairs) == pytest.approx(full.fun, rel=1e-9)
