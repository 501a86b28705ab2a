"""The paper's Figures 1 and 10: one panel per task with human (red) and agent (blue) paths.

Each panel draws the task's test-time layout (:func:`snap_behav.plots.base.draw_layout`), every
trial's path with an alpha that falls with the number of paths, the A* path dashed, the start and
goal, the blocked door crossed out and the opened door highlighted. Synthetic human data is
labelled in the legend and in the figure.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from matplotlib.axes import Axes
from matplotlib.collections import LineCollection
from matplotlib.figure import Figure
from matplotlib.patches import Circle

from snap_behav.catalog import Venue
from snap_behav.io.trials import index_trials
from snap_behav.layouts.tasks import Task
from snap_behav.plots.base import (
    AGENT_COLOUR,
    CLOSED_DOOR,
    HUMAN_COLOUR,
    OPEN_DOOR,
    SYNTHETIC_NOTE,
    draw_layout,
    mark_point,
)

SOURCE_COLOURS = {"human": HUMAN_COLOUR, "agent": AGENT_COLOUR}
OTHER_COLOURS = ("#2ca02c", "#9467bd", "#8c564b", "#e377c2")


def path_alpha(n_paths: int, *, k: float = 2.0, lo: float = 0.06, hi: float = 0.9) -> float:
    """Line alpha for ``n_paths`` overlaid paths: ``k / sqrt(n)`` clipped to ``[lo, hi]``."""
    return float(np.clip(k / np.sqrt(max(n_paths, 1)), lo, hi))


def source_colour(source: str, order: Sequence[str] = ()) -> str:
    """Red for humans, blue for agents, other named baselines from a fixed cycle."""
    if source in SOURCE_COLOURS:
        return SOURCE_COLOURS[source]
    others = [s for s in order if s not in SOURCE_COLOURS]
    i = others.index(source) if source in others else 0
    return OTHER_COLOURS[i % len(OTHER_COLOURS)]


def marker_key() -> tuple[list, list[str]]:
    """Legend proxies for what :func:`plot_trajectories` draws besides the paths."""
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    handles = [
        Line2D([], [], marker="^", ls="", color="#ff7f0e", markeredgecolor="black", ms=8),
        Line2D([], [], marker="*", ls="", color="#9467bd", markeredgecolor="black", ms=11),
        Patch(facecolor=OPEN_DOOR, alpha=0.55, edgecolor=OPEN_DOOR),
        Patch(facecolor=CLOSED_DOOR, alpha=0.9, edgecolor=CLOSED_DOOR),
        Line2D([], [], marker="x", ls="", color="black", ms=8, markeredgewidth=2.2),
        Patch(facecolor="none", edgecolor=OPEN_DOOR, lw=2.5),
    ]
    labels = ["start", "goal", "door open", "door closed", "closed for this task (detour)",
              "opened for this task (shortcut)"]
    return handles, labels


def mark_doors(ax: Axes, venue: Venue, task: Task) -> Axes:
    """Cross out the task's blocked doors and outline its opened doors."""
    for name in task.doors_closed:
        x0, y0, x1, y1 = venue.layout.door(name).geometry.bounds
        ax.plot([x0, x1], [y0, y1], color="black", lw=2.2, zorder=5, solid_capstyle="butt")
        ax.plot([x0, x1], [y1, y0], color="black", lw=2.2, zorder=5, solid_capstyle="butt")
    for name in task.doors_opened:
        g = venue.layout.door(name).geometry
        xs, ys = g.exterior.xy
        ax.plot(xs, ys, color=OPEN_DOOR, lw=3.0, zorder=5)
        ax.annotate("opened", g.exterior.coords[0], xytext=(3, -10), textcoords="offset points",
                    fontsize=6, color=OPEN_DOOR, zorder=6, fontweight="bold")
    return ax


def _segments(samples: pd.DataFrame) -> list[np.ndarray]:
    idx = index_trials(samples)
    xy = np.column_stack([idx.take(samples["x"].to_numpy(float)),
                          idx.take(samples["y"].to_numpy(float))])
    return np.split(xy, idx.starts[1:-1])


def save_task_trajectories(venue: Venue, task: Task, samples: pd.DataFrame, out) -> object:
    """One task's trajectories (:func:`plot_trajectories`) on its test-time plan, its changed
    doors marked, saved to ``out`` (png / svg / pdf; ``snap-behav layouts show
    --trajectories``)."""
    from snap_behav.plots.base import save_figure

    w, h = venue.layout.size
    fig, ax = plt.subplots(figsize=(7, max(3.0, 7 * h / max(w, 1e-9))))
    plot_trajectories(venue, task, samples, ax)
    ax.set_title(f"{venue.name} {task.id}: {task.kind}")
    try:
        return save_figure(fig, out)
    finally:
        plt.close(fig)


def plot_trajectories(venue: Venue, task: Task, samples: pd.DataFrame, ax: Axes | None = None, *,
                      reference: np.ndarray | None = None, legend: bool = True) -> Axes:
    """One task's panel of Figure 1/10.

    Parameters
    ----------
    venue, task
        The venue and the task (its test-time layout is drawn).
    samples
        Trajectory samples of this layout and task (any sources).
    reference
        The A* path to draw dashed (from the task's start).
    """
    layout = task.test_layout(venue.layout)
    ax = draw_layout(layout, ax, labels=False)
    mark_doors(ax, venue, task)
    sources = sorted(samples["source"].unique()) if len(samples) else []
    # humans under agents, as in the paper's figures
    for src in sorted(sources, key=lambda s: (s != "human", s)):
        sub = samples[samples["source"] == src]
        paths = _segments(sub)
        syn = bool(sub["synthetic"].any()) if "synthetic" in sub else False
        label = f"{src} ({len(paths)})" + (" SYNTHETIC" if syn and src == "human" else "")
        lc = LineCollection(paths, colors=source_colour(src, sources), linewidths=1.0,
                            alpha=path_alpha(len(paths)), zorder=3, label=label)
        ax.add_collection(lc)
    if reference is not None:
        ref = np.asarray(reference)
        ax.plot(ref[:, 0], ref[:, 1], color="black", ls="--", lw=1.4, zorder=4, label="A* path")
    mark_point(ax, task.start, "start")
    mark_point(ax, task.goal, "goal")
    # the goal radius: a trip ends where it first enters this circle (analysis.metrics)
    ax.add_patch(Circle(task.goal, task.goal_radius, fill=False, ls=":", lw=0.9,
                        ec="black", zorder=5))
    ax.set_title(f"{task.id}: {task.kind}", fontsize=9)
    if legend:
        leg = ax.legend(loc="lower right", fontsize=6, framealpha=0.9)
        for h in leg.legend_handles:
            if h is not None and hasattr(h, "set_alpha"):
                h.set_alpha(1.0)
    return ax


def trajectory_figure(samples: pd.DataFrame, venue: Venue, *, tasks: Sequence[str] | None = None,
                      references: Mapping[tuple[str, str], np.ndarray] | None = None,
                      ncols: int | None = None) -> Figure:
    """Figure 1/10 of the paper for one layout: a panel per task."""
    sel = samples[samples["layout"] == venue.name]
    present = set(sel["task"].unique())
    chosen = [t for t in venue.select(list(tasks) if tasks else None) if t.id in present] or \
        list(venue.select(list(tasks) if tasks else None))
    n = len(chosen)
    ncols = ncols or (n if n <= 3 else 3)  # 2 x 3 for the five tasks: panels big enough to read
    nrows = int(np.ceil(n / ncols))
    w, h = venue.layout.size
    pw = 3.4
    header = 1.05  # inches above the panels for the title lines and the two legends
    size = (pw * ncols, (pw * h / max(w, 1e-9) + 0.75) * nrows + header)
    fig, axes = plt.subplots(nrows, ncols, figsize=size, squeeze=False)
    for k, task in enumerate(chosen):
        ax = axes[k // ncols][k % ncols]
        ref = (references or {}).get((venue.name, task.id))
        plot_trajectories(venue, task, sel[sel["task"] == task.id], ax, reference=ref,
                          legend=False)
        if k % ncols:
            ax.set_ylabel("")
    for k in range(n, nrows * ncols):
        axes[k // ncols][k % ncols].set_axis_off()
    title = f"{venue.name}: trajectories per task (humans red, agents blue, A* dashed)"
    humans = sel[sel["source"] == "human"]
    if "synthetic" in humans and humans["synthetic"].any():
        title += "\n" + SYNTHETIC_NOTE
    handles, labels = {}, {}
    for ax in axes.flat:
        for hd, lb in zip(*ax.get_legend_handles_labels(), strict=True):
            key = lb.split(" (")[0]
            handles.setdefault(key, hd)
            labels.setdefault(key, lb)
    top = 1.0 - header / size[1]
    fig.tight_layout(rect=(0, 0, 1, top), h_pad=1.2)
    # legend and title just above the first row's titles (equal-aspect panels end below the
    # layout's rect; the figure is saved with a tight bounding box, so what is left above goes)
    fig.canvas.draw()
    inv = fig.transFigure.inverted()
    row_top = max(inv.transform(ax.get_tightbbox().p1)[1] for ax in axes[0] if ax.axison)
    y = row_top + 0.05 / size[1]
    key_handles, key_labels = marker_key()
    key = fig.legend(key_handles, key_labels, loc="lower center", bbox_to_anchor=(0.5, y),
                     ncol=len(key_handles), fontsize=7, frameon=False)
    y += 0.25 / size[1]
    if handles:
        leg = fig.legend(list(handles.values()), list(labels.values()), loc="lower center",
                         bbox_to_anchor=(0.5, y), ncol=len(handles), fontsize=8, frameon=False)
        for hd in leg.legend_handles:
            if hd is not None and hasattr(hd, "set_alpha"):
                hd.set_alpha(1.0)
        y += 0.3 / size[1]
    fig.add_artist(key)
    fig.suptitle(title, fontsize=10, color="black", y=y, va="bottom")
    return fig
