"""Wall variants for controller training: random openings and closures, never at a door."""

import numpy as np
import shapely

from snap_behav.agent.augment import wall_variants
from snap_behav.catalog import load_layout
from snap_behav.spatial.grid import rasterize


def test_variants_open_and_close_cells_away_from_doors():
    layout = load_layout("deepmind")
    base = rasterize(layout, 1.0).free
    doors = shapely.union_all([d.geometry for d in layout.doors]).buffer(1.0)
    variants = wall_variants(layout, 3, seed=0, gaps=5, closures=2)
    assert len({v.name for v in variants}) == 3
    for v in variants:
        free = rasterize(v, 1.0).free
        assert free.shape == base.shape
        opened, closed = free & ~base, base & ~free
        assert opened.sum() == len(v.metadata["opened"]) == 5
        assert closed.sum() == len(v.metadata["closed"]) == 2
        g = rasterize(v, 1.0)
        for rc in np.argwhere(opened | closed):
            x, y = g.cell_to_world(rc[None])[0]
            assert not doors.contains(shapely.Point(x, y))
        # doors keep their state: a closed door stays a wall
        assert [d.is_open for d in v.doors] == [d.is_open for d in layout.doors]


def test_variants_are_seeded():
    layout = load_layout("fep")
    a = wall_variants(layout, 2, seed=4)
    b = wall_variants(layout, 2, seed=4)
    c = wall_variants(layout, 2, seed=5)
    assert [v.metadata["opened"] for v in a] == [v.metadata["opened"] for v in b]
    assert [v.metadata["opened"] for v in a] != [v.metadata["opened"] for v in c]
    assert all(v.walkable.equals(w.walkable) for v, w in zip(a, b, strict=True))
