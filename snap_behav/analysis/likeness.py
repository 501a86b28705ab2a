"""How human-like is a model? Route-prediction scores of candidate models on human trials.

For every human trial, each candidate model contributes routes on the same task from the same
start (SNAP agents started where the trial started, the A* route, a fitted human model, ...).
This module takes those **route tables** (DESIGN.md trajectories tables, one per model) and never
runs an agent. A route table links each of its routes to the human trial it predicts by the
columns ``like_subject`` / ``like_trial`` (the agent's ``like`` mode writes them into its trials
table: :func:`with_like_columns` copies them onto the samples), or else by its start: a route
whose first sample lies within ``start_match_m`` of a human trial's first sample on the same
(layout, task) predicts that trial.

Routes
    The trip of every route, human or model, is the same rule as the metrics' (:mod:`.metrics`):
    its first sample to its first entry into the task's goal radius (to its last sample if it
    never enters), when venues are given; then resampled every ``step_m`` metres along its arc
    (:func:`snap_behav.analysis.similarity.resample_curve`).
Distances
    Discrete Frechet (m) and DTW (sum of coupled distances, m, at ``step_m``) from
    :mod:`snap_behav.analysis.similarity` (the one implementation, batched).
Score (lower is better)
    The energy score of the model's ``m`` routes ``X_1..X_m`` for the human route ``y`` and a
    distance ``d``::

        ES = 1/m sum_i d(X_i, y) - 1/(2 m (m - 1)) sum_{i != j} d(X_i, X_j)      (fair, default)
        ES = 1/m sum_i d(X_i, y) - 1/(2 m^2)       sum_{i != j} d(X_i, X_j)      (plain)

    The first term rewards routes near the person's, the second credits spread, so a model
    cannot win by scattering routes (which "distance to the nearest route" would reward). Every
    model is scored with the same ``m`` routes per trial; a model with one route on a trial (A*,
    any point forecast) has it repeated ``m`` times (spread 0, so its score is its distance);
    one with more than ``m`` routes has ``m`` drawn without replacement (seeded). The fair form
    (Ferro 2014) is unbiased for the score of the model's route distribution, so the model that
    generated the data scores best in expectation; the plain form scores the ``m`` routes as an
    empirical distribution and, with small ``m``, penalises spread a little. Propriety of the
    energy form needs a distance of negative type (Euclidean is); Frechet and DTW are not
    guaranteed to be, so the score is proper in practice rather than by theorem: the tests check
    that the generating model ranks first on synthetic data.
Per study
    The mean score per model and measure over the trials every model could score (complete
    cases), each model's share of trials won (lowest score; ties share the win), and the paired
    difference of two models (default ``snap - astar``) with its uncertainty from participants:
    a percentile bootstrap over participants of the mean of per-participant mean differences, and
    beside it the t interval on the participant means (n - 1 degrees of freedom). With ``n``
    participants the bootstrap has only ``C(2n - 1, n)`` distinct resamples (35 for 4
    participants), so its interval is coarse and, with few participants, too narrow:
    :func:`bootstrap_coverage` measures both intervals' coverage on synthetic participants.
"""

from __future__ import annotations

import logging
from collections.abc import Mapping
from dataclasses import dataclass, field
from math import comb

import numpy as np
import pandas as pd
from scipy import stats as sps

from snap_behav.analysis.reference import ReferenceCache, reattach
from snap_behav.analysis.segments import first_in_group
from snap_behav.analysis.similarity import MEASURES, resample_curve, similarity
from snap_behav.catalog import Venue
from snap_behav.errors import InputError, UsageError
from snap_behav.io.trials import index_trials

log = logging.getLogger(__name__)

#: The key of a human trial (a route table's ``like_subject`` / ``like_trial`` point at it).
TRIAL_KEY = ("study", "layout", "task", "subject", "trial")
LIKE_COLUMNS = ("like_subject", "like_trial")
ESTIMATORS = ("fair", "plain")


@dataclass(frozen=True)
class LikenessConfig:
    """Settings of the route-prediction score.

    Attributes
    ----------
    step_m
        Arc step (m) at which every route is resampled before the distances (one 1 m cell of the
        paper's state grid, section 3.1).
    n_routes
        Routes per model per trial, ``m``; None: the smallest number any model with more than one
        route offers on a trial (trials where a model offers between 2 and ``m - 1`` routes
        are not scored for it).
    measures
        Distances (columns of :data:`snap_behav.analysis.similarity.MEASURES`).
    estimator
        ``fair`` (unbiased for the route distribution) or ``plain`` (module docstring).
    start_match_m
        A route without ``like_subject`` / ``like_trial`` predicts the human trials whose first
        sample lies within this distance (m) of its own.
    pair
        The two models whose paired difference ``pair[0] - pair[1]`` is reported.
    n_boot
        Bootstrap resamples of participants.
    level
        Confidence level of the intervals.
    seed
        Seed of the route subsampling and of the bootstrap.
    """

    step_m: float = 1.0
    n_routes: int | None = None
    measures: tuple[str, ...] = ("frechet_m", "dtw_m")
    estimator: str = "fair"
    start_match_m: float = 0.5
    pair: tuple[str, str] = ("snap", "astar")
    n_boot: int = 4000
    level: float = 0.95
    seed: int = 0

    def __post_init__(self) -> None:
        if self.step_m <= 0:
            raise UsageError(f"step_m: expected a positive arc step in metres, got {self.step_m}")
        if self.n_routes is not None and self.n_routes < 1:
            raise UsageError(f"n_routes: expected >= 1 routes per model, got {self.n_routes}")
        bad = [m for m in self.measures if m not in MEASURES]
        if bad or not self.measures:
            raise UsageError(f"measures: expected some of {list(MEASURES)}, got "
                             f"{list(self.measures)}")
        if self.estimator not in ESTIMATORS:
            raise UsageError(f"estimator: expected one of {list(ESTIMATORS)}, got "
                             f"{self.estimator!r}")
        if not 0 < self.level < 1:
            raise UsageError(f"level: expected a confidence level in (0, 1), got {self.level}")
        if self.n_boot < 1:
            raise UsageError(f"n_boot: expected >= 1, got {self.n_boot}")


@dataclass(frozen=True)
class LikenessResult:
    """The scores and their summaries (see the module docstring for each definition).

    Attributes
    ----------
    scores
        One row per (human trial, model, measure): :data:`TRIAL_KEY`, ``model``, ``measure``,
        ``n_routes`` (m used), ``n_available`` (routes the model offered), ``to_human_m``
        (mean distance to the person's route), ``spread_m`` (the spread credit),
        ``score_m`` (energy score; NaN where the model could not be scored).
    summary
        Per (study, model, measure) on complete cases: ``n_trials``, ``n_participants``,
        ``mean_score_m``, ``sd_score_m``, ``median_score_m``, ``win_share`` (0..1).
    difference
        Per (study, measure): the paired difference ``pair[0] - pair[1]`` (columns in
        :func:`paired_difference`).
    config
        The settings used.
    """

    scores: pd.DataFrame
    summary: pd.DataFrame
    difference: pd.DataFrame
    config: LikenessConfig = field(default_factory=LikenessConfig)


# --- routes ---------------------------------------------------------------------------------

def with_like_columns(samples: pd.DataFrame, trials: pd.DataFrame | None) -> pd.DataFrame:
    """``samples`` with ``like_subject`` / ``like_trial`` copied from its trials table.

    The agent's ``like`` mode records which human trial each agent was started at in its trials
    table; the samples carry only the agent's own key. Samples already holding the columns, or
    trials lacking them, are returned unchanged.
    """
    if (all(c in samples.columns for c in LIKE_COLUMNS) or trials is None
            or not all(c in trials.columns for c in LIKE_COLUMNS)):
        return samples
    keys = ["study", "layout", "task", "source", "subject", "trial"]
    t = trials[[*keys, *LIKE_COLUMNS]].drop_duplicates(keys)
    return samples.merge(t, on=keys, how="left", validate="many_to_one")


def _goal_facts(keys: pd.DataFrame, venues: Mapping[str, Venue] | None
                ) -> tuple[np.ndarray, np.ndarray] | None:
    if venues is None:
        return None
    cache = ReferenceCache(venues)
    goal = np.full((len(keys), 2), np.nan)
    radius = np.full(len(keys), np.nan)
    for (layout, task), rows in keys.groupby(["layout", "task"], sort=True).indices.items():
        tk = cache.task(layout, task)
        goal[rows] = tk.goal
        radius[rows] = tk.goal_radius
    return goal, radius


def trip_samples(samples: pd.DataFrame, venues: Mapping[str, Venue] | None = None, *,
                 source: str = "<routes>"
                 ) -> tuple[pd.DataFrame, list[np.ndarray], list[np.ndarray]]:
    """Each trial's trip as logged: (keys, ``(k, 2)`` points, ``(k,)`` times).

    With ``venues``, a trip ends where it first enters its task's goal radius (the point where
    the entering segment crosses the goal circle, its time interpolated), as in
    :mod:`snap_behav.analysis.metrics`; without, it keeps every sample. ``keys`` has one row
    per trial (the trajectories key, plus ``like_subject`` / ``like_trial`` when the samples
    carry them) and ``start_x`` / ``start_y`` (the first sample).
    """
    from snap_behav.analysis.metrics import _trip

    idx = index_trials(samples, source)
    x = idx.take(samples["x"].to_numpy(dtype=float))
    y = idx.take(samples["y"].to_numpy(dtype=float))
    t = idx.take(samples["t"].to_numpy(dtype=float))
    keys = idx.keys.reset_index(drop=True).copy()
    first = idx.starts[:-1]
    for c in LIKE_COLUMNS:
        if c in samples.columns:
            keys[c] = idx.take(samples[c].to_numpy(dtype=object))[first]
    keys["start_x"], keys["start_y"] = x[first], y[first]
    st = idx.starts
    facts = _goal_facts(keys, venues)
    if facts is not None:
        goal, radius = facts
        trial = idx.trial_of_sample()
        near = np.hypot(x - goal[trial, 0], y - goal[trial, 1]) <= radius[trial]
        hit = first_in_group(near, trial, idx.n_trials)
        x, y, t, st, _ = _trip(x, y, t, st, trial, hit, goal, radius)
    xy = np.column_stack([x, y])
    pairs = list(zip(st[:-1], st[1:], strict=True))
    return keys, [xy[a:b] for a, b in pairs], [t[a:b] for a, b in pairs]


def trip_routes(samples: pd.DataFrame, venues: Mapping[str, Venue] | None = None, *,
                step_m: float = 1.0, source: str = "<routes>"
                ) -> tuple[pd.DataFrame, list[np.ndarray]]:
    """Each trial's trip (:func:`trip_samples`) resampled every ``step_m`` m along its arc:
    (keys, curves)."""
    keys, xy, _ = trip_samples(samples, venues, source=source)
    return keys, [resample_curve(c, step_m) for c in xy]


def astar_routes(humans: pd.DataFrame, venues: Mapping[str, Venue], *, cell_size: float = 1.0,
                 max_start_snap: float = 1.5, source: str = "astar") -> pd.DataFrame:
    """The A* route of every human trial as a route table (one route per trial).

    The reference of :mod:`snap_behav.analysis.reference`: the smoothed 8-connected A* path on
    the task's test-time layout from the trial's own first sample (re-attached to it) to the
    goal. ``t`` is the arc length at 1 m/s. Rows carry ``like_subject`` / ``like_trial``;
    trials without a reference (start off the grid, goal unreachable) get no route.
    """
    idx = index_trials(humans, "<humans>")
    first = idx.starts[:-1]
    sx = idx.take(humans["x"].to_numpy(dtype=float))[first]
    sy = idx.take(humans["y"].to_numpy(dtype=float))[first]
    keys = idx.keys.reset_index(drop=True)
    cache = ReferenceCache(venues, cell_size, max_start_snap)
    frames = []
    for (layout, task), rows in keys.groupby(["layout", "task"], sort=True).indices.items():
        start = np.column_stack([sx[rows], sy[rows]])
        cells = cache.start_cells(layout, task, start)
        for r, cell, s in zip(rows, cells, start, strict=True):
            if cell[0] < 0:
                continue
            ref = cache.path(layout, task, (int(cell[0]), int(cell[1])))
            if ref is None:
                continue
            pts = reattach(ref.points, s)
            arc = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(pts, axis=0).T))])
            k = keys.iloc[r]
            frames.append(pd.DataFrame({
                "study": k["study"], "layout": layout, "task": task, "source": source,
                "subject": f"{source}:{k['subject']}", "trial": int(k["trial"]), "t": arc,
                "x": pts[:, 0], "y": pts[:, 1], "synthetic": False,
                "like_subject": str(k["subject"]), "like_trial": int(k["trial"])}))
    missing = len(keys) - len(frames)
    if missing:
        log.warning("%d human trial(s) have no A* route (start off the grid or goal "
                    "unreachable)", missing)
    if not frames:
        raise InputError("no human trial has an A* route", source="<humans>", field="x, y")
    return pd.concat(frames, ignore_index=True)


def _link(hkeys: pd.DataFrame, mkeys: pd.DataFrame, tol: float, name: str) -> list[np.ndarray]:
    """For each human trial, the model trials (row numbers of ``mkeys``) predicting it."""
    out: list[list[int]] = [[] for _ in range(len(hkeys))]
    if all(c in mkeys.columns for c in LIKE_COLUMNS) and mkeys["like_subject"].notna().any():
        h = {(str(r.layout), str(r.task), str(r.subject), int(r.trial)): i
             for i, r in enumerate(hkeys.itertuples(index=False))}
        for j, r in enumerate(mkeys.itertuples(index=False)):
            if pd.isna(r.like_subject):
                continue
            i = h.get((str(r.layout), str(r.task), str(r.like_subject), int(r.like_trial)))
            if i is not None:
                out[i].append(j)
        return [np.asarray(v, dtype=np.int64) for v in out]
    mgroups = mkeys.groupby(["layout", "task"], sort=False).indices
    for (layout, task), hrows in hkeys.groupby(["layout", "task"], sort=False).indices.items():
        mrows = mgroups.get((layout, task))
        if mrows is None:
            continue
        hs = hkeys[["start_x", "start_y"]].to_numpy(float)[hrows]
        ms = mkeys[["start_x", "start_y"]].to_numpy(float)[mrows]
        d = np.hypot(hs[:, None, 0] - ms[None, :, 0], hs[:, None, 1] - ms[None, :, 1])
        for a, i in enumerate(hrows):
            out[i].extend(mrows[d[a] <= tol].tolist())
    if not any(len(v) for v in out):
        log.warning("model %s: no route starts within %.2f m of a human trial's start and it "
                    "has no like_subject / like_trial columns", name, tol)
    return [np.asarray(v, dtype=np.int64) for v in out]


# --- scores ---------------------------------------------------------------------------------

def energy_score(to_human: np.ndarray, pairwise: np.ndarray, m: int, *,
                 estimator: str = "fair") -> float:
    """Energy score of ``m`` routes from the distances to the person's route and between routes.

    Parameters
    ----------
    to_human
        ``(m,)`` distances ``d(X_i, y)``.
    pairwise
        Distances ``d(X_i, X_j)`` of the ``i < j`` pairs (``m (m - 1) / 2`` of them; pairs of a
        repeated route may be left out, they are 0).
    m
        Number of routes.
    estimator
        ``fair`` or ``plain`` (module docstring).
    """
    to_h = float(np.sum(to_human)) / m
    s = float(np.sum(pairwise))
    if m < 2:
        return to_h
    return to_h - (s / (m * (m - 1)) if estimator == "fair" else s / (m * m))


def route_scores(humans: pd.DataFrame, models: Mapping[str, pd.DataFrame],
                 venues: Mapping[str, Venue] | None = None,
                 config: LikenessConfig = LikenessConfig()) -> pd.DataFrame:
    """Energy score of every model on every human trial (``LikenessResult.scores``).

    Parameters
    ----------
    humans
        Trajectories table of the people (rows of source ``human``; all rows if none is).
    models
        ``name -> route table`` (trajectories tables; module docstring for how routes link to
        trials). The A* route comes from :func:`astar_routes`.
    venues
        ``layout id -> Venue``; trips end at the goal radius when given.
    config
        :class:`LikenessConfig`.
    """
    if not models:
        raise UsageError("expected at least one model's route table")
    if "source" in humans.columns and (humans["source"] == "human").any():
        humans = humans[humans["source"] == "human"]
    hkeys, hcurves = trip_routes(humans, venues, step_m=config.step_m, source="<humans>")
    linked: dict[str, tuple[list[np.ndarray], list[np.ndarray]]] = {}
    for name, table in models.items():
        mkeys, mcurves = trip_routes(table, venues, step_m=config.step_m, source=f"<{name}>")
        linked[name] = (_link(hkeys, mkeys, config.start_match_m, name), mcurves)
    counts = {name: np.array([len(v) for v in links]) for name, (links, _) in linked.items()}
    m = config.n_routes
    if m is None:
        many = np.concatenate([c[c > 1] for c in counts.values()] + [np.zeros(0, np.int64)])
        m = int(many.min()) if len(many) else 1
    rng = np.random.default_rng(config.seed)
    # gather every distance pair once: (human curve or model curve, model curve)
    pa: list[np.ndarray] = []
    pb: list[np.ndarray] = []
    jobs = []  # (human row, model, n_available, [pair ids to human], [pair ids between])
    names = list(models)
    for i in range(len(hkeys)):
        for name in names:
            links, mcurves = linked[name]
            ids = links[i]
            k = len(ids)
            if k == 0 or 1 < k < m:
                jobs.append((i, name, k, None, None))
                continue
            chosen = ids if k == 1 else np.sort(rng.choice(ids, m, replace=False))
            to_h = []
            for j in chosen:
                to_h.append(len(pa))
                pa.append(hcurves[i])
                pb.append(mcurves[j])
            between = []
            for u in range(len(chosen)):
                for v in range(u + 1, len(chosen)):
                    between.append(len(pa))
                    pa.append(mcurves[chosen[u]])
                    pb.append(mcurves[chosen[v]])
            jobs.append((i, name, k, to_h, between))
    dist = similarity(pa, pb) if pa else np.zeros((0, 3))
    cols = [MEASURES.index(c) for c in config.measures]
    rows = []
    records = hkeys[list(TRIAL_KEY)].to_dict("records")
    for i, name, k, to_h, between in jobs:
        base = records[i]
        for measure, col in zip(config.measures, cols, strict=True):
            row = {**base, "model": name, "measure": measure, "n_available": k,
                   "n_routes": m if to_h is not None else 0,
                   "to_human_m": np.nan, "spread_m": np.nan, "score_m": np.nan}
            if to_h is not None:
                d_h = dist[to_h, col]
                if len(to_h) == 1:  # one route, repeated m times: spread 0
                    d_h = np.repeat(d_h, m)
                d_b = dist[between, col] if between else np.zeros(0)
                score = energy_score(d_h, d_b, m, estimator=config.estimator)
                row.update(to_human_m=float(d_h.mean()), spread_m=float(d_h.mean()) - score,
                           score_m=score)
            rows.append(row)
    out = pd.DataFrame(rows)
    unscored = out[out["score_m"].isna()].groupby("model").size()
    for name, n in unscored.items():
        log.warning("model %s: %d (trial, measure) pair(s) not scored (no route, or fewer than "
                    "m = %d routes)", name, int(n), m)
    out.attrs["n_routes"] = m
    return out


def _complete(scores: pd.DataFrame) -> pd.DataFrame:
    """Rows of the (trial, measure) groups that every model scored."""
    keys = [*TRIAL_KEY, "measure"]
    n_models = scores["model"].nunique()
    ok = scores.dropna(subset=["score_m"])
    full = ok.groupby(keys, sort=False)["model"].transform("size") == n_models
    return ok[full]


def win_shares(scores: pd.DataFrame) -> pd.DataFrame:
    """Per (study, model, measure), the share of complete trials the model wins (lowest score;
    a tie of ``k`` models gives each ``1/k``)."""
    c = _complete(scores).copy()
    keys = [*TRIAL_KEY, "measure"]
    best = c.groupby(keys, sort=False)["score_m"].transform("min")
    c["win"] = (c["score_m"] <= best + 1e-12 * np.maximum(1.0, np.abs(best))).astype(float)
    c["win"] /= c.groupby(keys, sort=False)["win"].transform("sum")
    return (c.groupby(["study", "model", "measure"], sort=True)["win"].mean()
            .rename("win_share").reset_index())


def summarise(scores: pd.DataFrame) -> pd.DataFrame:
    """``LikenessResult.summary``: mean score and win share per (study, model, measure)."""
    c = _complete(scores)
    g = c.groupby(["study", "model", "measure"], sort=True)
    out = g.agg(n_trials=("score_m", "size"), n_participants=("subject", "nunique"),
                mean_score_m=("score_m", "mean"), sd_score_m=("score_m", "std"),
                median_score_m=("score_m", "median")).reset_index()
    return out.merge(win_shares(scores), on=["study", "model", "measure"], how="left")


# --- uncertainty over participants ----------------------------------------------------------

def distinct_resamples(n: int) -> int:
    """Distinct bootstrap resamples (multisets) of ``n`` participants: ``C(2n - 1, n)``."""
    return comb(2 * n - 1, n) if n > 0 else 0


def participant_intervals(means: np.ndarray, *, n_boot: int = 4000, level: float = 0.95,
                          rng: np.random.Generator | None = None, seed: int = 0
                          ) -> dict[str, float]:
    """Mean of per-participant means with a percentile bootstrap and a t interval.

    Parameters
    ----------
    means
        ``(n,)`` per-participant mean differences (each participant weighs the same).

    Returns
    -------
    dict
        ``estimate``, ``boot_low``, ``boot_high`` (resampling participants with replacement),
        ``t_low``, ``t_high`` (``mean +- t_{n-1} s / sqrt(n)``), ``boot_distinct`` (distinct
        bootstrap means seen).
    """
    x = np.asarray(means, dtype=float)
    x = x[np.isfinite(x)]
    n = len(x)
    nan = {"estimate": np.nan, "boot_low": np.nan, "boot_high": np.nan, "t_low": np.nan,
           "t_high": np.nan, "boot_distinct": 0}
    if n == 0:
        return nan
    rng = rng if rng is not None else np.random.default_rng(seed)
    est = float(x.mean())
    boot = x[rng.integers(0, n, (n_boot, n))].mean(axis=1)
    q = (1 - level) / 2
    lo, hi = np.quantile(boot, [q, 1 - q])
    out = {"estimate": est, "boot_low": float(lo), "boot_high": float(hi),
           "t_low": np.nan, "t_high": np.nan,
           "boot_distinct": int(len(np.unique(np.round(boot, 12))))}
    if n > 1:
        half = float(sps.t.ppf(1 - q, n - 1) * x.std(ddof=1) / np.sqrt(n))
        out["t_low"], out["t_high"] = est - half, est + half
    return out


def paired_difference(scores: pd.DataFrame, pair: tuple[str, str] = ("snap", "astar"), *,
                      n_boot: int = 4000, level: float = 0.95, seed: int = 0) -> pd.DataFrame:
    """Per (study, measure): the paired score difference ``pair[0] - pair[1]`` over trials.

    Columns: study, measure, model_a, model_b, n_trials, n_participants, mean_diff_m (mean over
    participants of their mean trial difference), boot_low_m / boot_high_m (percentile bootstrap
    over participants), t_low_m / t_high_m (t interval on participant means),
    boot_distinct_resamples (``C(2n - 1, n)``), boot_distinct_means (distinct bootstrap means
    seen), a_better_share (share of paired trials where ``pair[0]`` scores lower), level.
    Negative differences mean ``pair[0]`` predicts people better.
    """
    a, b = pair
    have = set(scores["model"])
    if a not in have or b not in have:
        raise UsageError(f"paired difference {a} - {b}: models present are {sorted(have)}")
    keys = [*TRIAL_KEY, "measure"]
    w = (scores[scores["model"].isin(pair)].dropna(subset=["score_m"])
         .pivot_table(index=keys, columns="model", values="score_m", aggfunc="first")
         .dropna().reset_index())
    rng = np.random.default_rng(seed)
    rows = []
    for (study, measure), g in w.groupby(["study", "measure"], sort=True):
        d = g[a] - g[b]
        per = d.groupby(g["subject"].astype(str)).mean()
        iv = participant_intervals(per.to_numpy(), n_boot=n_boot, level=level, rng=rng)
        rows.append({"study": study, "measure": measure, "model_a": a, "model_b": b,
                     "n_trials": int(len(g)), "n_participants": int(len(per)),
                     "mean_diff_m": iv["estimate"], "boot_low_m": iv["boot_low"],
                     "boot_high_m": iv["boot_high"], "t_low_m": iv["t_low"],
                     "t_high_m": iv["t_high"],
                     "boot_distinct_resamples": distinct_resamples(len(per)),
                     "boot_distinct_means": iv["boot_distinct"],
                     "a_better_share": float((d < 0).mean() + 0.5 * (d == 0).mean()),
                     "level": level})
    return pd.DataFrame(rows)


def bootstrap_coverage(n_participants: int = 20, trials_per_participant: int = 10, *,
                       true_diff: float = -1.0, sd_participant: float = 1.0,
                       sd_trial: float = 3.0, n_reps: int = 400, n_boot: int = 1000,
                       level: float = 0.95, seed: int = 0) -> dict[str, float]:
    """Coverage of :func:`participant_intervals` on SYNTHETIC participants with a known truth.

    Each replicate draws ``n_participants`` participants with effect ``true_diff + u_j``,
    ``u_j ~ N(0, sd_participant)``, and ``trials_per_participant`` paired trial differences per
    participant with skewed (centred gamma, shape 2) noise of SD ``sd_trial``; both intervals
    are computed from the participant means. Returns the share of replicates whose interval
    covers ``true_diff`` (``boot_coverage``, ``t_coverage``), their mean widths, and
    ``distinct_resamples``.
    """
    rng = np.random.default_rng(seed)
    hit_b = hit_t = 0
    wb, wt = [], []
    shape = 2.0
    for _ in range(n_reps):
        u = rng.normal(0.0, sd_participant, n_participants)
        e = (rng.gamma(shape, 1.0, (n_participants, trials_per_participant)) - shape)
        e *= sd_trial / np.sqrt(shape)
        means = true_diff + u + e.mean(axis=1)
        iv = participant_intervals(means, n_boot=n_boot, level=level, rng=rng)
        hit_b += iv["boot_low"] <= true_diff <= iv["boot_high"]
        hit_t += iv["t_low"] <= true_diff <= iv["t_high"]
        wb.append(iv["boot_high"] - iv["boot_low"])
        wt.append(iv["t_high"] - iv["t_low"])
    return {"n_participants": n_participants, "trials_per_participant": trials_per_participant,
            "n_reps": n_reps, "level": level, "boot_coverage": hit_b / n_reps,
            "t_coverage": hit_t / n_reps, "boot_mean_width": float(np.mean(wb)),
            "t_mean_width": float(np.mean(wt)),
            "distinct_resamples": distinct_resamples(n_participants)}


def likeness(humans: pd.DataFrame, models: Mapping[str, pd.DataFrame],
             venues: Mapping[str, Venue] | None = None,
             config: LikenessConfig = LikenessConfig()) -> LikenessResult:
    """Scores, per-study summary and the paired difference ``config.pair`` (module docstring).

    The paired difference is computed only when both models of ``config.pair`` are present.
    """
    scores = route_scores(humans, models, venues, config)
    summary = summarise(scores)
    if all(p in models for p in config.pair):
        diff = paired_difference(scores, config.pair, n_boot=config.n_boot, level=config.level,
                                 seed=config.seed)
    else:
        diff = pd.DataFrame()
    return LikenessResult(scores, summary, diff, config)


__all__ = ["ESTIMATORS", "LIKE_COLUMNS", "TRIAL_KEY", "LikenessConfig", "LikenessResult",
           "astar_routes", "bootstrap_coverage", "distinct_resamples", "energy_score",
           "likeness", "paired_difference", "participant_intervals", "route_scores",
           "summarise", "trip_routes", "trip_samples", "win_shares", "with_like_columns"]
