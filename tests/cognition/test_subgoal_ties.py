"""Tied SR entropies are broken at random with the seed, not by the lowest state id (issue 13:
the lowest id depends on the plan's orientation)."""

from __future__ import annotations

import numpy as np
import pytest

from snap_behav.cognition.subgoals import (
    ENTROPY_TIE,
    _pick_max,
    cluster_subgoals,
    discover_subgoals,
    sr_features,
)
from snap_behav.spatial.grid import GridMap


def test_pick_max_takes_the_tied_candidate_at_u_in_state_id_order():
    v = np.array([1.0, 3.0, 3.0 - ENTROPY_TIE / 2, 2.0])
    cand = np.array([10, 7, 4, 9])
    assert _pick_max(v, cand) == 4  # no u: the lowest id, as before
    assert _pick_max(v, cand, 0.0) == 4
    assert _pick_max(v, cand, 0.49) == 4
    assert _pick_max(v, cand, 0.5) == 7
    assert _pick_max(v, cand, 0.999) == 7
    assert _pick_max(np.array([1.0, 3.0, 2.0]), np.array([5, 8, 2]), 0.9) == 8  # no tie


def _side_shares(grid: GridMap, axis: int, seeds=range(40), k: int = 3) -> float:
    """Share of the subgoals on the lower side of a 2-cell corridor (``axis`` 0: rows, 1:
    columns) over ``seeds``."""
    feats = sr_features(grid, 0.95)
    low = []
    for s in seeds:
        sub = cluster_subgoals(grid, feats, k, seed=s)
        low.extend((sub.cells[:, axis] == 0).tolist())
    return float(np.mean(low))


@pytest.mark.parametrize("shape, axis", [((2, 12), 0), ((12, 2), 1)])
def test_ties_across_a_corridor_go_either_way(shape, axis):
    grid = GridMap(np.ones(shape, dtype=bool))
    feats = sr_features(grid, 0.95)
    cells = grid.free_cells
    # the two cells across the corridor have the same entropy (mirror images)
    other = cells.copy()
    other[:, axis] = 1 - other[:, axis]
    mate = np.array([np.flatnonzero((cells == o).all(axis=1))[0] for o in other])
    assert np.abs(feats.entropy - feats.entropy[mate]).max() <= ENTROPY_TIE
    # with the lowest id every pick sat on side 0 (ids are row-major from the bottom row);
    # now each side gets about half of the 120 picks, in either orientation
    assert 0.3 < _side_shares(grid, axis) < 0.7


def test_same_seed_same_subgoals_and_the_pick_is_still_a_maximum():
    grid = GridMap(np.ones((2, 12), dtype=bool))
    a = discover_subgoals(grid, 3, seed=5)
    b = discover_subgoals(grid, 3, seed=5)
    np.testing.assert_array_equal(a.states, b.states)
    for s in a.states:
        members = np.flatnonzero(a.labels == a.labels[s])
        assert a.entropy[s] >= a.entropy[members].max() - ENTROPY_TIE
