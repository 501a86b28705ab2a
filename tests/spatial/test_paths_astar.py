"""Shortest paths: A* = Dijkstra on random grids, no wall crossing, smoothing, fields, rays."""

from __future__ import annotations

import math

import networkx as nx
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from snap_behav.catalog import load_venue
from snap_behav.spatial.grid import GridMap, grid_adjacency
from snap_behav.spatial.paths import (
    astar,
    cast_rays,
    cell_path_length,
    distance_field,
    line_of_sight,
    lines_of_sight,
    shortest_path,
    smooth_path,
    state_distances,
)

# random occupancy grids, about a quarter walls
grids = arrays(bool, st.tuples(st.integers(2, 14), st.integers(2, 14)),
               elements=st.sampled_from([True, True, True, False]))


def valid_step(grid: GridMap, a, b) -> bool:
    dr, dc = int(b[0] - a[0]), int(b[1] - a[1])
    if max(abs(dr), abs(dc)) != 1 or not grid.free[b[0], b[1]]:
        return False
    if dr and dc:  # no corner cutting
        return bool(grid.free[a[0] + dr, a[1]] and grid.free[a[0], a[1] + dc])
    return True


@settings(max_examples=150, deadline=None)
@given(grids, st.data())
def test_astar_length_equals_dijkstra(free, data):
    grid = GridMap(free, cell_size=data.draw(st.sampled_from([1.0, 0.5])))
    if grid.n_free < 2:
        return
    cells = grid.free_cells
    i = data.draw(st.integers(0, len(cells) - 1))
    j = data.draw(st.integers(0, len(cells) - 1))
    path = astar(grid, cells[i], cells[j])
    d = state_distances(grid, np.array([i]))[0, j]
    if not np.isfinite(d):
        assert path is None
        return
    assert path is not None
    assert tuple(path[0]) == tuple(cells[i]) and tuple(path[-1]) == tuple(cells[j])
    assert cell_path_length(grid, path) == pytest.approx(d, abs=1e-9)
    assert all(valid_step(grid, a, b) for a, b in zip(path[:-1], path[1:], strict=True))


def test_adjacency_matches_networkx_grid_and_has_no_corner_cutting():
    free = np.array([[1, 1, 0], [0, 1, 1], [1, 0, 1]], bool)
    grid = GridMap(free)
    adj = grid_adjacency(grid).toarray()
    idx = grid.state_index
    # (0,0)-(1,1) diagonal: passes (0,1) free and (1,0) wall -> not allowed
    assert adj[idx[0, 0], idx[1, 1]] == 0
    assert adj[idx[0, 0], idx[0, 1]] == 1.0
    assert adj[idx[1, 2], idx[2, 2]] == 1.0
    assert np.allclose(adj, adj.T)
    g = nx.from_numpy_array(adj)
    assert nx.number_connected_components(g) == 2  # (2, 0) is isolated


@pytest.mark.parametrize("name", ["deepmind", "fep", "antmaze", "fourroom"])
def test_no_path_crosses_a_wall(name):
    venue = load_venue(name)
    for task in venue.tasks:
        grid = venue.grid(task)
        res = shortest_path(grid, task.start, task.goal)
        assert res is not None
        pts, length = res
        assert tuple(pts[0]) == task.start and tuple(pts[-1]) == task.goal
        dense = np.concatenate([np.linspace(a, b, max(2, int(np.hypot(*(b - a)) * 20)))
                                for a, b in zip(pts[:-1], pts[1:], strict=True)])
        assert grid.is_free_xy(dense).all(), (name, task.id)
        raw = shortest_path(grid, task.start, task.goal, smooth=False)
        assert length <= raw[1] + 1e-9  # smoothing never lengthens


def test_smooth_path_keeps_ends_and_shortens():
    grid = GridMap(np.ones((5, 5), bool))
    xy = grid.cell_to_world(np.array([[0, 0], [0, 1], [1, 2], [2, 3], [3, 4], [4, 4]]))
    sm = smooth_path(grid, xy)
    assert len(sm) == 2 and np.allclose(sm[0], xy[0]) and np.allclose(sm[-1], xy[-1])


def test_line_of_sight_blocked_by_wall():
    free = np.ones((3, 5), bool)
    free[:, 2] = False
    grid = GridMap(free)
    assert not line_of_sight(grid, (0.5, 1.5), (4.5, 1.5))
    assert line_of_sight(grid, (0.5, 0.5), (1.5, 2.5))
    assert shortest_path(grid, (0.5, 1.5), (4.5, 1.5)) is None


def test_lines_of_sight_batch_equals_one_at_a_time_for_one_target():
    """With one target the batch samples the segment as line_of_sight does: same answer, with
    and without clearance; a wall between blocks, a room's own cells are all in sight."""
    grid = load_venue("fourroom").grid()
    centres = grid.xy_of_state(np.arange(grid.n_free))
    rng = np.random.default_rng(0)
    for _ in range(100):
        a, b = centres[rng.integers(len(centres), size=2)]
        for cl in (0.0, 0.25):
            assert lines_of_sight(grid, a, b[None], clearance=cl)[0] == line_of_sight(
                grid, a, b, clearance=cl)
    room = centres[(centres[:, 0] < 5) & (centres[:, 1] < 5)]  # one room's interior
    assert lines_of_sight(grid, room[0], room).all()
    free = np.ones((3, 5), bool)
    free[:, 2] = False
    wall = GridMap(free)
    got = lines_of_sight(wall, (0.5, 1.5), np.array([[4.5, 1.5], [1.5, 0.5]]))
    assert got.tolist() == [False, True]


def test_distance_field_one_and_many_sources():
    grid = GridMap(np.ones((1, 7), bool))
    one = distance_field(grid, [(0.5, 0.5)])
    assert one[0].tolist() == [0, 1, 2, 3, 4, 5, 6]
    two = distance_field(grid, [(0.5, 0.5), (6.5, 0.5)])
    assert two[0].tolist() == [0, 1, 2, 3, 2, 1, 0]
    walls = np.ones((3, 3), bool)
    walls[1, 1] = False
    f = distance_field(GridMap(walls), [(0.5, 0.5)])
    assert math.isinf(f[1, 1]) and f[2, 2] == pytest.approx(4.0)  # round the wall, no cutting


def test_cast_rays_to_the_nearest_wall():
    free = np.zeros((5, 7), bool)
    free[1:4, 1:6] = True  # interior x in [1, 6], y in [1, 4]
    grid = GridMap(free)
    angles = np.array([0.0, math.pi / 2, math.pi, -math.pi / 2])
    d = cast_rays(grid, np.array([[2.0, 2.0]]), angles, max_range=10.0, step=0.01)
    assert d[0] == pytest.approx([4.0, 2.0, 1.0, 1.0], abs=0.02)
    far = cast_rays(grid, np.array([[2.0, 2.0]]), angles, max_range=0.5)
    assert np.all(far == 0.5)
