"""Fixtures of the analysis tests: hand-built venues and SYNTHETIC trajectories."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from shapely.geometry import box

from snap_behav.catalog import Venue, load_venue
from snap_behav.layouts.model import Layout
from snap_behav.layouts.tasks import Task


def walk(points, *, step: float = 0.1, speed: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """Points every ``step`` m along a polyline and their times at ``speed`` m/s."""
    p = np.asarray(points, dtype=float)
    cum = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(p, axis=0).T))])
    s = np.append(np.arange(0.0, cum[-1], step), cum[-1])
    xy = np.column_stack([np.interp(s, cum, p[:, 0]), np.interp(s, cum, p[:, 1])])
    return xy, s / speed


def trial_frame(xy, t, *, layout="room", task="T1", source="human", subject="s1", trial=0,
                synthetic=True) -> pd.DataFrame:
    xy = np.asarray(xy, dtype=float)
    return pd.DataFrame({"study": "test", "layout": layout, "task": task, "source": source,
                         "subject": subject, "trial": trial, "t": np.asarray(t, dtype=float),
                         "x": xy[:, 0], "y": xy[:, 1], "synthetic": synthetic})


@pytest.fixture(scope="session")
def room() -> Venue:
    """An empty 20 x 10 m room; T1 from (2, 5) to (18, 5)."""
    lay = Layout("room", box(0, 0, 20, 10))
    return Venue(lay, (Task("T1", (2.5, 5.5), (17.5, 5.5), goal_radius=1.0, time_limit=60.0),))


@pytest.fixture(scope="session")
def pillar() -> Venue:
    """A 20 x 10 m room with a pillar x 9..11, y 2..8; T1 from (2.5, 4.5) to (17.5, 4.5)."""
    lay = Layout("pillar", box(0, 0, 20, 10).difference(box(9, 2, 11, 8)))
    return Venue(lay, (Task("T1", (2.5, 4.5), (17.5, 4.5), goal_radius=1.0, time_limit=60.0),))


@pytest.fixture(scope="session")
def deepmind() -> Venue:
    return load_venue("deepmind")
