"""``snap-behav reproduce --study section4``: the paper's section 4 from the shipped runs.

Reads the results of ``benchmarks/section4.py`` (shipped in ``benchmarks/results/section4/``,
in a wheel ``snap_behav/_data/section4/``, or any folder the benchmark wrote) and writes, beside
the paper's numbers and clearly labelled *paper* vs *ours* with the budget each used:

- ``tables/table1.csv``: Table 1 (Ant Maze, success at 20 / 40 / 60 / 80 m goals) for SNAP
  learnt-map (Algorithm 1 from scratch), SNAP given-map (shipped controller + true map), HER,
  MAP-UGR (ours) and the paper's SNAP and MAP-UGR rows;
- ``tables/figure7_final.csv``: the last checkpoint of every Figure 7 curve (method, plan, seed,
  steps, wall time) and the success at the largest step count every method reached on the plan;
- ``figures/fig7_success.png`` (Figure 7: success of ten test episodes against environment
  steps), ``figures/fig6_distance.png`` (Figure 6 / Table 1: success per goal distance after
  training; the paper's Figure 6 draws it against training steps, our runs recorded it only at
  the end and at the baselines' budget), ``figures/fig5_arr_mse.png`` (Figure 5),
  ``figures/fig8_subgoal_methods.png`` (Figure 8), ``figures/fig9_planner.png`` (Figure 9): the
  last three from the learnt-map SNAP's Algorithm 1 logs;
- ``report.html`` (text escaped) and ``manifest.json`` (inputs, budgets, command).

Nothing is trained here: the numbers are the shipped runs' (regenerate them with the benchmark's
commands, listed in the report).
"""

from __future__ import annotations

import html
import json
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from snap_behav.errors import InputError

__all__ = ["PAPER_TABLE1", "Section4Result", "reproduce_section4", "section4_data_dir",
           "table1", "figure7_final"]

#: Paper Table 1 (mean, std) at 20 / 40 / 60 / 80 one-cell steps, policies trained 1 M steps.
PAPER_TABLE1 = {"snap": [(1.0, 0.0), (1.0, 0.0), (0.835, 0.163), (0.307, 0.305)],
                "mapugr": [(0.985, 0.034), (0.907, 0.138), (0.0, 0.0), (0.0, 0.0)]}
DISTANCES = (20, 40, 60, 80)
METHOD_NAMES = {"snap": "SNAP", "her": "HER", "mapugr": "MAP-UGR"}
PLANS = ("fourroom", "antmaze", "deepmind")
REGENERATE = (
    "for s in 0 1 2; do for plan in fourroom antmaze deepmind; do for m in her mapugr; do\n"
    "  T=''; [ $plan = antmaze ] && T=--table1\n"
    "  OMP_NUM_THREADS=1 nice -n 19 python benchmarks/section4.py --method $m --plan $plan "
    "--steps 20000 --seed $s $T\n"
    "done; done; done\n"
    "for plan in fourroom antmaze deepmind; do T=''; [ $plan = antmaze ] && T=--table1\n"
    "  OMP_NUM_THREADS=1 nice -n 19 python benchmarks/section4.py --snap-learned --plan $plan $T\n"
    "done\n"
    "OMP_NUM_THREADS=1 nice -n 19 python benchmarks/section4.py --snap-table1\n"
    "python benchmarks/section4.py --assemble")


def section4_data_dir() -> Path:
    """The shipped section 4 results (wheel: ``snap_behav/_data/section4``; checkout:
    ``benchmarks/results/section4``)."""
    from importlib import resources

    packaged = Path(str(resources.files("snap_behav"))) / "_data" / "section4"
    if packaged.is_dir():
        return packaged
    repo = Path(__file__).resolve().parents[2] / "benchmarks" / "results" / "section4"
    if repo.is_dir():
        return repo
    raise FileNotFoundError("the section 4 results are not installed (expected "
                            "snap_behav/_data/section4 or benchmarks/results/section4)")


def _read(path: Path, need: tuple[str, ...]) -> pd.DataFrame:
    try:
        df = pd.read_csv(path)
    except (OSError, ValueError) as exc:
        raise InputError(f"{path}: not a readable CSV ({exc})", source=path) from None
    missing = [c for c in need if c not in df.columns]
    if missing:
        raise InputError(f"{path}: expected columns {', '.join(need)}; missing "
                         f"{', '.join(missing)}", source=path, field=missing[0])
    return df


def _metas(folder: Path) -> dict[str, dict]:
    out = {}
    for p in sorted(folder.glob("meta_*.json")):
        try:
            out[p.stem[5:]] = json.loads(p.read_text())
        except (OSError, ValueError) as exc:
            raise InputError(f"{p}: not readable JSON ({exc})", source=p) from None
    return out


def table1(folder: Path) -> pd.DataFrame:
    """Table 1 rows, ours and the paper's: ``source`` (ours / paper), ``method``, ``map``
    (learned-map / given-map), ``distance_m``, ``mean``, ``std`` (over goals, or the paper's),
    ``n`` (goals x seeds), ``seeds``, ``train_steps``, ``max_steps``, ``when``."""
    parts = []
    for p in sorted(folder.glob("table1_*.csv")):
        if p.name == "table1.csv":
            continue
        df = _read(p, ("method", "map", "distance_m", "mean", "n", "train_steps", "max_steps",
                       "seed"))
        if "when" not in df.columns:
            df["when"] = "final"
        parts.append(df)
    rows = []
    if parts:
        ours = pd.concat(parts, ignore_index=True)
        for (m, mp, when, d), g in ours.groupby(["method", "map", "when", "distance_m"],
                                                sort=True):
            # pooled over seeds: each seed's n goals
            succ = np.repeat(g["mean"].to_numpy(), g["n"].astype(int).to_numpy())
            rows.append({"source": "ours", "method": METHOD_NAMES.get(m, m), "map": mp,
                         "distance_m": int(d), "mean": float(g["mean"].mean()),
                         "std": float(g["mean"].std(ddof=0)) if len(g) > 1 else
                         float(np.sqrt(succ.mean() * (1 - succ.mean()))),
                         "n": int(g["n"].sum()), "seeds": len(g),
                         "train_steps": int(g["train_steps"].median()),
                         "max_steps": int(g["max_steps"].median()), "when": when})
    for m, vals in PAPER_TABLE1.items():
        for d, (mean, std) in zip(DISTANCES, vals, strict=True):
            rows.append({"source": "paper", "method": METHOD_NAMES[m], "map": "learned-map",
                         "distance_m": d, "mean": mean, "std": std, "n": np.nan,
                         "seeds": np.nan, "train_steps": 1_000_000, "max_steps": np.nan,
                         "when": "after 1 M steps"})
    return pd.DataFrame(rows)


def _curves(folder: Path) -> pd.DataFrame:
    parts = [_read(p, ("method", "layout", "seed", "steps", "success", "wall_s"))
             for p in sorted(folder.glob("curve_*.csv"))]
    if not parts:
        raise InputError(f"{folder}: no curve_*.csv (Figure 7 curves) found", source=folder)
    cols = ["method", "layout", "seed", "steps", "success", "wall_s"]
    return pd.concat([p[cols] for p in parts], ignore_index=True)


def figure7_final(curves: pd.DataFrame) -> pd.DataFrame:
    """Per method and plan: seeds, the steps each reached (min over seeds), the last
    checkpoint's success (mean over seeds), the wall time (mean), and the success at the largest
    step count every method reached on that plan (``common_steps``, the checkpoint at or below
    it)."""
    rows = []
    for plan, gp in curves.groupby("layout", sort=True):
        common = int(gp.groupby(["method", "seed"])["steps"].max().min())
        for m, g in gp.groupby("method", sort=True):
            last = g.sort_values("steps").groupby("seed").tail(1)
            at = g[g["steps"] <= common].sort_values("steps").groupby("seed").tail(1)
            rows.append({"method": METHOD_NAMES.get(m, m), "layout": plan,
                         "map": "learned-map", "seeds": int(g["seed"].nunique()),
                         "steps_reached": int(last["steps"].min()),
                         "final_success": float(last["success"].mean()),
                         "wall_s": float(last["wall_s"].mean()), "common_steps": common,
                         "success_at_common_steps": float(at["success"].mean())
                         if len(at) else np.nan})
    return pd.DataFrame(rows)


def _claim_a(curves: pd.DataFrame) -> list[str]:
    """Claim (a): at equal steps SNAP's success above HER's and MAP-UGR's for most of
    training, per plan (checkpoints compared on a shared step grid, seeds averaged)."""
    out = []
    for plan, gp in curves.groupby("layout", sort=True):
        if "snap" not in set(gp["method"]):
            out.append(f"{plan}: no SNAP curve")
            continue
        common = gp.groupby(["method", "seed"])["steps"].max().min()
        # SNAP's own checkpoints within the common budget; a baseline at its last checkpoint
        # at or before each (its value before its first checkpoint: 0)
        snap_steps = np.unique(gp.loc[gp["method"] == "snap", "steps"].to_numpy())
        grid = snap_steps[snap_steps <= common]
        if len(grid) == 0:
            out.append(f"{plan}: no SNAP checkpoint within the common {int(common)} steps")
            continue

        def at(m: str, grid=grid, gp=gp) -> np.ndarray:
            vals = []
            for _, g in gp[gp["method"] == m].groupby("seed"):
                g = g.sort_values("steps")
                idx = np.searchsorted(g["steps"].to_numpy(), grid, side="right") - 1
                v = np.where(idx >= 0, g["success"].to_numpy()[np.maximum(idx, 0)], 0.0)
                vals.append(v)
            return np.mean(vals, axis=0)

        snap = at("snap")
        parts = []
        for m in ("her", "mapugr"):
            if m in set(gp["method"]):
                other = at(m)
                parts.append(f"above {METHOD_NAMES[m]} at {int(np.sum(snap > other))} of "
                             f"{len(grid)} checkpoints (equal at {int(np.sum(snap == other))})")
        held = all(np.mean(snap > at(m)) > 0.5 for m in ("her", "mapugr")
                   if m in set(gp["method"]))
        out.append(f"{plan} (SNAP's checkpoints up to {int(common)} steps, the largest count "
                   f"every method reached): SNAP " + ", ".join(parts)
                   + f": claim (a) {'holds' if held else 'does not hold'} on this plan")
    return out


@dataclass(frozen=True)
class Section4Result:
    """What :func:`reproduce_section4` wrote."""

    out: Path
    files: tuple[str, ...]
    seconds: float
    claims: tuple[str, ...] = field(default_factory=tuple)


def _plot_fig7(curves: pd.DataFrame, path: Path, snap_limit: str = "?") -> None:
    import matplotlib.pyplot as plt

    from snap_behav.plots.base import save_figure

    plans = [p for p in PLANS if p in set(curves["layout"])] + sorted(
        set(curves["layout"]) - set(PLANS))
    fig, axes = plt.subplots(1, len(plans), figsize=(4.2 * len(plans), 3.6), squeeze=False)
    colours = {"snap": "tab:blue", "her": "tab:orange", "mapugr": "tab:green"}
    styles = {"snap": ("-", "o"), "her": ("--", "s"), "mapugr": (":", "^")}
    for ax, plan in zip(axes[0], plans, strict=True):
        gp = curves[curves["layout"] == plan]
        for m, g in gp.groupby("method", sort=True):
            c = colours.get(m)
            ls, mk = styles.get(m, ("-", "o"))
            n = g["seed"].nunique()
            if n > 1:
                for _, gs in g.groupby("seed"):
                    ax.plot(gs["steps"] / 1000, 100 * gs["success"], color=c, alpha=0.25,
                            lw=0.8, ls=ls)
            mean = g.groupby("steps")["success"].mean()
            ax.plot(mean.index / 1000, 100 * mean.to_numpy(), color=c, lw=2, ls=ls, marker=mk,
                    ms=4, label=f"{METHOD_NAMES.get(m, m)} ({n} seed{'s' if n > 1 else ''})")
        ax.set_title(plan)
        ax.set_xlabel("environment steps (thousands)")
        ax.set_ylim(-3, 103)
        ax.grid(alpha=0.3)
    axes[0][0].set_ylabel("success of 10 test episodes (%)")
    axes[0][0].legend(fontsize=8, loc="upper left")
    fig.suptitle("Figure 7 (ours, every method learned-map): test episodes of 400 steps for HER / "
                 f"MAP-UGR, {snap_limit} for SNAP (from scratch, paper observation); thin "
                 "lines: seeds, thick: their mean", fontsize=9)
    fig.tight_layout()
    save_figure(fig, path)


def _plot_fig6(t1: pd.DataFrame, path: Path) -> None:
    import matplotlib.pyplot as plt

    from snap_behav.plots.base import save_figure

    ours = t1[t1["source"] == "ours"]
    rows = []
    for (m, mp, when), g in ours.groupby(["method", "map", "when"], sort=True):
        steps = int(g["train_steps"].median())
        limit = int(g["max_steps"].median())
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
    x = np.arange(len(DISTANCES))
    cmap = plt.get_cmap("tab10")
    for i, (label, s) in enumerate(rows):
        vals = [s.get(d, np.nan) for d in DISTANCES]
        hatch = "//" if label.startswith("paper") else None
        xs = x + (i - (len(rows) - 1) / 2) * width
        ax.bar(xs, vals, width, label=label, color=cmap(i % 10), hatch=hatch,
               edgecolor="black", lw=0.4)
        for xi, v in zip(xs, vals, strict=True):  # a zero bar is invisible: say 0
            if v == 0:
                ax.text(xi, 0.01, "0", ha="center", va="bottom", fontsize=7,
                        color=cmap(i % 10), fontweight="bold")
    ax.set_xticks(x, [f"{d} m" for d in DISTANCES])
    ax.set_xlabel("goal distance from the bottom-left start (geodesic)")
    ax.set_ylabel("success rate")
    ax.set_ylim(0, 1.05)
    ax.set_title("Figure 6 / Table 1, Ant Maze: success per goal distance after training "
                 "(paper hatched)", fontsize=10)
    ax.legend(fontsize=6.5, loc="center left", bbox_to_anchor=(1.01, 0.5))
    fig.tight_layout()
    save_figure(fig, path)


def _plot_logs(logs: pd.DataFrame, runs: tuple[str, ...], cols: tuple[str, ...], title: str,
               path: Path, window: int = 3) -> bool:
    import matplotlib.pyplot as plt

    from snap_behav.plots.base import save_figure

    sel = logs[logs["run"].isin(runs)]
    if sel.empty or sel["run"].nunique() < 2:
        return False
    plans = [p for p in PLANS if p in set(sel["layout"])]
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


def reproduce_section4(out: str | Path, source: str | Path | None = None,
                       command: str | None = None) -> Section4Result:
    """Write section 4's tables, figures and report from a results folder (default: shipped).

    Parameters
    ----------
    out
        Output folder (created; its files replaced).
    source
        A folder written by ``benchmarks/section4.py``; default :func:`section4_data_dir`.
    command
        The command line recorded in the manifest.
    """
    t0 = time.perf_counter()
    folder = Path(source) if source is not None else section4_data_dir()
    if not folder.is_dir():
        raise InputError(f"{folder}: not a folder of section 4 results", source=folder)
    out = Path(out)
    (out / "tables").mkdir(parents=True, exist_ok=True)
    (out / "figures").mkdir(parents=True, exist_ok=True)
    curves = _curves(folder)
    t1 = table1(folder)
    final = figure7_final(curves)
    metas = _metas(folder)
    files = []
    t1.to_csv(out / "tables" / "table1.csv", index=False)
    final.to_csv(out / "tables" / "figure7_final.csv", index=False)
    curves.to_csv(out / "tables" / "figure7_curves.csv", index=False)
    files += ["tables/table1.csv", "tables/figure7_final.csv", "tables/figure7_curves.csv"]
    limits = sorted({str(v.get("eval_max_steps")) for k, v in metas.items()
                     if k.startswith("snap_") and v.get("eval_max_steps")})
    _plot_fig7(curves, out / "figures" / "fig7_success.png", " / ".join(limits) or "?")
    files.append("figures/fig7_success.png")
    if (t1["source"] == "ours").any():
        _plot_fig6(t1, out / "figures" / "fig6_distance.png")
        files.append("figures/fig6_distance.png")
    logs = [pd.read_csv(p) for p in sorted(folder.glob("alg1log_*.csv"))]
    if logs:
        log = pd.concat(logs, ignore_index=True)
        spec = (("fig5_arr_mse.png", ("sr-entropy", "sr-options"), ("arr_mse",),
                 "Figure 5 (ours, SNAP learned-map): ARR error per episode, SR-entropy vs "
                 "SR-options"),
                ("fig8_subgoal_methods.png", ("sr-entropy", "sr-options"),
                 ("cumulative_reward", "length"),
                 "Figure 8 (ours, SNAP learned-map): subgoal methods (points: episodes; lines: "
                 "mean of 3)"),
                ("fig9_planner.png", ("sr-entropy", "sr-entropy, no planner"),
                 ("cumulative_reward", "length"),
                 "Figure 9 (ours, SNAP learned-map): with / without the planner (points: "
                 "episodes; lines: mean of 3)"))
        for name, runs, cols, title in spec:
            if _plot_logs(log, runs, cols, title, out / "figures" / name):
                files.append(f"figures/{name}")
    claims = tuple(_claim_a(curves)) + tuple(_claim_b(t1))
    _write_html(out / "report.html", t1, final, claims, files, metas)
    files.append("report.html")
    manifest = {"study": "section4", "source": str(folder), "command": command,
                "inputs": sorted(p.name for p in folder.iterdir() if p.is_file()),
                "runs": metas, "claims": list(claims), "files": files,
                "note": "no training here: the shipped runs' numbers; paper rows labelled "
                        "source=paper (1 M steps); every ours row states its map, steps, limit"}
    (out / "manifest.json").write_text(json.dumps(manifest, indent=1, default=str))
    files.append("manifest.json")
    return Section4Result(out, tuple(files), time.perf_counter() - t0, claims)


def _claim_b(t1: pd.DataFrame) -> list[str]:
    """Claim (b): SNAP's success at 80 m at least 0.8 of its success at 20 m."""
    out = []
    ours = t1[(t1["source"] == "ours") & (t1["method"] == "SNAP")]
    for (mp, when), g in ours.groupby(["map", "when"], sort=True):
        s = g.set_index("distance_m")["mean"]
        if 20 in s and 80 in s:
            ratio = s[80] / s[20] if s[20] > 0 else np.nan
            if mp == "given-map":  # not the paper's measurement: a reference, not the claim
                out.append(f"reference only, SNAP given-map (true map, no training): success "
                           f"80 m / 20 m = {s[80]:.2f} / {s[20]:.2f}")
                continue
            held = "holds" if s[20] > 0 and s[80] >= 0.8 * s[20] else "does not hold"
            steps = int(g["train_steps"].median())
            out.append(f"SNAP learned-map ({when}, {steps:,} steps): success 80 m / 20 m = "
                       f"{s[80]:.2f} / {s[20]:.2f} (ratio {ratio:.2f}): claim (b) {held}")
    if not any("claim (b)" in line for line in out):
        out.append("claim (b) untested: no learned-map SNAP row at 20 and 80 m")
    return out


def _table_html(df: pd.DataFrame) -> str:
    head = "".join(f"<th>{html.escape(str(c))}</th>" for c in df.columns)
    body = []
    for r in df.itertuples(index=False):
        cells = []
        for v in r:
            if isinstance(v, float):
                v = "" if np.isnan(v) else (f"{v:.3f}" if abs(v) < 1000 else f"{v:,.0f}")
            cells.append(f"<td>{html.escape(str(v))}</td>")
        body.append("<tr>" + "".join(cells) + "</tr>")
    return f"<table><tr>{head}</tr>{''.join(body)}</table>"


def _write_html(path: Path, t1: pd.DataFrame, final: pd.DataFrame, claims: tuple[str, ...],
                files: list[str], metas: dict) -> None:
    e = html.escape
    snap_meta = {k: v for k, v in metas.items() if k.startswith("snap_") and k != "snap_given"}
    budget = [f"{k}: {v.get('episodes')} episodes x (<= {v.get('max_steps_per_episode')} "
              f"exploration + {v.get('ppo_steps_per_episode')} PPO steps), test limit "
              f"{v.get('eval_max_steps')} steps" for k, v in sorted(snap_meta.items())]
    figs = "".join(f'<figure><img src="{e(f)}" style="max-width:100%"><figcaption>{e(f)}'
                   "</figcaption></figure>" for f in files if f.endswith(".png"))
    parts = [
        "<!doctype html><html><head><meta charset='utf-8'><title>SNAP section 4 (ours vs "
        "paper)</title><style>body{font-family:sans-serif;max-width:1100px;margin:auto}"
        "table{border-collapse:collapse;font-size:13px}td,th{border:1px solid #aaa;"
        "padding:2px 6px}</style></head><body>",
        "<h1>SNAP paper, section 4: our runs beside the paper's numbers</h1>",
        "<p><b>Read first.</b> Rows with source <i>paper</i> are the paper's (policies trained "
        "1 M steps). Ours are far smaller budgets on a shared 2-core CPU (steps in every row). "
        "<i>learned-map</i>: the method learnt the plan itself (HER, MAP-UGR, SNAP's Algorithm 1 "
        "from a random initialisation with the paper's observation). <i>given-map</i>: SNAP with "
        "the shipped portable controller and the plan's true SR / ARR / subgoals: not the "
        "paper's measurement, shown for reference only. Episode limits in our 0.5 m steps: HER /"
        " MAP-UGR 400 (the paper's 200 one-cell steps); SNAP's test limit as listed (the paper "
        "gave 3000 one-cell steps).</p>",
        "<h2>Table 1 (Ant Maze)</h2>", _table_html(t1),
        "<h2>Figure 7: last checkpoint per method and plan</h2>", _table_html(final),
        "<h2>The paper's claims on our runs</h2><ul>",
        "".join(f"<li>{e(c)}</li>" for c in claims), "</ul>",
        "<h2>SNAP learned-map budgets</h2><ul>",
        "".join(f"<li>{e(b)}</li>" for b in budget), "</ul>",
        "<h2>Figures</h2>", figs,
        "<h2>Regenerate the runs</h2><pre>", e(REGENERATE), "</pre></body></html>"]
    path.write_text("".join(parts))
