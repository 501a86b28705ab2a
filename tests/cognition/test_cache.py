"""The disk cache (issue 13.6): safe formats, content keys, atomic writes, damage rebuilt."""

from __future__ import annotations

import logging
from dataclasses import replace

import numpy as np
import pytest

from snap_behav import cache
from snap_behav.catalog import load_venue
from snap_behav.cognition import cogmap
from snap_behav.cognition.cogmap import (
    CognitiveMapConfig,
    build_cognitive_map,
    build_cognitive_maps,
    grid_fingerprint,
)

pytestmark = pytest.mark.usefixtures("tmp_cache")  # a fresh cache per test (tests/conftest.py)


@pytest.fixture(scope="module")
def fourroom_grid():
    return load_venue("fourroom").grid()


def test_cache_dir_from_the_environment(monkeypatch, tmp_path):
    monkeypatch.setenv(cache.ENV, str(tmp_path))
    assert cache.cache_dir("x") == tmp_path / "x"
    for off in ("off", "0", ""):
        monkeypatch.setenv(cache.ENV, off)
        assert cache.cache_dir() is None
        assert cache.save("x", "k", {"a": np.zeros(1)}) is None
        assert cache.load("x", "k") is None
    monkeypatch.delenv(cache.ENV)
    assert cache.cache_dir().parts[-2:] == (".cache", "snap-behav")


def test_round_trip_and_no_leftovers(tmp_cache):
    key = cache.content_key("t", {"a": 1})
    path = cache.save("t", key, {"x": np.arange(3), "y": np.array([0.5])}, {"note": "hi"})
    arrays, info = cache.load("t", key)
    np.testing.assert_array_equal(arrays["x"], [0, 1, 2])
    assert info == {"note": "hi"}
    assert sorted(p.name for p in path.parent.iterdir()) == [f"{key}.npz"]  # no temp files


def test_keys_follow_content_not_identity():
    a = cache.content_key("t", np.zeros(3), {"k": 16, "tau": 16.0})
    assert a == cache.content_key("t", np.zeros(3), {"tau": 16.0, "k": 16})
    assert len({a, cache.content_key("t", np.zeros(4), {"k": 16, "tau": 16.0}),
                cache.content_key("t", np.zeros(3, np.float32), {"k": 16, "tau": 16.0}),
                cache.content_key("t", np.zeros(3), {"k": 17, "tau": 16.0}),
                cache.content_key("u", np.zeros(3), {"k": 16, "tau": 16.0})}) == 5


def test_object_arrays_are_refused():
    with pytest.raises(TypeError, match="pickle"):
        cache.save("t", "k", {"x": np.array([{"a": 1}], dtype=object)})


@pytest.mark.parametrize("damage", ["garbage", "truncated", "pickled", "wrong key"])
def test_a_damaged_entry_is_dropped_with_a_warning(tmp_cache, caplog, damage):
    key = cache.content_key("t", damage)
    path = cache.save("t", key, {"x": np.arange(1000)})
    if damage == "garbage":
        path.write_bytes(b"not a zip at all")
    elif damage == "truncated":
        path.write_bytes(path.read_bytes()[:200])
    elif damage == "pickled":
        np.savez(path, x=np.array([object()], dtype=object))
    else:
        other = cache.content_key("t", "other")
        path.replace(path.with_name(f"{other}.npz"))
        path, key = path.with_name(f"{other}.npz"), other
    with caplog.at_level(logging.WARNING, logger="snap_behav.cache"):
        assert cache.load("t", key) is None
    assert "damaged entry" in caplog.text
    assert not path.exists()


def test_maps_are_the_single_builds_and_come_back_from_disk(fourroom_grid, monkeypatch,
                                                            tmp_cache):
    grid = fourroom_grid
    cfg = CognitiveMapConfig(k=10, tau=16.0)
    maps = build_cognitive_maps(grid, cfg, [0, 1])
    for seed, m in zip([0, 1], maps, strict=True):
        one = build_cognitive_map(grid, replace(cfg, seed=seed))
        np.testing.assert_array_equal(m.subgoals.states, one.subgoals.states)
        np.testing.assert_array_equal(m.subgoals.labels, one.subgoals.labels)
        assert m.graph.edges == one.graph.edges
        assert m.config.seed == seed
    assert len(list((tmp_cache / cogmap.MAP_KIND).glob("*.npz"))) == 2

    def boom(*a, **k):
        raise AssertionError("built although cached")

    monkeypatch.setattr(cogmap, "sr_features", boom)
    monkeypatch.setattr(cogmap, "cluster_subgoals", boom)
    again = build_cognitive_maps(grid, cfg, [0, 1])
    for a, b in zip(maps, again, strict=True):
        np.testing.assert_array_equal(a.subgoals.states, b.subgoals.states)
        np.testing.assert_array_equal(a.subgoals.labels, b.subgoals.labels)
        np.testing.assert_array_equal(a.subgoals.entropy, b.subgoals.entropy)
        assert a.graph.edges == b.graph.edges
        ends = grid.xy_of_state(np.array([0, grid.n_free - 1]))
        assert a.plan(*ends).nodes == b.plan(*ends).nodes


def test_a_changed_plan_or_setting_misses(fourroom_grid, tmp_cache):
    grid = fourroom_grid
    build_cognitive_maps(grid, CognitiveMapConfig(k=10), [0])
    build_cognitive_maps(grid, CognitiveMapConfig(k=11), [0])
    free = grid.free.copy()
    free[np.argwhere(free)[0][0], np.argwhere(free)[0][1]] = False
    build_cognitive_maps(type(grid)(free, grid.cell_size, grid.origin), CognitiveMapConfig(k=10),
                         [0])
    assert len(list((tmp_cache / cogmap.MAP_KIND).glob("*.npz"))) == 3
    assert grid_fingerprint(grid)["shape"] == list(grid.shape)


def test_a_corrupt_map_entry_is_rebuilt(fourroom_grid, caplog, tmp_cache):
    grid = fourroom_grid
    cfg = CognitiveMapConfig(k=10)
    first = build_cognitive_maps(grid, cfg, [0])[0]
    (entry,) = (tmp_cache / cogmap.MAP_KIND).glob("*.npz")
    entry.write_bytes(entry.read_bytes()[:100])
    with caplog.at_level(logging.WARNING):
        again = build_cognitive_maps(grid, cfg, [0])[0]
    assert "damaged entry" in caplog.text
    np.testing.assert_array_equal(first.subgoals.states, again.subgoals.states)
    assert entry.exists()  # written again


def test_masks_round_trip_as_bits_and_a_wrong_size_is_refused(caplog):
    # 3 x 5 = 15 cells in 2 bytes: the padding bits are dropped on the way back
    mask = np.array([[1, 0, 1, 1, 0], [0, 0, 1, 0, 1], [1, 1, 1, 0, 0]], dtype=bool)
    path = cache.save_mask("masks", "k1", mask, {"note": "test"})
    assert path is not None and path.is_file()
    back = cache.load_mask("masks", "k1", (3, 5))
    assert back.dtype == bool and np.array_equal(back, mask)
    assert cache.load("masks", "k1")[1] == {"shape": [3, 5], "note": "test"}
    with caplog.at_level(logging.WARNING, logger="snap_behav.cache"):
        assert cache.load_mask("masks", "k1", (4, 5)) is None
    assert "does not fit" in caplog.text
    assert cache.load_mask("masks", "absent", (3, 5)) is None
