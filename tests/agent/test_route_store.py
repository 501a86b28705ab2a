"""Route aims on disk (issue 18): a map's aims stored and read back, the same aims, none
recomputed; bad entries ignored; only for the optimal ARR; nothing with the cache off."""

from __future__ import annotations

import logging

import numpy as np
import pytest

from snap_behav import cache
from snap_behav.agent import route as routemod
from snap_behav.agent.route import AIMS_KIND, RouteAim
from snap_behav.catalog import load_venue
from snap_behav.cognition.arr import ARR, OptimalARR

pytestmark = pytest.mark.usefixtures("tmp_cache")  # a fresh cache per test (tests/conftest.py)


@pytest.fixture(scope="module")
def grid():
    return load_venue("fourroom").grid()


def _pairs(grid, n=60, seed=5):
    rng = np.random.default_rng(seed)
    return [tuple(int(v) for v in rng.choice(grid.n_free, 2, replace=False)) for _ in range(n)]


def _entries(root):
    folder = root / AIMS_KIND
    return sorted(folder.glob("*.npz")) if folder.is_dir() else []


def test_stored_aims_are_read_back_and_not_recomputed(grid, tmp_cache, monkeypatch):
    pairs = _pairs(grid)
    plain = RouteAim(grid, OptimalARR(grid))
    want = [plain.aim_state(s, t) for s, t in pairs]
    first = RouteAim(grid, OptimalARR(grid), stored=True)
    assert [first.aim_state(s, t) for s, t in pairs] == want
    assert not _entries(tmp_cache)  # written by store(), not on the way
    assert first.store() and len(_entries(tmp_cache)) == 1
    assert not first.store()  # nothing new since

    def refuse(*_a, **_k):
        raise AssertionError("an aim was recomputed although it is stored")

    monkeypatch.setattr(routemod, "lines_of_sight", refuse)
    second = RouteAim(grid, OptimalARR(grid), stored=True)
    assert [second.aim_state(s, t) for s, t in pairs] == want


def test_a_second_process_adds_to_the_entry(grid, tmp_cache):
    a, b = _pairs(grid, 30, 1), _pairs(grid, 30, 2)
    one, two = (RouteAim(grid, OptimalARR(grid), stored=True) for _ in range(2))
    for s, t in a:
        one.aim_state(s, t)
    for s, t in b:
        two.aim_state(s, t)
    assert one.store() and two.store()  # two merges what one wrote
    third = RouteAim(grid, OptimalARR(grid), stored=True)
    assert set(a) | set(b) <= set(third._aims)


def test_the_key_follows_grid_and_clearance(grid, tmp_cache):
    free = grid.free.copy()
    free[np.argwhere(free)[0][0], np.argwhere(free)[0][1]] = False
    from snap_behav.spatial.grid import GridMap

    other = GridMap(free, grid.cell_size, grid.origin)
    keys = {RouteAim(g, OptimalARR(g), c, stored=True)._key
            for g, c in ((grid, 0.25), (grid, 0.3), (other, 0.25))}
    assert len(keys) == 3


def test_bad_entries_are_ignored_with_a_warning(grid, tmp_cache, caplog):
    ra = RouteAim(grid, OptimalARR(grid), stored=True)
    cache.save(AIMS_KIND, ra._key, {"state": np.array([0, 1], np.int32),
                                    "target": np.array([2, grid.n_free], np.int32),
                                    "aim": np.array([1, 3], np.int32)})
    with caplog.at_level(logging.WARNING, logger="snap_behav.agent.route"):
        again = RouteAim(grid, OptimalARR(grid), stored=True)
    assert again._aims == {} and "off the grid" in caplog.text


def test_only_an_optimal_arr_and_nothing_with_the_cache_off(grid, tmp_cache, monkeypatch):
    with pytest.raises(ValueError, match="OptimalARR"):
        RouteAim(grid, ARR(grid.n_free), stored=True)
    monkeypatch.setenv(cache.ENV, "off")
    ra = RouteAim(grid, OptimalARR(grid), stored=True)
    ra.aim_state(*_pairs(grid, 1)[0])
    assert not ra.store() and not tmp_cache.exists()


def test_simulate_warm_reads_the_aims_and_gives_the_same_bytes(tmp_cache, monkeypatch):
    from snap_behav.agent import simulate as sim

    venue = load_venue("deepmind")
    tasks = venue.select("T1")
    sim.clear_caches()
    cold = sim.simulate_agents(venue, tasks, n=6, seed=0)
    assert len(_entries(tmp_cache)) >= 1
    sim.clear_caches()
    routemod._SHARED.clear()

    def refuse(*_a, **_k):
        raise AssertionError("an aim was recomputed although it is stored")

    monkeypatch.setattr(routemod, "lines_of_sight", refuse)
    warm = sim.simulate_agents(venue, tasks, n=6, seed=0)
    for a, b in zip(cold, warm, strict=True):
        assert a.equals(b)
