"""The paper's group tables from per-trial metrics: Table 2 (path length), Table 3 (A* overlap)
and the detour / shortcut rates, each beside the paper's value (:mod:`snap_behav.paper`).

Each builder returns a :class:`ResultTable`: a tidy long frame (one row per layout x task x
source, plus the "Average" rows) and a caption. A table built from synthetic trials says so in
its ``synthetic`` column and in its caption.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from snap_behav import paper

AVERAGE = "Average"
SYNTHETIC_CAPTION = ("SYNTHETIC data: this table was computed from generated trajectories, "
                     "not from real participants.")


@dataclass(frozen=True)
class ResultTable:
    """A results table: ``data`` (tidy), its ``name`` (file stem) and ``caption``."""

    name: str
    data: pd.DataFrame
    caption: str

    @property
    def synthetic(self) -> bool:
        """True when the table has a ``synthetic`` column and any of its rows is synthetic."""
        return bool("synthetic" in self.data and self.data["synthetic"].astype(bool).any())


def _caption(text: str, data: pd.DataFrame) -> str:
    syn = "synthetic" in data and data["synthetic"].astype(bool).any()
    return f"{text}\n{SYNTHETIC_CAPTION}" if syn else text


def _task_order(tasks) -> list[str]:
    def key(t: str):
        return (0, paper.TASKS.index(t)) if t in paper.TASKS else (1, t)
    return sorted(set(tasks), key=key)


def group_summary(trials: pd.DataFrame, metric: str, *, scale: float = 1.0) -> pd.DataFrame:
    """Mean and SD (ddof = 1) of ``metric`` per (layout, task, source), with "Average" rows.

    The "Average" row of a (layout, source) is the mean of its task means and the SD of those
    task means with ddof = 0: the rule that reproduces every column of the paper's Table 2.
    NaN values (trials without an A* reference) are left out and counted in ``n_missing``.
    """
    v = trials[metric].astype(float) * scale
    df = trials.assign(_v=v)
    g = df.groupby(["layout", "task", "source"], sort=False)
    out = g.agg(n=("_v", "count"), n_missing=("_v", lambda s: int(s.isna().sum())),
                mean=("_v", "mean"), sd=("_v", lambda s: float(s.std(ddof=1)) if s.count() > 1
                                         else np.nan),
                synthetic=("synthetic", "any")).reset_index()
    avg = (out.groupby(["layout", "source"], sort=False)
           .agg(n=("n", "sum"), n_missing=("n_missing", "sum"),
                mean=("mean", lambda s: paper.average_row(s.dropna())[0] if s.count() else np.nan),
                sd=("mean", lambda s: paper.average_row(s.dropna())[1] if s.count() else np.nan),
                synthetic=("synthetic", "any"))
           .reset_index().assign(task=AVERAGE))
    out = pd.concat([out, avg[out.columns]], ignore_index=True)
    order = {t: i for i, t in enumerate(_task_order(out.loc[out.task != AVERAGE, "task"]))}
    order[AVERAGE] = len(order)
    out = (out.assign(_o=out["task"].map(order))
           .sort_values(["layout", "_o", "source"], kind="mergesort")
           .drop(columns="_o").reset_index(drop=True))
    out["synthetic"] = out["synthetic"].astype(bool)
    return out


def table2(trials: pd.DataFrame) -> ResultTable:
    """Table 2: path length (m), mean +- SD per layout x task x source, beside the paper's."""
    s = group_summary(trials, "path_length_m")
    vals = [paper.table2_value(r.layout, r.task, r.source) for r in s.itertuples()]
    s["paper_mean"] = [v[0] if v else np.nan for v in vals]
    s["paper_sd"] = [v[1] if v else np.nan for v in vals]
    cap = _caption("Table 2: path length (m), mean +- SD per task (SD ddof = 1); the Average row "
                   "is the mean of the task means +- their SD (ddof = 0). Paper values from "
                   f"{paper.CITATION}.", s)
    return ResultTable("table2_path_length", s, cap)


def table3(trials: pd.DataFrame) -> ResultTable:
    """Table 3: A* overlap (%), mean per layout x task x source, beside the paper's."""
    s = group_summary(trials, "overlap_pct")
    s["paper_pct"] = [paper.table3_value(r.layout, r.task, r.source) for r in s.itertuples()]
    s["paper_pct"] = s["paper_pct"].astype(float)
    cap = _caption("Table 3: share of the path within the tolerance of the A* path (%), mean "
                   "(+- SD) per task; the Average row is the mean of the task means. Paper values "
                   f"from {paper.CITATION}.", s)
    return ResultTable("table3_astar_overlap", s, cap)


def rates(trials: pd.DataFrame) -> ResultTable:
    """Reached-goal, detour-success (detour tasks) and shortcut (shortcut tasks) rates in %.

    One row per layout x task x source, and one pooled row per source over all layouts' tasks of
    each kind (the paper quotes pooled rates only: 99 % detour and 99.5 % shortcut for the agent,
    64.28 % shortcut for humans).
    """
    df = trials.copy()
    rows = []
    for (layout, task, source), g in df.groupby(["layout", "task", "source"], sort=True):
        kind = str(g["kind"].iloc[0])
        rows.append(_rate_row(layout, task, source, kind, g))
    # the paper's pooled rates stand beside a pool of the paper's own layouts only (not a
    # user's plan, nor a pool that mixes one in)
    papers = {str(k[0]).lower() for k in paper.TABLE2}
    for (source, kind), g in df.groupby(["source", "kind"], sort=True):
        if kind in ("detour", "shortcut"):
            own = bool(set(g["layout"].astype(str).str.lower()) <= papers)
            rows.append(_rate_row("all", f"all {kind}", source, kind, g, with_paper=own))
    out = pd.DataFrame(rows)
    if len(out):
        order = {t: i for i, t in enumerate(_task_order(out["task"]))}
        out = (out.assign(_l=out["layout"].eq("all"), _o=out["task"].map(order))
               .sort_values(["_l", "layout", "_o", "source"], kind="mergesort")
               .drop(columns=["_l", "_o"]).reset_index(drop=True))
    cap = _caption("Rates (%): reached the goal within the time limit; detour success (detour "
                   "tasks: reached the goal with the door blocked); shortcut taken (shortcut "
                   "tasks: crossed the opened door). Paper values are pooled over both layouts "
                   f"({paper.CITATION}).", out if len(out) else df)
    return ResultTable("rates", out, cap)


def _pct(s: pd.Series) -> float:
    s = s.dropna().astype(float)
    return float(100.0 * s.mean()) if len(s) else np.nan


def _rate_row(layout: str, task: str, source: str, kind: str, g: pd.DataFrame,
              with_paper: bool = False) -> dict:
    rate = {"detour": "detour_success", "shortcut": "shortcut_taken"}.get(kind)
    value = _pct(g[rate]) if rate else np.nan
    # the paper quotes pooled rates only: beside the pooled rows, never a single layout's
    pv = paper.rate_value(source, rate) if rate and layout == "all" and with_paper else None
    return {
        "layout": layout, "task": task, "source": source, "kind": kind, "n": int(len(g)),
        "reached_goal_pct": _pct(g["reached_goal"]),
        "rate": rate or "", "rate_pct": value,
        "paper_pct": np.nan if pv is None else pv,
        "synthetic": bool(g["synthetic"].any()),
    }


def wide(table: ResultTable, *, decimals: int = 2) -> pd.DataFrame:
    """The paper's layout of a Table 2 / 3: one row per task, a column per layout x source
    ("ours" and "paper" side by side) and a ``synthetic`` column."""
    d = table.data
    pct = "paper_pct" in d
    rows = []
    for task in [*_task_order(d.loc[d.task != AVERAGE, "task"]), AVERAGE]:
        sub = d[d.task == task]
        if not len(sub):
            continue
        row = {"task": task}
        for r in sub.itertuples():
            col = f"{r.layout} {r.source}"
            row[col] = _pm(r.mean, r.sd, decimals) + ("%" if pct else "")
            if pct:
                row[f"{col} (paper)"] = "" if np.isnan(r.paper_pct) else f"{r.paper_pct:.0f}%"
            else:
                row[f"{col} (paper)"] = ("" if np.isnan(r.paper_mean)
                                         else _pm(r.paper_mean, r.paper_sd, 2))
        row["synthetic"] = "yes" if sub["synthetic"].any() else "no"
        rows.append(row)
    out = pd.DataFrame(rows).fillna("")
    # a layout the paper did not study (a user's plan, a MAGELLAN town) has no paper column
    empty = [c for c in out.columns if c.endswith("(paper)") and not out[c].astype(bool).any()]
    return out.drop(columns=empty)


def _pm(mean: float, sd: float, decimals: int) -> str:
    if np.isnan(mean):
        return "n/a"
    return f"{mean:.{decimals}f}" + ("" if np.isnan(sd) else f" ± {sd:.{decimals}f}")
