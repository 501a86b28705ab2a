"""Agent learning figures: Figure 5 (ARR MSE per episode), Figures 8 / 9 (reward, length), and the
in-loop controller's PPO success per episode (Algorithm 1)."""

from __future__ import annotations

import matplotlib.pyplot as plt
import pandas as pd
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator

__all__ = ["plot_arr_mse", "plot_controller_success", "plot_learning_curves"]


def plot_arr_mse(log: pd.DataFrame, ax: Axes | None = None) -> Axes:
    """Figure 5: MSE between the incremental and the optimal ARR per episode, one line per run
    (``log`` from :func:`snap_behav.agent.incremental.incremental_log`, with a ``run`` column)."""
    if ax is None:
        _, ax = plt.subplots(figsize=(5.5, 3.6))
    for run, g in log.groupby("run", sort=True):
        ax.plot(g["episode"], g["arr_mse"], marker="o", ms=3, label=run)
    ax.set_xlabel("episode")
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    ax.set_ylabel("MSE(ARR, optimal ARR)")
    ax.set_title("Figure 5: ARR error during exploration")
    ax.legend(fontsize=8)
    return ax


def plot_learning_curves(log: pd.DataFrame, title: str = "", window: int = 5) -> Figure:
    """Figures 8 and 9: cumulative reward and episode length per episode, one colour per run:
    the episodes as faint points, their running mean over ``window`` episodes as the line
    (episodes are bimodal, goal reached in tens of steps or not within epsilon; 1: no mean)."""
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.6))
    for run, g in log.groupby("run", sort=True):
        for ax, col in zip(axes, ("cumulative_reward", "length"), strict=True):
            if window > 1 and len(g) > window:
                pts = ax.plot(g["episode"], g[col], "o", ms=3, alpha=0.35)[0]
                mean = g[col].rolling(window, min_periods=1).mean()
                ax.plot(g["episode"], mean, color=pts.get_color(),
                        label=f"{run} (mean of {window})")
            else:
                ax.plot(g["episode"], g[col], marker="o", ms=3, label=run)
    axes[0].set_ylabel("cumulative reward")
    axes[1].set_ylabel("episode length (steps)")
    for ax in axes:
        ax.set_xlabel("episode")
        ax.xaxis.set_major_locator(MaxNLocator(integer=True))
        ax.legend(fontsize=8)
    fig.suptitle(title)
    fig.tight_layout()
    return fig


def plot_controller_success(log: pd.DataFrame, ax: Axes | None = None) -> Axes:
    """Controller training inside Algorithm 1: per episode, the share of the PPO training
    episodes of that episode's update that reached their local target, one line per run
    (``controller_success`` of :func:`snap_behav.agent.incremental.incremental_log`; episodes
    without PPO training are left out). The cumulative PPO steps label the top axis."""
    if ax is None:
        _, ax = plt.subplots(figsize=(5.5, 3.6))
    drawn = False
    for run, g in log.groupby("run", sort=True):
        g = g[g["controller_success"].notna()]
        if len(g):
            ax.plot(g["episode"], g["controller_success"], marker="o", ms=3, label=run)
            drawn = True
    ax.set_ylim(-0.02, 1.02)
    ax.set_xlabel("episode")
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    ax.set_ylabel("PPO local targets reached")
    ax.set_title("Controller training during exploration")
    if drawn:
        ax.legend(fontsize=8)
        steps = log.groupby("episode")["ppo_steps_total"].max()
        if steps.max() > 0:
            top = ax.secondary_xaxis("top")
            ticks = [int(e) for e in ax.get_xticks() if e in steps.index]
            top.set_xticks(ticks, [f"{steps[e] / 1000:.0f}k" for e in ticks], fontsize=7)
            top.set_xlabel("PPO steps (cumulative)", fontsize=8)
    else:
        ax.text(0.5, 0.5, "controller not trained", ha="center", va="center",
                transform=ax.transAxes)
    return ax
