"""SYNTHETIC stand-in trajectories for the report tests: noisy A* paths, clearly labelled.

They are not the humans engineer's synthetic cohort nor the SNAP agent: only inputs of the right
shape so the orchestration (compare, report, manifest) can be tested on a tiny layout.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from snap_behav.catalog import Venue
from snap_behav.spatial.paths import shortest_path


def noisy_astar_table(venue: Venue, subjects: list[str], *, source: str, seed: int,
                      study: str = "standin", noise: float = 0.15, step: float = 0.5,
                      speed: float = 1.2) -> pd.DataFrame:
    """One trial per subject and task: the A* path, densified every ``step`` m, jittered by
    ``noise`` m where the jittered point stays on free ground. ``synthetic`` is True for humans."""
    rng = np.random.default_rng(seed)
    rows = []
    for task in venue.tasks:
        grid = venue.grid(task)
        pts, _ = shortest_path(grid, task.start, task.goal)
        seg = np.diff(pts, axis=0)
        cum = np.concatenate([[0.0], np.cumsum(np.hypot(seg[:, 0], seg[:, 1]))])
        for subj in subjects:
            s = np.arange(0.0, cum[-1], step)
            s = np.append(s, cum[-1])
            xy = np.column_stack([np.interp(s, cum, pts[:, 0]), np.interp(s, cum, pts[:, 1])])
            jit = xy + rng.normal(0.0, noise, xy.shape)
            jit[[0, -1]] = xy[[0, -1]]
            ok = grid.is_free_xy(jit)
            xy[ok] = jit[ok]
            t = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(xy, axis=0).T)) / speed])
            rows.append(pd.DataFrame({
                "study": study, "layout": venue.name, "task": task.id, "source": source,
                "subject": subj, "trial": 0, "t": t, "x": xy[:, 0], "y": xy[:, 1],
                "synthetic": source == "human"}))
    return pd.concat(rows, ignore_index=True)
