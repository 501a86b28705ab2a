"""Issue 15: per-layout median excess ratio, humans and agents, under the trip definition before
and after commit 5d9053c ("one trip for humans and agents"), on the SAME trajectories.

Before: path = the whole logged trip, shortest = grid A* to the goal's centre (the metrics module
as of 5d9053c^, read from git history). After: path to the first entry into the goal radius,
shortest = exact geodesic to the goal disc (the current module). Only the measurement changes,
so the difference is the definitions' alone.

Usage (after ``snap-behav reproduce --out R1`` and ``snap-behav reproduce --study magellan --out
R2``)::

    python benchmarks/trip_before_after.py --paper R1 --magellan R2 \
        --out benchmarks/results/trip_definition/before_after.csv
"""
from __future__ import annotations

import argparse
import importlib.util
import subprocess
import sys
import tempfile
from pathlib import Path

import pandas as pd

from snap_behav import catalog
from snap_behav.analysis.metrics import MetricsConfig, trial_metrics
from snap_behav.io.tables import KEY, read_trajectories

BEFORE_COMMIT = "5d9053c^"
ROOT = Path(__file__).resolve().parents[1]


def old_metrics_module():
    """The metrics module as it was before the change, loaded from git history."""
    src = subprocess.run(["git", "-C", str(ROOT), "show",
                          f"{BEFORE_COMMIT}:snap_behav/analysis/metrics.py"],
                         check=True, capture_output=True, text=True).stdout
    with tempfile.TemporaryDirectory() as tmp:  # loaded once: the file is not needed after
        path = Path(tmp) / "metrics_before.py"
        path.write_text(src)
        spec = importlib.util.spec_from_file_location("metrics_before", path)
        mod = importlib.util.module_from_spec(spec)
        sys.modules["metrics_before"] = mod
        spec.loader.exec_module(mod)
    return mod


def summary(trials: pd.DataFrame, study: str, definition: str) -> pd.DataFrame:
    rows = []
    for (lay, src), g in trials.groupby(["layout", "source"]):
        r = g["excess_ratio"].dropna()
        rows.append(dict(study=study, layout=lay, source=src, definition=definition,
                         trials=len(g), with_ratio=len(r),
                         median_excess=round(float(r.median()), 4),
                         min_excess=round(float(r.min()), 4),
                         below_1=int((r < 1 - 1e-6).sum())))
    return pd.DataFrame(rows)


def both(samples: pd.DataFrame, venues: dict, study: str, old) -> pd.DataFrame:
    before = old.trial_metrics(samples, venues, old.MetricsConfig())
    after = trial_metrics(samples, venues, MetricsConfig())
    return pd.concat([summary(before, study, "before"), summary(after, study, "after")])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--paper", type=Path, help="output folder of `snap-behav reproduce`")
    ap.add_argument("--magellan", type=Path,
                    help="output folder of `snap-behav reproduce --study magellan`")
    ap.add_argument("--out", type=Path, required=True)
    a = ap.parse_args()
    old = old_metrics_module()
    parts = []
    if a.paper:
        venues = {n: catalog.load_venue(n) for n in ("deepmind", "fep")}
        files = [ROOT / "data/cohorts/synthetic-deepmind.parquet",
                 ROOT / "data/cohorts/synthetic-fep.parquet",
                 *sorted((a.paper / "trajectories").glob("agents-*[!s].parquet"))]
        s = pd.concat([read_trajectories(f)[0] for f in files], ignore_index=True)
        print(f"paper study: {s[list(KEY)].drop_duplicates().shape[0]} trials, {len(s)} samples"
              " (humans SYNTHETIC)")
        parts.append(both(s, venues, "paper (humans SYNTHETIC)", old))
    if a.magellan:
        from snap_behav.humans.magellan import load_magellan, shipped_participants
        from snap_behav.study.magellan import MAGELLAN_BLOCK_M
        venues, humans = load_magellan(shipped_participants(), block_m=MAGELLAN_BLOCK_M)
        files = sorted((a.magellan / "trajectories").glob("agents-magellan-?.parquet"))
        s = pd.concat([humans, *[read_trajectories(f)[0] for f in files]], ignore_index=True)
        print(f"MAGELLAN study: {s[list(KEY)].drop_duplicates().shape[0]} trials, {len(s)} samples,"
              f" {MAGELLAN_BLOCK_M:g} m per block")
        parts.append(both(s, venues, "magellan (real humans)", old))
    df = pd.concat(parts, ignore_index=True)
    a.out.parent.mkdir(parents=True, exist_ok=True)
    df.to_csv(a.out, index=False)
    print(df.to_string(index=False))


if __name__ == "__main__":
    main()
