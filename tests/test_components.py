"""Connected components numbered by their first point (gat_sim.components)."""

import math

import numpy as np
import pytest

from gat_sim.components import (
    CELL_MIN_POINTS,
    DENSE_MAX_POINTS,
    linked_components,
    pair_components,
    planar_components,
)
from gat_sim.errors import InvalidArgumentError


def _dense(xy: np.ndarray, gap_m: float) -> tuple[np.ndarray, int]:
    x, y = xy[:, 0], xy[:, 1]
    return linked_components(np.hypot(x[None, :] - x[:, None], y[None, :] - y[:, None]) <= gap_m)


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


@pytest.mark.parametrize("gap_m", [0.3, 0.05, 1.0])
def test_the_cells_find_the_dense_matrix_components_of_a_large_cloud(gap_m: float) -> None:
    rng = np.random.default_rng(3)
    walks = [np.cumsum(rng.normal(0, 0.05, (200, 2)), 0) + rng.uniform(0, 10, 2) for _ in range(3)]
    spaced = np.stack([np.arange(20) * gap_m, np.full(20, 9.5)], axis=1)  # pairs exactly gap apart
    blob = rng.normal(0, 0.1, (800, 2)) + np.array([5.0, 5.0])  # a person beside the LiDAR
    xy = np.concatenate([*walks, spaced, blob, rng.uniform(0, 10, (150, 2))])
    xy = xy[rng.permutation(len(xy))]
    cells, dense = planar_components(xy, gap_m), _dense(xy, gap_m)
    assert cells[1] == dense[1] > 3
    assert np.array_equal(cells[0], dense[0])  # same components, numbered alike


def test_points_linked_across_two_cells_diagonally_are_one_component() -> None:
    # The cells' side is gap / sqrt(2) (less a millionth): a point just inside one cell's far
    # corner and one just inside the corner of the cell two along both axes are 0.3 m apart
    # less 0.25 um, so a search of the eight adjacent cells alone would miss their link.
    side = 0.3 / math.sqrt(2.0) * (1.0 - 1e-6)
    eps = 2e-8
    near = [(0.0, 0.0), (side - eps, side - eps), (2 * side + eps, 2 * side + eps)]
    far = [(50.0 + k, 0.0) for k in range(CELL_MIN_POINTS)]  # each alone
    xy = np.array(near + far)
    assert math.hypot(*(xy[2] - xy[1])) <= 0.3
    label, k = planar_components(xy, 0.3)
    assert k == CELL_MIN_POINTS + 1
    assert label[:3].tolist() == [0, 0, 0] and label[3:].tolist() == list(range(1, k))
    assert np.array_equal(label, _dense(xy, 0.3)[0])


def test_few_points_and_bad_gaps() -> None:
    assert planar_components(np.zeros((0, 2)), 0.3)[1] == 0
    label, k = planar_components(np.array([[0.0, 0.0], [0.2, 0.0], [1.0, 0.0]]), 0.3)
    assert (label.tolist(), k) == ([0, 0, 1], 2)
    for bad in (0.0, -1.0, math.nan, math.inf):
        with pytest.raises(InvalidArgumentError, match="gap_m"):
            planar_components(np.zeros((3, 2)), bad)
    for n in (3, CELL_MIN_POINTS + 1):  # both branches
        xy = np.zeros((n, 2))
        xy[2, 1] = math.nan
        with pytest.raises(InvalidArgumentError, match=r"1 of \d+ are not, the first row 2"):
            planar_components(xy, 0.3)
