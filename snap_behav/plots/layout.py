"""Layout figures: the plan with its doors, starts, goal and a task's A* path."""

from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt
from matplotlib.axes import Axes

from snap_behav.catalog import Venue
from snap_behav.layouts.tasks import Task
from snap_behav.plots.base import CLOSED_DOOR, draw_geometry, draw_layout, mark_point, save_figure
from snap_behav.rasters import raster
from snap_behav.spatial.paths import shortest_path


def point_kinds(venue: Venue) -> dict[str, str]:
    """``name -> "start" | "goal"`` of the layout's named points: a point that is some task's
    goal is a goal, one that is some task's start a start; a point no task uses is a goal when
    its name starts with ``goal`` (or is ``G``), else a start."""
    goals = {tuple(t.goal) for t in venue.tasks}
    starts = {tuple(t.start) for t in venue.tasks}
    out = {}
    for name, xy in venue.layout.points.items():
        key = tuple(xy)
        out[name] = ("goal" if key in goals else "start" if key in starts else
                     "goal" if name.lower().startswith("goal") or name == "G" else "start")
    return out


def _mark_grid_closed(ax: Axes, layout) -> list[str]:
    """Hatch the open doors the 1 m grid closes (drawn open, yet impassable to the agents)."""
    from snap_behav.layouts.taskcheck import grid_closed_doors

    shut = grid_closed_doors(layout, raster(layout))
    for i, d in enumerate(shut):
        draw_geometry(ax, d.geometry, facecolor="none", edgecolor=CLOSED_DOOR, hatch="xxxx",
                      lw=1.2, zorder=2, label="open, but closed by the 1 m grid" if i == 0
                      else None)
    return [d.name for d in shut]


def plot_task(venue: Venue, task: Task | None = None, ax: Axes | None = None) -> Axes:
    """Draw the venue (test-time layout of ``task`` if given) with starts, goal and A* path.

    Starts are triangles, goals stars (:func:`point_kinds`); open doors that the 1 m grid closes
    are hatched red (:func:`snap_behav.layouts.taskcheck.grid_closed_doors`).
    """
    layout = task.test_layout(venue.layout) if task else venue.layout
    ax = draw_layout(layout, ax, door_labels=True)
    shut = _mark_grid_closed(ax, layout)
    if task is None:
        kinds = point_kinds(venue)
        for kind in ("start", "goal"):
            names = [n for n in layout.points if kinds[n] == kind]
            for i, name in enumerate(names):
                mark_point(ax, layout.points[name], kind, name,
                           legend=kind if i == 0 else None)
        if layout.points or shut:
            ax.legend(loc="upper right", fontsize=7)
        ax.set_title(f"{layout.name}" + (" [stand-in plan]" if layout.approximation else ""))
        return ax
    res = shortest_path(raster(layout), task.start, task.goal)
    if res is not None:
        pts, length = res
        ax.plot(pts[:, 0], pts[:, 1], "k--", lw=1.5, zorder=4, label=f"A* path ({length:.1f} m)")
    else:
        ax.plot([], [], " ", label="no A* path: the goal is unreachable")
    mark_point(ax, task.start, "start", "start")
    mark_point(ax, task.goal, "goal", "goal")
    ax.legend(loc="upper right", fontsize=7)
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
