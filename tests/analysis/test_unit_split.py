"""A trial's per-trial row does not depend on the other trials analysed with it.

``analyze`` cuts its inputs into work units (dataset files, ``--unit-trials`` chunks); the
per-trial table must be the same bytes whichever way the trials are split into units and in
whatever order the rows come. Before the per-trial arc sums, ``resample_along_arc`` summed arc
length across the whole table, so ``leave_x`` / ``leave_y`` / ``leave_t_s`` moved by ~1e-11 with
the trials before a trial in its unit. SYNTHETIC data (the shipped synthetic DeepMind cohort).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from snap_behav.analysis.pipeline import AnalysisConfig, per_trial
from snap_behav.analysis.segments import (
    cumsum_per_trial,
    resample_along_arc,
    resample_curves,
    search_per_trial,
)
from snap_behav.analysis.similarity import resample_curve
from snap_behav.catalog import load_venue
from snap_behav.io.tables import KEY, read_trajectories

COHORT = Path(__file__).resolve().parents[2] / "data" / "cohorts" / "synthetic-deepmind.parquet"


def _ragged(rng, n_trials, max_len, *, decimals=None):
    sizes = rng.integers(0, max_len, n_trials)
    starts = np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64)
    x = rng.normal(0, 5, starts[-1])
    y = rng.normal(0, 5, starts[-1])
    if decimals is not None:  # repeated points: zero-length segments
        x, y = np.round(x, decimals), np.round(y, decimals)
    return x, y, starts


def test_cumsum_per_trial_is_each_trials_own_cumsum():
    rng = np.random.default_rng(0)
    for _ in range(20):
        v = rng.normal(size=0)
        sizes = rng.integers(0, 300, rng.integers(1, 40))
        starts = np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64)
        v = rng.exponential(1.0, starts[-1]) * 10.0 ** rng.integers(-3, 4, starts[-1])
        got = cumsum_per_trial(v, starts)
        for a, b in zip(starts[:-1], starts[1:], strict=True):
            assert got[a:b].tobytes() == np.cumsum(v[a:b]).tobytes()
        # a global cumsum would not do: the trials' sums would start from the previous total
        assert not np.array_equal(got, np.cumsum(v)) or (sizes > 0).sum() <= 1


def test_search_per_trial_matches_a_search_within_each_trial():
    rng = np.random.default_rng(1)
    x, _, starts = _ragged(rng, 30, 50)
    trial = np.repeat(np.arange(len(starts) - 1), np.diff(starts))
    vals = cumsum_per_trial(np.abs(x), starts)
    q_trial = np.repeat(np.arange(len(starts) - 1), 7)
    sizes = np.diff(starts)
    top = np.where(sizes > 0, vals[np.maximum(starts[1:] - 1, 0)], 1.0)
    q = rng.uniform(-1, 1.2, len(q_trial)) * top[q_trial]
    q[::5] = vals[np.minimum(starts[:-1][q_trial[::5]], len(vals) - 1)]  # exact ties
    for side in ("left", "right"):
        got = search_per_trial(vals, trial, q, q_trial, side=side)
        want = starts[:-1][q_trial] + np.array(
            [np.searchsorted(vals[starts[t]:starts[t + 1]], v, side=side)
             for t, v in zip(q_trial, q, strict=True)])
        np.testing.assert_array_equal(got, want)


@pytest.mark.parametrize("decimals", [None, 0])
def test_resample_curves_is_resample_curve_of_each_trial(decimals):
    rng = np.random.default_rng(2)
    x, y, starts = _ragged(rng, 40, 30, decimals=decimals)
    for step in (0.3, 1.0, 6.0):
        pts, off = resample_curves(x, y, starts, step)
        for i, (a, b) in enumerate(zip(starts[:-1], starts[1:], strict=True)):
            got = pts[off[i]:off[i + 1]]
            if a == b:
                assert len(got) == 0
                continue
            want = resample_curve(np.column_stack([x[a:b], y[a:b]]), step)
            assert got.shape == want.shape and got.tobytes() == want.tobytes()


def test_resampled_arc_of_a_trial_is_the_same_alone_or_after_others():
    rng = np.random.default_rng(3)
    x, y, starts = _ragged(rng, 25, 60)
    t = np.arange(len(x), dtype=float)
    rs = resample_along_arc(x, y, t, starts, 0.25)
    for i, (a, b) in enumerate(zip(starts[:-1], starts[1:], strict=True)):
        one = resample_along_arc(x[a:b], y[a:b], t[a:b], np.array([0, b - a]), 0.25)
        sl = slice(rs.starts[i], rs.starts[i + 1])
        assert rs.xy[sl].tobytes() == one.xy.tobytes()
        assert rs.t[sl].tobytes() == one.t.tobytes()
        assert rs.s[sl].tobytes() == one.s.tobytes()


def _units(samples: pd.DataFrame, sizes: list[int] | None, order: np.ndarray) -> list:
    """Split whole trials (in ``order``) into consecutive units of the given sizes."""
    keys = samples[list(KEY)].drop_duplicates().reset_index(drop=True).iloc[order]
    code = pd.MultiIndex.from_frame(samples[list(KEY)])
    out, lo = [], 0
    for n in sizes or [len(keys)]:
        want = pd.MultiIndex.from_frame(keys.iloc[lo:lo + n])
        out.append(samples[code.isin(want)].reset_index(drop=True))
        lo += n
    assert lo >= len(keys)
    return out


def test_per_trial_table_is_the_same_whichever_way_trials_are_split_into_units():
    samples = read_trajectories(COHORT)[0]
    venues = {"deepmind": load_venue("deepmind")}
    n = samples[list(KEY)].drop_duplicates().shape[0]
    assert n >= 20
    cfg = AnalysisConfig(similarity=False, figures=False)
    whole = per_trial(samples, venues, cfg)
    rng = np.random.default_rng(4)
    cuts = rng.multinomial(n - 4, np.ones(3) / 3).tolist() + [1, 1, 1, 1]
    splits = [
        ([1] * n, np.arange(n)),                       # one trial per unit
        ([7] * (n // 7 + 1), np.arange(n)[::-1]),      # units of 7, trials in reverse
        (cuts, rng.permutation(n)),                    # uneven units, shuffled trials
    ]
    for sizes, order in splits:
        parts = [per_trial(u, venues, cfg) for u in _units(samples, sizes, order) if len(u)]
        got = (pd.concat(parts, ignore_index=True)
               .sort_values(list(KEY), kind="mergesort").reset_index(drop=True))
        pd.testing.assert_frame_equal(got, whole, check_exact=True)
        for c in ("leave_x", "leave_y", "leave_t_s", "leave_s_m", "overlap_pct"):
            assert got[c].to_numpy().tobytes() == whole[c].to_numpy().tobytes(), c
    # rows in any order: the same table
    shuffled = samples.sample(frac=1.0, random_state=5).reset_index(drop=True)
    pd.testing.assert_frame_equal(per_trial(shuffled, venues, cfg), whole, check_exact=True)
