"""OptimalARR's one-source queries (the planners' hot path, issue 18) give what the general
path gives, as new arrays, and keep the distance-field cache's LRU order."""

import numpy as np

from snap_behav.cognition.arr import OptimalARR
from snap_behav.spatial.grid import GridMap


def _grid():
    free = np.ones((9, 12), dtype=bool)
    free[4, 1:11] = False  # a wall with gaps at both ends
    return GridMap(free, name="walls")


def test_one_source_equals_the_general_path_and_returns_new_arrays():
    g = _grid()
    arr = OptimalARR(g, cache=4)
    ref = OptimalARR(g, cache=4)
    for s in (0, 5, g.n_free - 1, 5):
        full = arr.distance([s])
        assert full.shape == (1, g.n_free)
        # the general route (two sources) has the same row
        both = ref.distance([s, 0])
        assert full.tobytes() == both[:1].tobytes()
        some = arr.distance(s, [3, 1, 2])
        assert some.tobytes() == both[:1, [3, 1, 2]].tobytes()
        full[0, :] = -1.0  # the caller's copy, not the cache
        assert (arr.distance([s]) >= 0).all()


def test_one_source_hits_move_the_field_to_the_end_of_the_cache():
    g = _grid()
    arr = OptimalARR(g, cache=2)
    arr.distance([1])
    arr.distance([2])
    arr.distance([1])  # hit: 1 is now the most recent
    arr.distance([3])  # evicts 2, the least recent
    assert list(arr._cache) == [1, 3]
