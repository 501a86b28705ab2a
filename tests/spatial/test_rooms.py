"""The synthetic rooms-and-doors plan: exact cell counts, the grid and the layout agree."""

import numpy as np

from snap_behav.spatial.grid import rasterize
from snap_behav.spatial.rooms import rooms_free, rooms_grid, rooms_layout, rooms_side


def test_cells_are_rooms_plus_doors():
    side, room, door = 3, 4, 2
    free = rooms_free(side, room, door)
    assert free.shape == (3 * 5 + 1, 3 * 5 + 1)
    doors = 2 * side * (side - 1)  # between horizontal and vertical neighbours
    assert free.sum() == side * side * room * room + doors * door
    assert not free[0].any() and not free[:, 0].any()  # an outer wall


def test_side_gives_about_the_asked_cells():
    assert rooms_side(10_000) == 8 and rooms_side(1) == 1
    assert abs(rooms_grid(rooms_side(40_000)).n_free - 40_000) / 40_000 < 0.1


def test_layout_rasterises_to_the_grid():
    lay = rooms_layout(2, room=4)
    assert np.array_equal(rasterize(lay, 1.0).free, rooms_grid(2, room=4).free)
