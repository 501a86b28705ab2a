"""LRUDict: bounded, least recently used dropped first; simulate's caches are bounded."""

import pytest

from snap_behav.lru import LRUDict


def test_least_recently_used_is_dropped():
    d = LRUDict(2)
    d["a"], d["b"] = 1, 2
    assert d["a"] == 1          # a is now the most recent
    d["c"] = 3                  # drops b
    assert list(d) == ["a", "c"] and "b" not in d and len(d) == 2
    d["a"] = 4                  # rewriting refreshes too
    d["d"] = 5                  # drops c
    assert dict(d) == {"a": 4, "d": 5}
    with pytest.raises(ValueError, match="maxsize must be >= 1"):
        LRUDict(0)


def test_simulate_caches_are_bounded():
    from snap_behav import rasters
    from snap_behav.agent import simulate

    assert isinstance(simulate._MAPS, LRUDict) and simulate._MAPS.maxsize == simulate.MAX_MAPS
    # worlds live with the rasters, in the one bounded cache of derived tables (issue 17)
    assert isinstance(rasters._CACHE, LRUDict) and rasters._CACHE.maxsize == rasters.MAX_ITEMS
