"""Per-trial metrics of a trajectories table (DESIGN.md "Metrics"), vectorised over all samples.

:func:`trial_metrics` turns the samples of any number of trials (humans, agents or both, any
layouts) into one row per trial, keyed by :data:`snap_behav.io.tables.KEY`. Each output column is
defined once, in :data:`METRIC_DEFINITIONS`; that text is the definition.

**A trip** is one definition for humans and agents alike: a trial's samples from its first
sample to its first entry into the goal radius (the point where the segment reaching the first
sample within the radius crosses the goal circle), or to its last sample when it never enters.
Path length, A* overlap, the departure point and the door tests are measured on the trip; what
was logged after the entry stays in the trajectories table and is reported as ``after_goal_m``.
The shortest length is the exact geodesic from the trip's first sample to the goal disc
(:mod:`snap_behav.spatial.visibility`), so a trip whose segments lie in the free area has an
excess ratio of at least 1.

Vectorisation: samples are handled as flat arrays with trial offsets (:mod:`.segments`); the only
Python loops run over (layout, task) pairs, distinct A* start cells and the opened / blocked doors,
never over samples or trials.
"""

from __future__ import annotations

import logging
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
import pandas as pd

from snap_behav.analysis.doors import crossed_door, door_sides, entered_area
from snap_behav.analysis.reference import ReferenceCache
from snap_behav.analysis.segments import (
    distance_to_references,
    first_in_group,
    pad_polylines,
    per_trial_sum,
    resample_along_arc,
    segment_lengths,
)
from snap_behav.catalog import Venue
from snap_behav.io.tables import KEY
from snap_behav.io.trials import TrialIndex, index_trials
from snap_behav.lru import LRUDict

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class MetricsConfig:
    """Settings of the per-trial metrics.

    Attributes
    ----------
    overlap_tolerance
        Distance (m) from the A* path within which a stretch of path "overlaps" it. DESIGN.md
        "Metrics": 1 m, one cell of the paper's 1 m grid (section 3.1); Table 3 does not state it.
    resample_step
        Arc step (m) at which paths are resampled for the overlap and the departure point.
    cell_size
        Grid cell (m) of the A* reference, 1 m as the paper's state grid (section 3.1).
    max_start_snap
        A first sample in a wall cell is moved to the nearest free cell within this distance (m).
    door_side_radius
        How far (m) on each side of an opened door counts as that door's side (shortcut test).
    """

    overlap_tolerance: float = 1.0   # DESIGN.md "Metrics": 1 m (one cell, paper 3.1)
    resample_step: float = 0.25      # a quarter cell: overlap resolution 0.25 m of arc
    cell_size: float = 1.0           # paper 3.1: 1 x 1 m states
    max_start_snap: float = 1.5      # one diagonal cell
    door_side_radius: float = 2.0    # two cells either side of the door


#: Output columns and their definitions (these are the metrics' definitions).
METRIC_DEFINITIONS: dict[str, str] = {
    "synthetic": "true when any sample of the trial is synthetic (generated humans)",
    "kind": "the task's kind: shortest, detour, shortcut or distance",
    "n_samples": "number of samples in the trial",
    "duration_s": "t of the last sample minus t of the first (s)",
    "path_length_m": (
        "the trip's length (m): sum of the straight segment lengths from the first sample to the "
        "trial's first entry into the goal radius (the point where the segment that ends at the "
        "first sample within goal_radius of the goal crosses the goal circle; 0 when the first "
        "sample is inside), or to the last sample when no sample comes within the radius; the "
        "same rule for humans and agents"),
    "after_goal_m": (
        "length (m) logged after that entry into the goal radius (0 when the trial never "
        "enters it); path_length_m + after_goal_m is the whole logged path"),
    "mean_speed_mps": (
        "(path_length_m + after_goal_m) / duration_s: the whole logged path over the whole "
        "logged time (m/s); NaN for a zero duration"),
    "start_x": "x of the first sample (m)",
    "start_y": "y of the first sample (m)",
    "end_x": "x of the last sample (m)",
    "end_y": "y of the last sample (m)",
    "off_area_samples": (
        "number of samples outside the task's test-time free area (boundary counts as inside): "
        "samples in the wall tolerance of a human log, or through a closed door"),
    "shortest_length_m": (
        "exact geodesic (m) in the task's test-time free area (closed doors are walls) from the "
        "trial's first sample to the goal disc (all points within goal_radius of the goal): a "
        "visibility graph over the area's reflex vertices and the goal circle's crossings of "
        "its boundary, Dijkstra from the disc (snap_behav.spatial.visibility), not a grid path; "
        "a first sample outside the area is moved to the nearest point of the area within "
        "max_start_snap, else NaN; 0 when the first sample is in the disc"),
    "excess_ratio": (
        "path_length_m / shortest_length_m (1 = as short as possible; never below 1 for a trip "
        "whose segments lie in the free area); NaN when shortest_length_m is 0 or NaN"),
    "overlap_pct": (
        "A* overlap (%, paper Table 3): share of the trip's length (path_length_m, resampled "
        "evenly along its arc at resample_step) lying within overlap_tolerance of the smoothed "
        "A* path"),
    "reached_goal": (
        "the path comes within the task's goal radius of the goal at a time (since the first "
        "sample) no later than the task's time limit"),
    "time_to_goal_s": "time (s) of the first sample within the goal radius; NaN if never",
    "detour_success": (
        "detour tasks only (T3/T4): reached_goal, and no sample or segment midpoint of the trip "
        "inside the blocked door's footprint; NA for other tasks"),
    "shortcut_taken": (
        "shortcut tasks only (T5): the trip (up to its entry into the goal radius, then the "
        "goal itself when reached_goal) crosses the opened door's footprint from the free "
        "ground on one side to the other (see analysis.doors.crossed_door); NA for other "
        "tasks"),
    "leave_x": ("x (m) of the trip's first resampled point farther than overlap_tolerance "
                "from A*"),
    "leave_y": "y (m) of that point",
    "leave_s_m": "arc position (m from the start) of that point; NaN if the path never leaves",
    "leave_t_s": "time (s since the first sample) at that point",
}

METRIC_COLUMNS = tuple(METRIC_DEFINITIONS)


#: Reference caches kept per process (one per venues mapping and grid settings), so the work
#: units of one analysis (:mod:`snap_behav.study.kernels`) share each task's grids, A* paths and
#: goal geodesic graph instead of building them again per unit.
REFERENCE_CACHES = 8
_CACHES: LRUDict = LRUDict(REFERENCE_CACHES)


def reference_cache(venues: Mapping[str, Venue], cell_size: float = 1.0,
                    max_snap: float = 1.5) -> ReferenceCache:
    """The process's :class:`ReferenceCache` of these venues and settings (built on first use).

    Entries are keyed by the venues' identity (venues are frozen) and hold them, so an id is
    never reused while its entry lives; at most :data:`REFERENCE_CACHES` are kept (LRU). A
    cache's contents depend only on the venue, task and start cell, so a shared cache gives
    the same numbers as a fresh one."""
    key = (float(cell_size), float(max_snap),
           tuple(sorted((str(k), id(v)) for k, v in venues.items())))
    hit = _CACHES.get(key)
    if hit is None:
        hit = (dict(venues), ReferenceCache(dict(venues), cell_size, max_snap))
        _CACHES[key] = hit
    return hit[1]


def _bool_per_trial(values: np.ndarray, starts: np.ndarray) -> np.ndarray:
    out = np.zeros(len(starts) - 1, dtype=bool)
    nonempty = starts[:-1] < starts[1:]
    if nonempty.any():
        out[nonempty] = np.logical_or.reduceat(values.astype(bool), starts[:-1][nonempty])
    return out


@dataclass(frozen=True)
class _TaskArrays:
    kind: np.ndarray
    goal: np.ndarray
    radius: np.ndarray
    limit: np.ndarray
    ref_a: np.ndarray
    ref_b: np.ndarray
    ref_valid: np.ndarray
    has_ref: np.ndarray
    shortest: np.ndarray
    ref_points: list
    ref_id: np.ndarray


def _task_arrays(idx: TrialIndex, start_xy: np.ndarray, cache: ReferenceCache) -> _TaskArrays:
    """Per-trial task facts, A* reference paths (one A* per distinct start cell) and the exact
    shortest length (geodesic to the goal disc, :meth:`ReferenceCache.geodesic`)."""
    n = idx.n_trials
    kind = np.empty(n, dtype=object)
    goal = np.full((n, 2), np.nan)
    radius = np.full(n, np.nan)
    limit = np.full(n, np.nan)
    ref_id = np.full(n, -1, dtype=np.int64)
    polylines: list[np.ndarray] = []
    ref_len: list[float] = []
    lay = idx.keys["layout"].to_numpy(dtype=object)
    tsk = idx.keys["task"].to_numpy(dtype=object)
    pairs = pd.DataFrame({"l": lay, "t": tsk}).groupby(["l", "t"], sort=True).indices
    for (layout, task_id), rows in pairs.items():  # one pass per (layout, task)
        task = cache.task(layout, task_id)
        kind[rows] = task.kind
        goal[rows] = task.goal
        radius[rows] = task.goal_radius
        limit[rows] = task.time_limit
        cells = cache.start_cells(layout, task_id, start_xy[rows])
        uniq, inv = np.unique(cells, axis=0, return_inverse=True)
        inv = inv.reshape(-1)
        for u, cell in enumerate(uniq):  # one A* per distinct start cell
            if cell[0] < 0:
                continue
            ref = cache.path(layout, task_id, (int(cell[0]), int(cell[1])))
            if ref is None:
                continue
            ref_id[rows[inv == u]] = len(polylines)
            polylines.append(ref.points)
            ref_len.append(ref.length)
    a, b, valid = pad_polylines(polylines or [np.zeros((1, 2))])
    has = ref_id >= 0
    rid = np.maximum(ref_id, 0)
    ta, tb, tv = a[rid], b[rid], valid[rid]
    # re-attach each reference to the trial's own start: only the first segment changes
    first_b = tb[:, 0]
    old = np.hypot(*(first_b - ta[:, 0]).T)
    ta[:, 0] = start_xy
    new = np.hypot(*(first_b - ta[:, 0]).T)
    del old, new
    tv = tv & has[:, None]
    n_missing = int((~has).sum())
    if n_missing:
        log.warning("%d trial(s) have no A* reference (start off the free grid or goal "
                    "unreachable); their overlap is NaN", n_missing)
    # the shortest length: the exact geodesic to the goal disc, one batch per (layout, task),
    # once per distinct start point (each point's geodesic depends on that point alone)
    shortest = np.full(n, np.nan)
    for (layout, task_id), rows in pairs.items():
        uniq, inv = np.unique(start_xy[rows], axis=0, return_inverse=True)
        shortest[rows] = cache.geodesic(layout, task_id, uniq)[inv.reshape(-1)]
    return _TaskArrays(kind, goal, radius, limit, ta, tb, tv, has, shortest, polylines, ref_id)


def _trip(x: np.ndarray, y: np.ndarray, t: np.ndarray, starts: np.ndarray, trial: np.ndarray,
          hit: np.ndarray, goal: np.ndarray, radius: np.ndarray):
    """The samples of each trial's trip: up to its first sample within the goal radius
    (``hit``), that sample moved back to where the segment reaching it crosses the goal circle
    (its time interpolated along the segment). Trials with ``hit < 0`` keep every sample.

    With ``p = a + u (b - a)`` on the entering segment ``a -> b`` (``a`` outside, ``b`` inside
    the circle ``|p - g| = r``), ``u`` is the root in ``[0, 1]`` of
    ``|d|^2 u^2 + 2 (f . d) u + |f|^2 - r^2 = 0`` with ``d = b - a``, ``f = a - g``.
    """
    n = len(starts) - 1
    pos = np.arange(len(x)) - starts[trial] if len(x) else np.zeros(0, dtype=np.int64)
    cut = np.where(hit >= 0, hit - starts[:-1], np.iinfo(np.int64).max)
    keep = pos <= cut[trial]
    x, y, t = x.copy(), y.copy(), t.copy()
    k = np.flatnonzero((hit >= 0) & (hit > starts[:-1]))  # entered after the first sample
    if len(k):
        b_i, a_i = hit[k], hit[k] - 1
        a = np.column_stack([x[a_i], y[a_i]])
        d = np.column_stack([x[b_i], y[b_i]]) - a
        f = a - goal[k]
        qa = (d * d).sum(1)
        qb = 2 * (f * d).sum(1)
        qc = (f * f).sum(1) - radius[k] ** 2
        root = np.sqrt(np.maximum(qb * qb - 4 * qa * qc, 0.0))
        with np.errstate(divide="ignore", invalid="ignore"):
            u = np.where(qa > 0, (-qb - root) / np.where(qa > 0, 2 * qa, 1), 1.0)
        u = np.clip(np.nan_to_num(u, nan=1.0), 0.0, 1.0)
        x[b_i] = a[:, 0] + u * d[:, 0]
        y[b_i] = a[:, 1] + u * d[:, 1]
        t[b_i] = t[a_i] + u * (t[b_i] - t[a_i])
    sizes = np.bincount(trial[keep], minlength=n) if len(x) else np.zeros(n, dtype=np.int64)
    new_starts = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(sizes, out=new_starts[1:])
    return x[keep], y[keep], t[keep], new_starts, trial[keep]


def _off_area(idx: TrialIndex, x: np.ndarray, y: np.ndarray, trial: np.ndarray,
              cache: ReferenceCache) -> np.ndarray:
    """Samples per trial outside its task's test-time free area (boundary inside)."""
    import shapely

    n = idx.n_trials
    out_pt = np.zeros(len(x), dtype=bool)
    lay = idx.keys["layout"].to_numpy(dtype=object)
    tsk = idx.keys["task"].to_numpy(dtype=object)
    of_trial = np.zeros(n, dtype=np.int64)
    pairs = pd.DataFrame({"l": lay, "t": tsk}).groupby(["l", "t"], sort=True).indices
    for g, rows in enumerate(pairs.values()):
        of_trial[rows] = g
    sample_pair = of_trial[trial]
    for g, ((layout, task_id), _rows) in enumerate(pairs.items()):
        sel = np.flatnonzero(sample_pair == g)
        area = cache.free_area(layout, task_id)
        out_pt[sel] = ~shapely.intersects_xy(area, x[sel], y[sel])
    return np.bincount(trial[out_pt], minlength=n).astype(np.int64)


def trial_metrics(samples: pd.DataFrame, venues: Mapping[str, Venue],
                  config: MetricsConfig = MetricsConfig(), *,
                  source: str = "<samples>") -> pd.DataFrame:
    """One row of metrics per trial of a trajectories table.

    Parameters
    ----------
    samples
        Trajectories table (DESIGN.md schema): :data:`KEY`, ``t``, ``x``, ``y``, optional
        ``synthetic``. Any row order; trials are grouped by key and ordered by ``t``.
    venues
        ``layout id -> Venue`` for every layout in the table (shipped or not).
    config
        :class:`MetricsConfig`.
    source
        Name of the table's file, for error messages.

    Returns
    -------
    DataFrame
        :data:`KEY` columns then :data:`METRIC_COLUMNS` (definitions in
        :data:`METRIC_DEFINITIONS`), sorted by key.

    Examples
    --------
    A trial that walks 2 m east from the start of the four-room task and stops short of the goal:

    >>> import pandas as pd
    >>> samples = pd.DataFrame({"study": "demo", "layout": "fourroom", "task": "T1",
    ...                         "source": "human", "subject": "P01", "trial": 1,
    ...                         "t": [0.5, 0.0, 1.0], "x": [2.5, 1.5, 3.5], "y": 11.5,
    ...                         "synthetic": True})
    >>> from snap_behav.analysis.metrics import trial_metrics
    >>> from snap_behav.catalog import load_venue
    >>> metrics = trial_metrics(samples, {"fourroom": load_venue("fourroom")})
    >>> metrics[["kind", "n_samples", "path_length_m", "mean_speed_mps", "reached_goal"]]
           kind  n_samples  path_length_m  mean_speed_mps  reached_goal
    0  shortest          3            2.0             2.0         False
    >>> round(float(metrics["shortest_length_m"].iloc[0]), 2)
    13.79
    """
    return _trial_metrics(samples, venues, config, source)[0]


@dataclass(frozen=True)
class _Internals:
    """What :func:`trial_metrics` computed on the way that the similarity to A* reuses."""

    idx: TrialIndex
    x: np.ndarray
    y: np.ndarray
    start_xy: np.ndarray
    tasks: _TaskArrays


def _trial_metrics(samples: pd.DataFrame, venues: Mapping[str, Venue], config: MetricsConfig,
                   source: str) -> tuple[pd.DataFrame, _Internals]:
    cache = reference_cache(venues, config.cell_size, config.max_start_snap)
    idx = index_trials(samples, source)
    n = idx.n_trials
    st = idx.starts
    first, last = st[:-1], st[1:] - 1
    x = idx.take(samples["x"].to_numpy(dtype=float))
    y = idx.take(samples["y"].to_numpy(dtype=float))
    t = idx.take(samples["t"].to_numpy(dtype=float))
    syn = (idx.take(samples["synthetic"].to_numpy(dtype=bool)) if "synthetic" in samples
           else np.zeros(len(x), dtype=bool))
    trial = idx.trial_of_sample()
    end_xy = np.column_stack([x[last], y[last]])
    synthetic = _bool_per_trial(syn, st)

    seg_all = segment_lengths(x, y, st)
    whole = per_trial_sum(seg_all, st)
    duration = t[last] - t[first]
    with np.errstate(divide="ignore", invalid="ignore"):
        speed = np.where(duration > 0, whole / np.where(duration > 0, duration, 1), np.nan)
    start_xy = np.column_stack([x[first], y[first]])
    ta = _task_arrays(idx, start_xy, cache)
    internals = _Internals(idx, x, y, start_xy, ta)

    # reached goal: first sample within the goal radius, no later than the time limit
    near = np.hypot(x - ta.goal[trial, 0], y - ta.goal[trial, 1]) <= ta.radius[trial]
    hit = first_in_group(near, trial, n)
    ttg = np.where(hit >= 0, t[np.maximum(hit, 0)] - t[first], np.nan)
    reached = (hit >= 0) & (ttg <= ta.limit)
    off_area = _off_area(idx, x, y, trial, cache)

    # the trip: first sample to the first entry into the goal radius (module docstring);
    # overlap, departure and the door tests are measured on the trip
    x, y, t, st, trial = _trip(x, y, t, st, trial, hit, ta.goal, ta.radius)
    first = st[:-1]
    seg = segment_lengths(x, y, st)
    length = per_trial_sum(seg, st)
    after = np.maximum(whole - length, 0.0)

    # A* overlap and the first departure from the A* corridor
    rs = resample_along_arc(x, y, t, st, config.resample_step)
    ref_of_pt = np.where(ta.has_ref[rs.trial], rs.trial, -1)
    d = distance_to_references(rs.xy, ref_of_pt, ta.ref_a, ta.ref_b, ta.ref_valid)
    inside = d <= config.overlap_tolerance
    w_in = per_trial_sum(np.where(inside, rs.weight, 0.0), rs.starts)
    w_all = per_trial_sum(rs.weight, rs.starts)
    with np.errstate(divide="ignore", invalid="ignore"):
        overlap = np.where(w_all > 0, 100.0 * w_in / np.where(w_all > 0, w_all, 1), 100.0)
    overlap = np.where(ta.has_ref, overlap, np.nan)
    zero_len = (length <= 0) & ta.has_ref
    overlap[zero_len] = 100.0
    out_idx = first_in_group((d > config.overlap_tolerance), rs.trial, n)
    left = out_idx >= 0
    oi = np.maximum(out_idx, 0)
    leave_x = np.where(left, rs.xy[oi, 0], np.nan)
    leave_y = np.where(left, rs.xy[oi, 1], np.nan)
    leave_s = np.where(left, rs.s[oi], np.nan)
    leave_t = np.where(left, rs.t[oi] - t[first], np.nan)
    del rs, d, inside, ref_of_pt

    # detour success and shortcut taken, only on the trials of those kinds
    detour = pd.array(np.full(n, pd.NA), dtype="boolean")
    shortcut = pd.array(np.full(n, pd.NA), dtype="boolean")
    seg_start = np.zeros(len(x), dtype=bool)
    seg_start[first[first < len(x)]] = True
    lay = idx.keys["layout"].to_numpy(dtype=object)
    tsk = idx.keys["task"].to_numpy(dtype=object)
    pairs = pd.DataFrame({"l": lay, "t": tsk}).groupby(["l", "t"], sort=True).indices
    for (layout, task_id), rows in pairs.items():
        task = cache.task(layout, task_id)
        if task.kind not in ("detour", "shortcut"):
            continue
        in_pair = np.zeros(n, dtype=bool)
        in_pair[rows] = True
        sel = in_pair[trial]  # samples of this (layout, task)
        sx, sy, str_ = x[sel], y[sel], trial[sel]
        test = task.test_layout(cache.venue(layout).layout)
        if task.kind == "detour":
            passed = np.zeros(n, dtype=bool)
            for name in task.doors_closed:
                passed |= entered_area(sx, sy, str_, n, test.door(name).geometry, seg_start[sel])
            detour[rows] = reached[rows] & ~passed[rows]
        else:
            took = np.zeros(n, dtype=bool)
            for name in task.doors_opened:
                door = test.door(name)
                sides = door_sides(test, door, config.door_side_radius)
                took |= crossed_door(sx, sy, str_, n, door.geometry, sides, task.goal,
                                     reached)
            shortcut[rows] = took[rows]

    with np.errstate(divide="ignore", invalid="ignore"):
        excess = np.where(ta.shortest > 0, length / np.where(ta.shortest > 0, ta.shortest, 1),
                          np.nan)
    cols = {
        "synthetic": synthetic,
        "kind": ta.kind.astype(str),
        "n_samples": idx.sizes,
        "duration_s": duration,
        "path_length_m": length,
        "after_goal_m": after,
        "mean_speed_mps": speed,
        "start_x": start_xy[:, 0],
        "start_y": start_xy[:, 1],
        "end_x": end_xy[:, 0],
        "end_y": end_xy[:, 1],
        "off_area_samples": off_area,
        "shortest_length_m": ta.shortest,
        "excess_ratio": excess,
        "overlap_pct": overlap,
        "reached_goal": reached,
        "time_to_goal_s": ttg,
        "detour_success": detour,
        "shortcut_taken": shortcut,
        "leave_x": leave_x,
        "leave_y": leave_y,
        "leave_s_m": leave_s,
        "leave_t_s": leave_t,
    }
    out = idx.keys.copy()
    for c in KEY:
        if c != "trial":
            out[c] = out[c].astype(str)
    out["trial"] = out["trial"].astype(np.int64)
    out = pd.concat([out, pd.DataFrame(cols)], axis=1)
    out = out.sort_values(list(KEY), kind="mergesort").reset_index(drop=True)
    return out, internals


def reference_paths(trials: pd.DataFrame, venues: Mapping[str, Venue],
                    config: MetricsConfig = MetricsConfig()) -> dict[tuple[str, str], np.ndarray]:
    """The A* path of each (layout, task) from the task's own start (for figures)."""
    cache = reference_cache(venues, config.cell_size, config.max_start_snap)
    out = {}
    for layout, task_id in sorted(set(zip(trials["layout"], trials["task"], strict=True))):
        task = cache.task(layout, task_id)
        cell = cache.start_cells(layout, task_id, np.asarray([task.start]))[0]
        ref = cache.path(layout, task_id, (int(cell[0]), int(cell[1]))) if cell[0] >= 0 else None
        if ref is not None:
            out[(layout, task_id)] = ref.points
    return out
