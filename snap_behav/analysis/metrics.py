"""Per-trial metrics of a trajectories table (DESIGN.md "Metrics"), vectorised over all samples.

:func:`trial_metrics` turns the samples of any number of trials (humans, agents or both, any
layouts) into one row per trial, keyed by :data:`snap_behav.io.tables.KEY`. Each output column is
defined once, in :data:`METRIC_DEFINITIONS`; that text is the definition.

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
    TrialIndex,
    distance_to_references,
    first_in_group,
    index_trials,
    pad_polylines,
    per_trial_sum,
    resample_along_arc,
    segment_lengths,
)
from snap_behav.catalog import Venue
from snap_behav.io.tables import KEY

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
    "path_length_m": "sum of the straight segment lengths between consecutive samples (m)",
    "mean_speed_mps": "path_length_m / duration_s (m/s); NaN for a zero duration",
    "start_x": "x of the first sample (m)",
    "start_y": "y of the first sample (m)",
    "end_x": "x of the last sample (m)",
    "end_y": "y of the last sample (m)",
    "shortest_length_m": (
        "length (m) of the shortest path on the task's test-time layout from the trial's first "
        "sample to the task's goal: A* on the 8-connected grid without corner cutting, then "
        "any-angle smoothing; NaN when no free cell is within max_start_snap of the start"),
    "excess_ratio": "path_length_m / shortest_length_m (1 = as short as A*)",
    "overlap_pct": (
        "A* overlap (%, paper Table 3): share of the trial's length, resampled evenly along its "
        "arc at resample_step, lying within overlap_tolerance of the smoothed A* path"),
    "reached_goal": (
        "the path comes within the task's goal radius of the goal at a time (since the first "
        "sample) no later than the task's time limit"),
    "time_to_goal_s": "time (s) of the first sample within the goal radius; NaN if never",
    "detour_success": (
        "detour tasks only (T3/T4): reached_goal, and no sample or segment midpoint inside the "
        "blocked door's footprint; NA for other tasks"),
    "shortcut_taken": (
        "shortcut tasks only (T5): the path crosses the opened door's footprint from the free "
        "ground on one side to the other (see analysis.doors.crossed_door); NA for other tasks"),
    "leave_x": "x (m) of the first resampled point farther than overlap_tolerance from A*",
    "leave_y": "y (m) of that point",
    "leave_s_m": "arc position (m from the start) of that point; NaN if the path never leaves",
    "leave_t_s": "time (s since the first sample) at that point",
}

METRIC_COLUMNS = tuple(METRIC_DEFINITIONS)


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
    """Per-trial task facts and reference paths (one A* per distinct start cell)."""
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
    lengths = np.asarray(ref_len or [np.nan])[rid] - old + new
    shortest = np.where(has, lengths, np.nan)
    tv = tv & has[:, None]
    n_missing = int((~has).sum())
    if n_missing:
        log.warning("%d trial(s) have no A* reference (start off the free grid or goal "
                    "unreachable); their shortest length and overlap are NaN", n_missing)
    return _TaskArrays(kind, goal, radius, limit, ta, tb, tv, has, shortest, polylines, ref_id)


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
    """
    cache = ReferenceCache(venues, config.cell_size, config.max_start_snap)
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

    seg = segment_lengths(x, y, st)
    length = per_trial_sum(seg, st)
    duration = t[last] - t[first]
    with np.errstate(divide="ignore", invalid="ignore"):
        speed = np.where(duration > 0, length / np.where(duration > 0, duration, 1), np.nan)
    start_xy = np.column_stack([x[first], y[first]])
    ta = _task_arrays(idx, start_xy, cache)

    # reached goal: first sample within the goal radius, no later than the time limit
    near = np.hypot(x - ta.goal[trial, 0], y - ta.goal[trial, 1]) <= ta.radius[trial]
    hit = first_in_group(near, trial, n)
    ttg = np.where(hit >= 0, t[np.maximum(hit, 0)] - t[first], np.nan)
    reached = (hit >= 0) & (ttg <= ta.limit)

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
                took |= crossed_door(sx, sy, str_, n, door.geometry, sides)
            shortcut[rows] = took[rows]

    with np.errstate(divide="ignore", invalid="ignore"):
        excess = length / ta.shortest
    cols = {
        "synthetic": _bool_per_trial(syn, st),
        "kind": ta.kind.astype(str),
        "n_samples": idx.sizes,
        "duration_s": duration,
        "path_length_m": length,
        "mean_speed_mps": speed,
        "start_x": start_xy[:, 0],
        "start_y": start_xy[:, 1],
        "end_x": x[last],
        "end_y": y[last],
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
    return out


def reference_paths(trials: pd.DataFrame, venues: Mapping[str, Venue],
                    config: MetricsConfig = MetricsConfig()) -> dict[tuple[str, str], np.ndarray]:
    """The A* path of each (layout, task) from the task's own start (for figures)."""
    cache = ReferenceCache(venues, config.cell_size, config.max_start_snap)
    out = {}
    for layout, task_id in sorted(set(zip(trials["layout"], trials["task"], strict=True))):
        task = cache.task(layout, task_id)
        cell = cache.start_cells(layout, task_id, np.asarray([task.start]))[0]
        ref = cache.path(layout, task_id, (int(cell[0]), int(cell[1]))) if cell[0] >= 0 else None
        if ref is not None:
            out[(layout, task_id)] = ref.points
    return out
