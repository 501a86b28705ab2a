"""Benchmark: snap-behav's per-trial metrics against MovingPandas, same data, same process.

Problem: SYNTHETIC trajectories on the DeepMind layout (the five tasks' A* paths with smooth
sideways noise of random amplitude), ``--trials`` trials of ``--samples`` samples each (default
100,000 x 100 = 10,000,000 samples).

Timed, from the same in-memory trajectories DataFrame:

- ours: :func:`snap_behav.analysis.metrics.trial_metrics` -- every per-trial metric of the
  analysis except path similarity (path length, A* length from each trial's start, excess ratio,
  A* overlap, reached goal, duration, speed, detour / shortcut flags, departure point);
- MovingPandas: building a ``GeoDataFrame`` of points in a projected metric CRS, a
  ``TrajectoryCollection`` (one trajectory per trial, given a ready integer trajectory id) and
  each trajectory's ``get_length()`` -- path length only. The conversion of ``t`` (s) to the
  datetimes MovingPandas needs is timed separately.

Then, apart: the similarity measures (discrete Frechet, DTW, Hausdorff to A*) on
``--similarity-trials`` trials, and as many agent-human pairs.

Run (MovingPandas installed per benchmarks/requirements.txt)::

    /tmp/benchvenv/bin/python benchmarks/bench_metrics.py
"""

from __future__ import annotations

import argparse
import gc
import resource
import time
import warnings

import numpy as np
import pandas as pd

from snap_behav.analysis.metrics import trial_metrics
from snap_behav.analysis.similarity import similarity, similarity_to_astar, trial_curves
from snap_behav.catalog import load_venue
from snap_behav.io.tables import KEY
from snap_behav.spatial.paths import shortest_path

CRS = "EPSG:32631"  # a projected metric CRS (UTM 31N); crs=None would be read as lon/lat


def make_samples(n_trials: int, k: int, seed: int) -> pd.DataFrame:
    """SYNTHETIC: ``n_trials`` trials of ``k`` samples, vectorised (no loop over trials)."""
    venue = load_venue("deepmind")
    rng = np.random.default_rng(seed)
    bases, lengths = [], []
    for task in venue.tasks:
        pts, length = shortest_path(venue.grid(task), task.start, task.goal)
        cum = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(pts, axis=0).T))])
        s = np.linspace(0, cum[-1], k)
        bases.append(np.column_stack([np.interp(s, cum, pts[:, 0]), np.interp(s, cum, pts[:, 1])]))
        lengths.append(length)
    bases = np.stack(bases)  # (5, k, 2)
    task_of = rng.integers(0, len(venue.tasks), n_trials)
    amp = rng.uniform(0.0, 1.5, n_trials)[:, None]
    ph = rng.uniform(0, 2 * np.pi, (n_trials, 2))
    u = np.linspace(0, 1, k)[None, :]
    env = np.sin(np.pi * u)
    xy = bases[task_of].copy()
    xy[..., 0] += amp * env * np.sin(4 * np.pi * u + ph[:, :1])
    xy[..., 1] += amp * env * np.sin(6 * np.pi * u + ph[:, 1:])
    dt = (np.asarray(lengths)[task_of] / (k - 1))[:, None]  # 1 m/s
    t = dt * np.arange(k)[None, :]
    src = np.where(np.arange(n_trials) % 2 == 0, "agent", "human")
    ids = np.arange(n_trials)

    def col(values: np.ndarray) -> pd.Series:
        codes, uniq = pd.factorize(values)
        return pd.Series(pd.Categorical.from_codes(np.repeat(codes, k), uniq)).astype(str)

    return pd.DataFrame({
        "study": col(np.full(n_trials, "bench")), "layout": col(np.full(n_trials, "deepmind")),
        "task": col(np.array([venue.tasks[i].id for i in task_of])), "source": col(src),
        "subject": col(np.array([f"s{i // 5:06d}" for i in ids])),
        "trial": np.repeat(ids % 5, k).astype(np.int64),
        "t": t.ravel(), "x": xy[..., 0].ravel(), "y": xy[..., 1].ravel(),
        "synthetic": True,
        "_traj_id": np.repeat(ids, k),  # the ready trajectory id given to MovingPandas
    })


def peak_gb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1e6


def bench_movingpandas(samples: pd.DataFrame, n_trials: int) -> dict | None:
    try:
        import geopandas as gpd
        import movingpandas as mpd
    except ImportError:
        print("MovingPandas not installed (see benchmarks/requirements.txt): baseline skipped")
        return None
    warnings.filterwarnings("ignore")
    k_rows = int((samples["_traj_id"] < n_trials).sum())
    sub = samples.iloc[:k_rows]
    t0 = time.perf_counter()
    times = pd.Timestamp("2026-01-01") + pd.to_timedelta(sub["t"].to_numpy(), unit="s")
    t1 = time.perf_counter()
    df = pd.DataFrame({"traj_id": sub["_traj_id"].to_numpy(), "t": times,
                       "x": sub["x"].to_numpy(), "y": sub["y"].to_numpy()})
    gdf = gpd.GeoDataFrame(df, geometry=gpd.points_from_xy(df["x"], df["y"]), crs=CRS)
    tc = mpd.TrajectoryCollection(gdf, "traj_id", t="t")
    t2 = time.perf_counter()
    lengths = np.array([tr.get_length() for tr in tc.trajectories])
    t3 = time.perf_counter()
    return {"n_trials": len(tc.trajectories), "to_datetime_s": t1 - t0, "build_s": t2 - t1,
            "lengths_s": t3 - t2, "lengths": lengths}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=100_000)
    ap.add_argument("--samples", type=int, default=100, help="samples per trial")
    ap.add_argument("--mp-trials", type=int, default=None,
                    help="trials given to MovingPandas (default all; fewer -> its time is "
                         "scaled up linearly and marked as projected)")
    ap.add_argument("--similarity-trials", type=int, default=1000)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()

    t0 = time.perf_counter()
    samples = make_samples(args.trials, args.samples, args.seed)
    print(f"problem: {len(samples):,} samples, {args.trials:,} trials "
          f"({args.samples} samples each), layout deepmind, SYNTHETIC; "
          f"generated in {time.perf_counter() - t0:.1f} s")
    venues = {"deepmind": load_venue("deepmind")}

    gc.collect()
    t0 = time.perf_counter()
    m = trial_metrics(samples.drop(columns="_traj_id"), venues)
    ours = time.perf_counter() - t0
    print(f"ours   trial_metrics (all non-similarity metrics): {ours:8.2f} s  "
          f"({len(samples) / ours / 1e6:.2f} M samples/s, peak RSS {peak_gb():.1f} GB)")
    print(f"       mean path {m.path_length_m.mean():.2f} m, overlap {m.overlap_pct.mean():.1f} %, "
          f"reached {100 * m.reached_goal.mean():.1f} %")

    n_mp = args.mp_trials or args.trials
    gc.collect()
    mp = bench_movingpandas(samples, n_mp)
    if mp is not None:
        scale = args.trials / mp["n_trials"]
        build = (mp["build_s"] + mp["lengths_s"]) * scale
        tag = "" if scale == 1 else f" (projected x{scale:.0f} from {mp['n_trials']:,} trials)"
        first = samples.drop_duplicates("_traj_id")[[*KEY, "_traj_id"]]
        ours_len = m.merge(first, on=list(KEY)).sort_values("_traj_id")["path_length_m"]
        ok = np.allclose(mp["lengths"], ours_len.to_numpy()[: mp["n_trials"]], rtol=1e-9)
        b_s, l_s, d_s = (mp[k] * scale for k in ("build_s", "lengths_s", "to_datetime_s"))
        print(f"movingpandas build TrajectoryCollection:        {b_s:8.2f} s{tag}")
        print(f"movingpandas get_length per trajectory:         {l_s:8.2f} s{tag}")
        print(f"movingpandas t -> datetime (not in the ratio):  {d_s:8.2f} s")
        print(f"ratio (MovingPandas build + lengths) / ours:    {build / ours:8.1f} x"
              f"   lengths agree: {ok}   peak RSS {peak_gb():.1f} GB")

    n = min(args.similarity_trials, args.trials)
    sub = samples[samples["_traj_id"] < n].drop(columns="_traj_id")
    t0 = time.perf_counter()
    sim = similarity_to_astar(sub, venues, step=1.0)
    t_ref = time.perf_counter() - t0
    _, curves = trial_curves(sub, 1.0)
    half = len(curves) // 2
    t0 = time.perf_counter()
    similarity(curves[:half], curves[half: 2 * half])
    t_pairs = time.perf_counter() - t0
    print(f"similarity to A* (Frechet, DTW, Hausdorff), {n:,} trials, 1 m step: {t_ref:6.2f} s "
          f"(median Frechet {sim.frechet_m.median():.2f} m)")
    print(f"similarity between {half:,} trial pairs:                  {t_pairs:6.2f} s")


if __name__ == "__main__":
    main()
