"""Vectorised operations on a whole trajectories table: trial boundaries, arc length, resampling.

Every function here works on flat arrays of samples grouped by trial (contiguous, in time order)
and on the trial ``starts`` offsets (``starts[i]`` = first sample of trial ``i``, plus a final
``n_samples`` sentinel), with numpy segment operations (``reduceat``, ``cumsum``,
``searchsorted``): no Python loop over samples or trials.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["segment_lengths", "per_trial_sum", "cumsum_per_trial",
           "search_per_trial", "resample_curves", "first_in_group", "Resampled",
           "resample_along_arc", "distance_to_references", "pad_polylines"]


def segment_lengths(x: np.ndarray, y: np.ndarray, starts: np.ndarray) -> np.ndarray:
    """Length (m) of the segment ending at each sample; 0 at every trial's first sample."""
    seg = np.zeros(len(x))
    if len(x) > 1:
        seg[1:] = np.hypot(np.diff(x), np.diff(y))
    seg[starts[:-1][starts[:-1] < len(x)]] = 0.0
    return seg


def per_trial_sum(values: np.ndarray, starts: np.ndarray) -> np.ndarray:
    """Sum of ``values`` within each trial (0 for empty trials)."""
    n = len(starts) - 1
    out = np.zeros(n)
    nonempty = starts[:-1] < starts[1:]
    if nonempty.any():
        out[nonempty] = np.add.reduceat(values, starts[:-1][nonempty])
    return out


def cumsum_per_trial(values: np.ndarray, starts: np.ndarray) -> np.ndarray:
    """Cumulative sum of ``values`` restarted at every trial's first sample.

    Each trial's sums are those of ``np.cumsum`` on that trial alone, bit for bit (a running
    sum from the trial's first value), whatever trials come before it: trials are gathered
    into rows of a zero-padded 2-D array per power-of-two length and summed along the rows
    (``np.add.accumulate`` adds in order; padding comes after a row's values, so it cannot
    change them). The Python loop runs over the length classes (at most ~40), not over trials.
    """
    v = np.asarray(values, dtype=float)
    out = np.empty(len(v))
    first = starts[:-1]
    sizes = np.diff(starts)
    nonempty = np.flatnonzero(sizes > 0)
    if not len(nonempty):
        return out
    width = 1 << np.ceil(np.log2(sizes[nonempty])).astype(np.int64)
    for w in np.unique(width):
        rows = nonempty[width == w]
        pos = first[rows][:, None] + np.arange(int(w))[None, :]
        valid = np.arange(int(w))[None, :] < sizes[rows][:, None]
        block = np.where(valid, v[np.minimum(pos, len(v) - 1)], 0.0)
        np.cumsum(block, axis=1, out=block)
        out[pos[valid]] = block[valid]
    return out


def search_per_trial(sorted_values: np.ndarray, trial_of_value: np.ndarray,
                     queries: np.ndarray, trial_of_query: np.ndarray, side: str = "left"
                     ) -> np.ndarray:
    """``np.searchsorted`` of each query among its own trial's values, all trials at once.

    ``sorted_values`` must be non-decreasing within each trial and ``trial_of_value``
    non-decreasing. The key is the complex number ``trial + 1j * value``: numpy orders complex
    numbers by real part, then imaginary part, so one search over the flat array finds the
    same place as a search within the trial alone (both parts exact: no offset is added to a
    value). Returns flat positions."""
    keys = trial_of_value.astype(float) + 1j * np.asarray(sorted_values, dtype=float)
    q = trial_of_query.astype(float) + 1j * np.asarray(queries, dtype=float)
    return np.searchsorted(keys, q, side=side)


def resample_curves(x: np.ndarray, y: np.ndarray, starts: np.ndarray, step: float
                    ) -> tuple[np.ndarray, np.ndarray]:
    """Every trial's polyline resampled every ``step`` m along its arc, both ends kept:
    :func:`snap_behav.analysis.similarity.resample_curve` of each trial, bit for bit, for all
    trials at once (the same ``linspace`` points and ``np.interp`` arithmetic, per trial).

    Returns ``(points, offsets)``: ``(m, 2)`` points and ``(n_trials + 1,)`` offsets."""
    n_tr = len(starts) - 1
    first, sizes = starts[:-1], np.diff(starts)
    trial = np.repeat(np.arange(n_tr), sizes)
    cum = cumsum_per_trial(segment_lengths(x, y, starts), starts)
    last = starts[1:] - 1
    length = np.where(sizes > 0, cum[np.maximum(last, 0)] if len(cum) else 0.0, 0.0)
    single = (sizes < 2) | ~(length > 0)  # one point: the first sample
    with np.errstate(divide="ignore", invalid="ignore"):
        k = np.where(single, 0, np.maximum(1, np.ceil(length / step))).astype(np.int64)
    npts = np.where(sizes > 0, k + 1, 0)
    offsets = np.concatenate([[0], np.cumsum(npts)]).astype(np.int64)
    qt = np.repeat(np.arange(n_tr), npts)
    j = np.arange(offsets[-1]) - offsets[:-1][qt]
    kk = k[qt]
    w = np.where(k > 0, length / np.maximum(k, 1), 0.0)  # linspace's step
    s = j * w[qt] + 0.0
    s = np.where(j == kk, length[qt], s)  # linspace sets its last point to stop
    # np.interp: j such that cum[j] <= s < cum[j + 1] within the trial
    g = search_per_trial(cum, trial, s, qt, side="right") - 1
    g = np.clip(g, first[qt], last[qt])
    g1 = np.minimum(g + 1, last[qt])
    at_end = (g == last[qt]) | (cum[g] == s)
    pts = np.empty((len(s), 2))
    for c, fp in enumerate((x, y)):
        with np.errstate(divide="ignore", invalid="ignore"):
            slope = (fp[g1] - fp[g]) / (cum[g1] - cum[g])
            val = slope * (s - cum[g]) + fp[g]
            bad = np.isnan(val) & ~at_end
            if bad.any():
                alt = slope[bad] * (s[bad] - cum[g1][bad]) + fp[g1][bad]
                alt = np.where(np.isnan(alt) & (fp[g][bad] == fp[g1][bad]), fp[g][bad], alt)
                val[bad] = alt
        pts[:, c] = np.where(at_end, fp[g], val)
    one = single[qt]
    pts[one, 0] = x[first[qt[one]]]
    pts[one, 1] = y[first[qt[one]]]
    return pts, offsets


def first_in_group(mask: np.ndarray, group: np.ndarray, n_groups: int) -> np.ndarray:
    """Index of the first True of ``mask`` in each group (``group`` non-decreasing), -1 if none."""
    out = np.full(n_groups, -1, dtype=np.int64)
    hits = np.flatnonzero(mask)
    if len(hits):
        g, first = np.unique(group[hits], return_index=True)
        out[g] = hits[first]
    return out


@dataclass(frozen=True)
class Resampled:
    """Points spaced evenly along each trial's arc (one arc interval per point).

    Attributes
    ----------
    xy
        ``(m, 2)`` points: the midpoint of each of the ``k_i`` equal arc intervals of trial ``i``.
    trial
        ``(m,)`` trial number of each point (non-decreasing).
    s
        ``(m,)`` arc position (m from the trial's start).
    t
        ``(m,)`` time at that arc position (linear in each segment).
    weight
        ``(m,)`` arc length each point stands for (``L_i / k_i``).
    starts
        ``(n_trials + 1,)`` offsets of each trial's points.
    """

    xy: np.ndarray
    trial: np.ndarray
    s: np.ndarray
    t: np.ndarray
    weight: np.ndarray
    starts: np.ndarray


def resample_along_arc(x: np.ndarray, y: np.ndarray, t: np.ndarray, starts: np.ndarray,
                       step: float, *, max_points: int | None = None) -> Resampled:
    """Resample every trial evenly along its arc length.

    Trial ``i`` of length ``L_i`` is cut into ``k_i = max(1, ceil(L_i / step))`` equal intervals
    and represented by their midpoints; a zero-length trial gives one point at its start.
    Each point carries the arc length it stands for, so a share of points is a share of length.

    Parameters
    ----------
    x, y, t
        Samples in trial order.
    starts
        Trial offsets (with the final sentinel).
    step
        Largest arc interval, metres.
    max_points
        Cap on ``k_i`` per trial (None: no cap).
    """
    if step <= 0:
        raise ValueError("step must be > 0")
    n_tr = len(starts) - 1
    seg = segment_lengths(x, y, starts)
    # each trial's own arc, summed from its first sample, so a trial's points do not depend on
    # the trials before it in the table (a global cumsum moved them by ~1e-13 with the unit split)
    cum = cumsum_per_trial(seg, starts)
    first = starts[:-1]
    nonempty = first < starts[1:]
    length = per_trial_sum(seg, starts)
    k = np.where(length > 0, np.ceil(length / step), 1).astype(np.int64)
    k = np.where(nonempty, k, 0)
    if max_points is not None:
        k = np.minimum(k, max_points)
    pstarts = np.concatenate([[0], np.cumsum(k)])
    trial = np.repeat(np.arange(n_tr), k)
    j = np.arange(pstarts[-1]) - np.repeat(pstarts[:-1], k)
    w = np.where(k > 0, length / np.maximum(k, 1), 0.0)
    s_local = (j + 0.5) * w[trial]
    q = s_local
    # segment (i-1, i) of the query's own trial holding it: cum[i-1] < q <= cum[i]
    i = search_per_trial(cum, np.repeat(np.arange(n_tr), np.diff(starts)), q, trial,
                         side="left")
    i = np.minimum(np.maximum(i, first[trial] + 1), starts[1:][trial] - 1)
    zero = length[trial] <= 0
    i = np.where(zero, first[trial], i)
    i0 = np.where(zero, first[trial], i - 1)
    span = cum[i] - cum[i0]
    frac = np.where(span > 0, (q - cum[i0]) / np.where(span > 0, span, 1.0), 0.0)
    frac = np.clip(frac, 0.0, 1.0)
    px = x[i0] + frac * (x[i] - x[i0])
    py = y[i0] + frac * (y[i] - y[i0])
    pt = t[i0] + frac * (t[i] - t[i0])
    return Resampled(np.column_stack([px, py]), trial, s_local, pt, w[trial], pstarts)


def _chunk_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray, valid: np.ndarray) -> np.ndarray:
    ab = b - a
    ap = p[:, None, :] - a
    den = np.einsum("ijk,ijk->ij", ab, ab)
    u = np.einsum("ijk,ijk->ij", ap, ab) / np.where(den > 0, den, 1.0)
    u = np.clip(u, 0.0, 1.0)
    dx = ap[..., 0] - u * ab[..., 0]
    dy = ap[..., 1] - u * ab[..., 1]
    d2 = dx * dx + dy * dy
    d2 = np.where(valid, d2, np.inf)
    return np.sqrt(d2.min(axis=1))


def distance_to_references(pts: np.ndarray, ref_of_pt: np.ndarray, ref_a: np.ndarray,
                           ref_b: np.ndarray, ref_valid: np.ndarray, *,
                           chunk: int = 200_000) -> np.ndarray:
    """Distance from each point to the polyline ``ref_of_pt`` among padded reference polylines.

    ``ref_a``/``ref_b`` are ``(R, n_seg, 2)`` segment ends, ``ref_valid`` ``(R, n_seg)``.
    Points with ``ref_of_pt < 0`` get ``nan``.
    """
    out = np.full(len(pts), np.nan)
    ok = np.flatnonzero(ref_of_pt >= 0)
    for lo in range(0, len(ok), chunk):
        sel = ok[lo:lo + chunk]
        r = ref_of_pt[sel]
        out[sel] = _chunk_distance(pts[sel], ref_a[r], ref_b[r], ref_valid[r])
    return out


def pad_polylines(lines: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Pad polylines (each ``(k_i, 2)``, ``k_i >= 1``) to segment arrays ``(R, n_seg, 2)``.

    A one-point polyline becomes one zero-length segment (distance to a point).
    """
    n_seg = max([max(len(p) - 1, 1) for p in lines] or [1])
    R = len(lines)
    a = np.zeros((R, n_seg, 2))
    b = np.zeros((R, n_seg, 2))
    valid = np.zeros((R, n_seg), dtype=bool)
    for r, p in enumerate(lines):  # one row per reference path, not per sample
        p = np.asarray(p, dtype=float).reshape(-1, 2)
        if len(p) == 1:
            p = np.vstack([p, p])
        m = len(p) - 1
        a[r, :m] = p[:-1]
        b[r, :m] = p[1:]
        valid[r, :m] = True
    return a, b, valid
