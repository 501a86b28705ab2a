"""The body-area raster tested a few rows at a time (issue 18: bounded coordinate arrays on
large plans) equals the raster tested at once."""

import numpy as np
import pytest
import shapely

from snap_behav.agent import world as W
from snap_behav.agent.world import EnvConfig
from snap_behav.spatial.grid import rasterize


@pytest.mark.parametrize("rows", [1, 7, 256])
def test_raster_in_parts_equals_one_go(deepmind, rows, monkeypatch):
    cfg = EnvConfig()
    grid = rasterize(deepmind.layout, 1.0)
    area = deepmind.layout.free_area.buffer(-cfg.agent_radius, join_style="mitre")
    shapely.prepare(area)
    monkeypatch.setattr(W, "RASTER_ROWS", 10**9)
    whole = W._raster(area, grid, cfg.collision_resolution)
    monkeypatch.setattr(W, "RASTER_ROWS", rows)
    parts = W._raster(area, grid, cfg.collision_resolution)
    assert parts.free.shape == whole.free.shape and whole.free.any() and (~whole.free).any()
    assert np.array_equal(parts.free, whole.free)
    assert parts.cell_size == whole.cell_size and parts.origin == whole.origin
