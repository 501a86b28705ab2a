"""MAGELLAN seek trips compared: human vs SNAP agent vs shortest street path, per trip and town.

Computed from the analysis's per-trial metrics only (``path_length_m``, ``shortest_length_m``,
``start_x`` / ``start_y``); :mod:`snap_behav.study.magellan` runs the study and writes the tables.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pandas as pd

#: Agents started at a human trip's start belong to that trip when their first sample lies
#: within this distance (m) of the trip's first sample.
START_MATCH_M = 0.5


def street_path_tables(trials: pd.DataFrame, block_m: float) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Human vs agent vs shortest street path per MAGELLAN seek trip, and per town.

    Built from the analysis's per-trial metrics (``path_length_m``, ``shortest_length_m``,
    ``start_x``/``start_y``): each human trip is paired with the agent trials of the same town and
    task that were started at it: by ``like_subject``/``like_trial`` when the agent trials carry
    them (the agent's ``like`` mode), else those whose first sample lies within
    :data:`START_MATCH_M` of the trip's. Ratios (path / shortest) are scale-free; metres
    follow the stated ``block_m``.

    Returns
    -------
    trips, towns
        One row per human trip; one row per town plus an ``all`` row (medians).
    """
    hum = trials[trials["source"] == "human"]
    ag = trials[trials["source"] == "agent"]
    rows = []
    for r in hum.itertuples(index=False):
        a = ag[(ag["layout"] == r.layout) & (ag["task"] == r.task)]
        if "like_subject" in a.columns and a["like_subject"].notna().any():
            a = a[(a["like_subject"].astype(str) == str(r.subject))
                  & (a["like_trial"].astype("Int64") == int(r.trial))]
        elif len(a):
            d = np.hypot(a["start_x"].to_numpy() - r.start_x, a["start_y"].to_numpy() - r.start_y)
            a = a[d <= START_MATCH_M]
        rows.append({
            "layout": r.layout, "task": r.task, "subject": r.subject,
            "shortest_m": r.shortest_length_m, "human_m": r.path_length_m,
            "agent_m": float(a["path_length_m"].mean()) if len(a) else np.nan,
            "n_agents": int(len(a)),
            # a trip that starts inside the goal radius has no shortest path (0 m): no ratio
            "human_ratio": (r.path_length_m / r.shortest_length_m
                            if r.shortest_length_m > 0 else np.nan),
            "agent_ratio": (float((a["path_length_m"] / a["shortest_length_m"].where(
                a["shortest_length_m"] > 0)).mean()) if len(a) else np.nan),
            "human_reached_goal": bool(r.reached_goal),
            "agent_reached_goal_pct": (100.0 * float(a["reached_goal"].mean())
                                       if len(a) else np.nan),
        })
    trips = pd.DataFrame(rows)
    if not len(trips):
        return trips, trips

    def summary(g: pd.DataFrame, layout: str) -> dict[str, Any]:
        return {"layout": layout, "trips": int(len(g)), "participants": int(g.subject.nunique()),
                "median shortest (m)": g.shortest_m.median(),
                "median human (m)": g.human_m.median(), "median agent (m)": g.agent_m.median(),
                "median human / shortest": g.human_ratio.median(),
                "median agent / shortest": g.agent_ratio.median(),
                "human reached goal (%)": 100.0 * g.human_reached_goal.mean(),
                "agent reached goal (%)": g.agent_reached_goal_pct.mean()}

    towns = [summary(g, lay) for lay, g in trips.groupby("layout", sort=True)]
    towns.append(summary(trips, "all"))
    out = pd.DataFrame(towns)
    out.attrs["block_m"] = block_m
    return trips, out
