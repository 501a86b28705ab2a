"""Invariance of the SNAP agent to where a plan lies (issue 13): the DeepMind plan moved and turned.

The shipped DeepMind plan and its tasks are moved by (+1000, -500) m and turned by 90 degrees
(:func:`snap_behav.layouts.transform.moved`); ``n`` agents per task run on both with the same
seed. Per task, the reached share (and detour success / shortcut taken where the task has one)
of the moved plan is compared with the original's by two one-sided tests (TOST) against a
margin of +-3 points; equivalent when both one-sided p < 0.05 (the 90 % interval of the
difference lies inside the margin).

The agents are not independent units. Agent ``i`` knows cognitive map ``i % maps``
(``SimConfig.n_maps``; the maps differ by their K-means++ subgoal seed), and whatever the map
decides (which subgoals, hence which route, hence whether a shortcut is taken) is shared by all
``n / maps`` agents of that map. The turned plan's cells come in another order, so the same seed
clusters them into other subgoals: the two plans' maps are two independent samples of maps. The
decision therefore uses a map-clustered standard error (:func:`clustered_tost`):

- per plan, the cluster-robust variance of the share ``p = sum x_j / sum n_j`` over its maps
  ``j`` (the ratio estimator's linearised variance with the ``M / (M - 1)`` small-sample factor,
  :func:`cluster_variance`; with equal maps this is the between-map variance of the per-map
  shares over ``M``);
- its design effect ``deff = var_cluster / var_binomial``; the variance used is the
  Agresti-Caffo one (one success and one failure added, so a pair of 100 % shares has a finite
  error) times ``max(1, deff)``: never narrower than treating agents as independent;
- the difference's degrees of freedom by Welch-Satterthwaite over the two plans' ``M - 1``
  (Student t, not the normal: five maps are five units).

The agent-level Agresti-Caffo TOST (every agent an independent unit, :func:`tost`) is printed
beside for comparison. ``--maps n`` gives every agent its own map (then the two agree). The
table on stdout is the same bytes for the same arguments; timing goes to stderr.

Usage::

    python benchmarks/bench_invariance.py [--n 200] [--maps 200] [--seed 0] [--margin 3]
        [--tasks T5] [--per-map FILE.csv] [--without EXT,...]
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time
from dataclasses import replace

import numpy as np
import pandas as pd
from scipy.stats import norm
from scipy.stats import t as student_t

from snap_behav.agent.planner import PlannerConfig
from snap_behav.agent.simulate import SimConfig, simulate_agents
from snap_behav.analysis.metrics import trial_metrics
from snap_behav.catalog import Venue, load_venue
from snap_behav.layouts.transform import moved

MEASURES = ("reached_goal", "detour_success", "shortcut_taken")


def tost(x1: int, n1: int, x2: int, n2: int, margin: float) -> tuple[float, float, float]:
    """Agent-level TOST: difference p2 - p1, its Agresti-Caffo SE and the larger one-sided p.

    Every agent is an independent Bernoulli trial (normal approximation).

    Parameters
    ----------
    x1, n1, x2, n2
        Successes and agents of the original (1) and the moved plan (2).
    margin
        Equivalence margin (a share, e.g. 0.03).

    Returns
    -------
    d, se, p
        ``p2 - p1``, its standard error and ``max(p_low, p_high)``.
    """
    p1, p2 = x1 / n1, x2 / n2
    a1, a2 = (x1 + 1) / (n1 + 2), (x2 + 1) / (n2 + 2)
    se = math.sqrt(a1 * (1 - a1) / (n1 + 2) + a2 * (1 - a2) / (n2 + 2))
    d = p2 - p1
    p_low = 1 - norm.cdf((d + margin) / se)
    p_high = norm.cdf((d - margin) / se)
    return d, se, max(p_low, p_high)


def cluster_variance(x: np.ndarray, n: np.ndarray) -> float:
    """Cluster-robust variance of the share ``p = sum(x) / sum(n)`` over clusters (maps).

    ``M / (M - 1) * sum_j (x_j - p n_j)^2 / N^2`` with ``N = sum(n)`` (the linearised variance
    of a ratio estimator, CR1 factor). With equal cluster sizes it is ``s^2 / M``, ``s^2`` the
    sample variance of the per-cluster shares. One cluster: NaN (no between-map information).

    Parameters
    ----------
    x, n
        ``(M,)`` successes and trials per cluster (``n_j >= 1``).

    Returns
    -------
    float
        The variance of ``p``.
    """
    x, n = np.asarray(x, dtype=float), np.asarray(n, dtype=float)
    if x.shape != n.shape or x.ndim != 1:
        raise ValueError(f"x and n: expected two (M,) arrays, got {x.shape} and {n.shape}")
    if (n < 1).any() or (x < 0).any() or (x > n).any():
        raise ValueError("expected 0 <= x_j <= n_j and n_j >= 1 in every cluster")
    m = len(n)
    if m < 2:
        return float("nan")
    big_n = n.sum()
    p = x.sum() / big_n
    return float(m / (m - 1) * np.sum((x - p * n) ** 2) / big_n ** 2)


def clustered_tost(x1: np.ndarray, n1: np.ndarray, x2: np.ndarray, n2: np.ndarray,
                   margin: float) -> dict[str, float]:
    """TOST of ``p2 - p1`` with a standard error that respects agents clustered in maps.

    Per plan ``k``, the Agresti-Caffo variance ``a (1 - a) / (N + 2)`` (``a = (X + 1) /
    (N + 2)``) is multiplied by ``max(1, deff_k)``, ``deff_k = cluster_variance / (p (1 - p) /
    N)`` (1 where ``p`` is 0 or 1, or with a single map); the degrees of freedom of the
    difference are Welch-Satterthwaite's over ``M_k - 1`` (infinite where neither plan's
    variance comes from its maps). One-sided p-values from Student's t.

    Parameters
    ----------
    x1, n1, x2, n2
        ``(M_k,)`` successes and agents per map, original (1) and moved plan (2).
    margin
        Equivalence margin (a share).

    Returns
    -------
    dict
        ``d`` (difference of the pooled shares), ``se``, ``df``, ``p`` (the larger one-sided
        p), ``lo`` / ``hi`` (90 % interval, ``d -+ t_{0.95, df} se``), ``deff1`` / ``deff2``
        (each plan's design effect, NaN where undefined) and ``deff`` (the difference's:
        summed cluster variances over summed binomial ones, NaN where undefined).
    """
    parts = []
    for x, n in ((x1, n1), (x2, n2)):
        x, n = np.asarray(x, dtype=float), np.asarray(n, dtype=float)
        big_n, big_x = float(n.sum()), float(x.sum())
        p = big_x / big_n
        vc = cluster_variance(x, n)
        vb = p * (1 - p) / big_n
        deff = vc / vb if vb > 0 and np.isfinite(vc) else float("nan")
        a = (big_x + 1) / (big_n + 2)
        v = a * (1 - a) / (big_n + 2) * max(1.0, deff if np.isfinite(deff) else 1.0)
        from_maps = bool(np.isfinite(deff) and deff > 1.0)
        parts.append((p, v, deff, vc, vb, len(n), from_maps))
    (p1, v1, e1, c1, b1, m1, f1), (p2, v2, e2, c2, b2, m2, f2) = parts
    d = p2 - p1
    se = math.sqrt(v1 + v2)
    # only the variance that came from the maps has M - 1 degrees of freedom
    den = (v1 ** 2 / (m1 - 1) if f1 else 0.0) + (v2 ** 2 / (m2 - 1) if f2 else 0.0)
    df = (v1 + v2) ** 2 / den if den > 0 else math.inf
    dist = student_t(df) if np.isfinite(df) else norm
    p_low = 1 - dist.cdf((d + margin) / se)
    p_high = dist.cdf((d - margin) / se)
    q = float(dist.ppf(0.95))
    sb = (b1 if b1 > 0 else 0.0) + (b2 if b2 > 0 else 0.0)
    sc = (c1 if np.isfinite(c1) else 0.0) + (c2 if np.isfinite(c2) else 0.0)
    return {"d": d, "se": se, "df": df, "p": float(max(p_low, p_high)), "lo": d - q * se,
            "hi": d + q * se, "deff1": e1, "deff2": e2,
            "deff": sc / sb if sb > 0 and np.isfinite(c1) and np.isfinite(c2) else float("nan")}


def per_map_counts(metrics: pd.DataFrame, trials: pd.DataFrame) -> pd.DataFrame:
    """Successes and agents per (task, measure, map): the table the clustered TOST reads.

    Parameters
    ----------
    metrics
        :func:`~snap_behav.analysis.metrics.trial_metrics` of a run.
    trials
        The run's trials table (its ``subgoal_seed`` names each agent's map).

    Returns
    -------
    pandas.DataFrame
        ``task, measure, map, agents, successes``, sorted by task, measure (in
        :data:`MEASURES` order) and map; measures a task does not have left out.
    """
    key = ["task", "subject", "trial"]
    df = metrics.merge(trials[[*key, "subgoal_seed"]], on=key, how="left", validate="1:1")
    if df["subgoal_seed"].isna().any():
        raise ValueError("trial_metrics rows without a trial in the trials table")
    rows = []
    for col in MEASURES:
        v = df[["task", "subgoal_seed", col]].dropna()
        if v.empty:
            continue
        g = v.assign(ok=v[col].astype(bool)).groupby(["task", "subgoal_seed"], sort=True)["ok"]
        out = pd.DataFrame({"agents": g.size(), "successes": g.sum()}).reset_index()
        rows.append(out.assign(measure=col).rename(columns={"subgoal_seed": "map"}))
    out = pd.concat(rows, ignore_index=True)[["task", "measure", "map", "agents", "successes"]]
    out["map"] = out["map"].astype(int)
    out["successes"] = out["successes"].astype(int)
    order = out["measure"].map({m: i for i, m in enumerate(MEASURES)})
    return (out.assign(_o=order).sort_values(["task", "_o", "map"], kind="stable")
            .drop(columns="_o").reset_index(drop=True))


def compare(c0: pd.DataFrame, c1: pd.DataFrame, margin: float) -> pd.DataFrame:
    """Per (task, measure): the agent-level and the map-clustered TOST of moved minus original.

    Parameters
    ----------
    c0, c1
        :func:`per_map_counts` of the original and the moved plan.
    margin
        Equivalence margin in points.

    Returns
    -------
    pandas.DataFrame
        One row per (task, measure) of ``c0``, in its order.
    """
    rows = []
    for (task, col), g0 in c0.groupby(["task", "measure"], sort=False):
        g1 = c1[(c1["task"] == task) & (c1["measure"] == col)]
        if g1.empty:
            raise ValueError(f"task {task} {col}: no agents on the moved plan")
        x0, n0 = g0["successes"].to_numpy(), g0["agents"].to_numpy()
        x1, n1 = g1["successes"].to_numpy(), g1["agents"].to_numpy()
        d, se, p = tost(int(x0.sum()), int(n0.sum()), int(x1.sum()), int(n1.sum()),
                        margin / 100)
        c = clustered_tost(x0, n0, x1, n1, margin / 100)
        rows.append({"task": task, "measure": col, "maps": f"{len(g0)}/{len(g1)}",
                     "original_pct": 100 * x0.sum() / n0.sum(),
                     "moved_pct": 100 * x1.sum() / n1.sum(), "diff_points": 100 * d,
                     "agent_ci90": f"[{100 * (d - 1.645 * se):.1f}, {100 * (d + 1.645 * se):.1f}]",
                     "agent_p": p, "deff": c["deff"],
                     "df": c["df"] if np.isfinite(c["df"]) else float("inf"),
                     "map_ci90": f"[{100 * c['lo']:.1f}, {100 * c['hi']:.1f}]",
                     "map_p": c["p"], "equivalent": c["p"] < 0.05})
    return pd.DataFrame(rows)


def run(venue: Venue, n: int, seed: int, ids: list[str] | None, config: SimConfig
        ) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Trial metrics and per-map counts of ``n`` agents on the chosen tasks of ``venue``."""
    chosen = [t for t in venue.tasks if ids is None or t.id in ids]
    samples, trials = simulate_agents(venue, tasks=chosen, n=n, seed=seed, config=config)
    m = trial_metrics(samples, {venue.name: venue})
    return m, per_map_counts(m, trials)


def main(argv: list[str] | None = None) -> None:
    """Run the benchmark (see the module docstring)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=200, help="agents per task")
    ap.add_argument("--maps", type=int, default=SimConfig().n_maps,
                    help="cognitive maps per plan (SimConfig.n_maps; 1..n, default %(default)s)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--margin", type=float, default=3.0, help="points")
    ap.add_argument("--tasks", help="comma-separated task ids (default: all)")
    ap.add_argument("--without", help="comma-separated planner extensions to switch off")
    ap.add_argument("--per-map", help="write the per-map counts of both plans to this CSV")
    a = ap.parse_args(argv)
    if not 1 <= a.maps <= a.n:
        ap.error(f"--maps: expected 1 <= maps <= n ({a.n}), got {a.maps}")
    base = load_venue("deepmind")
    lay, tasks = moved(base.layout, base.tasks, offset=(1000.0, -500.0), rotation_deg=90.0)
    turned = Venue(replace(lay, name="deepmind-moved"), tasks)
    ids = [t.strip() for t in a.tasks.split(",")] if a.tasks else None
    chosen = [t for t in base.tasks if ids is None or t.id in ids]
    if not chosen:
        ap.error(f"--tasks: none of {ids} is a deepmind task ({[t.id for t in base.tasks]})")
    planner = PlannerConfig()
    if a.without:
        planner = planner.without(*[w.strip() for w in a.without.split(",")])
    config = SimConfig(n_maps=a.maps, planner=planner)
    per = a.n / a.maps
    print(f"problem: deepmind, {len(chosen)} tasks x {a.n} agents on {a.maps} cognitive maps "
          f"per plan ({per:.1f} agents per map per task), original vs moved (+1000, -500) m and "
          f"turned 90 deg, seed {a.seed}, margin +-{a.margin} points"
          + (f", without {a.without}" if a.without else ""))
    t0, c0 = time.perf_counter(), time.process_time()
    m0, k0 = run(base, a.n, a.seed, ids, config)
    m1, k1 = run(turned, a.n, a.seed, ids, config)
    df = compare(k0, k1, a.margin)
    with pd.option_context("display.width", 200, "display.max_columns", 20):
        print(df.to_string(index=False, float_format=lambda v: f"{v:.3f}"))
    print("agent_*: every agent independent (Agresti-Caffo, normal); map_*, deff, df: agents "
          "clustered in maps (cluster-robust variance, never below the agent-level one; "
          "Student t, Welch-Satterthwaite df); equivalent: map_p < 0.05")
    ex = np.nanmedian(m1["excess_ratio"]) / np.nanmedian(m0["excess_ratio"])
    print(f"median excess ratio moved / original: {ex:.3f}")
    print(f"all equivalent within +-{a.margin} points (map-clustered): "
          f"{bool(df['equivalent'].all())}; agent-level: {bool((df['agent_p'] < 0.05).all())}")
    if a.per_map:
        pd.concat([k0.assign(plan="original"), k1.assign(plan="moved")], ignore_index=True)[
            ["plan", "task", "measure", "map", "agents", "successes"]].to_csv(
                a.per_map, index=False, lineterminator="\n")
    print(f"wall {time.perf_counter() - t0:.0f} s, CPU {time.process_time() - c0:.0f} s, "
          f"load {os.getloadavg()[0]:.2f}", file=sys.stderr)


if __name__ == "__main__":
    main()
