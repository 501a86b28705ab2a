"""Successor representation (paper 3.1.2, Eq. 3-5)."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp

from snap_behav.cognition.sr import (
    SRSolver,
    adjacency_from_buffer,
    is_reversible,
    sr_embedding,
    successor_representation,
    transition_matrix,
    transition_matrix_from_buffer,
)
from snap_behav.spatial.grid import GridMap


def _ring(n: int) -> sp.csr_matrix:
    i = np.arange(n)
    return sp.csr_matrix((np.ones(2 * n), (np.r_[i, i], np.r_[(i + 1) % n, (i - 1) % n])),
                         shape=(n, n))


def _room(rows: int = 9, cols: int = 11) -> GridMap:
    free = np.ones((rows, cols), dtype=bool)
    free[rows // 2, : cols // 2] = False  # a wall half across, so the walk is not symmetric
    free[0, -1] = False
    return GridMap(free)


@pytest.mark.parametrize("gamma", [0.0, 0.5, 0.95, 0.99])
def test_rows_of_a_closed_chain_sum_to_one_over_one_minus_gamma(gamma):
    M = successor_representation(transition_matrix(_ring(12)), gamma)
    np.testing.assert_allclose(M.sum(axis=1), 1.0 / (1.0 - gamma), rtol=1e-10)


def test_sr_matches_the_truncated_series():
    T = transition_matrix(_room()).toarray()
    gamma = 0.9
    series = np.zeros_like(T)
    power = np.eye(len(T))
    for _ in range(400):  # gamma^400 ~ 5e-19
        series += power
        power = gamma * power @ T
    np.testing.assert_allclose(successor_representation(T, gamma), series, atol=1e-10)


def test_transition_matrix_is_stochastic_with_self_loops_for_unvisited_states():
    T = transition_matrix_from_buffer(6, [(0, 1), (1, 2), (2, 2)])
    np.testing.assert_allclose(np.asarray(T.sum(axis=1)).ravel(), 1.0)
    assert T[1, 0] == pytest.approx(0.5) and T[1, 2] == pytest.approx(0.5)
    for s in (3, 4, 5):  # never visited: absorbing
        assert T[s, s] == 1.0
    assert T[2, 2] == 0.0  # a step that stayed in its cell is not a transition


def test_buffer_rejects_states_outside_the_grid():
    with pytest.raises(ValueError, match=r"\[0, 4\)"):
        adjacency_from_buffer(4, [(0, 4)])
    with pytest.raises(ValueError, match="gamma"):
        successor_representation(transition_matrix(_ring(4)), 1.0)


def test_banded_and_lu_routes_give_the_same_rows():
    grid = _room(30, 25)
    T = transition_matrix(grid)
    assert is_reversible(T)
    states = np.array([0, 7, 100, grid.n_free - 1])
    lu = SRSolver(T, 0.95, method="lu").rows(states)
    banded = SRSolver(T, 0.95, method="banded").rows(states)
    np.testing.assert_allclose(banded, lu, atol=1e-12)
    single = SRSolver(T, 0.95, method="banded", dtype=np.float32).rows(states)
    np.testing.assert_allclose(single, lu, atol=1e-5)


def test_banded_route_needs_a_reversible_walk():
    T = sp.csr_matrix(np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]]))
    assert not is_reversible(T)
    with pytest.raises(ValueError, match="reversible"):
        SRSolver(T, 0.9, method="banded")


def test_full_embedding_preserves_sr_row_distances():
    grid = _room(6, 7)
    T = transition_matrix(grid)
    n = grid.n_free
    coords, theta = sr_embedding(T, 0.9, dim=n)
    M = successor_representation(T, 0.9)
    deg = np.asarray((T != 0).sum(axis=1)).ravel()
    i, j = 3, n - 5
    row_d2 = (((M[i] - M[j]) ** 2) / deg).sum()
    np.testing.assert_allclose(((coords[i] - coords[j]) ** 2).sum(), row_d2, rtol=1e-8)
    assert np.all(np.diff(theta) <= 1e-12)  # descending
    assert theta[0] == pytest.approx(1.0 / (1.0 - 0.9))  # the constant eigenvector of M


def test_sparse_embedding_matches_dense_one():
    T = transition_matrix(_room(14, 16))
    sparse, t1 = sr_embedding(T, 0.95, dim=8, dense_limit=0)  # shift-invert eigsh
    dense, t2 = sr_embedding(T, 0.95, dim=8)  # dense generalised eigh
    np.testing.assert_allclose(t1, t2, rtol=1e-8)
    # coordinates are unique up to a distance-preserving rotation: compare distances
    for i, j in [(0, 1), (10, 150), (5, 200)]:
        np.testing.assert_allclose(np.linalg.norm(sparse[i] - sparse[j]),
                                   np.linalg.norm(dense[i] - dense[j]), rtol=1e-6)
