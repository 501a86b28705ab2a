"""Invariance of the SNAP agent to where a plan lies (issue 13): the DeepMind plan moved and turned.

The shipped DeepMind plan and its tasks are moved by (+1000, -500) m and turned by 90 degrees
(:func:`snap_behav.layouts.transform.moved`); ``n`` agents per task run on both with the same
seed. Per task, the reached share (and detour success / shortcut taken where the task has one)
of the moved plan is compared with the original's by two one-sided tests (TOST) against a
margin of +-3 points, with Agresti-Caffo standard errors (one success and one failure added to
each side, so a pair of 100 % rates has a finite error); equivalent when both one-sided p < 0.05
(the 90 % interval of the difference lies inside the margin). Printed with the problem size.

Usage::

    python benchmarks/bench_invariance.py [--n 200] [--seed 0] [--margin 3] [--tasks T5]
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np
import pandas as pd
from scipy.stats import norm

from snap_behav.agent.simulate import simulate_agents
from snap_behav.analysis.metrics import trial_metrics
from snap_behav.catalog import Venue, load_venue
from snap_behav.layouts.transform import moved


def tost(x1: int, n1: int, x2: int, n2: int, margin: float) -> tuple[float, float, float]:
    """Difference p2 - p1, its Agresti-Caffo SE and the larger of the two one-sided p-values."""
    p1, p2 = x1 / n1, x2 / n2
    a1, a2 = (x1 + 1) / (n1 + 2), (x2 + 1) / (n2 + 2)
    se = math.sqrt(a1 * (1 - a1) / (n1 + 2) + a2 * (1 - a2) / (n2 + 2))
    d = p2 - p1
    p_low = 1 - norm.cdf((d + margin) / se)
    p_high = norm.cdf((d - margin) / se)
    return d, se, max(p_low, p_high)


def run(venue: Venue, n: int, seed: int, tasks: list[str] | None) -> pd.DataFrame:
    chosen = [t for t in venue.tasks if tasks is None or t.id in tasks]
    samples, _ = simulate_agents(venue, tasks=chosen, n=n, seed=seed)
    return trial_metrics(samples, {venue.name: venue})


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=200)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--margin", type=float, default=3.0, help="points")
    ap.add_argument("--tasks", help="comma-separated task ids (default: all)")
    a = ap.parse_args()
    base = load_venue("deepmind")
    lay, tasks = moved(base.layout, base.tasks, offset=(1000.0, -500.0), rotation_deg=90.0)
    from dataclasses import replace

    turned = Venue(replace(lay, name="deepmind-moved"), tasks)
    ids = [t.strip() for t in a.tasks.split(",")] if a.tasks else None
    chosen = [t for t in base.tasks if ids is None or t.id in ids]
    print(f"problem: deepmind, {len(chosen)} tasks x {a.n} agents, original vs moved "
          f"(+1000, -500) m and turned 90 deg, seed {a.seed}, margin +-{a.margin} points")
    t0 = time.perf_counter()
    m0 = run(base, a.n, a.seed, ids)
    m1 = run(turned, a.n, a.seed, ids)
    rows = []
    for task in chosen:
        r0, r1 = m0[m0["task"] == task.id], m1[m1["task"] == task.id]
        for col in ("reached_goal", "detour_success", "shortcut_taken"):
            v0, v1 = r0[col].dropna().astype(bool), r1[col].dropna().astype(bool)
            if len(v0) == 0:
                continue
            d, se, p = tost(int(v0.sum()), len(v0), int(v1.sum()), len(v1), a.margin / 100)
            rows.append({"task": task.id, "measure": col, "original_pct": 100 * v0.mean(),
                         "moved_pct": 100 * v1.mean(), "diff_points": 100 * d,
                         "ci90_points": f"[{100 * (d - 1.645 * se):.1f}, "
                                        f"{100 * (d + 1.645 * se):.1f}]",
                         "tost_p": p, "equivalent": p < 0.05})
    df = pd.DataFrame(rows)
    with pd.option_context("display.width", 140, "display.max_columns", 20):
        print(df.to_string(index=False, float_format=lambda v: f"{v:.3f}"))
    ex = np.nanmedian(m1["excess_ratio"]) / np.nanmedian(m0["excess_ratio"])
    print(f"median excess ratio moved / original: {ex:.3f}")
    print(f"all equivalent within +-{a.margin} points: {bool(df['equivalent'].all())}; "
          f"wall {time.perf_counter() - t0:.0f} s")


if __name__ == "__main__":
    main()
