"""``snap-behav reproduce --study section4``: the paper's section 4 from the shipped runs.

Reads the results of ``benchmarks/section4.py`` (shipped in ``benchmarks/results/section4/``,
in a wheel ``snap_behav/_data/section4/``, or any folder the benchmark wrote) and writes, beside
the paper's numbers and clearly labelled *paper* vs *ours* with the budget each used:

- ``tables/table1.csv``: Table 1 (Ant Maze, success at 20 / 40 / 60 / 80 m goals) for SNAP
  learnt-map (Algorithm 1 from scratch), SNAP given-map (shipped controller + true map), HER,
  MAP-UGR (ours) and the paper's SNAP and MAP-UGR rows; every row with its test limit
  (``max_steps``);
- ``tables/figure7_final.csv``: the last checkpoint of every Figure 7 curve (method, plan, test
  limit, seeds, steps, wall time) and the success at the largest step count every method reached
  on the plan;
- ``tables/claim_a.csv``: claim (a) per plan, baseline and SNAP test limit (``equal_limit``
  marks the reading where SNAP's test episodes are as long as the baseline's: the primary one);
- ``figures/fig7_success.png`` (Figure 7: success of ten test episodes against environment
  steps; SNAP at every test limit it was evaluated at, the baselines' limit drawn solid),
  ``figures/fig6_distance.png`` (Figure 6 / Table 1: success per goal distance after training;
  the paper's Figure 6 draws it against training steps, our runs recorded it only at the end
  and at the baselines' budget), ``figures/fig5_arr_mse.png`` (Figure 5),
  ``figures/fig8_subgoal_methods.png`` (Figure 8), ``figures/fig9_planner.png`` (Figure 9): the
  last three from the learnt-map SNAP's Algorithm 1 logs;
- ``report.html`` (text escaped) and ``manifest.json`` (inputs, budgets, command).

A results folder holds curves, tables and ``meta_*.json`` at its top level and may hold
subfolders of the same kind (``limit400/``: the same SNAP runs evaluated with another test
limit). Each curve's test limit is read from its run's meta file (``config.max_steps`` for HER /
MAP-UGR, ``eval_max_steps`` for SNAP).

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

__all__ = ["PAPER_TABLE1", "Section4Result", "claim_a", "figure7_curves", "figure7_final",
           "reproduce_section4", "section4_data_dir", "table1"]

#: Paper Table 1 (mean, std) at 20 / 40 / 60 / 80 one-cell steps, policies trained 1 M steps.
PAPER_TABLE1 = {"snap": [(1.0, 0.0), (1.0, 0.0), (0.835, 0.163), (0.307, 0.305)],
                "mapugr": [(0.985, 0.034), (0.907, 0.138), (0.0, 0.0), (0.0, 0.0)]}
DISTANCES = (20, 40, 60, 80)
METHOD_NAMES = {"snap": "SNAP", "her": "HER", "mapugr": "MAP-UGR"}
PLANS = ("fourroom", "antmaze", "deepmind")
REGENERATE = r"""# the shipped runs (HER / MAP-UGR: seed 0 on every plan, seed 1 on fourroom too)
B="OMP_NUM_THREADS=1 nice -n 19 python benchmarks/section4.py"
O=benchmarks/results/section4
for plan in fourroom antmaze deepmind; do for m in her mapugr; do
  T=''; [ $plan = antmaze ] && T=--table1
  $B --method $m --plan $plan --steps 20000 --seed 0 $T --out $O
done; done
for m in her mapugr; do $B --method $m --plan fourroom --steps 20000 --seed 1 --out $O; done
# SNAP learned-map (Algorithm 1 from scratch): test limit 1,200 (own) and 400 (the baselines')
for plan in fourroom antmaze deepmind; do
  T=''; E=2; [ $plan = antmaze ] && T=--table1 && E=3
  S="--snap-learned --plan $plan --episodes 12 --max-steps 1500 --ppo-steps 2048 --eval-every $E"
  $B $S $T --eval-max-steps 1200 --runs sr-entropy --out $O
  for s in 0 1 2; do
    $B $S $T --seed $s --eval-max-steps 400 --runs sr-entropy --out $O/limit400
  done
  $B $S --runs sr-options,no-planner --out $O          # Figures 5, 8, 9
done
$B --snap-table1 --out $O                              # SNAP given-map (reference only)
python benchmarks/section4.py --assemble --out $O
snap-behav reproduce --study section4 --out out/section4"""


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
    """Every ``meta_*.json`` of the folder (key: the stem after ``meta_``) and of its
    subfolders (key: ``<subfolder>/<stem>``)."""
    out = {}
    for p in sorted(folder.glob("meta_*.json")) + sorted(folder.glob("*/meta_*.json")):
        key = p.stem[5:] if p.parent == folder else f"{p.parent.name}/{p.stem[5:]}"
        try:
            out[key] = json.loads(p.read_text())
        except (OSError, ValueError) as exc:
            raise InputError(f"{p}: not readable JSON ({exc})", source=p) from None
        if not isinstance(out[key], dict):
            raise InputError(f"{p}: expected a JSON object", source=p)
    return out


def _result_files(folder: Path, pattern: str) -> list[Path]:
    """``pattern`` files of the folder, then of its subfolders (other test limits)."""
    return sorted(folder.glob(pattern)) + sorted(folder.glob(f"*/{pattern}"))


def table1(folder: Path) -> pd.DataFrame:
    """Table 1 rows, ours and the paper's: ``source`` (ours / paper), ``method``, ``map``
    (learned-map / given-map), ``distance_m``, ``mean``, ``std`` (over goals, or the paper's),
    ``n`` (goals x seeds), ``seeds``, ``train_steps``, ``max_steps``, ``when``."""
    parts = []
    for p in _result_files(folder, "table1_*.csv"):
        if p.name == "table1.csv":
            continue
        df = _read(p, ("method", "map", "distance_m", "mean", "n", "train_steps", "max_steps",
                       "seed"))
        if "when" not in df.columns:
            df["when"] = "final"
        parts.append(df.assign(_file=str(p)))
    rows = []
    if parts:
        ours = pd.concat(parts, ignore_index=True)
        key = ["method", "map", "when", "distance_m", "max_steps", "seed"]
        dup = ours[ours.duplicated(key, keep=False)]
        if len(dup):
            files = sorted(set(dup["_file"]))
            raise InputError(f"{', '.join(files)}: the same Table 1 row ("
                             + ", ".join(f"{k}={dup.iloc[0][k]}" for k in key)
                             + ") in more than one file; expected each run once",
                             source=Path(files[0]), field="seed")
        for (m, mp, when, limit, d), g in ours.groupby(
                ["method", "map", "when", "max_steps", "distance_m"], sort=True):
            # pooled over seeds: each seed's n goals
            succ = np.repeat(g["mean"].to_numpy(), g["n"].astype(int).to_numpy())
            rows.append({"source": "ours", "method": METHOD_NAMES.get(m, m), "map": mp,
                         "distance_m": int(d), "mean": float(g["mean"].mean()),
                         "std": float(g["mean"].std(ddof=0)) if len(g) > 1 else
                         float(np.sqrt(succ.mean() * (1 - succ.mean()))),
                         "n": int(g["n"].sum()), "seeds": len(g),
                         "train_steps": int(g["train_steps"].median()),
                         "max_steps": int(limit), "when": when})
    for m, vals in PAPER_TABLE1.items():
        for d, (mean, std) in zip(DISTANCES, vals, strict=True):
            rows.append({"source": "paper", "method": METHOD_NAMES[m], "map": "learned-map",
                         "distance_m": d, "mean": mean, "std": std, "n": np.nan,
                         "seeds": np.nan, "train_steps": 1_000_000, "max_steps": np.nan,
                         "when": "after 1 M steps"})
    return pd.DataFrame(rows)


def _test_limit(meta: dict | None, method: str) -> float:
    """A run's test-episode limit in steps from its meta file (NaN: not recorded)."""
    if not meta:
        return np.nan
    value = meta.get("eval_max_steps") if method == "snap" else (
        (meta.get("config") or {}).get("max_steps"))
    try:
        return float(value) if value is not None else np.nan
    except (TypeError, ValueError):
        return np.nan


def figure7_curves(folder: Path) -> pd.DataFrame:
    """Every Figure 7 curve of a results folder and its subfolders: ``method``, ``layout``,
    ``seed``, ``steps``, ``success``, ``wall_s``, ``test_limit`` (the test episodes' step
    limit, from the run's ``meta_<stem>.json`` beside the curve; NaN when there is none) and
    ``folder`` (``.`` or the subfolder's name).

    Raises
    ------
    InputError
        No curve, a curve missing a column, or one (method, plan, seed, test limit) in two
        files.
    """
    cols = ["method", "layout", "seed", "steps", "success", "wall_s"]
    parts = []
    for p in _result_files(folder, "curve_*.csv"):
        df = _read(p, tuple(cols))[cols].copy()
        meta_path = p.with_name(f"meta_{p.stem[6:]}.json")
        meta = None
        if meta_path.is_file():
            try:
                meta = json.loads(meta_path.read_text())
            except (OSError, ValueError) as exc:
                raise InputError(f"{meta_path}: not readable JSON ({exc})",
                                 source=meta_path) from None
        methods = set(df["method"])
        limit = _test_limit(meta if isinstance(meta, dict) else None,
                            next(iter(methods)) if len(methods) == 1 else "")
        df["test_limit"] = limit
        df["folder"] = "." if p.parent == folder else p.parent.name
        df["_file"] = str(p)
        parts.append(df)
    if not parts:
        raise InputError(f"{folder}: no curve_*.csv (Figure 7 curves) found", source=folder)
    curves = pd.concat(parts, ignore_index=True)
    key = ["method", "layout", "seed", "test_limit"]
    runs = curves.drop_duplicates(key + ["_file"])
    dup = runs[runs.fillna({"test_limit": -1}).duplicated(key, keep=False)]
    if len(dup):
        files = sorted(set(dup["_file"]))
        raise InputError(f"{', '.join(files)}: the same curve (method, plan, seed, test limit "
                         f"{dup.iloc[0]['test_limit']}) in more than one file; expected each run "
                         "once", source=Path(files[0]), field="seed")
    return curves.drop(columns="_file")


def _limit_text(v: float) -> str:
    return "unknown" if np.isnan(v) else f"{int(v):,}"


def figure7_final(curves: pd.DataFrame) -> pd.DataFrame:
    """Per plan, method and test limit: seeds, the steps each reached (min over seeds), the
    last checkpoint's success (mean over seeds), the wall time (mean), and the success at the
    largest step count every method reached on that plan (``common_steps``, the checkpoint at
    or below it). ``equal_limit``: the test limit is the plan's baselines' (HER / MAP-UGR)
    limit."""
    if "test_limit" not in curves.columns:
        curves = curves.assign(test_limit=np.nan)
    rows = []
    for plan, gp in curves.groupby("layout", sort=True):
        common = int(gp.groupby(["method", "seed", "test_limit"], dropna=False)["steps"]
                     .max().min())
        base = set(gp.loc[gp["method"] != "snap", "test_limit"].dropna())
        for (m, limit), g in gp.groupby(["method", "test_limit"], sort=True, dropna=False):
            last = g.sort_values("steps").groupby("seed").tail(1)
            at = g[g["steps"] <= common].sort_values("steps").groupby("seed").tail(1)
            rows.append({"method": METHOD_NAMES.get(m, m), "layout": plan,
                         "map": "learned-map", "test_limit": limit,
                         "equal_limit": bool(limit in base) if m == "snap" else True,
                         "seeds": int(g["seed"].nunique()),
                         "steps_reached": int(last["steps"].min()),
                         "final_success": float(last["success"].mean()),
                         "wall_s": float(last["wall_s"].mean()), "common_steps": common,
                         "success_at_common_steps": float(at["success"].mean())
                         if len(at) else np.nan})
    return pd.DataFrame(rows)


def _mean_curve(g: pd.DataFrame, grid: np.ndarray) -> np.ndarray:
    """Seed-mean success on ``grid``: each seed's curve linearly interpolated between its
    checkpoints (held at its first value before the first one); ``grid`` must not pass any
    seed's last checkpoint."""
    vals = []
    for _, gs in g.groupby("seed"):
        gs = gs.sort_values("steps")
        vals.append(np.interp(grid, gs["steps"].to_numpy(float), gs["success"].to_numpy(float)))
    return np.mean(vals, axis=0)


#: The readings of claim (a): SNAP at the baselines' test limit with every seed shipped (the
#: primary one), SNAP at another (its own, longer) limit, and SNAP at the baselines' limit on
#: only the seeds the other limit has (so the two differ by the limit alone).
READINGS = ("equal limits", "own limit", "equal limits, own-limit seeds")


def claim_a(curves: pd.DataFrame) -> pd.DataFrame:
    """Claim (a) on the data: at equal environment steps SNAP's success above HER's and
    MAP-UGR's for most of training, per plan, baseline and reading (:data:`READINGS`).

    SNAP is compared at its own checkpoints (every seed's, as measured: SNAP is not
    interpolated) up to the largest step count every curve of the plan reached
    (``common_steps``); the baseline there is its seed-mean curve (every 2,000 steps) linearly
    interpolated at SNAP's step count. ``checkpoints``: (SNAP seed, checkpoint) pairs;
    ``above`` / ``equal``: pairs where SNAP's success is above / equal to the baseline's;
    ``mean_difference``: SNAP minus the baseline over the pairs; ``most``: SNAP above at more
    than half of them; ``equal_limit``: SNAP's test episodes as long as the baseline's (with a
    longer limit SNAP's test goals are easier to reach); ``seeds_used``: SNAP's seeds.
    """
    if "test_limit" not in curves.columns:
        curves = curves.assign(test_limit=np.nan)
    rows = []
    for plan, gp in curves.groupby("layout", sort=True):
        snap = gp[gp["method"] == "snap"]
        if snap.empty:
            continue
        common = int(gp.groupby(["method", "seed", "test_limit"], dropna=False)["steps"]
                     .max().min())
        base = {m: gp[gp["method"] == m] for m in ("her", "mapugr")}
        base = {m: g for m, g in base.items() if len(g)}
        b_lims = {m: sorted(set(g["test_limit"].dropna())) for m, g in base.items()}
        equal = {lim for v in b_lims.values() if len(v) == 1 for lim in v}
        readings = []
        for limit, gs in snap.groupby("test_limit", sort=True, dropna=False):
            readings.append(("equal limits" if limit in equal else "own limit", limit, gs))
        own_seeds = {frozenset(gs["seed"]) for r, _, gs in readings if r == "own limit"}
        for r, limit, gs in list(readings):
            if r == "equal limits":
                for seeds in own_seeds:
                    if seeds != frozenset(gs["seed"]) and seeds & set(gs["seed"]):
                        readings.append((READINGS[2], limit, gs[gs["seed"].isin(seeds)]))
        for reading, limit, gs in readings:
            pts = gs[gs["steps"] <= common].sort_values(["seed", "steps"])
            steps = pts["steps"].to_numpy(float)
            s = pts["success"].to_numpy(float)
            seeds = sorted(set(gs["seed"]))
            if len(seeds) > 1:
                where = "; ".join(f"seed {k}: " + " ".join(str(int(v)) for v in g["steps"])
                                  for k, g in pts.groupby("seed"))
            else:
                where = " ".join(str(int(v)) for v in steps)
            for m, gb in base.items():
                b = _mean_curve(gb, steps) if len(steps) else np.array([])
                rows.append({
                    "layout": plan, "baseline": METHOD_NAMES[m], "reading": reading,
                    "snap_test_limit": limit,
                    "baseline_test_limit": b_lims[m][0] if len(b_lims[m]) == 1 else np.nan,
                    "equal_limit": bool(not np.isnan(limit) and b_lims[m] == [limit]),
                    "common_steps": common, "snap_seeds": len(seeds),
                    "seeds_used": " ".join(str(int(k)) for k in seeds),
                    "baseline_seeds": int(gb["seed"].nunique()), "checkpoints": len(steps),
                    "checkpoint_steps": where,
                    "snap_success": " ".join(f"{v:.2f}" for v in s),
                    "baseline_success": " ".join(f"{v:.2f}" for v in b),
                    "above": int(np.sum(s > b + 1e-9)),
                    "equal": int(np.sum(np.abs(s - b) <= 1e-9)),
                    "mean_difference": float(np.mean(s - b)) if len(steps) else np.nan,
                    "most": bool(len(steps) and np.sum(s > b + 1e-9) > len(steps) / 2)})
    return pd.DataFrame(rows)


def _claim_a_lines(ca: pd.DataFrame, plans: list[str]) -> dict[str, list[str]]:
    """The report's claim (a) sentences per reading (:data:`READINGS`), each made from
    :func:`claim_a`'s rows: a line per plan and a count; the primary reading also names the
    plans it could not test."""
    said: dict[str, list[str]] = {r: [] for r in READINGS}
    if ca.empty:
        said[READINGS[0]].append("claim (a) untested: no SNAP curve beside a baseline's")
        return said
    for reading in READINGS:
        out = said[reading]
        sel = ca[ca["reading"] == reading]
        verdicts = {}
        for (plan, limit), g in sel.groupby(["layout", "snap_test_limit"], sort=False,
                                            dropna=False):
            n = int(g["checkpoints"].iloc[0])
            b_lim = " / ".join(f"{r.baseline} {_limit_text(r.baseline_test_limit)}"
                               for r in g.itertuples())
            seeds = str(g["seeds_used"].iloc[0])
            seeds_txt = f"seed{'s' if ' ' in seeds else ''} {seeds}"
            head = (f"{plan}, SNAP ({seeds_txt}) tested with {_limit_text(limit)}-step "
                    "episodes " + ("(its own limit; baselines " + b_lim + ": NOT an equal "
                                   "comparison)" if reading == "own limit" else
                                   "(as the baselines: equal limits)"))
            if n == 0:
                out.append(f"{head}: no SNAP checkpoint within the "
                           f"{int(g['common_steps'].iloc[0]):,} steps every method reached: "
                           "claim (a) untested")
                continue
            parts = [f"above {r.baseline} ({r.baseline_seeds} seed"
                     f"{'s' if r.baseline_seeds > 1 else ''}) at {r.above} of {n} (equal at "
                     f"{r.equal}; mean difference {r.mean_difference:+.2f})"
                     for r in g.itertuples()]
            held = bool(g["most"].all())
            verdicts.setdefault(plan, []).append(held)
            thin = " (on fewer than 3 checkpoints: weak evidence)" if n < 3 else ""
            out.append(f"{head}, at SNAP's checkpoints {g['checkpoint_steps'].iloc[0]} (up to "
                       f"{int(g['common_steps'].iloc[0]):,} steps, the most every method "
                       f"reached): SNAP {', '.join(parts)}: claim (a) "
                       f"{'holds' if held else 'does not hold'} on this plan{thin}")
        if reading == READINGS[0]:
            for plan in plans:
                if plan in set(ca["layout"]) and plan not in set(sel["layout"]):
                    lim = ca.loc[ca["layout"] == plan, "baseline_test_limit"].dropna()
                    out.append(f"{plan}: no SNAP curve with the baselines' "
                               f"{_limit_text(lim.iloc[0]) if len(lim) else 'unknown'}-step "
                               "test limit: claim (a) at equal limits untested on this plan")
        tested = [p for p in plans if p in verdicts]
        holds = [p for p in tested if all(verdicts[p])]
        label = {READINGS[0]: "at equal test limits",
                 READINGS[1]: "with SNAP at its own (longer) test limit",
                 READINGS[2]: "at equal test limits on the own-limit run's seeds only"}[reading]
        if tested:
            out.append(f"claim (a) {label}: holds on {len(holds)} of {len(tested)} plans"
                       + (f" ({', '.join(holds)})" if holds else "")
                       + (f"; does not hold on {', '.join(p for p in tested if p not in holds)}"
                          if len(holds) < len(tested) else ""))
        elif reading == READINGS[0]:
            out.append("claim (a) at equal test limits untested: no SNAP curve with the "
                       "baselines' test limit (benchmarks/section4.py --snap-learned "
                       "--eval-max-steps <the baselines' limit>)")
    return said


@dataclass(frozen=True)
class Section4Result:
    """What :func:`reproduce_section4` wrote."""

    out: Path
    files: tuple[str, ...]
    seconds: float
    claims: tuple[str, ...] = field(default_factory=tuple)


def _plot_fig7(curves: pd.DataFrame, path: Path) -> None:
    """Figure 7: every curve against environment steps; SNAP at the baselines' test limit
    solid, at any other limit faint dash-dot (both labelled with their limit); a grey line at
    the largest step count every curve of the plan reached (where claim (a) is read)."""
    import matplotlib.pyplot as plt

    from snap_behav.plots.base import save_figure

    if "test_limit" not in curves.columns:
        curves = curves.assign(test_limit=np.nan)
    plans = [p for p in PLANS if p in set(curves["layout"])] + sorted(
        set(curves["layout"]) - set(PLANS))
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
            limits.setdefault(METHOD_NAMES.get(m, m), set()).add(_limit_text(limit))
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
                    label=f"{METHOD_NAMES.get(m, m)}, {_limit_text(limit)}-step tests"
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


def _plot_fig6(t1: pd.DataFrame, path: Path) -> None:
    import matplotlib.pyplot as plt

    from snap_behav.plots.base import save_figure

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
    curves = figure7_curves(folder)
    t1 = table1(folder)
    final = figure7_final(curves)
    ca = claim_a(curves)
    metas = _metas(folder)
    files = []
    t1.to_csv(out / "tables" / "table1.csv", index=False)
    final.to_csv(out / "tables" / "figure7_final.csv", index=False)
    curves.to_csv(out / "tables" / "figure7_curves.csv", index=False)
    ca.to_csv(out / "tables" / "claim_a.csv", index=False)
    files += ["tables/table1.csv", "tables/figure7_final.csv", "tables/figure7_curves.csv",
              "tables/claim_a.csv"]
    _plot_fig7(curves, out / "figures" / "fig7_success.png")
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
    plans = [p for p in PLANS if p in set(curves["layout"])] + sorted(
        set(curves["layout"]) - set(PLANS))
    a_lines, b_lines = _claim_a_lines(ca, plans), _claim_b(t1)
    claims = tuple(c for r in READINGS for c in a_lines[r]) + tuple(b_lines)
    _write_html(out / "report.html", t1, final, ca, a_lines, b_lines, files, metas, curves)
    files.append("report.html")
    manifest = {"study": "section4", "source": str(folder), "command": command,
                "inputs": sorted(str(p.relative_to(folder)) for p in folder.rglob("*")
                                 if p.is_file()),
                "runs": metas, "claims": list(claims), "files": files,
                "note": "no training here: the shipped runs' numbers; paper rows labelled "
                        "source=paper (1 M steps); every ours row states its map, steps, limit"}
    (out / "manifest.json").write_text(json.dumps(manifest, indent=1, default=str))
    files.append("manifest.json")
    return Section4Result(out, tuple(files), time.perf_counter() - t0, claims)


def _claim_b(t1: pd.DataFrame) -> list[str]:
    """Claim (b): SNAP's success at 80 m at least 0.8 of its success at 20 m, per learned-map
    Table 1 reading (when, test limit); the given-map row is a labelled reference only."""
    out = []
    verdicts = []
    ours = t1[(t1["source"] == "ours") & (t1["method"] == "SNAP")]
    for (mp, when, limit), g in ours.groupby(["map", "when", "max_steps"], sort=True):
        s = g.set_index("distance_m")["mean"]
        if 20 in s and 80 in s:
            ratio = s[80] / s[20] if s[20] > 0 else np.nan
            if mp == "given-map":  # not the paper's measurement: a reference, not the claim
                out.append(f"reference only, SNAP given-map (true map, no training, "
                           f"{int(limit):,}-step limit): success 80 m / 20 m = "
                           f"{s[80]:.2f} / {s[20]:.2f}")
                continue
            held = bool(s[20] > 0 and s[80] >= 0.8 * s[20])
            verdicts.append(held)
            steps = int(g["train_steps"].median())
            out.append(f"SNAP learned-map ({when}, {steps:,} steps, {int(limit):,}-step test "
                       f"limit): success 80 m / 20 m = {s[80]:.2f} / {s[20]:.2f} (ratio "
                       f"{ratio:.2f}): claim (b) {'holds' if held else 'does not hold'}")
    if not verdicts:
        out.append("claim (b) untested: no learned-map SNAP row at 20 and 80 m")
    else:
        out.append(f"claim (b): holds in {sum(verdicts)} of {len(verdicts)} learned-map "
                   "readings")
    return out


def _table_html(df: pd.DataFrame) -> str:
    """An escaped HTML table; a float column whose values are all whole numbers (counts,
    steps, limits) is written as integers, other floats with 3 decimals."""
    rates = {"mean", "std", "final_success", "success_at_common_steps", "mean_difference"}
    whole = {c for c in df.columns if df[c].dtype.kind == "f" and c not in rates
             and np.all(np.isnan(df[c]) | (df[c] == np.round(df[c])))}
    head = "".join(f"<th>{html.escape(str(c))}</th>" for c in df.columns)
    body = []
    for r in df.itertuples(index=False):
        cells = []
        for c, v in zip(df.columns, r, strict=True):
            if isinstance(v, float):
                v = ("" if np.isnan(v) else f"{int(v):,}" if c in whole
                     else f"{v:.3f}" if abs(v) < 1000 else f"{v:,.0f}")
            elif isinstance(v, (int, np.integer)) and not isinstance(v, (bool, np.bool_)):
                v = f"{int(v):,}"
            cells.append(f"<td>{html.escape(str(v))}</td>")
        body.append("<tr>" + "".join(cells) + "</tr>")
    return f"<table><tr>{head}</tr>{''.join(body)}</table>"


def _runs_table(metas: dict) -> pd.DataFrame:
    """One row per recorded run (meta file): steps, wall and evaluation seconds, test limit,
    commit: "state the steps and wall time" (issue 14, item 5)."""
    rows = []
    for key, v in sorted(metas.items()):
        runs = v.get("runs") if isinstance(v.get("runs"), dict) else None
        method = v.get("method", "snap" if "snap" in key else "")
        common = {"file": f"meta_{key}.json" if "/" not in key else
                  "{}/meta_{}.json".format(*key.split("/", 1)),
                  "method": METHOD_NAMES.get(method, method), "plan": v.get("plan", "antmaze"),
                  "seed": v.get("seed"), "map": v.get("map", "learned-map" if method != "snap"
                                                      else "given-map"),
                  "test_limit": _test_limit(v, method) if method else np.nan,
                  "commit": v.get("commit", "")}
        if runs:
            for run, r in runs.items():  # a run without test episodes has no test limit
                rows.append({**common, "run": run, "steps": r.get("steps"),
                             "wall_s": r.get("wall_s"), "eval_s": r.get("eval_s"),
                             "test_limit": common["test_limit"] if r.get("eval_s")
                             else np.nan})
        else:
            if common["map"] == "given-map":
                common["test_limit"] = v.get("max_steps", np.nan)
            rows.append({**common, "run": "", "steps": v.get("steps", 0),
                         "wall_s": v.get("wall_s"), "eval_s": v.get("eval_s")})
    return pd.DataFrame(rows)


def _limits_said(curves: pd.DataFrame) -> str:
    out = []
    for m in ("her", "mapugr", "snap"):
        lim = sorted(set(curves.loc[curves["method"] == m, "test_limit"].dropna()))
        if lim:
            out.append(f"{METHOD_NAMES[m]} {' and '.join(f'{int(v):,}' for v in lim)}")
    return "; ".join(out) or "not recorded"


def _write_html(path: Path, t1: pd.DataFrame, final: pd.DataFrame, ca: pd.DataFrame,
                a_lines: dict[str, list[str]], b_lines: list[str], files: list[str],
                metas: dict,
                curves: pd.DataFrame) -> None:
    e = html.escape
    snap_meta = {k: v for k, v in metas.items()
                 if k.rsplit("/", 1)[-1].startswith("snap_") and k != "snap_given"}
    budget = [f"{k}: {v.get('episodes')} episodes x (<= {v.get('max_steps_per_episode')} "
              f"exploration + {v.get('ppo_steps_per_episode')} PPO steps), test limit "
              f"{v.get('eval_max_steps')} steps" for k, v in sorted(snap_meta.items())]
    figs = "".join(f'<figure><img src="{e(f)}" style="max-width:100%"><figcaption>{e(f)}'
                   "</figcaption></figure>" for f in files if f.endswith(".png"))
    primary, beside, same_seeds = (a_lines[r] for r in READINGS)
    ca_show = ca.drop(columns=["common_steps"], errors="ignore")
    parts = [
        "<!doctype html><html><head><meta charset='utf-8'><title>SNAP section 4 (ours vs "
        "paper)</title><style>body{font-family:sans-serif;max-width:1100px;margin:auto}"
        "table{border-collapse:collapse;font-size:13px;display:block;overflow-x:auto}"
        "td,th{border:1px solid #aaa;padding:2px 6px}</style></head><body>",
        "<h1>SNAP paper, section 4: our runs beside the paper's numbers</h1>",
        "<p><b>Read first.</b> Rows with source <i>paper</i> are the paper's (policies trained "
        "1 M steps). Ours are far smaller budgets on a shared 2-core CPU (steps in every row). "
        "<i>learned-map</i>: the method learnt the plan itself (HER, MAP-UGR, SNAP's Algorithm 1 "
        "from a random initialisation with the paper's observation). <i>given-map</i>: SNAP with "
        "the shipped portable controller and the plan's true SR / ARR / subgoals: not the "
        "paper's measurement, shown for reference only. Test-episode limits in our 0.5 m steps "
        f"(from the runs' meta files): {e(_limits_said(curves))}. The paper gave HER / MAP-UGR "
        "200 one-cell steps (400 of ours) and SNAP 3,000 (6,000 of ours); claim (a) is read "
        "first with SNAP's test episodes as long as the baselines' (equal limits), and SNAP at "
        "its own longer limit is shown beside it, labelled.</p>",
        "<h2>The paper's claims on our runs</h2>",
        "<h3>(a) At equal environment steps SNAP's success is above HER's and MAP-UGR's for most"
        " of training: equal test limits (the primary reading)</h3><ul>",
        "".join(f"<li>{e(c)}</li>" for c in primary) or "<li>no equal-limit reading</li>",
        "</ul><h3>(a) beside it: SNAP at its own test limit (not an equal comparison)</h3><ul>",
        "".join(f"<li>{e(c)}</li>" for c in beside) or "<li>none</li>",
        "</ul><h3>(a) at equal test limits on the own-limit run's seeds only (so it differs "
        "from the reading above by the limit alone)</h3><ul>",
        "".join(f"<li>{e(c)}</li>" for c in same_seeds) or "<li>none (the same seeds)</li>",
        "</ul><p>Per checkpoint (SNAP's own checkpoints, every seed's as measured, within the "
        "steps every curve reached; the baselines' seed-mean curves interpolated there):</p>",
        _table_html(ca_show),
        "<h3>(b) SNAP's success at 80 m is at least 0.8 of its success at 20 m (Table 1)</h3>"
        "<ul>", "".join(f"<li>{e(c)}</li>" for c in b_lines), "</ul>",
        "<h2>Table 1 (Ant Maze)</h2>", _table_html(t1),
        "<h2>Figure 7: last checkpoint per method, plan and test limit</h2>",
        _table_html(final),
        "<h2>Runs: steps reached and wall time</h2><p>Wall times on 2 shared cores, often "
        "loaded by other jobs: upper bounds. SNAP's steps are exploration + PPO environment "
        "steps (evaluation not counted, as for the baselines).</p>",
        _table_html(_runs_table(metas)),
        "<h2>SNAP learned-map budgets</h2><ul>",
        "".join(f"<li>{e(b)}</li>" for b in budget), "</ul>",
        "<h2>Figures</h2>", figs,
        "<h2>Regenerate the runs</h2><pre>", e(REGENERATE), "</pre></body></html>"]
    path.write_text("".join(parts))
