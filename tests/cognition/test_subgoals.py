"""SR-entropy and SR-options subgoals (paper 3.4)."""

from __future__ import annotations

import numpy as np
import pytest

from snap_behav.catalog import load_venue
from snap_behav.cognition.bottlenecks import bottleneck_cells, bottleneck_distance
from snap_behav.cognition.sr import SRSolver, transition_matrix
from snap_behav.cognition.subgoals import discover_subgoals, sr_entropy, sr_entropy_all
from snap_behav.spatial.grid import GridMap


@pytest.fixture(scope="module")
def fourroom():
    venue = load_venue("fourroom")
    return venue, venue.grid()


def test_entropy_of_a_uniform_row_is_log_n_and_of_a_point_is_zero():
    np.testing.assert_allclose(sr_entropy(np.ones((1, 8))), np.log(8))
    np.testing.assert_allclose(sr_entropy(np.eye(4)[:1]), 0.0, atol=1e-12)


@pytest.mark.parametrize("method", ["sr-entropy", "sr-options"])
def test_subgoals_are_deterministic_for_a_seed(fourroom, method):
    _, grid = fourroom
    a = discover_subgoals(grid, 10, method=method, seed=4)
    b = discover_subgoals(grid, 10, method=method, seed=4)
    np.testing.assert_array_equal(a.states, b.states)
    np.testing.assert_array_equal(a.labels, b.labels)
    assert len(np.unique(a.states)) == 10


def test_sr_entropy_subgoal_is_its_clusters_highest_entropy_state(fourroom):
    _, grid = fourroom
    sub = discover_subgoals(grid, 10, seed=0)
    for s in sub.states:
        members = np.flatnonzero(sub.labels == sub.labels[s])
        assert sub.entropy[s] >= sub.entropy[members].max() - 1e-9
    np.testing.assert_allclose(sub.xy, grid.xy_of_state(sub.states))


def test_only_visited_states_are_clustered(fourroom):
    _, grid = fourroom
    visited = np.arange(0, grid.n_free, 2)
    sub = discover_subgoals(grid, 5, seed=1, visited=visited)
    assert set(sub.states.tolist()) <= set(visited.tolist())
    assert (sub.labels[1::2] == -1).all()


def test_sr_entropy_subgoals_sit_at_four_room_doorways(fourroom):
    """Paper 3.4: SR-entropy subgoals are bottleneck states. On Four Room, k = 10, seed 0, the
    four one-cell doorways are all subgoals, and SR-entropy subgoals are nearer to doorways than
    SR-options ones (measured: 1.0 vs 2.6 m mean over 10 seeds; docs/architecture.md)."""
    venue, grid = fourroom
    doors = bottleneck_cells(grid, venue.layout)
    assert len(doors) == 4
    ent = discover_subgoals(grid, 10, method="sr-entropy", seed=0)
    opt = discover_subgoals(grid, 10, method="sr-options", seed=0)
    d_ent = bottleneck_distance(grid, ent.xy, doors)
    d_opt = bottleneck_distance(grid, opt.xy, doors)
    assert (d_ent == 0).sum() == 4
    assert d_ent.mean() < d_opt.mean()


def test_large_route_matches_the_full_rows_route():
    grid = GridMap(np.ones((40, 40), dtype=bool))  # 1600 states: banded solver
    T = transition_matrix(grid)
    exact = sr_entropy(SRSolver(T, 0.95, method="lu").rows(np.arange(grid.n_free)))
    np.testing.assert_allclose(sr_entropy_all(T, 0.95), exact, atol=1e-10)
    a = discover_subgoals(grid, 6, seed=2, T=T, embedding_dim=16)
    b = discover_subgoals(grid, 6, seed=2, T=T, embedding_dim=16)
    np.testing.assert_array_equal(a.states, b.states)
    np.testing.assert_allclose(a.entropy, exact, atol=1e-10)
    single = sr_entropy_all(T, 0.95, dtype=np.float32)
    np.testing.assert_allclose(single, exact, atol=1e-5)


def test_bad_arguments_are_rejected(fourroom):
    _, grid = fourroom
    with pytest.raises(ValueError, match="method"):
        discover_subgoals(grid, 4, method="centroid")
    with pytest.raises(ValueError, match="k"):
        discover_subgoals(grid, grid.n_free + 1)


def test_bottleneck_cells_are_one_cell_gaps():
    free = np.ones((5, 7), dtype=bool)
    free[:, 3] = False
    free[2, 3] = True  # a one-cell door in a wall
    cells = bottleneck_cells(GridMap(free.copy()))
    assert cells.tolist() == [[2, 3]]
    free[1, 3] = True  # two cells wide: only with max_width=2
    assert len(bottleneck_cells(GridMap(free))) == 0
    assert len(bottleneck_cells(GridMap(free), max_width=2)) == 2
