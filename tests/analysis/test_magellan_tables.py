"""MAGELLAN street-path tables (report/magellan.py): hand-built trials, exact values."""

import math

import pandas as pd

from snap_behav.analysis.magellan import street_path_tables


def _trial(source, subject, shortest, path, start=(0.0, 0.0), reached=True):
    return {"source": source, "layout": "magellan-A", "task": "seek1", "subject": subject,
            "trial": 0, "shortest_length_m": shortest, "path_length_m": path,
            "start_x": start[0], "start_y": start[1], "reached_goal": reached}


def test_a_trip_starting_inside_the_goal_radius_has_no_ratio_and_breaks_nothing():
    trials = pd.DataFrame([
        _trial("human", "p1", 40.0, 50.0), _trial("agent", "agent000", 40.0, 44.0),
        _trial("human", "p2", 0.0, 3.0, start=(100.0, 0.0)),  # started inside the goal disc
        _trial("agent", "agent001", 0.0, 0.0, start=(100.0, 0.0)),
    ])
    trips, towns = street_path_tables(trials, 10.0)
    by = trips.set_index("subject")
    assert by.loc["p1", "human_ratio"] == 1.25
    assert by.loc["p1", "agent_ratio"] == 1.1
    assert math.isnan(by.loc["p2", "human_ratio"]) and math.isnan(by.loc["p2", "agent_ratio"])
    assert towns.set_index("layout").loc["all", "median human / shortest"] == 1.25
