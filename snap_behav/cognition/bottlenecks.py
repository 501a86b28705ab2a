"""Bottleneck cells, to test the claim that SR-entropy subgoals sit at bottlenecks (3.4).

Definition (objective, no tuning): a free cell is a **bottleneck cell** when

1. its centre lies in an *open* door's footprint (the layout's doorways), or
2. the passage through it is at most ``max_width`` cells wide: the run of free cells through it
   along x or along y (wall to wall) has length ``<= max_width``. With ``max_width = 1`` (the
   default) these are one-cell gaps and corridors (two opposite free 4-neighbours, or dead ends);
   ``max_width = 2`` also counts two-cell doorways and corridors.

The distance of a subgoal to the nearest bottleneck cell is geodesic (8-connected, metres) over
the free grid (:func:`snap_behav.spatial.paths.distance_field`).
"""

from __future__ import annotations

import numpy as np
import shapely

from snap_behav.layouts.model import Layout
from snap_behav.spatial.grid import GridMap
from snap_behav.spatial.paths import distance_field

__all__ = ["bottleneck_cells", "bottleneck_distance"]


def _run_lengths(free: np.ndarray) -> np.ndarray:
    """Length of the horizontal run of free cells through each cell (0 on walls)."""
    out = np.zeros(free.shape, dtype=np.int64)
    for r in range(free.shape[0]):
        row = free[r]
        edges = np.flatnonzero(np.diff(np.r_[0, row.astype(np.int8), 0]))
        for a, b in zip(edges[::2], edges[1::2], strict=True):
            out[r, a:b] = b - a
    return out


def bottleneck_cells(grid: GridMap, layout: Layout | None = None, max_width: int = 1
                     ) -> np.ndarray:
    """``(m, 2)`` (row, col) of the bottleneck cells (open doors and narrow passages, see above).

    Parameters
    ----------
    grid
        Occupancy grid.
    layout
        The layout whose open doors count as bottlenecks (optional).
    max_width
        Widest passage (cells) that counts as a bottleneck.
    """
    free = grid.free
    width = np.minimum(_run_lengths(free), _run_lengths(free.T).T)
    gap = free & (width <= max_width)
    if layout is not None:
        centres = grid.cell_to_world(np.argwhere(np.ones(free.shape, dtype=bool)))
        cx = centres[:, 0].reshape(free.shape)
        cy = centres[:, 1].reshape(free.shape)
        for door in layout.doors:
            if door.is_open:
                gap |= free & shapely.contains_xy(door.geometry, cx, cy)
    return np.argwhere(gap)


def bottleneck_distance(grid: GridMap, xy: np.ndarray, cells: np.ndarray) -> np.ndarray:
    """Geodesic distance (m) from each point of ``xy`` (``(k, 2)``) to the nearest of ``cells``.

    ``inf`` when there are no bottleneck cells or none is reachable.
    """
    xy = np.atleast_2d(np.asarray(xy, dtype=float))
    if len(cells) == 0:
        return np.full(len(xy), np.inf)
    field = distance_field(grid, grid.cell_to_world(np.asarray(cells)))
    rc = grid.world_to_cell(xy)
    return field[rc[:, 0], rc[:, 1]]
