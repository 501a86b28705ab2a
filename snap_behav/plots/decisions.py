"""People's decision points beside the SR-entropy / SR-options subgoals on one plan (the
``likeness`` study's figure; the points from :func:`snap_behav.analysis.decisions.decision_points`).
"""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from snap_behav.catalog import Venue


def decision_figure(venue: Venue, points: pd.DataFrame, subgoals: pd.DataFrame,
                    path: str | Path) -> Path:
    """Draw ``venue``'s plan, the decision points (``kind``: pause, slow, turn, divergence;
    columns ``x``, ``y``) and the subgoals of each method (``method``, ``x``, ``y``), and save
    the figure to ``path``; returns the path.

    Examples
    --------
    >>> decision_figure(venue, points, subgoals, "decisions_deepmind.png")  # doctest: +SKIP
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from snap_behav.plots.base import draw_layout, save_figure

    fig, ax = plt.subplots(figsize=(7, 7))
    draw_layout(venue.layout, ax)
    marks = {"pause": ("o", "tab:red"), "slow": ("o", "tab:orange"), "turn": ("^", "tab:blue"),
             "divergence": ("s", "tab:purple")}
    for kind, g in points.groupby("kind"):
        m, c = marks.get(kind, ("o", "grey"))
        ax.scatter(g["x"], g["y"], s=10, marker=m, color=c, alpha=0.5, label=f"{kind} (people)")
    for method, g in subgoals.groupby("method"):
        ax.scatter(g["x"], g["y"], s=140, marker="*" if method == "sr-entropy" else "X",
                   color="black" if method == "sr-entropy" else "tab:green",
                   edgecolor="white", zorder=5, label=f"{method} subgoals")
    ax.set_title(f"{venue.name}: decision points vs subgoals")
    ax.legend(loc="upper right", fontsize=7, framealpha=0.8)
    try:
        return save_figure(fig, Path(path))
    finally:
        plt.close(fig)
