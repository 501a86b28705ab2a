"""Heat map of where paths first leave the A* corridor (``leave_x``, ``leave_y`` of the metrics)."""

from __future__ import annotations

from collections.abc import Sequence

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from matplotlib.axes import Axes
from matplotlib.colors import ListedColormap
from matplotlib.ticker import MaxNLocator

from snap_behav.catalog import Venue
from snap_behav.layouts.tasks import Task
from snap_behav.plots.base import draw_layout, mark_point, synthetic_footer
from snap_behav.plots.trajectories import mark_doors


def plot_departures(trials: pd.DataFrame, venue: Venue, task: Task, ax: Axes | None = None, *,
                    source: str = "human", cell: float = 1.0, reference: np.ndarray | None = None
                    ) -> Axes:
    """Counts of first departures from the A* corridor per ``cell`` x ``cell`` m bin, drawn over
    the task's test-time layout (empty bins transparent)."""
    layout = task.test_layout(venue.layout)
    ax = draw_layout(layout, ax, labels=False)
    mark_doors(ax, venue, task)
    sel = trials[(trials.layout == venue.name) & (trials.task == task.id)
                 & (trials.source == source)]
    pts = sel[["leave_x", "leave_y"]].dropna().to_numpy(float)
    ex = layout.metadata.get("extent") or layout.bounds
    xb = np.arange(np.floor(ex[0]), np.ceil(ex[2]) + cell, cell)
    yb = np.arange(np.floor(ex[1]), np.ceil(ex[3]) + cell, cell)
    h, _, _ = np.histogram2d(pts[:, 0], pts[:, 1], bins=[xb, yb]) if len(pts) else (
        np.zeros((len(xb) - 1, len(yb) - 1)), None, None)
    masked = np.ma.masked_equal(h.T, 0)
    # the light end of the map is cut off: one departure must stand out on the white floor
    cmap = ListedColormap(plt.get_cmap("YlOrRd")(np.linspace(0.35, 1.0, 256)))
    mesh = ax.pcolormesh(xb, yb, masked, cmap=cmap, zorder=2, alpha=0.9,
                         vmin=0.5, vmax=max(1.5, h.max() + 0.5))
    cb = plt.colorbar(mesh, ax=ax, fraction=0.046, pad=0.02)
    cb.locator = MaxNLocator(integer=True)
    cb.update_ticks()
    cb.set_label("first departures", fontsize=7)
    cb.ax.tick_params(labelsize=6)
    if reference is not None:
        ax.plot(reference[:, 0], reference[:, 1], color="black", ls="--", lw=1.2, zorder=4)
    mark_point(ax, task.start, "start")
    mark_point(ax, task.goal, "goal")
    n_left = len(pts)
    ax.set_title(f"{task.id}: {source} leave A* ({n_left}/{len(sel)} trials)", fontsize=8)
    return ax


def departure_figure(trials: pd.DataFrame, venue: Venue, *, source: str = "human",
                     tasks: Sequence[str] | None = None, references=None):
    """One :func:`plot_departures` panel per task of ``venue``."""
    present = set(trials.loc[trials.layout == venue.name, "task"])
    chosen = [t for t in venue.select(list(tasks) if tasks else None) if t.id in present]
    chosen = chosen or list(venue.tasks)
    n = len(chosen)
    ncols = min(n, 5)
    nrows = int(np.ceil(n / ncols))
    w, h = venue.layout.size
    fig, axes = plt.subplots(nrows, ncols, figsize=(3.8 * ncols, 3.4 * h / max(w, 1e-9) * nrows
                                                   + 0.9), squeeze=False)
    for k, task in enumerate(chosen):
        ref = (references or {}).get((venue.name, task.id))
        plot_departures(trials, venue, task, axes[k // ncols][k % ncols], source=source,
                        reference=ref)
    for k in range(n, nrows * ncols):
        axes[k // ncols][k % ncols].set_axis_off()
    fig.suptitle(f"{venue.name}: where {source} paths first leave the A* corridor", fontsize=10)
    sub = trials[(trials.layout == venue.name) & (trials.source == source)]
    bottom = 0.0
    if "synthetic" in sub and sub["synthetic"].any():
        bottom = synthetic_footer(fig)
    fig.tight_layout(rect=(0, bottom, 1, 1 - 0.3 / fig.get_figheight()))
    return fig
