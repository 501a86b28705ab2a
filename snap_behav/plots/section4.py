"""The figures of the paper's section 4 from our runs' tables (:mod:`snap_behav.analysis.section4`
computes them; :mod:`snap_behav.study.section4` asks for the figures): Figure 7 (success against
environment steps), Figure 6 / Table 1 (success per goal distance), and Figures 5, 8 and 9 from
the learnt-map SNAP's Algorithm 1 episode logs.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from snap_behav import paper
from snap_behav.plots.base import save_figure


def figure7_success(curves: pd.DataFrame, path: Path) -> None:
    """Figure 7: every curve against environment steps; SNAP at the baselines' test limit
    solid, at any other limit faint dash-dot (both labelled with their limit); a grey line at
    the largest step count every curve of the plan reached (where claim (a) is read)."""
    import matplotlib.pyplot as plt


    if "test_limit" not in curves.columns:
        curves = curves.assign(test_limit=np.nan)
    plans = [p for p in paper.SECTION4_PLANS if p in set(curves["layout"])] + sorted(
        set(curves["layout"]) - set(paper.SECTION4_PLANS))
    fig, axes = plt.subplots(1, len(plans), figsize=(4.4 * len(plans), 3.9), squeeze=False)
    colours = {"snap": "tab:blue", "her": "tab:orange", "mapugr": "tab:green"}
    styles = {"snap": ("-", "o"), "her": ("--", "s"), "mapugr": (":", "^")}
    limits: dict[str, set] = {}
    for ax, plan in zip(axes[0], plans, strict=True):
        gp = curves[curves["layout"] == plan]
        base = set(gp.loc[gp["method"] != "snap", "test_limit"].dropna())
        common = gp.groupby(["method", "seed", "test_limit"], dropna=False)["steps"].max().min()
        ax.axvline(common / 1000, color="0.5", lw=0.8, ls=":")
        for (m, limit), g in gp.groupby(["method", "test_limit"], sort=True, dropna=False):
            limits.setdefault(paper.METHOD_NAMES.get(m, m), set()).add(paper.limit_text(limit))
            c = colours.get(m)
            ls, mk = styles.get(m, ("-", "o"))
            own = m == "snap" and limit not in base
            alpha, lw, mfc = (0.55, 1.2, "none") if own else (1.0, 2.0, None)
            if own:
                ls = "-."
            n = g["seed"].nunique()
            if n > 1:
                for _, gs in g.groupby("seed"):
                    ax.plot(gs["steps"] / 1000, 100 * gs["success"], color=c, alpha=0.25,
                            lw=0.8, ls=ls)
            # the seeds' mean per checkpoint (k-th of each seed; SNAP's seeds reach their
            # checkpoints at different steps: x is the mean of theirs)
            gk = g.sort_values(["seed", "steps"]).assign(
                k=lambda d: d.groupby("seed").cumcount())
            full = gk.groupby("k")["seed"].nunique() == n
            mean = gk[gk["k"].isin(full[full].index)].groupby("k")[["steps", "success"]].mean()
            mean = mean.set_index("steps")["success"]
            tag = ("own limit, not equal" if own else "= baselines'") if m == "snap" else ""
            ax.plot(mean.index / 1000, 100 * mean.to_numpy(), color=c, lw=lw, ls=ls,
                    marker=mk, ms=4, alpha=alpha, mfc=mfc,
                    label=f"{paper.METHOD_NAMES.get(m, m)}, {paper.limit_text(limit)}-step tests"
                          + (f" ({tag})" if tag else "")
                          + f", {n} seed{'s' if n > 1 else ''}")
        ax.set_title(plan)
        ax.set_xlabel("environment steps (thousands)")
        ax.set_ylim(-3, 103)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=6.5, loc="upper left")
    axes[0][0].set_ylabel("success of 10 test episodes (%)")
    said = "; ".join(f"{m} {' and '.join(sorted(v, key=lambda t: (len(t), t)))}"
                     for m, v in sorted(limits.items()))
    fig.suptitle("Figure 7 (ours, every method learned-map; SNAP from scratch, paper "
                 f"observation). Test-episode limits in steps: {said}. Thin lines: seeds, thick:"
                 " their mean per checkpoint; dotted grey: the most steps every curve reached",
                 fontsize=8.5)
    fig.tight_layout()
    save_figure(fig, path)

def figure6_distance(t1: pd.DataFrame, path: Path) -> None:
    """Figure 6 / Table 1 (Ant Maze): success per goal distance after training, one bar per
    Table 1 reading of ours and the paper's rows hatched, saved to ``path``."""
    import matplotlib.pyplot as plt


    ours = t1[t1["source"] == "ours"]
    rows = []
    for (m, mp, when, limit), g in ours.groupby(["method", "map", "when", "max_steps"],
                                                sort=True):
        steps = int(g["train_steps"].median())
        limit = int(limit)
        if mp == "given-map":
            label = (f"ours: {m}, GIVEN map (true map + shipped\ncontroller, no training; limit "
                     f"{limit}): not comparable")
        else:
            label = f"ours: {m}, learned-map, {when}\n({steps:,} steps, limit {limit})"
        rows.append((label, g.set_index("distance_m")["mean"]))
    for m, g in t1[t1["source"] == "paper"].groupby("method", sort=True):
        rows.append((f"paper: {m}, learned-map\n(1 M steps)", g.set_index("distance_m")["mean"]))
    fig, ax = plt.subplots(figsize=(9, 4.2))
    width = 0.8 / max(len(rows), 1)
    x = np.arange(len(paper.TABLE1_DISTANCES))
    cmap = plt.get_cmap("tab10")
    for i, (label, s) in enumerate(rows):
        vals = [s.get(d, np.nan) for d in paper.TABLE1_DISTANCES]
        hatch = "//" if label.startswith("paper") else None
        xs = x + (i - (len(rows) - 1) / 2) * width
        ax.bar(xs, vals, width, label=label, color=cmap(i % 10), hatch=hatch,
               edgecolor="black", lw=0.4)
        for xi, v in zip(xs, vals, strict=True):  # a zero bar is invisible: say 0
            if v == 0:
                ax.text(xi, 0.01, "0", ha="center", va="bottom", fontsize=7,
                        color=cmap(i % 10), fontweight="bold")
    ax.set_xticks(x, [f"{d} m" for d in paper.TABLE1_DISTANCES])
    ax.set_xlabel("goal distance from the bottom-left start (geodesic)")
    ax.set_ylabel("success rate")
    ax.set_ylim(0, 1.05)
    ax.set_title("Figure 6 / Table 1, Ant Maze: success per goal distance after training "
                 "(paper hatched)", fontsize=10)
    ax.legend(fontsize=6.5, loc="center left", bbox_to_anchor=(1.01, 0.5))
    fig.tight_layout()
    save_figure(fig, path)

def episode_log_figure(logs: pd.DataFrame, runs: tuple[str, ...], cols: tuple[str, ...],
                       title: str, path: Path, window: int = 3) -> bool:
    """Figures 5, 8 and 9: the Algorithm 1 episode logs of ``runs`` (one panel per column of
    ``cols`` and plan; points: episodes, lines: a ``window``-episode running mean, ARR error
    unsmoothed), saved to ``path``. False (nothing drawn) with fewer than two of the runs."""
    import matplotlib.pyplot as plt


    sel = logs[logs["run"].isin(runs)]
    if sel.empty or sel["run"].nunique() < 2:
        return False
    plans = [p for p in paper.SECTION4_PLANS if p in set(sel["layout"])]
    labels = {"arr_mse": "MSE(incremental ARR, optimal ARR)",
              "cumulative_reward": "cumulative reward", "length": "episode length (steps)"}
    fig, axes = plt.subplots(len(cols), len(plans), figsize=(4.2 * len(plans), 3.0 * len(cols)),
                             squeeze=False)
    for j, plan in enumerate(plans):
        gp = sel[sel["layout"] == plan]
        for i, col in enumerate(cols):
            ax = axes[i][j]
            for run, g in gp.groupby("run", sort=True):
                mean = g.groupby("episode")[col].mean()
                sm = mean.rolling(window, min_periods=1).mean() if col != "arr_mse" else mean
                line = ax.plot(mean.index, sm.to_numpy(), lw=1.8, label=run)[0]
                if col != "arr_mse":
                    ax.plot(mean.index, mean.to_numpy(), "o", ms=2.5, alpha=0.35,
                            color=line.get_color())
            ax.set_title(plan if i == 0 else "", fontsize=10)
            ax.set_xlabel("episode")
            ax.set_ylabel(labels[col], fontsize=8)
            ax.grid(alpha=0.3)
    axes[0][0].legend(fontsize=7)
    fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    save_figure(fig, path)
    return True
