"""Fixtures for the human-logs tests: a clean walk on the deepmind layout, written as logs."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from snap_behav.catalog import load_venue
from snap_behav.spatial.paths import shortest_path


@pytest.fixture(scope="session")
def deepmind():
    return load_venue("deepmind")


def walk(venue, task_id: str, speed: float = 1.3, dt: float = 0.1) -> pd.DataFrame:
    """A clean walk along the task's shortest path: columns t (s), x, y (m)."""
    task = venue.task(task_id)
    pts, _ = shortest_path(venue.grid(task), task.start, task.goal)
    arc = np.r_[0.0, np.cumsum(np.hypot(*np.diff(pts, axis=0).T))]
    s = np.arange(0.0, arc[-1], speed * dt)
    s = np.append(s, arc[-1])
    return pd.DataFrame({"t": s / speed, "x": np.interp(s, arc, pts[:, 0]),
                         "y": np.interp(s, arc, pts[:, 1])})


def walk_log(venue, subjects, tasks) -> pd.DataFrame:
    """A log in our own column names (metres, seconds): each subject walks each task once
    (:func:`walk`, trial 1), subjects outer, tasks inner."""
    parts = []
    for subject in subjects:
        for tid in tasks:
            w = walk(venue, tid)
            w.insert(0, "subject", subject)
            w.insert(1, "task", tid)
            w.insert(2, "trial", 1)
            parts.append(w)
    return pd.concat(parts, ignore_index=True)


@pytest.fixture(scope="session")
def clean_log(deepmind) -> pd.DataFrame:
    """Two subjects x tasks T1, T2 in our own column names (metres, seconds)."""
    return walk_log(deepmind, ("P1", "P2"), ("T1", "T2"))
