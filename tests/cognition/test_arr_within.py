"""The optimal ARR's bounded distances and directed search (issue 18): the same values as the
whole undirected Dijkstra field, bit for bit, where they are defined."""

import numpy as np
import pytest
from scipy.sparse import csgraph

from snap_behav.cognition.arr import OptimalARR
from snap_behav.spatial.grid import GridMap

ROOMS = """\
######################
#......#.......#.....#
#......#.......#.....#
#..............#.....#
#......#.............#
####.######.####.....#
#.........#..........#
#.........#.....######
#...............#....#
#.........#..........#
######################
"""


@pytest.fixture(scope="module")
def grid() -> GridMap:
    """Rooms, doors and a diagonal-rich open part at 0.5 m cells (moves of 0.5 and 0.707 m)."""
    free = np.array([[c == "." for c in row] for row in ROOMS.splitlines()])
    return GridMap(free[::-1], cell_size=0.5)


def test_directed_fields_equal_scipys_undirected_search_bitwise(grid):
    arr = OptimalARR(grid)
    states = np.arange(0, grid.n_free, 7)
    want = csgraph.dijkstra(arr._adj, directed=False, indices=states)
    assert np.array_equal(arr.distance(states), want)
    assert np.array_equal(arr.pair_distances(states, states, chunk=5), want[:, states])
    assert np.array_equal(arr.sums(states), np.exp(-arr.lam * want).sum(axis=1))


@pytest.mark.parametrize("limit", [0.5, 2.0, 3.5355339059327378, 5.0])
def test_distances_within_a_limit_are_the_fields_values_and_inf_beyond(grid, limit):
    arr = OptimalARR(grid)
    every = np.arange(grid.n_free)
    full = csgraph.dijkstra(arr._adj, directed=False, indices=every[::11])
    for s, row in zip(every[::11], full, strict=True):
        got = arr.distance_within(int(s), every, limit)
        near = row <= limit
        assert near.any() and (~near).any()
        assert np.array_equal(got[near], row[near])  # exact, bit for bit, up to the limit
        assert np.isinf(got[~near]).all()
        # a subset in any order, repeated states included (the cached bounded field)
        pick = np.r_[every[::-3], every[:4], int(s)]
        assert np.array_equal(arr.distance_within(int(s), pick, limit), got[pick])
    assert not arr._cache  # bounded fields never enter distance()'s cache


def test_a_held_field_answers_a_bounded_query_the_same(grid):
    arr = OptimalARR(grid)
    every = np.arange(grid.n_free)
    bounded = arr.distance_within(5, every, 4.0)
    arr.distance([5])  # now the whole field is held
    assert np.array_equal(arr.distance_within(5, every, 4.0), bounded)


def test_bounded_fields_are_kept_up_to_the_cache_size(grid):
    arr = OptimalARR(grid)
    for s in range(10):
        arr.distance_within(s, [0, 1], 2.0, cache=4)
    assert len(arr._near) == 4
    assert list(arr._near) == [(s, 2.0) for s in range(6, 10)]


def test_a_one_off_limit_is_not_kept_and_keeps_the_kept_fields(grid):
    arr = OptimalARR(grid)
    arr.distance_within(3, [4, 5], 2.0)
    kept = list(arr._near)
    d = arr.distance_within(7, [4, 5], 1.3, cache=0)
    assert list(arr._near) == kept  # nothing added, nothing pushed out
    assert np.array_equal(d, arr.distance_within(7, [4, 5], 1.3))
