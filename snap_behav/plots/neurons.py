"""Firing maps of the agent's spatial neurons: grid-cell modules (Figure 3) and BVCs.

Also the grid-code direction readout curve (angular error of a linear readout vs. distance).
"""

from __future__ import annotations

import math

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from snap_behav.cognition.bvc import BoundaryVectorCells
from snap_behav.cognition.gridcells import GridCells
from snap_behav.layouts.model import Layout
from snap_behav.plots.base import draw_layout
from snap_behav.spatial.grid import GridMap

__all__ = ["plot_grid_modules", "plot_bvc_maps", "plot_direction_readout"]


def plot_grid_modules(gc: GridCells | None = None, size: float = 102.0,
                      resolution: float = 0.5, cell_in_module: int = 0) -> Figure:
    """Figure 3: one cell of each module over a ``size`` x ``size`` m box (paper: 102 m).

    Returns the Figure (one panel per module, titled with its scale).
    """
    gc = gc or GridCells()
    n = gc.n_modules
    fig, axes = plt.subplots(1, n, figsize=(3.2 * n, 3.4))
    per = gc.n_cells // n
    for m, ax in enumerate(np.atleast_1d(axes)):
        cell = m * per + cell_in_module
        img = gc.firing_map(cell, (0.0, 0.0, size, size), resolution)
        ax.imshow(img, origin="lower", extent=(0, size, 0, size), cmap="jet")
        ax.set_title(f"S = {gc.config.scales[m]:g} m")
        ax.set_xlabel("x (m)")
        if m == 0:
            ax.set_ylabel("y (m)")
    fig.suptitle(f"Grid-cell modules (Eq. 6), orientation {gc.config.orientation:.2f} rad")
    fig.tight_layout()
    return fig


def plot_bvc_maps(layout: Layout, grid: GridMap, cells: list[int] | None = None,
                  bvc: BoundaryVectorCells | None = None, spacing: float = 0.25) -> Figure:
    """Firing maps of a few BVCs over a layout (one panel per cell).

    Parameters
    ----------
    layout, grid
        The layout (drawn underneath) and the grid its rays are cast on.
    cells
        Cell indices (default: four cells, preferring 1 m and 3 m to the east and north).
    """
    from snap_behav.cognition.bvc import BVCField

    bvc = bvc or BoundaryVectorCells()
    field = BVCField(bvc, grid, spacing)
    nd = bvc.config.n_directions
    dists = list(bvc.config.distances)
    if cells is None:
        cells = [dists.index(1.0) * nd + 0, dists.index(1.0) * nd + nd // 4,
                 dists.index(3.0) * nd + 0, dists.index(3.0) * nd + nd // 4]
    fig, axes = plt.subplots(1, len(cells), figsize=(3.6 * len(cells), 3.6))
    ex = (field.origin[0], field.origin[0] + field.nx * spacing,  # left, right, bottom, top
          field.origin[1], field.origin[1] + field.ny * spacing)
    xs = field.origin[0] + (np.arange(field.nx) + 0.5) * spacing
    ys = field.origin[1] + (np.arange(field.ny) + 0.5) * spacing
    gx, gy = np.meshgrid(xs, ys)
    free = grid.is_free_xy(np.stack([gx, gy], -1))
    for ax, cell in zip(np.atleast_1d(axes), cells, strict=True):
        draw_layout(layout, ax, labels=False)
        img = field.table[:, cell].reshape(field.ny, field.nx)
        img = np.ma.masked_where(~free, img)
        ax.imshow(img, origin="lower", extent=ex, cmap="jet", zorder=2, vmin=0)
        ax.set_title(f"BVC {cell}: {bvc.pref_distance[cell]:g} m, "
                     f"{math.degrees(bvc.pref_direction[cell]):.0f} deg", fontsize=9)
    fig.tight_layout()
    return fig


def plot_direction_readout(distances: np.ndarray, errors: dict[str, np.ndarray],
                           ax: Axes | None = None) -> Axes:
    """Angular error (deg) of a direction readout vs. distance, one line per code."""
    if ax is None:
        _, ax = plt.subplots(figsize=(5.5, 3.8))
    for name, err in errors.items():
        ax.plot(distances, np.degrees(err), marker="o", label=name)
    ax.axhline(90, color="grey", ls=":", label="chance (90 deg)")
    ax.set_xlabel("distance to target (m)")
    ax.set_ylabel("mean angular error (deg)")
    ax.set_title("Direction read out of the grid code GC(agent) - GC(target)")
    ax.legend(fontsize=7)
    return ax
