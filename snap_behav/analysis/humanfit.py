"""Summary statistics for fitting a human wayfinding model to real trips (issue 19 item 3).

The fit itself (simulating the synthetic cohort's model on the real trips' starts and goals) is
in :mod:`snap_behav.study.humanfit`; this module only reads per-trial tables, as the rest of
``analysis`` does, so the same statistics describe people and the model alike.

Moments of a set of trips (simulated method of moments, McFadden 1989; Gourieroux, Monfort &
Renault 1993):

- ``log_excess_q25``, ``log_excess_q50``, ``log_excess_q75``, ``log_excess_q90``: quantiles of
  ``log(path / shortest)`` over trips (the metrics' ``excess_ratio``: first sample to the first
  entry into the goal radius, over the geodesic to the goal disc). Logs, so that a ratio of 2 and
  one of 4 are as far apart as 1 and 2, and the statistic is scale-free.
- ``overlap_mean``: mean share of a trip within the overlap tolerance of the A* path
  (``overlap_pct / 100``).
- ``turns_per_100m``: turns above the decision-point threshold
  (:func:`snap_behav.analysis.decisions.decision_points`) per 100 m of trip, pooled over trips;
  only when the trips carry ``n_turns`` (:func:`with_turn_counts`).

:func:`smm_distance` is the weighted squared distance between two moment vectors, each moment
divided by its bootstrap standard error over the observed trips (:func:`moment_scales`); the
held-out check (:func:`held_out`) compares excess-ratio distributions with the two-sample
Kolmogorov-Smirnov statistic and the difference of medians.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from snap_behav.errors import UsageError

#: The moments, in order (module docstring).
MOMENTS = ("log_excess_q25", "log_excess_q50", "log_excess_q75", "log_excess_q90",
           "overlap_mean", "turns_per_100m")
#: Trip key of the per-trial tables.
TRIP_KEY = ("layout", "task", "subject", "trial")
#: Smallest bootstrap standard error used as a moment's scale (a constant moment would divide
#: by zero otherwise).
MIN_SCALE = 1e-3


def _usable(trials: pd.DataFrame) -> pd.DataFrame:
    need = {"excess_ratio", "overlap_pct", "path_length_m"}
    missing = sorted(need - set(trials.columns))
    if missing:
        raise UsageError(f"trip moments need the per-trial metrics columns {missing}")
    r = trials["excess_ratio"].to_numpy(dtype=float)
    return trials[np.isfinite(r) & (r > 0)]


def with_turn_counts(trials: pd.DataFrame, turns: pd.DataFrame) -> pd.DataFrame:
    """``trials`` with ``n_turns``: the decision points of kind ``turn`` of each trip
    (:data:`TRIP_KEY` columns of ``turns``; other kinds are ignored)."""
    if "kind" in turns.columns:
        turns = turns[turns["kind"] == "turn"]
    key = list(TRIP_KEY)
    counts = turns.astype({k: str for k in key}).groupby(key).size().rename("n_turns")
    out = trials.astype({k: str for k in key}).merge(counts, left_on=key, right_index=True,
                                                     how="left")
    out["n_turns"] = out["n_turns"].fillna(0).astype(np.int64)
    out.index = trials.index
    return out


def trip_moments(trials: pd.DataFrame) -> pd.Series:
    """The moments of a set of trips (module docstring).

    Parameters
    ----------
    trials
        Per-trial metrics (:func:`snap_behav.analysis.metrics.trial_metrics`): ``excess_ratio``,
        ``overlap_pct``, ``path_length_m``, and ``n_turns`` (:func:`with_turn_counts`) for
        ``turns_per_100m``; trips with a non-finite ratio are left out.

    Returns
    -------
    Series
        Indexed by the moment names (``turns_per_100m`` only with ``n_turns``).
    """
    t = _usable(trials)
    if not len(t):
        raise UsageError("no trip with a finite excess ratio")
    lr = np.log(t["excess_ratio"].to_numpy(dtype=float))
    q = np.quantile(lr, [0.25, 0.5, 0.75, 0.9])
    out = dict(zip(MOMENTS[:4], q.tolist(), strict=True))
    out["overlap_mean"] = float(np.mean(t["overlap_pct"].to_numpy(dtype=float))) / 100.0
    if "n_turns" in t.columns:
        length = float(t["path_length_m"].sum())
        out["turns_per_100m"] = 100.0 * float(t["n_turns"].sum()) / length if length > 0 \
            else 0.0
    return pd.Series(out, dtype=float)


def moment_scales(trials: pd.DataFrame, *, n_boot: int = 200, seed: int = 0) -> pd.Series:
    """Bootstrap standard error of each moment over the trips (resampled with replacement),
    floored at :data:`MIN_SCALE`: the weights of :func:`smm_distance`."""
    t = _usable(trials).reset_index(drop=True)
    rng = np.random.default_rng(seed)
    draws = [trip_moments(t.iloc[rng.integers(0, len(t), len(t))]) for _ in range(int(n_boot))]
    return pd.DataFrame(draws).std(ddof=1).clip(lower=MIN_SCALE)


def smm_distance(observed: pd.Series, simulated: pd.Series, scales: pd.Series) -> float:
    """``sum_k ((simulated_k - observed_k) / scale_k) ** 2`` over the moments ``observed`` has."""
    keys = list(observed.index)
    missing = [k for k in keys if k not in simulated.index or k not in scales.index]
    if missing:
        raise UsageError(f"moments {missing} are missing from the simulated set or the scales")
    d = (simulated[keys].to_numpy(dtype=float) - observed.to_numpy(dtype=float)) / \
        scales[keys].to_numpy(dtype=float)
    return float(np.sum(d * d))


def held_out(observed: pd.DataFrame, model: pd.DataFrame) -> dict[str, float]:
    """Excess-ratio distributions of held-out people vs the model on the same trips.

    Returns ``ks`` (two-sample Kolmogorov-Smirnov statistic), ``ks_p`` (its p-value),
    ``median_observed``, ``median_model``, ``median_diff`` (model - observed) and the trip
    counts.
    """
    from scipy.stats import ks_2samp

    a = _usable(observed)["excess_ratio"].to_numpy(dtype=float)
    b = _usable(model)["excess_ratio"].to_numpy(dtype=float)
    if not len(a) or not len(b):
        raise UsageError("held-out check: no trip with a finite excess ratio on one side")
    res = ks_2samp(a, b)
    return {"ks": float(res.statistic), "ks_p": float(res.pvalue),
            "median_observed": float(np.median(a)), "median_model": float(np.median(b)),
            "median_diff": float(np.median(b) - np.median(a)),
            "n_observed": int(len(a)), "n_model": int(len(b))}
