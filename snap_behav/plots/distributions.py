"""Distributions of a per-trial metric per task and source: box plots with the trials as points."""

from __future__ import annotations

from collections.abc import Callable, Sequence

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from matplotlib.axes import Axes

from snap_behav import paper
from snap_behav.plots.base import synthetic_footer
from snap_behav.plots.trajectories import source_colour

LABELS = {"path_length_m": "path length (m)", "overlap_pct": "A* overlap (%)",
          "excess_ratio": "excess ratio (path / A*)"}


def _task_order(tasks) -> list[str]:
    return sorted(set(tasks), key=lambda t: (0, paper.TASKS.index(t)) if t in paper.TASKS
                  else (1, t))


def plot_distribution(trials: pd.DataFrame, metric: str, ax: Axes | None = None, *,
                      layout: str | None = None, seed: int = 0,
                      paper_value: Callable[[str, str, str], float | None] | None = None) -> Axes:
    """Box plot per task x source of ``metric``, every trial drawn as a jittered point.

    Parameters
    ----------
    trials
        Per-trial metrics.
    layout
        Draw this layout only (default: the first in the table).
    seed
        Seed of the jitter (same seed, same figure).
    paper_value
        ``(layout, task, source) -> value`` drawn as a black diamond (the paper's mean).
    """
    if ax is None:
        _, ax = plt.subplots(figsize=(7, 3.5))
    layout = layout or sorted(trials["layout"].unique())[0]
    df = trials[trials["layout"] == layout]
    tasks = _task_order(df["task"])
    sources = sorted(df["source"].unique(), key=lambda s: (s != "agent", s))
    rng = np.random.default_rng(seed)
    width = 0.8 / max(len(sources), 1)
    for si, src in enumerate(sources):
        colour = source_colour(src, sources)
        pos, data = [], []
        for ti, task in enumerate(tasks):
            v = df.loc[(df.task == task) & (df.source == src), metric].dropna().to_numpy(float)
            if not len(v):
                continue
            p = ti + (si - (len(sources) - 1) / 2) * width
            pos.append(p)
            data.append(v)
            ax.scatter(p + rng.uniform(-width / 4, width / 4, len(v)), v, s=6, color=colour,
                       alpha=0.5, zorder=3, linewidths=0)
            pv = paper_value(layout, task, src) if paper_value else None
            if pv is not None:
                ax.scatter([p], [pv], marker="D", s=28, color="black", zorder=5,
                           label="paper mean" if (si, ti) == (0, 0) else None)
        if data:
            bp = ax.boxplot(data, positions=pos, widths=width * 0.8, patch_artist=True,
                            showfliers=False, manage_ticks=False, zorder=2)
            for b in bp["boxes"]:
                b.set(facecolor=colour, alpha=0.25, edgecolor=colour)
            for part in ("whiskers", "caps", "medians"):
                for line in bp[part]:
                    line.set(color=colour)
            syn = df.loc[df.source == src, "synthetic"].any()
            ax.plot([], [], color=colour, lw=6, alpha=0.5,
                    label=src + (" (SYNTHETIC)" if syn and src == "human" else ""))
    ax.set_xticks(range(len(tasks)))
    ax.set_xticklabels(tasks)
    ax.set_xlabel("task")
    ax.set_ylabel(LABELS.get(metric, metric))
    ax.set_title(f"{layout}: {LABELS.get(metric, metric)}", fontsize=9)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), frameon=False)
    ax.grid(axis="y", alpha=0.3)
    return ax


def distribution_figure(trials: pd.DataFrame, metrics: Sequence[str] = ("path_length_m",
                                                                          "overlap_pct"),
                        *, layout: str | None = None, seed: int = 0, stand_in: bool = False):
    """Side-by-side distributions of ``metrics`` for one layout, paper means marked.

    ``stand_in``: the layout is an approximation of the paper's plan (``Layout.approximation``);
    the figure then says that the paper's means were measured on the real building.
    """
    fig, axes = plt.subplots(1, len(metrics), figsize=(6 * len(metrics), 3.8), squeeze=False)
    lookups = {"path_length_m": lambda lay, t, s: (paper.table2_value(lay, t, s) or (None,))[0],
               "overlap_pct": paper.table3_value}
    for ax, metric in zip(axes[0], metrics, strict=True):
        plot_distribution(trials, metric, ax, layout=layout, seed=seed,
                          paper_value=lookups.get(metric))
    lay = layout or sorted(trials["layout"].unique())[0]
    sub = trials[(trials["layout"] == lay) & (trials["source"] == "human")]
    bottom = synthetic_footer(fig) if sub["synthetic"].any() else 0.0
    top = 1.0
    if stand_in:
        fig.suptitle(f"{lay} is a STAND-IN floorplan, not the paper's: the paper's means (black "
                     "diamonds) were measured in the real building", fontsize=9, color="#444444")
        top = 1 - 0.3 / fig.get_figheight()
    fig.tight_layout(rect=(0, bottom, 1, top))
    return fig
