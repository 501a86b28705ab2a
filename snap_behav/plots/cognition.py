"""Cognitive-map figures: SR-entropy maps with subgoals (paper Figure 4 left) and optimal
SR-entropy and ARR maps (Figure 4 right), the subgoal graph.

The functions take plain arrays (per-state values, subgoal coordinates), so this module does not
depend on :mod:`snap_behav.cognition`; the CLI and the report compute the values.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes

from snap_behav.layouts.model import Layout
from snap_behav.plots.base import draw_layout, mark_point, save_figure
from snap_behav.spatial.grid import GridMap

__all__ = [
    "ENTROPY_MARKER",
    "OPTIONS_MARKER",
    "plot_state_map",
    "plot_subgoal_graph",
    "plot_subgoals",
    "save_subgoal_figure",
]

#: SR-entropy subgoals: white stars; SR-options subgoals: black crosses.
ENTROPY_MARKER = dict(marker="*", s=170, c="white", edgecolors="black", linewidths=0.8)
OPTIONS_MARKER = dict(marker="X", s=70, c="black", edgecolors="white", linewidths=0.6)


def _state_image(grid: GridMap, values: np.ndarray) -> np.ndarray:
    img = np.full(grid.shape, np.nan)
    img[grid.free] = np.asarray(values, dtype=float)
    return img


def plot_state_map(grid: GridMap, values: np.ndarray, ax: Axes | None = None, *,
                   layout: Layout | None = None, cmap: str = "viridis",
                   label: str = "", title: str = "") -> Axes:
    """Per-state values (``(n_free,)``, state order of ``grid``) as a heat map over the plan.

    Walls are drawn from ``layout`` when given (else left blank). A colour bar carries ``label``.
    """
    if ax is None:
        _, ax = plt.subplots(figsize=(6, 6 * grid.shape[0] / max(grid.shape[1], 1)))
    if layout is not None:
        draw_layout(layout, ax, labels=False)
    x0, y0 = grid.origin
    extent = (x0, x0 + grid.shape[1] * grid.cell_size, y0, y0 + grid.shape[0] * grid.cell_size)
    im = ax.imshow(_state_image(grid, values), origin="lower", extent=extent, cmap=cmap,
                   interpolation="nearest", zorder=2)
    ax.figure.colorbar(im, ax=ax, shrink=0.8, label=label)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    if title:
        ax.set_title(title, fontsize=9)
    return ax


def plot_subgoals(ax: Axes, xy: np.ndarray, method: str, label: str | None = None) -> Axes:
    """Mark subgoals: ``method`` ``"sr-entropy"`` (stars) or ``"sr-options"`` (crosses)."""
    xy = np.atleast_2d(np.asarray(xy, dtype=float))
    style = ENTROPY_MARKER if method == "sr-entropy" else OPTIONS_MARKER
    ax.scatter(xy[:, 0], xy[:, 1], zorder=6, label=label or method, **style)
    return ax


def plot_subgoal_graph(ax: Axes, xy: np.ndarray, edges: Sequence[tuple[int, int, float]],
                       colour: str = "#ff7f0e") -> Axes:
    """Draw the subgoal graph's edges ``(i, j, weight)`` between subgoal points ``xy``."""
    xy = np.asarray(xy, dtype=float)
    for i, j, _ in edges:
        ax.plot(*xy[[i, j]].T, color=colour, lw=1.0, alpha=0.8, zorder=5)
    return ax


def save_subgoal_figure(out: str | Path, grid: GridMap, entropy: np.ndarray, *,
                        layout: Layout | None = None,
                        entropy_xy: np.ndarray | None = None,
                        options_xy: np.ndarray | None = None,
                        arr_values: np.ndarray | None = None,
                        arr_target: Sequence[float] | None = None,
                        edges: Sequence[tuple[int, int, float]] | None = None,
                        title: str = "") -> Path:
    """Figure 4 of the paper for one layout, written atomically to ``out``.

    Left: the SR-entropy map with SR-entropy subgoals (stars) and SR-options subgoals (crosses)
    and, if ``edges`` is given, the SR-entropy subgoal graph. Right (when ``arr_values`` is
    given): the optimal ARR ``D[target, s]`` of every state.
    """
    panels = 2 if arr_values is not None else 1
    aspect = grid.shape[0] / max(grid.shape[1], 1)
    fig, axes = plt.subplots(1, panels, figsize=(6.2 * panels, max(3.5, 5.5 * aspect)),
                             squeeze=False)
    ax = plot_state_map(grid, entropy, axes[0, 0], layout=layout, cmap="magma",
                        label="SR entropy (nats)", title="SR entropy and subgoals")
    if edges is not None and entropy_xy is not None:
        plot_subgoal_graph(ax, entropy_xy, edges)
    if options_xy is not None:
        plot_subgoals(ax, options_xy, "sr-options")
    if entropy_xy is not None:
        plot_subgoals(ax, entropy_xy, "sr-entropy")
    if options_xy is not None or entropy_xy is not None:
        ax.legend(loc="upper right", fontsize=7, framealpha=0.8)
    if arr_values is not None:
        ax2 = plot_state_map(grid, arr_values, axes[0, 1], layout=layout, cmap="viridis",
                             label="ARR D[target, s]", title="optimal ARR from the target")
        if arr_target is not None:
            mark_point(ax2, arr_target, "goal", "target")
    if title:
        fig.suptitle(title, fontsize=10)
    try:
        return save_figure(fig, out)
    finally:
        plt.close(fig)
