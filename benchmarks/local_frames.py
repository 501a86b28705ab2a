"""The shipped controller alone on local targets within tau, in each of its frames.

For every plan of a suite, 100 local (start, target) episodes (half in line of sight, half
hidden behind a wall; :func:`snap_behav.agent.evaluate.local_target_success`, seed 0, tau 16 m)
per frame of :data:`snap_behav.agent.policy.FRAMES`; prints reached % by frame and line of
sight with the problem size, and writes the per-episode table.

Usage::

    python benchmarks/local_frames.py --suite dev --out local_frames.parquet
"""

from __future__ import annotations

import argparse
import time

import pandas as pd

from snap_behav.agent.evaluate import local_target_success
from snap_behav.agent.policy import FRAMES, default_controller
from snap_behav.agent.targets import TargetConfig
from snap_behav.agent.world import NavWorld
from snap_behav.layouts.suites import suite_venues


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--suite", default="dev")
    ap.add_argument("--n", type=int, default=100)
    ap.add_argument("--out")
    a = ap.parse_args()
    plans = suite_venues(a.suite)
    print(f"problem: {a.suite} suite, {len(plans)} plans x {a.n} episodes x {len(FRAMES)} frames")
    t0 = time.perf_counter()
    rows = []
    for venue in plans:
        for frame in FRAMES:
            ctrl = default_controller().with_frame(frame)
            world = NavWorld(venue.layout, ctrl.env_config())
            df = local_target_success(world, ctrl, n=a.n, seed=0,
                                      targets=TargetConfig(tau=16.0, p_los=0.5))
            df["frame"], df["plan"] = frame, venue.name
            rows.append(df)
    d = pd.concat(rows, ignore_index=True)
    tab = (100 * d.groupby(["frame", "los"])["reached"].mean()).unstack()
    tab.columns = ["hidden_pct" if not c else "in_sight_pct" for c in tab.columns]
    print(tab.round(1).to_string())
    print(f"wall {time.perf_counter() - t0:.0f} s")
    if a.out:
        d.to_parquet(a.out, index=False)


if __name__ == "__main__":
    main()
