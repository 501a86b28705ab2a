"""Caveats built from the data (issue 15 item 3; issue 13 item 5), agents started where the
humans started (issue 15 item 2), and compare's warning line."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from snap_behav.catalog import load_venue
from snap_behav.io.tables import write_trajectories
from snap_behav.report.caveats import (
    CaveatInputs,
    agent_goal_shortfalls,
    data_caveats,
    shortfall_line,
)
from snap_behav.study.compare import agent_starts, simulate_side

from .standins import noisy_astar_table


def _trials(rows):
    """Per-trial metrics rows: (layout, task, source, reached, after_goal_m, synthetic)."""
    return pd.DataFrame([{"layout": lay, "task": task, "source": src, "subject": f"{src}{i}",
                          "trial": 0, "reached_goal": ok, "after_goal_m": after,
                          "synthetic": syn, "excess_ratio": 1.2, "off_area_samples": 0,
                          "overlap_pct": 90.0}
                         for i, (lay, task, src, ok, after, syn) in enumerate(rows)])


def test_agent_goal_shortfalls_from_the_agents_trials_table():
    # T1: 19 of 20 agents reached the goal (95%, not flagged); T2: 18 of 20 (90%, flagged)
    agents = pd.DataFrame({"layout": "room", "task": ["T1"] * 20 + ["T2"] * 20,
                           "reached_goal": [True] * 19 + [False] + [True] * 18 + [False] * 2})
    assert agent_goal_shortfalls(None, agents) == [("room", "T2", 90.0, 20)]
    assert shortfall_line(agent_goal_shortfalls(None, agents)) == (
        "warning: fewer than 95% of agents reached the goal on room T2 (90.0% of 20)")
    assert shortfall_line([]) == ""
    # without an agents' table, the analysis's trials (source agent) are read
    t = _trials([("room", "T1", "agent", False, 0.0, False),
                 ("room", "T1", "agent", True, 0.0, False),
                 ("room", "T1", "human", False, 0.0, False)])
    assert agent_goal_shortfalls(t) == [("room", "T1", 50.0, 2)]


def test_caveats_say_what_the_data_show_and_nothing_fixed():
    t = _trials([("room", "T1", "human", True, 2.5, True), ("room", "T1", "human", False, 0.0,
                                                            True),
                 ("room", "T1", "agent", True, 0.0, False)])
    c = data_caveats(CaveatInputs(trials=t, import_report={"reasons": {"ok": 5, "time_back": 3,
                                                                       "nan_xy": 1}}))
    text = "\n".join(c)
    assert "SYNTHETIC inputs: humans 2 of 2 trials" in text
    assert "humans that did not reach the goal within the time limit (per task): room T1 1/2" \
        in text
    assert "Fewer than 95% of the SNAP agents" not in text  # the one agent arrived
    assert ("Fewer than 10 trials per source on: room T1 SNAP agents 1; room T1 humans 2"
            in text)
    assert "humans: 1 of 2 trials go on after entering the goal radius (median 2.50 m" in text
    assert "set aside 4 human sample row(s): nan_xy 1, time_back 3" in text
    # the paper's numbers only where the tables show them
    assert "64.28" not in text and "paper" not in text.lower()
    rates = pd.DataFrame({"source": ["human"], "rate": ["shortcut_taken"], "paper_pct": [64.28]})
    text = "\n".join(data_caveats(CaveatInputs(trials=t, rates=rates, overlap_tolerance=1.0)))
    assert "The paper's 64.28% human shortcut rate is 9/14" in text
    assert "within 1 m of the smoothed A* path" in text


def test_no_caveat_without_a_reason():
    t = pd.DataFrame([{"layout": "room", "task": "T1", "source": s, "subject": f"{s}{i}",
                       "trial": 0, "reached_goal": True, "after_goal_m": 0.0, "synthetic": False,
                       "excess_ratio": 1.1, "off_area_samples": 0}
                      for s in ("human", "agent") for i in range(10)])
    assert data_caveats(CaveatInputs(trials=t)) == []


@pytest.fixture(scope="module")
def fourroom():
    return load_venue("fourroom")


def _moved_humans(venue, dx):
    h = noisy_astar_table(venue, ["p1", "p2"], source="human", seed=1)
    first = h.groupby(["task", "subject"]).head(1).index
    h.loc[first, "x"] += dx  # the first sample only: the log starts dx m from the task's start
    return h


def test_agents_start_where_humans_started_when_far_from_the_task_start(fourroom, tmp_path):
    task = fourroom.tasks[0]
    near = _moved_humans(fourroom, 0.5 * task.goal_radius)
    starts, how = agent_starts(fourroom, fourroom.tasks, near)
    assert starts is None and set(how.values()) == {"task"}

    far = _moved_humans(fourroom, 1.5 * task.goal_radius)
    starts, how = agent_starts(fourroom, fourroom.tasks, far)
    assert how[("fourroom", task.id)] == "human"
    first = far.groupby(["task", "subject"]).head(1)
    assert sorted((x, y) for x, y, _, _ in starts[task.id]) == sorted(
        zip(first["x"], first["y"], strict=True))

    seen = {}

    def fake_simulate(venue, tasks, n, seed, *, config=None, starts=None):
        seen["starts"] = starts
        return noisy_astar_table(venue, [f"agent{i:03d}" for i in range(n)], source="agent",
                                 seed=seed), None

    side = simulate_side(fourroom, fourroom.tasks, 2, 0, tmp_path, fake_simulate, humans=far)
    assert seen["starts"] is starts or seen["starts"] == starts
    assert side.starts[("fourroom", task.id)] == "human" and side.simulated


def test_compare_prints_a_warning_naming_the_tasks_agents_missed(fourroom, tmp_path, capsys):
    from snap_behav.cli import main

    h = write_trajectories(noisy_astar_table(fourroom, ["p1", "p2"], source="human", seed=1),
                           tmp_path / "humans.parquet")
    a = noisy_astar_table(fourroom, ["a0", "a1"], source="agent", seed=2, noise=0.05)
    # agent a1 stops half way on every task: 50% reached the goal
    keep = np.ones(len(a), dtype=bool)
    for _, g in a[a["subject"] == "a1"].groupby("task"):
        keep[g.index[len(g) // 2:]] = False
    a = write_trajectories(a[keep].reset_index(drop=True), tmp_path / "agents.parquet")
    rc = main(["compare", "--layout", "fourroom", "--humans", str(h), "--agents", str(a),
               "--quiet", "--out", str(tmp_path / "out")])
    assert rc in (0, None)
    err = capsys.readouterr().err
    tasks = ", ".join(f"fourroom {t.id} (50.0% of 2)" for t in fourroom.tasks)
    assert f"warning: fewer than 95% of agents reached the goal on {tasks}" in err
    html = (tmp_path / "out" / "report.html").read_text()
    assert "Fewer than 95% of the SNAP agents reached the goal" in html
