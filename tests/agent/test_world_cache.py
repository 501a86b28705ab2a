"""World tables on disk (issue 18): BVC lattice and collision raster cached, same results."""

from __future__ import annotations

import logging

import numpy as np
import pytest

from snap_behav import cache
from snap_behav.agent import simulate as sim
from snap_behav.agent.world import COLLISION_KIND, EnvConfig, NavWorld
from snap_behav.cognition import bvc as bvcmod
from snap_behav.cognition.bvc import FIELD_KIND, BoundaryVectorCells, BVCConfig, BVCField
from snap_behav.io.tables import write_trajectories
from snap_behav.spatial.grid import GridMap

pytestmark = pytest.mark.usefixtures("tmp_cache")  # a fresh cache per test (tests/conftest.py)


def _entries(root, kind):
    folder = root / kind
    return sorted(folder.glob("*.npz")) if folder.is_dir() else []


def _same(a: NavWorld, b: NavWorld) -> None:
    np.testing.assert_array_equal(a.bvc_field.table, b.bvc_field.table)
    np.testing.assert_array_equal(a.bvc_field.rays, b.bvc_field.rays)
    assert a.bvc_field.table.dtype == b.bvc_field.table.dtype == np.float32
    np.testing.assert_array_equal(a.collision.free, b.collision.free)


def _no_building(monkeypatch):
    def refuse(*_a, **_k):
        raise AssertionError("built although the cache holds it")

    monkeypatch.setattr("snap_behav.cognition.bvc._Rows._compute", refuse)
    monkeypatch.setattr("snap_behav.agent.world._raster", refuse)


def test_warm_world_equals_a_fresh_one_and_builds_nothing(deepmind, tmp_cache, monkeypatch):
    fresh = NavWorld(deepmind.layout, cache=False)
    assert not tmp_cache.exists()  # cache=False writes nothing
    cold = NavWorld(deepmind.layout)
    assert len(_entries(tmp_cache, FIELD_KIND)) == 1
    assert len(_entries(tmp_cache, COLLISION_KIND)) == 1
    _no_building(monkeypatch)
    warm = NavWorld(deepmind.layout)
    _same(fresh, cold)
    _same(fresh, warm)
    # only the rows of lattice points in free cells are stored, float32, compressed
    path = _entries(tmp_cache, FIELD_KIND)[0]
    with np.load(path, allow_pickle=False) as z:
        rows = z["table"].shape[0]
        assert z["table"].dtype == np.float32 and z["rays"].dtype == np.float32
    assert rows < len(fresh.bvc_field.table)
    assert path.stat().st_size < 0.5 * (fresh.bvc_field.table.nbytes
                                        + fresh.bvc_field.rays.nbytes)


def test_a_world_from_a_base_is_stored_and_read_as_a_fresh_one(deepmind, tmp_cache,
                                                               monkeypatch):
    task = deepmind.select("T5")[0]
    test_layout = task.test_layout(deepmind.layout)
    fresh = NavWorld(test_layout, cache=False)
    train = NavWorld(deepmind.layout)
    from_base = NavWorld(test_layout, base=train)
    _same(fresh, from_base)
    _no_building(monkeypatch)
    _same(fresh, NavWorld(test_layout))


def test_the_key_follows_what_changes_the_tables(tmp_cache):
    free = np.ones((12, 14), bool)
    free[:, 7] = False
    free[4, 7] = True
    grid = GridMap(free, 1.0, (0.0, 0.0))
    bvc = BoundaryVectorCells()
    BVCField(bvc, grid, cache=True)
    BVCField(bvc, grid, cache=True)  # same everything: read back, no new entry
    assert len(_entries(tmp_cache, FIELD_KIND)) == 1
    other_door = free.copy()
    other_door[4, 7], other_door[9, 7] = False, True
    variants = [
        (bvc, GridMap(other_door, 1.0, (0.0, 0.0)), 0.25),
        (bvc, GridMap(free, 1.0, (0.5, 0.0)), 0.25),  # moved
        (bvc, grid, 0.5),  # lattice spacing
        (BoundaryVectorCells(BVCConfig(sigma_ang=0.25)), grid, 0.25),
        (BoundaryVectorCells(BVCConfig(max_range=6.0)), grid, 0.25),
    ]
    for i, (b, g, spacing) in enumerate(variants, start=2):
        got = BVCField(b, g, spacing, cache=True)
        assert len(_entries(tmp_cache, FIELD_KIND)) == i
        want = BVCField(b, g, spacing)
        np.testing.assert_array_equal(got.table, want.table)
        np.testing.assert_array_equal(got.rays, want.rays)


def test_the_key_holds_the_code(monkeypatch, tmp_cache):
    """An edited ray caster or response (this module's source) never reads an old table."""
    grid = GridMap(np.ones((6, 6), bool), 1.0, (0.0, 0.0))
    BVCField(BoundaryVectorCells(), grid, cache=True)
    monkeypatch.setattr(bvcmod, "FIELD_FORMAT", bvcmod.FIELD_FORMAT + 1)
    BVCField(BoundaryVectorCells(), grid, cache=True)
    assert len(_entries(tmp_cache, FIELD_KIND)) == 2


def test_collision_key_follows_radius_and_resolution(deepmind, tmp_cache):
    NavWorld(deepmind.layout)
    w = NavWorld(deepmind.layout, EnvConfig(agent_radius=0.2))
    assert len(_entries(tmp_cache, COLLISION_KIND)) == 2
    np.testing.assert_array_equal(
        w.collision.free, NavWorld(deepmind.layout, EnvConfig(agent_radius=0.2),
                                   cache=False).collision.free)


@pytest.mark.parametrize("damage", ["truncate", "garbage", "wrong_rows"])
def test_damaged_entries_are_rebuilt_with_a_warning(deepmind, tmp_cache, caplog, damage):
    fresh = NavWorld(deepmind.layout, cache=False)
    NavWorld(deepmind.layout)
    for kind in (FIELD_KIND, COLLISION_KIND):
        path = _entries(tmp_cache, kind)[0]
        if damage == "truncate":
            path.write_bytes(path.read_bytes()[: path.stat().st_size // 2])
        elif damage == "garbage":
            path.write_bytes(b"not a zip file")
        else:  # a whole, readable entry whose arrays do not fit the plan
            with np.load(path, allow_pickle=False) as z:
                arrays = {k: z[k] for k in z.files}
            arrays = {k: (v[:-3] if k != "__meta__" else v) for k, v in arrays.items()}
            np.savez(path, **arrays)
    with caplog.at_level(logging.WARNING, logger="snap_behav"):
        again = NavWorld(deepmind.layout)
    _same(fresh, again)
    assert sum("cache" in r.getMessage() for r in caplog.records) >= 2
    again2 = NavWorld(deepmind.layout)  # the rebuilt entries are whole again
    _same(fresh, again2)


def test_cache_off_writes_nothing(deepmind, tmp_path, monkeypatch):
    monkeypatch.setenv(cache.ENV, "off")
    w = NavWorld(deepmind.layout)
    assert w.bvc_field.table.shape[0] > 0
    assert not (tmp_path / "cache").exists()


def test_simulate_gives_the_same_bytes_cold_warm_and_without_cache(deepmind, controller,
                                                                   tmp_path, monkeypatch):
    """The trajectory tables of a run on an empty cache, a run reading it in a fresh process
    state, and a run with the cache switched off are byte-identical."""
    tasks = deepmind.select("T1,T5")  # T5 has its own doors: a world built from a base

    def run(name):
        sim.clear_caches()
        s, t = sim.simulate_agents(deepmind, tasks, n=3, seed=2, controller=controller)
        return write_trajectories(s, tmp_path / name, t, {"seed": 2}).read_bytes()

    cold = run("cold.parquet")
    assert _entries(tmp_path / "cache", FIELD_KIND)
    with monkeypatch.context() as m:
        _no_building(m)
        warm = run("warm.parquet")
    monkeypatch.setenv(cache.ENV, "off")
    off = run("off.parquet")
    sim.clear_caches()
    assert cold == warm == off
