"""Shared drawing primitives: the layout under every figure, and deterministic saving."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.axes import Axes  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402
from matplotlib.patches import PathPatch  # noqa: E402
from matplotlib.path import Path as MplPath  # noqa: E402
from shapely.geometry.base import BaseGeometry  # noqa: E402

from snap_behav.io.safe import atomic_path  # noqa: E402
from snap_behav.layouts.model import Layout  # noqa: E402

WALL_COLOUR = "#3a3a3a"
FLOOR_COLOUR = "#ffffff"
OPEN_DOOR = "#2ca02c"
CLOSED_DOOR = "#d62728"
HUMAN_COLOUR = "#d62728"   # paper Figure 1: humans red
AGENT_COLOUR = "#1f77b4"   # agents blue
SYNTHETIC_NOTE = "SYNTHETIC human data (labelled stand-in, not real participants)"


def synthetic_footer(fig: Figure) -> float:
    """Write :data:`SYNTHETIC_NOTE` along the bottom of ``fig``.

    Returns
    -------
    float
        The figure fraction it takes (0.32 in at any figure height): pass it as the bottom of
        ``tight_layout``'s ``rect`` so no axis label runs into the note.
    """
    fig.text(0.5, 0.04 / fig.get_figheight(), SYNTHETIC_NOTE, ha="center", va="bottom",
             fontsize=9, color="#d62728", fontweight="bold")
    return 0.32 / fig.get_figheight()


def _polygon_path(geom: BaseGeometry) -> MplPath:
    verts, codes = [], []
    polys = getattr(geom, "geoms", [geom])
    for poly in polys:
        if poly.geom_type != "Polygon" or poly.is_empty:
            continue
        for ring in [poly.exterior, *poly.interiors]:
            xy = np.asarray(ring.coords)
            verts.append(xy)
            codes.append([MplPath.MOVETO] + [MplPath.LINETO] * (len(xy) - 2) + [MplPath.CLOSEPOLY])
    if not verts:
        return MplPath(np.zeros((1, 2)))
    return MplPath(np.concatenate(verts), np.concatenate(codes))


def draw_geometry(ax: Axes, geom: BaseGeometry, **kwargs) -> Axes:
    """Fill a (multi)polygon with holes."""
    ax.add_patch(PathPatch(_polygon_path(geom), **kwargs))
    return ax


def draw_layout(layout: Layout, ax: Axes | None = None, *, doors: bool = True,
                labels: bool = True, door_labels: bool = False) -> Axes:
    """Draw walls (dark), walkable floor (white) and doors (green open, red closed).

    Parameters
    ----------
    layout
        The layout to draw (door states as they are in it).
    ax
        Axes to draw on (a new figure when None).
    doors, labels
        Draw doors / label named points.
    """
    if ax is None:
        _, ax = plt.subplots(figsize=(6, 6 * layout.size[1] / max(layout.size[0], 1e-9)))
    ex = layout.metadata.get("extent") or layout.bounds
    ax.add_patch(plt.Rectangle((ex[0], ex[1]), ex[2] - ex[0], ex[3] - ex[1],
                               color=WALL_COLOUR, zorder=0))
    draw_geometry(ax, layout.walkable, facecolor=FLOOR_COLOUR, edgecolor="none", zorder=0.5)
    if doors:
        for d in layout.doors:
            colour = OPEN_DOOR if d.is_open else CLOSED_DOOR
            draw_geometry(ax, d.geometry, facecolor=colour, alpha=0.55 if d.is_open else 0.9,
                          edgecolor=colour, zorder=1)
            if door_labels:
                ax.annotate(d.name, d.centre, fontsize=6, ha="center", va="center", zorder=5)
    ax.set_xlim(ex[0], ex[2])
    ax.set_ylim(ex[1], ex[3])
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    return ax


def mark_point(ax: Axes, xy, kind: str, label: str | None = None,
               legend: str | None = None) -> Axes:
    """Mark a start (triangle) or goal (star); ``legend``: its entry in the axes' legend."""
    style = {"start": dict(marker="^", color="#ff7f0e", s=90),
             "goal": dict(marker="*", color="#9467bd", s=180)}[kind]
    ax.scatter([xy[0]], [xy[1]], zorder=6, edgecolors="black", linewidths=0.6, label=legend,
               **style)
    if label:
        ax.annotate(label, xy, xytext=(4, 4), textcoords="offset points", fontsize=7, zorder=6)
    return ax


def save_figure(fig, path: str | Path, *, dpi: int = 150) -> Path:
    """Save a figure atomically with no embedded dates, so the same figure gives the same bytes.

    The format follows the suffix (png, svg, pdf).
    """
    path = Path(path)
    fmt = path.suffix.lstrip(".").lower() or "png"
    meta = {"png": {"Software": None}, "svg": {"Date": None}, "pdf": {"CreationDate": None,
                                                                       "ModDate": None}}.get(fmt)
    with matplotlib.rc_context({"svg.hashsalt": "snap-behav"}), atomic_path(path) as tmp:
        fig.savefig(tmp, format=fmt, dpi=dpi, bbox_inches="tight", metadata=meta)
    return path
