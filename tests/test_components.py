"""Connected components numbered by their first point (gat_sim.components)."""

import numpy as np

from gat_sim.components import DENSE_MAX_POINTS, linked_components, pair_components


def _chain_graph(n_chain: int) -> tuple[int, np.ndarray, np.ndarray, list[int]]:
    """A lone point, a chain of ``n_chain`` points listed from its far end (the smallest label
    must travel the whole chain), and two unlinked points: (n, i, j, expected labels)."""
    chain = np.arange(1, n_chain + 1)[::-1]  # point ids, far end first
    i, j = chain[:-1], chain[1:]
    n = n_chain + 3
    return n, i, j, [0] + [1] * n_chain + [2, 3]


def test_a_chain_listed_from_its_far_end_is_one_component_numbered_by_its_first_point():
    n, i, j, expected = _chain_graph(30)
    near = np.eye(n, dtype=bool)
    near[i, j] = near[j, i] = True
    label, k = linked_components(near)
    assert k == 4
    assert label.tolist() == expected
    label, k = pair_components(n, i, j)
    assert (label.tolist(), k) == (expected, 4)


def test_the_sparse_search_of_a_large_graph_numbers_its_components_as_the_dense_one():
    n, i, j, expected = _chain_graph(DENSE_MAX_POINTS + 50)
    label, k = pair_components(n, i, j)  # scipy's path
    assert (label.tolist(), k) == (expected, 4)
    rng = np.random.default_rng(0)
    n = DENSE_MAX_POINTS + 1
    i, j = rng.integers(0, n, 200), rng.integers(0, n, 200)
    near = np.eye(n, dtype=bool)
    near[i, j] = near[j, i] = True
    sparse, dense = pair_components(n, i, j), linked_components(near)
    assert sparse[1] == dense[1] > 50
    assert np.array_equal(sparse[0], dense[0])


def test_no_points_and_no_links():
    assert pair_components(0, np.zeros(0, int), np.zeros(0, int))[1] == 0
    label, k = pair_components(3, np.zeros(0, int), np.zeros(0, int))
    assert (label.tolist(), k) == ([0, 1, 2], 3)
