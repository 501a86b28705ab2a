"""Rasterising layouts to GridMaps: the centre rule, thin walls, frames and state indexing."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from shapely.geometry import box

from snap_behav.layouts.model import Door, Layout
from snap_behav.spatial.grid import GridMap, rasterize
from snap_behav.spatial.paths import shortest_path


def test_centre_rule_for_partial_cells():
    # walkable [0, 3.4] x [0, 2.6]: centres 0.5..2.5 in x, 0.5..2.5 in y are inside; 3.5 is not
    lay = Layout("p", box(0, 0, 3.4, 2.6))
    grid = rasterize(lay)
    assert grid.shape == (3, 4)
    assert grid.free[:, :3].all() and not grid.free[:, 3].any()
    assert grid.n_free == 9


def test_cell_size_and_origin_below_zero():
    lay = Layout("p", box(-2, -1, 2, 1))
    grid = rasterize(lay, cell_size=0.5)
    assert grid.origin == (-2.0, -1.0) and grid.shape == (4, 8)
    assert grid.free.all()
    assert tuple(grid.world_to_cell(np.array([-1.9, -0.9]))) == (0, 0)
    assert tuple(grid.cell_to_world(np.array([3, 7]))) == (1.75, 0.75)


@settings(max_examples=60, deadline=None)
@given(st.floats(0.0, 29.999), st.floats(0.0, 19.999), st.sampled_from([0.25, 0.5, 1.0, 2.0]))
def test_frame_point_cell_and_back(x, y, cs):
    grid = GridMap(np.ones((int(20 / cs), int(30 / cs)), bool), cs)
    rc = grid.world_to_cell(np.array([x, y]))
    cx, cy = grid.cell_to_world(rc)
    assert abs(cx - x) <= cs / 2 + 1e-9 and abs(cy - y) <= cs / 2 + 1e-9  # same cell
    assert tuple(grid.world_to_cell(np.array([cx, cy]))) == tuple(rc)
    s = grid.state_of_xy(np.array([x, y]))
    assert tuple(grid.free_cells[s]) == tuple(rc)
    assert np.allclose(grid.xy_of_state(s), (cx, cy))
    # row 0 is the bottom: y grows with the row
    assert rc[0] == int(y // cs)


def test_states_are_row_major_free_cells():
    free = np.array([[1, 0, 1], [1, 1, 0]], bool)
    grid = GridMap(free)
    assert grid.free_cells.tolist() == [[0, 0], [0, 2], [1, 0], [1, 1]]
    assert grid.state_index[1, 1] == 3 and grid.state_index[0, 1] == -1
    assert grid.state_of_xy(np.array([[1.5, 0.5], [5.0, 5.0]])).tolist() == [-1, -1]


def thin_wall_room(door_open: bool = True) -> Layout:
    """Two rooms split by a 0.3 m wall at x = 4.9 .. 5.2 (between cell centres 4.5 and 5.5)."""
    door = Door("gap", box(4.9, 2.2, 5.2, 3.8), door_open)  # 1.6 m doorway
    walk = box(0, 0, 10, 6).difference(box(4.9, 0, 5.2, 6)).union(door.geometry)
    return Layout("thin", walk, (door,))


def test_thin_walls_do_not_leak():
    lay = thin_wall_room(door_open=False)
    leaky = rasterize(lay, seal=False)
    assert shortest_path(leaky, (1, 1), (9, 1)) is not None  # centre rule alone leaks
    assert shortest_path(rasterize(lay), (1, 1), (9, 1)) is None


def test_thin_wall_doorway_stays_open():
    lay = thin_wall_room(door_open=True)
    res = shortest_path(rasterize(lay), (1, 1), (9, 1))
    assert res is not None
    pts, _ = res
    # the path passes the wall through the doorway
    crossing = pts[np.argmax(pts[:, 0] > 5.0) - 1: np.argmax(pts[:, 0] > 5.0) + 1]
    assert ((crossing[:, 1] > 1.5) & (crossing[:, 1] < 4.5)).any()


def test_grid_aligned_maps_are_unchanged_by_sealing():
    from snap_behav.catalog import load_venue

    for name in ("deepmind", "fep", "antmaze", "fourroom"):
        v = load_venue(name)
        for t in (None, *v.tasks):
            lay = t.test_layout(v.layout) if t else v.layout
            assert np.array_equal(rasterize(lay).free, rasterize(lay, seal=False).free)


@pytest.mark.parametrize("name", ["deepmind", "fep"])
def test_closed_door_cells_are_walls(name):
    from snap_behav.catalog import load_venue

    v = load_venue(name)
    t5 = v.task("T5")
    door = v.layout.door(t5.doors_opened[0])
    assert not v.grid().is_free_xy([door.centre])[0]
    assert v.grid(t5).is_free_xy([door.centre])[0]


def test_gridmap_is_read_only_but_leaves_the_callers_array_alone():
    free = np.ones((3, 3), bool)
    grid = GridMap(free)
    free[1, 1] = False  # the caller can still change its own array ...
    assert grid.free[1, 1]  # ... without changing the grid
    with pytest.raises(ValueError):
        grid.free[0, 0] = False
    with pytest.raises(ValueError):
        grid.free_cells[0, 0] = 5


@pytest.mark.parametrize("spec, cell", [("thin", 0.05), ("thin", 1.0), ("thin", 0.25),
                                        ("gen:office:5002:random", 0.25),
                                        ("gen:corridors:7903:random", 0.25), ("deepmind", 0.05)])
def test_sealing_near_the_boundary_only_is_sealing_every_pair(spec, cell, monkeypatch):
    # issue 18: only neighbour pairs with an end within two cells of the boundary are tested;
    # the others are covered by the free area, so the grid is the one of testing all pairs
    from snap_behav.catalog import load_venue
    from snap_behav.spatial import grid as grid_mod

    if spec == "thin":  # walls thinner than a cell, turned: leaks at every cell size
        from shapely import affinity

        base = thin_wall_room(door_open=False)
        lays = [Layout("thin", affinity.rotate(base.walkable, a, origin=(5, 3)), ())
                for a in (0.0, 17.0, 45.0)]
    else:
        v = load_venue(spec)
        lays = [v.layout, v.tasks[0].test_layout(v.layout)]
    for lay in lays:
        banded = rasterize(lay, cell)
        with monkeypatch.context() as m:
            m.setattr(grid_mod, "_near_boundary", lambda *a: None)
            every = rasterize(lay, cell)
        assert np.array_equal(banded.free, every.free)
        if spec == "thin" and cell == 1.0:  # the 0.3 m wall is thinner than a cell: sealed
            assert not np.array_equal(rasterize(lay, cell, seal=False).free, every.free)
