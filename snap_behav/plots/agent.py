"""Agent learning figures: Figure 5 (ARR MSE per episode), Figures 8 / 9 (reward, length)."""

from __future__ import annotations

import matplotlib.pyplot as plt
import pandas as pd
from matplotlib.axes import Axes
from matplotlib.figure import Figure

__all__ = ["plot_arr_mse", "plot_learning_curves"]


def plot_arr_mse(log: pd.DataFrame, ax: Axes | None = None) -> Axes:
    """Figure 5: MSE between the incremental and the optimal ARR per episode, one line per run
    (``log`` from :func:`snap_behav.agent.incremental.incremental_log`, with a ``run`` column)."""
    if ax is None:
        _, ax = plt.subplots(figsize=(5.5, 3.6))
    for run, g in log.groupby("run", sort=True):
        ax.plot(g["episode"], g["arr_mse"], marker="o", ms=3, label=run)
    ax.set_xlabel("episode")
    ax.set_ylabel("MSE(ARR, optimal ARR)")
    ax.set_title("Figure 5: ARR error during exploration")
    ax.legend(fontsize=8)
    return ax


def plot_learning_curves(log: pd.DataFrame, title: str = "") -> Figure:
    """Figures 8 and 9: cumulative reward and episode length per episode, one line per run."""
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.6))
    for run, g in log.groupby("run", sort=True):
        axes[0].plot(g["episode"], g["cumulative_reward"], marker="o", ms=3, label=run)
        axes[1].plot(g["episode"], g["length"], marker="o", ms=3, label=run)
    axes[0].set_ylabel("cumulative reward")
    axes[1].set_ylabel("episode length (steps)")
    for ax in axes:
        ax.set_xlabel("episode")
        ax.legend(fontsize=8)
    fig.suptitle(title)
    fig.tight_layout()
    return fig
