"""SYNTHETIC trajectories for tests, benchmarks and demos of the analysis (never real data).

:func:`noisy_walks` walks each task's A* path (optionally through a random free waypoint) at a set
speed, with smooth sideways noise. Every row it makes has ``synthetic = True`` and study
``"synthetic-fixture"``, whatever the ``source`` label ("agent" / "human") says.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pandas as pd

from snap_behav.catalog import Venue
from snap_behav.spatial.paths import shortest_path

STUDY = "synthetic-fixture"


def walk_polyline(points: np.ndarray, speed: float = 1.0, dt: float = 0.1) -> np.ndarray:
    """Points every ``speed * dt`` metres along a polyline (both ends kept), ``(k, 2)``."""
    p = np.asarray(points, dtype=float)
    seg = np.hypot(*np.diff(p, axis=0).T)
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    if cum[-1] <= 0:
        return p[:1].copy()
    s = np.append(np.arange(0.0, cum[-1], speed * dt), cum[-1])
    return np.column_stack([np.interp(s, cum, p[:, 0]), np.interp(s, cum, p[:, 1])])


def noisy_walks(venue: Venue, n_per_task: int, *, source: str = "human",
                tasks: Sequence[str] | None = None, noise: float = 0.15,
                detour_share: float = 0.0, speed: float = 1.0, dt: float = 0.1,
                seed: int = 0, subject_prefix: str | None = None) -> pd.DataFrame:
    """SYNTHETIC walks: ``n_per_task`` trials per task of ``venue`` (one subject per trial index).

    Parameters
    ----------
    noise
        Amplitude (m) of the smooth sideways noise.
    detour_share
        Share of trials routed through a random free cell before heading for the goal.
    seed
        Seed of the trial's own ``numpy.random.Generator``: same seed, same table.
    """
    rng = np.random.default_rng(seed)
    prefix = subject_prefix or source[:1]
    rows = []
    for task in venue.select(list(tasks) if tasks else None):
        grid = venue.grid(task)
        free_xy = grid.xy_of_state(np.arange(grid.n_free))
        for i in range(n_per_task):
            start = np.asarray(task.start) + rng.uniform(-0.2, 0.2, 2)
            if not grid.is_free_xy(start[None])[0]:
                start = np.asarray(task.start, dtype=float)
            pts = None
            if rng.random() < detour_share:
                via = free_xy[rng.integers(len(free_xy))]
                a = shortest_path(grid, start, via)
                b = shortest_path(grid, via, task.goal)
                if a is not None and b is not None:
                    pts = np.vstack([a[0], b[0][1:]])
            if pts is None:
                pts = shortest_path(grid, start, task.goal)[0]
            xy = walk_polyline(pts, speed, dt)
            if len(xy) > 2 and noise > 0:
                # smooth sideways noise, zero at both ends
                k = len(xy)
                phase = rng.uniform(0, 2 * np.pi, 2)
                u = np.linspace(0, 1, k)
                env = np.sin(np.pi * u)
                nx = noise * env * np.sin(2 * np.pi * 2 * u + phase[0])
                ny = noise * env * np.sin(2 * np.pi * 3 * u + phase[1])
                xy = xy + np.column_stack([nx, ny])
            t = np.arange(len(xy)) * dt
            rows.append(pd.DataFrame({
                "study": STUDY, "layout": venue.name, "task": task.id, "source": source,
                "subject": f"{prefix}{i:03d}", "trial": 0, "t": t, "x": xy[:, 0], "y": xy[:, 1],
                "synthetic": True,
            }))
    return pd.concat(rows, ignore_index=True)
