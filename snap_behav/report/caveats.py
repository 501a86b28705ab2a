"""The report's caveats, built from the data of the run (no fixed text).

:func:`data_caveats` is the one place caveats are made: each entry is a function of what was
compared (the analysis's per-trial metrics, the agents' trials table, the importer's report, the
layouts, the parameters) and appears only when the data call for it. Other issues add their
entries here, as a new ``_caveat_*`` function listed in :data:`CAVEAT_BUILDERS`.

:func:`agent_goal_shortfalls` (issue 13, item 5) is also what ``snap-behav compare`` prints as a
warning line.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd

from snap_behav.layouts.model import Layout

#: A task is flagged when fewer than this share of its agents reached the goal.
AGENT_GOAL_MIN_PCT = 95.0
#: A task is flagged when a source has fewer trials than this on it.
MIN_TRIALS_PER_SOURCE = 10


@dataclass(frozen=True)
class CaveatInputs:
    """What a run knows when it writes its report (every field optional but ``trials``).

    Attributes
    ----------
    trials
        The analysis's per-trial metrics (``snap_behav.analysis.metrics.trial_metrics``); None
        when the run's analysis gave none (then only the entries that need no trials appear).
    agent_trials
        The agents' own trials table (``simulate_agents``: ``reached_goal``, ``timed_out``), when
        there is one; the goal-rate check reads it, else ``trials``.
    layouts
        The compared layouts.
    import_report
        The humans importer's report (``ImportResult.report``) when raw logs were imported.
    rates
        The analysis's ``rates`` table (with the paper's ``paper_pct``).
    overlap_tolerance
        The A* overlap tolerance used (m).
    agents_simulated
        True when the agents were simulated in this run (their parameters are ours).
    agent_starts
        ``(layout, task) -> "human"`` for the tasks whose agents started at the human trials'
        own first samples; other tasks started at the task's start.
    start_adjustments
        ``(layout, task) -> (moved, skipped, largest move in m)``: human first samples off the
        free training grid that the agents' starts moved onto it or skipped
        (``snap_behav.agent.simulate.starts_like``).
    human_trials
        The humans' own trials table (the importer's, or the one stored beside a trajectories
        table), when there is one; its ``task_by_rule`` flag marks trials whose task came from
        the mapping's ``ids.task_by_goal`` rule.
    task_warnings
        One line per compared task whose door change changes nothing
        (:func:`snap_behav.layouts.taskcheck.task_warnings`).
    """

    trials: pd.DataFrame | None
    agent_trials: pd.DataFrame | None = None
    layouts: Sequence[Layout] = ()
    import_report: dict[str, Any] | None = None
    rates: pd.DataFrame | None = None
    overlap_tolerance: float | None = None
    agents_simulated: bool = False
    agent_starts: dict[tuple[str, str], str] = field(default_factory=dict)
    start_adjustments: dict[tuple[str, str], tuple[int, int, float]] = field(
        default_factory=dict)
    human_trials: pd.DataFrame | None = None
    task_warnings: Sequence[str] = ()


def _tasks_text(items: Sequence[str]) -> str:
    return "; ".join(items)


def _by_task(df: pd.DataFrame) -> pd.core.groupby.DataFrameGroupBy:
    return df.groupby(["layout", "task"], sort=True)


def agent_goal_shortfalls(trials: pd.DataFrame | None, agent_trials: pd.DataFrame | None = None,
                          min_pct: float = AGENT_GOAL_MIN_PCT) -> list[tuple[str, str, float, int]]:
    """``(layout, task, percent reached, n)`` of every task where fewer than ``min_pct`` % of the
    agents reached the goal: from the agents' trials table when it has ``reached_goal`` (the
    simulation's own record), else from the analysis's trials (``source == "agent"``)."""
    src = agent_trials if (agent_trials is not None and len(agent_trials)
                           and "reached_goal" in agent_trials) else None
    if src is None:
        if trials is None or not len(trials):
            return []
        src = trials[trials["source"] == "agent"]
    if not len(src):
        return []
    out = []
    for (layout, task), g in _by_task(src):
        pct = 100.0 * float(g["reached_goal"].astype(bool).mean())
        if pct < min_pct:
            out.append((str(layout), str(task), pct, int(len(g))))
    return out


def shortfall_line(shortfalls: Sequence[tuple[str, str, float, int]]) -> str:
    """The warning ``compare`` prints (empty when there is none)."""
    if not shortfalls:
        return ""
    return (f"warning: fewer than {AGENT_GOAL_MIN_PCT:g}% of agents reached the goal on "
            + ", ".join(f"{lay} {task} ({pct:.1f}% of {n})" for lay, task, pct, n in shortfalls))


def _source_name(src: str) -> str:
    return {"agent": "SNAP agents", "human": "humans"}.get(src, src)


def _caveat_agent_goal(d: CaveatInputs) -> list[str]:
    short = agent_goal_shortfalls(d.trials, d.agent_trials)
    if not short:
        return []
    return [f"Fewer than {AGENT_GOAL_MIN_PCT:g}% of the SNAP agents reached the goal on "
            f"{len(short)} task(s): " + _tasks_text(
                [f"{lay} {task} {pct:.1f}% of {n}" for lay, task, pct, n in short])
            + ". Their path lengths and overlaps mix finished trips with time-outs (a "
              "time-out's trip is its whole path)."]


def _caveat_timeouts(d: CaveatInputs) -> list[str]:
    out = []
    t = d.trials
    for src in sorted(t["source"].unique()):
        sub = t[t["source"] == src]
        items = []
        for (lay, task), g in _by_task(sub):
            k = int((~g["reached_goal"].astype(bool)).sum())
            if k:
                items.append(f"{lay} {task} {k}/{len(g)}")
        if items:
            out.append(f"{_source_name(src)} that did not reach the goal within the time limit "
                       f"(per task): {_tasks_text(items)}.")
    return out


def _caveat_few_trials(d: CaveatInputs) -> list[str]:
    t = d.trials
    counts = t.groupby(["layout", "task", "source"]).size()
    items = [f"{lay} {task} {_source_name(src)} {int(n)}" for (lay, task, src), n in counts.items()
             if n < MIN_TRIALS_PER_SOURCE]
    if not items:
        return []
    return [f"Fewer than {MIN_TRIALS_PER_SOURCE} trials per source on: {_tasks_text(items)}; "
            "their per-task statistics are weak."]


def _caveat_synthetic(d: CaveatInputs) -> list[str]:
    t = d.trials
    syn = t[t["synthetic"].astype(bool)]
    if not len(syn):
        return []
    parts = [f"{_source_name(s)} {len(g)} of {int((t['source'] == s).sum())} trials"
             for s, g in syn.groupby("source")]
    return [f"SYNTHETIC inputs: {', '.join(parts)} are generated, not recorded; nothing about "
            "human behaviour follows from them."]


def _caveat_stand_in(d: CaveatInputs) -> list[str]:
    names = [lay.name for lay in d.layouts if lay.approximation]
    if not names:
        return []
    return [f"Stand-in plan(s): {', '.join(names)} approximate the real building; lengths and "
            "rates on them are not the paper's building's."]


def _caveat_import(d: CaveatInputs) -> list[str]:
    rep = d.import_report
    if not rep:
        return []
    reasons = {k: int(v) for k, v in (rep.get("reasons") or {}).items() if k != "ok" and v}
    if not reasons:
        return []
    total = sum(reasons.values())
    return [f"The importer set aside {total} human sample row(s): "
            + ", ".join(f"{k} {v}" for k, v in sorted(reasons.items()))
            + " (trajectories/humans.quarantine, if written)."]


def _caveat_after_goal(d: CaveatInputs) -> list[str]:
    t = d.trials
    if "after_goal_m" not in t:
        return []
    out = []
    for src in sorted(t["source"].unique()):
        sub = t[(t["source"] == src) & (t["after_goal_m"] > 1e-9)]
        if len(sub):
            out.append(f"{_source_name(src)}: {len(sub)} of {int((t['source'] == src).sum())} "
                       f"trials go on after entering the goal radius (median "
                       f"{sub['after_goal_m'].median():.2f} m, up to "
                       f"{sub['after_goal_m'].max():.2f} m); that part is kept in the "
                       "trajectories and reported as after_goal_m, not counted in path length.")
    return out


def _caveat_off_area(d: CaveatInputs) -> list[str]:
    t = d.trials
    if "off_area_samples" not in t:
        return []
    out = []
    for src in sorted(t["source"].unique()):
        sub = t[(t["source"] == src) & (t["off_area_samples"] > 0)]
        if len(sub):
            ratio = sub["excess_ratio"]
            low = int((ratio < 1).sum())
            out.append(f"{_source_name(src)}: {len(sub)} trials have samples outside the "
                       "test-time free area (wall tolerance or a closed door)"
                       + (f"; {low} of them have an excess ratio below 1" if low else "")
                       + ".")
    return out


def _caveat_starts(d: CaveatInputs) -> list[str]:
    out = []
    items = [f"{lay} {task}" for (lay, task), how in sorted(d.agent_starts.items())
             if how == "human"]
    if items:
        out.append(f"Agents started at the human trials' own first samples on "
                   f"{_tasks_text(items)} (the humans' starts differ from the task's start by "
                   "more than the goal radius); on the other tasks at the task's start.")
    adj = sorted(d.start_adjustments.items())
    moved = sum(v[0] for _, v in adj)
    skipped = sum(v[1] for _, v in adj)
    if moved or skipped:
        largest = max((v[2] for _, v in adj if v[0]), default=0.0)
        out.append(
            f"{moved + skipped} human trial start(s) lie off the free grid of the training "
            f"layout: {moved} moved to the nearest free cell centre (up to {largest:.2f} m), "
            f"{skipped} skipped (no agent starts there; farther than the snap distance) - per "
            "task: " + _tasks_text([f"{lay} {task} {a} moved / {b} skipped"
                                    for (lay, task), (a, b, _) in adj]) + ".")
    return out


def _caveat_task_rule(d: CaveatInputs) -> list[str]:
    """Trials whose task was assigned by ``ids.task_by_goal`` (issue 15 item 4)."""
    ht = d.human_trials
    rule = (d.import_report or {}).get("task_by_goal") or {}
    if ht is None or "task_by_rule" not in ht or not ht["task_by_rule"].astype(bool).any():
        return []
    flagged = ht[ht["task_by_rule"].astype(bool)]
    per = [f"{lay} {task} {len(g)}" for (lay, task), g in _by_task(flagged)]
    within = (f", within {float(rule['within_m']):g} m" if rule.get("within_m") is not None
              else "")
    aside = int(rule.get("rows_without_goal", 0) or 0)
    return [f"{len(flagged)} of {len(ht)} human trials had no task id: their task was assigned "
            f"by a rule (the task whose goal is nearest to the trial's last sample{within}) on "
            f"{_tasks_text(per)}. Their reached-goal rate is high by construction (a trial is "
            "kept only where it ended near a goal) and says nothing about wayfinding success; "
            "their starts are their own first samples."
            + (f" {aside} sample row(s) of trials that ended near no goal were set aside."
               if aside else "")]


def _caveat_task_changes(d: CaveatInputs) -> list[str]:
    """Detour / shortcut tasks whose door change changes nothing (stranger check s8, item 4)."""
    if not d.task_warnings:
        return []
    return [f"{len(d.task_warnings)} door change(s) of the compared tasks change nothing, so "
            "those tasks' detour / shortcut rates measure no detour or shortcut: "
            + _tasks_text(d.task_warnings) + "."]


def _caveat_paper(d: CaveatInputs) -> list[str]:
    out = []
    rates = d.rates
    has_paper = rates is not None and len(rates) and rates["paper_pct"].notna().any()
    if has_paper:
        out.append("The paper's numbers are shown beside ours, never replaced by them; no "
                   "parameter was fitted to the paper's human columns.")
        hs = rates[(rates["source"] == "human") & (rates["rate"] == "shortcut_taken")
                   & rates["paper_pct"].notna()]
        if len(hs):
            out.append(f"The paper's {float(hs['paper_pct'].iloc[0]):g}% human shortcut rate is "
                       "9/14, not a share of its 27 participants; it is shown for reference only.")
    if d.agents_simulated:
        out.append("The paper leaves gamma, tau, the reward-prediction-error threshold, the BVC "
                   "parameters and the walking speed unstated: the values used are listed under "
                   "Methods.")
    if d.overlap_tolerance is not None and "overlap_pct" in d.trials:
        out.append(f"A* overlap is the share of a trip's length within {d.overlap_tolerance:g} m "
                   "of the smoothed A* path on the task's test-time layout; the paper does not "
                   "state its tolerance.")
    return out


#: The caveat builders, in report order.
CAVEAT_BUILDERS: tuple[Callable[[CaveatInputs], list[str]], ...] = (
    _caveat_synthetic, _caveat_stand_in, _caveat_task_changes, _caveat_agent_goal,
    _caveat_timeouts,
    _caveat_few_trials, _caveat_task_rule, _caveat_starts, _caveat_after_goal, _caveat_off_area,
    _caveat_import, _caveat_paper,
)


_WITHOUT_TRIALS = (_caveat_stand_in, _caveat_import, _caveat_starts, _caveat_agent_goal,
                   _caveat_task_rule, _caveat_task_changes)


def data_caveats(inputs: CaveatInputs) -> list[str]:
    """Every caveat the run's data call for, in :data:`CAVEAT_BUILDERS` order."""
    out: list[str] = []
    needs_trials = inputs.trials is None or not len(inputs.trials)
    for build in CAVEAT_BUILDERS:
        if needs_trials and build not in _WITHOUT_TRIALS:
            continue
        out.extend(build(inputs))
    return out


def ratio_summary(trials: pd.DataFrame) -> pd.DataFrame:
    """Median / minimum excess ratio and the count below 1 per layout and source (the note of
    issue 15)."""
    t = trials[np.isfinite(trials["excess_ratio"])]
    g = t.groupby(["layout", "source"])["excess_ratio"]
    return pd.DataFrame({"n": g.size(), "median": g.median(), "min": g.min(),
                         "below_1": g.apply(lambda s: int((s < 1 - 1e-6).sum()))}).reset_index()
