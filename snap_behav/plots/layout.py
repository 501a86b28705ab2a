"""Layout figures: the plan with its doors, starts, goal and a task's A* path."""

from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt
from matplotlib.axes import Axes

from snap_behav.catalog import Venue
from snap_behav.layouts.tasks import Task
from snap_behav.plots.base import draw_layout, mark_point, save_figure
from snap_behav.spatial.grid import rasterize
from snap_behav.spatial.paths import shortest_path


def plot_task(venue: Venue, task: Task | None = None, ax: Axes | None = None) -> Axes:
    """Draw the venue (test-time layout of ``task`` if given) with starts, goal and A* path."""
    layout = task.test_layout(venue.layout) if task else venue.layout
    ax = draw_layout(layout, ax, door_labels=True)
    if task is None:
        for name, xy in layout.points.items():
            mark_point(ax, xy, "goal" if name.startswith("goal") else "start", name)
        ax.set_title(f"{layout.name}" + (" [stand-in plan]" if layout.approximation else ""))
        return ax
    res = shortest_path(rasterize(layout), task.start, task.goal)
    if res is not None:
        pts, length = res
        ax.plot(pts[:, 0], pts[:, 1], "k--", lw=1.5, zorder=4, label=f"A* path ({length:.1f} m)")
        ax.legend(loc="upper right", fontsize=7)
    mark_point(ax, task.start, "start", "start")
    mark_point(ax, task.goal, "goal", "goal")
    tag = " [stand-in plan]" if layout.approximation else ""
    ax.set_title(f"{layout.name}{tag} {task.id}: {task.description}", fontsize=9)
    return ax


def save_layout_figure(venue: Venue, task: Task | None, out: str | Path) -> Path:
    """Draw :func:`plot_task` into ``out`` (png/svg/pdf)."""
    w, h = venue.layout.size
    fig, ax = plt.subplots(figsize=(7, max(3.0, 7 * h / max(w, 1e-9))))
    plot_task(venue, task, ax)
    try:
        return save_figure(fig, out)
    finally:
        plt.close(fig)
