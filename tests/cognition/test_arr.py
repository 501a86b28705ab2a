"""Approximate reward representation (paper 3.1.1, Eq. 1-2)."""

from __future__ import annotations

import numpy as np
import pytest

from snap_behav.cognition.arr import ARR, OptimalARR, arr_distance, arr_mse, optimal_arr
from snap_behav.spatial.grid import GridMap
from snap_behav.spatial.paths import astar


def _grid() -> GridMap:
    free = np.ones((4, 5), dtype=bool)
    free[1:3, 2] = False  # a wall in the middle
    return GridMap(free)


def _random_walk(grid: GridMap, rng: np.random.Generator, steps: int) -> np.ndarray:
    cells = [tuple(grid.free_cells[rng.integers(grid.n_free)])]
    moves = [(1, 0), (-1, 0), (0, 1), (0, -1)]
    for _ in range(steps):
        r, c = cells[-1]
        options = [(r + dr, c + dc) for dr, dc in moves
                   if 0 <= r + dr < grid.shape[0] and 0 <= c + dc < grid.shape[1]
                   and grid.free[r + dr, c + dc]]
        cells.append(options[rng.integers(len(options))])
    cells = np.array(cells)
    return grid.state_index[cells[:, 0], cells[:, 1]]


def test_arr_starts_as_identity_and_never_decreases():
    grid = _grid()
    arr = ARR(grid.n_free)
    np.testing.assert_array_equal(arr.toarray(), np.eye(grid.n_free))
    rng = np.random.default_rng(3)
    before = arr.toarray()
    for _ in range(15):
        arr.update(_random_walk(grid, rng, 12))
        now = arr.toarray()
        assert np.all(now >= before)
        np.testing.assert_array_equal(np.diag(now), 1.0)
        np.testing.assert_array_equal(now, now.T)
        before = now
    assert (before > 0).sum() > grid.n_free  # it learnt something


def test_update_keeps_the_fewest_steps_seen():
    arr = ARR(5)
    arr.update([0, 1, 2, 3, 0])  # 0 and 3 are 3 steps apart, then 1 step apart
    assert arr.value(0, 3)[0, 0] == pytest.approx(np.exp(-0.1 * 1))
    assert arr.value(1, 3)[0, 0] == pytest.approx(np.exp(-0.1 * 2))
    assert arr.distance(0, 4)[0, 0] == np.inf  # never experienced


def test_exhaustive_buffer_reaches_the_optimal_arr():
    grid = _grid()
    arr = ARR(grid.n_free)
    cells = grid.free_cells
    for i in range(grid.n_free):
        for j in range(grid.n_free):
            path = astar(grid, cells[i], cells[j])
            states = grid.state_index[path[:, 0], path[:, 1]]
            arr.update(states, grid.cell_to_world(path))
    opt = optimal_arr(grid)
    np.testing.assert_allclose(arr.toarray(), opt, atol=1e-12)
    assert arr_mse(arr.toarray(), opt) == pytest.approx(0.0, abs=1e-20)
    assert arr_mse(np.eye(grid.n_free), opt) > 0


def test_sparse_and_dense_arr_agree():
    grid = _grid()
    dense, sparse = ARR(grid.n_free, dense=True), ARR(grid.n_free, dense=False)
    rng = np.random.default_rng(0)
    for _ in range(5):
        walk = _random_walk(grid, rng, 10)
        dense.update(walk)
        sparse.update(walk)
    np.testing.assert_allclose(sparse.toarray(), dense.toarray())
    np.testing.assert_allclose(sparse.sums([0, 3]), dense.sums([0, 3]))


def test_distance_inverts_eq1_and_optimal_arr_is_lazy_and_exact():
    assert arr_distance(np.exp(-0.1 * 7.5)) == pytest.approx(7.5)
    assert arr_distance(1.0) == 0.0
    assert arr_distance(0.0) == np.inf
    grid = _grid()
    lazy = OptimalARR(grid)
    dense = optimal_arr(grid)
    np.testing.assert_allclose(lazy.value([0, 5], [1, 2, 3]), dense[np.ix_([0, 5], [1, 2, 3])])
    np.testing.assert_allclose(lazy.sums([4]), dense[4].sum())
    # around the wall: geodesic, not straight
    a, b = grid.state_index[1, 1], grid.state_index[1, 3]
    assert lazy.distance([a], [b])[0, 0] > 2.0 + 1e-9


def test_update_rejects_bad_input():
    arr = ARR(3)
    with pytest.raises(ValueError, match=r"\[0, 3\)"):
        arr.update([0, 3])
    with pytest.raises(ValueError, match="positions"):
        arr.update([0, 1], np.zeros((3, 2)))
