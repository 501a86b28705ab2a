"""Shortcut and detour flags on hand-built trajectories on the DeepMind layout."""

from __future__ import annotations

import numpy as np
import pandas as pd

from snap_behav.analysis.metrics import trial_metrics
from tests.analysis.conftest import trial_frame, walk


def _run(deepmind, task, paths):
    frames = []
    for k, corners in enumerate(paths):
        xy, t = walk(corners)
        frames.append(trial_frame(xy, t, layout="deepmind", task=task, trial=k))
    return trial_metrics(pd.concat(frames), {"deepmind": deepmind})


def test_shortcut_taken_only_when_crossing_the_opened_door(deepmind):
    t5 = deepmind.task("T5")
    door = deepmind.layout.door("shortcut_door").centre  # (19.5, 10.5)
    s, g = t5.start, t5.goal
    through = [s, (20.5, 10.5), door, (18.5, 10.5), g]
    peek = [s, (20.5, 10.5), door, (20.5, 10.5), (20.5, 13.5)]  # enters the doorway, turns back
    stays = [s, (20.5, 12.5), (20.5, 15.5)]  # never near the door's far side
    m = _run(deepmind, "T5", [through, peek, stays])
    assert m["shortcut_taken"].tolist() == [True, False, False]
    assert m["detour_success"].isna().all()
    assert bool(m.loc[0, "reached_goal"])


def test_detour_success_needs_goal_without_the_blocked_door(deepmind):
    t3 = deepmind.task("T3")
    s, g = t3.start, t3.goal
    # round through the bottom corridor and the open south door (x 15-16, y 5)
    around = [s, (8.5, 4.5), (15.5, 4.5), (15.5, 6.5), g]
    # through the blocked west door (x 10, y 6-7): a log that walks through a wall
    blocked = [s, (8.5, 7.0), (10.5, 7.0), (12.5, 7.5), g]
    short = [s, (8.5, 4.5), (12.5, 4.5)]  # gives up before the goal
    m = _run(deepmind, "T3", [around, blocked, short])
    assert m["detour_success"].tolist() == [True, False, False]
    assert m["shortcut_taken"].isna().all()
    assert bool(m.loc[1, "reached_goal"])  # reached it, but not as a detour


def test_sparse_samples_still_cross(deepmind):
    t5 = deepmind.task("T5")
    # three samples only: east of the door, west of the door, goal (no sample in the doorway)
    xy = np.array([t5.start, (20.6, 10.5), (18.4, 10.5), t5.goal])
    m = trial_metrics(trial_frame(xy, np.arange(4.0), layout="deepmind", task="T5"),
                      {"deepmind": deepmind})
    assert bool(m.loc[0, "shortcut_taken"])


def test_a_trip_cut_inside_the_door_by_a_goal_beside_it_still_crosses(deepmind):
    # the goal 0.6 m west of the opened door (x 19-20): the trip is cut where it enters the
    # 1 m goal disc, at x = 19.4, inside the door's footprint; it reached the goal on the far
    # side, so it crossed (the stranger plan gen:streets:7905 C2 scored 0 % for this)
    from dataclasses import replace

    from snap_behav.catalog import Venue

    t5 = deepmind.task("T5")
    task = replace(t5, id="C9", goal=(18.4, 10.5))
    venue = Venue(deepmind.layout, (task,))
    frames = []
    for k, corners in enumerate([[t5.start, (20.5, 10.5), (18.4, 10.5)],
                                 [t5.start, (20.5, 10.5), (19.6, 10.5), (20.5, 12.5)]]):
        xy, t = walk(corners)
        frames.append(trial_frame(xy, t, layout="deepmind", task="C9", trial=k))
    m = trial_metrics(pd.concat(frames), {"deepmind": venue})
    assert m["reached_goal"].tolist() == [True, False]
    assert m["shortcut_taken"].tolist() == [True, False]  # the second turned back in the door
