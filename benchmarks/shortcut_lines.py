"""Which shortcut tasks the paper's mechanism can take: a straight line through the opened door.

In the paper (3.5) a shortcut is taken by vector navigation: walking its remembered route, the
agent heads straight for the goal when the BVCs see no boundary that way. That is possible only
where some point of the training route has a straight line to the goal that is free at test
time and passes through the opened door (it was blocked in training). Per shortcut task of a
suite: ``line_from_route`` (such a point exists on the training A* path, sampled every 0.5 m;
free = the segment inside the test layout's free area shrunk by the agent's radius),
``line_from_start`` (the start is such a point), and, joined with an ``evaluate`` trials table,
the shortcut taken % per class. A measurement of the tasks, not of the agent: nothing here is
tuned.

Usage::

    python benchmarks/shortcut_lines.py --suite test [--trials T.parquet[,...]] [--agent snap] \
        [--out FILE.csv]
"""

from __future__ import annotations

import argparse

import numpy as np
import pandas as pd
import shapely
from shapely.geometry import LineString

from snap_behav.agent.world import EnvConfig
from snap_behav.layouts.suites import suite_venues
from snap_behav.spatial.grid import rasterize
from snap_behav.spatial.paths import shortest_path


def _resample(pts: np.ndarray, step: float) -> np.ndarray:
    seg = np.hypot(*np.diff(pts, axis=0).T)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    at = np.arange(0.0, s[-1] + 1e-9, step)
    return np.column_stack([np.interp(at, s, pts[:, 0]), np.interp(at, s, pts[:, 1])])


def task_lines(venue, task, radius: float) -> dict:
    """``line_from_route`` / ``line_from_start`` of one shortcut task (module docstring)."""
    train = venue.layout
    test = task.test_layout(train)
    free = shapely.buffer(test.free_area, -radius)
    shapely.prepare(free)
    doors = shapely.union_all([train.door(d).geometry for d in task.doors_opened])
    res = shortest_path(rasterize(train), task.start, task.goal)
    if res is None:
        return {"line_from_route": False, "line_from_start": False}
    pts = _resample(res[0], 0.5)

    def ok(p) -> bool:
        line = LineString([tuple(p), task.goal])
        return bool(free.contains(line) and line.intersects(doors))

    return {"line_from_route": any(ok(p) for p in pts), "line_from_start": ok(pts[0])}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--suite", default="test")
    ap.add_argument("--trials")
    ap.add_argument("--agent", default="snap")
    ap.add_argument("--out")
    a = ap.parse_args()
    radius = EnvConfig().agent_radius
    rows = []
    for venue in suite_venues(a.suite):
        for task in venue.tasks:
            if task.kind == "shortcut":
                rows.append({"plan": venue.name, "task": task.id,
                             **task_lines(venue, task, radius)})
    df = pd.DataFrame(rows)
    print(f"problem: {a.suite} suite, {len(df)} shortcut tasks on {df['plan'].nunique()} plans")
    print(f"a straight line through the opened door from the training route: "
          f"{int(df['line_from_route'].sum())} tasks, from the start: "
          f"{int(df['line_from_start'].sum())}")
    if a.trials:
        t = pd.concat([pd.read_parquet(p) for p in a.trials.split(",")], ignore_index=True)
        t = t[(t["agent"] == a.agent) & (t["kind"] == "shortcut")]
        per = (t.assign(taken=t["shortcut_taken"].astype(float))
               .groupby(["plan", "task"])["taken"].mean().mul(100).rename("taken_pct"))
        df = df.merge(per.reset_index(), on=["plan", "task"], how="left")
        for key, g in df.groupby("line_from_route"):
            print(f"line_from_route={key}: {len(g)} tasks, {a.agent} shortcut taken "
                  f"{g['taken_pct'].mean():.1f} % (mean over tasks)")
    if a.out:
        df.to_csv(a.out, index=False)


if __name__ == "__main__":
    main()
