"""A BVC field computed in parts of FIELD_CHUNK lattice points (issue 18: bounded float64
temporaries on large plans) holds the same numbers as one computed in one go, with the
skipping ray caster's prepared grid shared by the parts."""

import numpy as np
import pytest

from snap_behav.cognition import bvc as bvcmod
from snap_behav.cognition.bvc import BoundaryVectorCells, BVCField
from snap_behav.spatial.grid import GridMap


def _rooms(cell=0.25):
    free = np.ones((40, 56), bool)
    free[[0, -1], :] = free[:, [0, -1]] = False
    free[:, 28] = False
    free[10:14, 28] = True  # a door
    free[20, :14] = False  # a half wall
    return GridMap(free, cell, (1.5, -2.0))


@pytest.mark.parametrize("chunk", [113, 4000])
def test_parts_give_the_numbers_of_one_go(chunk, monkeypatch):
    grid = _rooms()
    bvc = BoundaryVectorCells()
    monkeypatch.setattr(bvcmod, "FIELD_CHUNK", 10**9)
    whole = BVCField(bvc, grid, spacing=0.25)
    calls = []
    real = bvcmod.RayGrid

    def counted(*a, **k):
        calls.append(1)
        return real(*a, **k)

    monkeypatch.setattr(bvcmod, "RayGrid", counted)
    monkeypatch.setattr(bvcmod, "FIELD_CHUNK", chunk)
    parts = BVCField(bvc, grid, spacing=0.25)
    assert parts.table.tobytes() == whole.table.tobytes()
    assert parts.rays.tobytes() == whole.rays.tobytes()
    assert len(calls) == 1  # one prepared grid shared by every part


def test_parts_from_a_base_give_the_numbers_of_a_fresh_field(monkeypatch):
    base_grid = _rooms()
    free = base_grid.free.copy()
    free[10:14, 28] = False
    free[30:34, 28] = True  # the door moved
    grid = GridMap(free, base_grid.cell_size, base_grid.origin)
    bvc = BoundaryVectorCells()
    fresh = BVCField(bvc, grid, spacing=0.25)
    monkeypatch.setattr(bvcmod, "FIELD_CHUNK", 1234)
    reused = BVCField(bvc, grid, spacing=0.25, base=BVCField(bvc, base_grid, spacing=0.25))
    assert reused.table.tobytes() == fresh.table.tobytes()
    assert reused.rays.tobytes() == fresh.rays.tobytes()


def test_ray_distances_with_a_prepared_grid_are_the_plain_ones():
    grid = _rooms()
    bvc = BoundaryVectorCells()
    xy = np.random.default_rng(0).uniform([1.5, -2.0], [15.5, 8.0], (300, 2))
    plain = bvc.ray_distances(grid, xy)  # few rays: the plain traversal
    assert bvc.ray_distances(grid, xy, prepared=bvc.prepare(grid)).tobytes() == plain.tobytes()
    with pytest.raises(ValueError, match="another grid"):
        bvc.ray_distances(_rooms(0.5), xy, prepared=bvc.prepare(grid))
