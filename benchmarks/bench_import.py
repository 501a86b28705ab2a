"""Benchmark: import + validate 1,000,000 samples (10,000 trials) from CSV vs a bare read_csv.

The log is generated on the deepmind layout (valid walks along each task's shortest path with
tracker noise, plus a few bad rows so that every check runs its failure path). Both timings come
from the same process and the same file; the import includes reading, unit conversion, every
validation check (raster lookup for walls) and the trials table. Target: import <= 3x read_csv.

Usage: ``python benchmarks/bench_import.py [--samples 1000000] [--trials 10000]``
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd

from snap_behav.catalog import load_venue
from snap_behav.humans.importer import import_logs
from snap_behav.spatial.paths import shortest_path


def make_log(path: Path, n_samples: int, n_trials: int, seed: int = 0) -> None:
    venue = load_venue("deepmind")
    rng = np.random.default_rng(seed)
    per = n_samples // n_trials
    paths = {}
    for task in venue.tasks:
        pts, _ = shortest_path(venue.grid(task), task.start, task.goal)
        arc = np.r_[0.0, np.cumsum(np.hypot(*np.diff(pts, axis=0).T))]
        s = np.linspace(0.0, arc[-1], per)
        paths[task.id] = (np.interp(s, arc, pts[:, 0]), np.interp(s, arc, pts[:, 1]), arc[-1])
    ids = [t.id for t in venue.tasks]
    k = np.arange(n_trials)
    task = np.array(ids)[k % len(ids)]
    subject = np.char.add("P", (k // (len(ids) * 20)).astype(str))
    trial = (k // len(ids)) % 20 + 1
    xs = np.concatenate([paths[t][0] for t in task]) + rng.normal(0, 0.02, per * n_trials)
    ys = np.concatenate([paths[t][1] for t in task]) + rng.normal(0, 0.02, per * n_trials)
    ts = np.concatenate([np.linspace(0, paths[t][2] / 1.3, per) for t in task])
    df = pd.DataFrame({"subject": np.repeat(subject, per), "task": np.repeat(task, per),
                       "trial": np.repeat(trial, per), "t": ts.round(4), "x": xs.round(4),
                       "y": ys.round(4)})
    bad = rng.choice(len(df), 50, replace=False)
    df.loc[bad[:10], "x"] = np.nan
    df.loc[bad[10:20], "x"] = 500.0
    df.loc[bad[20:30], "y"] = 24.5  # a wall row of the plan
    df.to_csv(path, index=False)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=1_000_000)
    ap.add_argument("--trials", type=int, default=10_000)
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    venue = load_venue("deepmind")
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "log.csv"
        make_log(path, args.samples, args.trials)
        size_mb = path.stat().st_size / 1e6
        bare, ours = [], []
        for _ in range(args.repeats):
            t0 = time.perf_counter()
            pd.read_csv(path)
            bare.append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            res = import_logs([path], venue)
            ours.append(time.perf_counter() - t0)
        f = res.report["files"][0]
        print(f"problem: {f['rows_read']:,} samples, {args.trials:,} trials, CSV {size_mb:.1f} MB "
              f"(layout deepmind)")
        print(f"rows kept {f['rows_kept']:,} + quarantined {f['rows_quarantined']} "
              f"{f['reasons']}")
        b, o = min(bare), min(ours)
        print("both read the CSV with pandas.read_csv(path): default C engine, inferred dtypes "
              "(the importer's own read)")
        print(f"bare pandas.read_csv:      {b:7.3f} s (best of {args.repeats})")
        print(f"import + validate (ours):  {o:7.3f} s (best of {args.repeats})")
        print(f"ratio ours / bare:         {o / b:7.2f}x (target <= 3x)")


if __name__ == "__main__":
    main()
