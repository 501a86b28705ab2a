"""One home for a plan's rasters (issue 17): the venue asks one cache, and so does everyone else."""

from __future__ import annotations

import numpy as np

from snap_behav import rasters
from snap_behav.catalog import load_venue
from snap_behav.spatial.grid import rasterize


def test_venue_world_and_cohort_share_one_raster_per_door_state():
    from snap_behav.agent.world import NavWorld
    from snap_behav.humans.synthetic import _raster

    venue = load_venue("deepmind")
    task = venue.task("T5")  # a door state of its own
    grid = venue.grid(task)
    # a new test-time layout object with the same doors finds the same raster
    assert rasters.raster(task.test_layout(venue.layout)) is grid
    assert _raster(task.test_layout(venue.layout)) is grid
    world = NavWorld(task.test_layout(venue.layout))
    assert world.grid is grid
    # ... and it is the raster rasterize makes (the cache changes nothing but the work)
    fresh = rasterize(task.test_layout(venue.layout))
    assert np.array_equal(fresh.free, grid.free) and fresh.origin == grid.origin
    assert venue.grid() is not grid  # the training layout's doors differ


def test_cell_size_and_sealing_are_part_of_the_key():
    venue = load_venue("fourroom")
    a = venue.grid()
    assert venue.grid(cell_size=0.5) is not a
    assert venue.grid(cell_size=0.5).cell_size == 0.5
    assert venue.grid(seal=False) is not a


def test_derived_tables_are_built_once_per_layout_content_and_kind():
    venue = load_venue("fourroom")
    calls = []

    def build():
        calls.append(1)
        return object()

    first = venue.derived(("test-table", 1), build)
    assert venue.derived(("test-table", 1), build) is first
    assert venue.derived(("test-table", 2), build) is not first
    assert len(calls) == 2


def test_the_cache_is_bounded_and_can_be_cleared():
    venue = load_venue("fourroom")
    for i in range(rasters.MAX_ITEMS + 5):
        venue.derived(("filler", i), lambda: 0)
    assert len(rasters._CACHE) == rasters.MAX_ITEMS
    rasters.clear()
    assert len(rasters._CACHE) == 0


def test_venue_records_the_files_it_was_loaded_from(tmp_path):
    shipped = load_venue("fourroom")
    assert [p.name for p in shipped.sources][-1] == "tasks.yaml"
    assert all(p.is_file() for p in shipped.sources)
    plan = tmp_path / "room.txt"
    plan.write_text("#####\n#...#\n#...#\n#####\n")
    venue = load_venue(plan)
    assert venue.sources == (plan,)
    assert load_venue("gen:office:3").sources == ()  # generated: no file
    assert venue == load_venue(plan)  # the sources are not part of equality


def test_large_rasters_come_back_from_the_disk_cache_as_built(monkeypatch, tmp_path):
    # issue 18: a raster of DISK_CELLS cells or more is stored as bits and read back by a later
    # run (here: after forgetting the in-process cache), the same grid without rasterising
    from snap_behav.spatial import grid as grid_mod

    monkeypatch.setenv("SNAP_BEHAV_CACHE", str(tmp_path))
    monkeypatch.setattr(rasters, "DISK_CELLS", 1000)
    venue = load_venue("deepmind")
    lay = venue.task("T5").test_layout(venue.layout)
    rasters.clear()
    built = rasters.raster(lay, 0.25)
    small = rasters.raster(lay, 1.0)  # 868 cells: not stored
    files = list((tmp_path / rasters.RASTER_KIND).glob("*.npz"))
    assert len(files) == 1
    rasters.clear()
    monkeypatch.setattr(grid_mod, "rasterize", lambda *a, **k: (_ for _ in ()).throw(
        AssertionError("rasterised again")))
    read = rasters.raster(lay, 0.25)
    assert read is not built and np.array_equal(read.free, built.free)
    assert (read.origin, read.cell_size, read.name) == (built.origin, built.cell_size, built.name)
    # another door state is another entry; a damaged entry is rebuilt
    monkeypatch.undo()
    monkeypatch.setenv("SNAP_BEHAV_CACHE", str(tmp_path))
    monkeypatch.setattr(rasters, "DISK_CELLS", 1000)
    rasters.clear()
    rasters.raster(venue.layout, 0.25)
    assert len(list((tmp_path / rasters.RASTER_KIND).glob("*.npz"))) == 2
    files[0].write_bytes(b"damaged")
    rasters.clear()
    again = rasters.raster(lay, 0.25)
    assert np.array_equal(again.free, built.free)
    assert np.array_equal(small.free, rasterize(lay, 1.0).free)
    rasters.clear()
