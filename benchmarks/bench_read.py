"""Benchmark: reading a trajectories table (``read_trajectories``: Parquet read + schema checks)
against a bare Parquet read, and against the previous checks, in the same run (issue 18.5).

The table is synthetic (labelled so): the behavioural study's shape, 2 layouts x 5 tasks x
``--agents`` agents x ``--steps`` samples, with its trials table. Three readers, each the best
of ``--repeats`` in CPU seconds (one process; the box's load average is printed):

- ``bare``: ``pyarrow.parquet.read_table(...).to_pandas()`` of both files, no checks;
- ``old``: the Parquet read followed by the schema checks as they were before this change
  (every column coerced and copied, the frame rebuilt; kept below as ``_old_check_table``,
  whose per-column conversion is the library's own ``tables._convert`` without the fast path);
- ``new``: :func:`snap_behav.io.tables.read_trajectories` (columns that already have the
  schema's dtype kept as read; missing-value and finite checks as whole-column operations).

``old`` and ``new`` must give equal frames (values, dtypes, column order). Usage::

    python benchmarks/bench_read.py [--agents 100] [--steps 300] [--repeats 7]
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow.parquet as pq

from snap_behav.io import tables as T


def _old_check_table(df: pd.DataFrame, kind: str, source: str) -> pd.DataFrame:
    """``check_table(..., sort=False)`` before issue 18.5: every column through
    ``T._convert`` (no dtype fast path), the frame rebuilt."""
    cols = T.load_schema(kind)["x-columns"]
    out = {}
    for c, spec in cols.items():
        if c in df.columns:
            out[c] = T._convert(df[c].reset_index(drop=True), spec["dtype"], source, c)
    for c in df.columns:
        if c not in cols:
            out[c] = df[c].reset_index(drop=True)
    if kind == "trajectories":
        for c, limit in T.FINITE_LIMITS.items():
            if c in out:
                T._check_finite(out[c], c, limit, source)
    return pd.DataFrame(out)


def _old_read(path: Path):
    df, meta = T.read_table(path)
    df = _old_check_table(df, "trajectories", str(path))
    tp = T.trials_path(path)
    return df, _old_check_table(T.read_table(tp)[0], "trials", str(tp)), meta


def _bare(path: Path):
    return (pq.read_table(path).to_pandas(), pq.read_table(T.trials_path(path)).to_pandas())


def _best(fn, repeats: int) -> float:
    fn()
    best = float("inf")
    for _ in range(repeats):
        t0 = time.process_time()
        fn()
        best = min(best, time.process_time() - t0)
    return best


def synthetic_study(agents: int, steps: int) -> tuple[pd.DataFrame, pd.DataFrame]:
    rng = np.random.default_rng(0)
    parts = []
    for lay in ("deepmind", "fep"):
        for task in ("T1", "T2", "T3", "T4", "T5"):
            for a in range(agents):
                parts.append(pd.DataFrame({
                    "study": "synthetic-bench", "layout": lay, "task": task, "source": "agent",
                    "subject": f"agent{a:03d}", "trial": 0, "t": np.arange(steps) * 0.5,
                    "x": rng.uniform(0, 30, steps), "y": rng.uniform(0, 30, steps),
                    "synthetic": True, "heading": rng.uniform(-3, 3, steps)}))
    samples = pd.concat(parts, ignore_index=True)
    return samples, T.trials_from_samples(samples)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--agents", type=int, default=100)
    ap.add_argument("--steps", type=int, default=300)
    ap.add_argument("--repeats", type=int, default=7)
    args = ap.parse_args()
    samples, trials = synthetic_study(args.agents, args.steps)
    with tempfile.TemporaryDirectory() as tmp:
        path = T.write_trajectories(samples, Path(tmp) / "study.parquet", trials,
                                    {"synthetic": True})
        old, new = _old_read(path), T.read_trajectories(path)
        for a, b in zip(old[:2], new[:2], strict=True):
            pd.testing.assert_frame_equal(a, b, check_exact=True)
        bare = _best(lambda: _bare(path), args.repeats)
        t_old = _best(lambda: _old_read(path), args.repeats)
        t_new = _best(lambda: T.read_trajectories(path), args.repeats)
    print(f"synthetic study table: {len(samples):,} samples, {len(trials):,} trials "
          f"({path.name} + trials), best of {args.repeats}, CPU seconds")
    print(f"bare Parquet read:   {bare:7.3f}")
    print(f"old checks:          {t_old:7.3f}  ({t_old / bare:4.2f}x bare)")
    print(f"read_trajectories:   {t_new:7.3f}  ({t_new / bare:4.2f}x bare; target <= 1.5x)")
    print(f"old / new:           {t_old / t_new:7.2f}x   same frames: yes")
    print(f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")


if __name__ == "__main__":
    main()
