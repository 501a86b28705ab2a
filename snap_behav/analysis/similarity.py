"""Path similarity: discrete Frechet distance, dynamic time warping and Hausdorff distance.

All three compare two curves given as points; here both curves are first resampled evenly along
their arc at the same ``step`` (m), so the measures do not depend on a log's sampling rate.
The dynamic programmes run over anti-diagonals, vectorised across a batch of curve pairs (pairs
are padded to the batch's longest; padding never feeds the cells that give each pair's answer).

Definitions (``d(p, q)`` the Euclidean distance in metres):

- discrete Frechet (Eiter & Mannila 1994): the smallest, over monotone couplings of the two point
  sequences, of the largest coupled distance ``max d(p_i, q_j)``;
- DTW: the smallest, over monotone couplings, of the sum of coupled distances (m, at ``step``);
- Hausdorff: ``max(max_i min_j d(p_i, q_j), max_j min_i d(p_i, q_j))``.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence

import numpy as np
import pandas as pd

from snap_behav.analysis.metrics import MetricsConfig, _task_arrays, reference_cache
from snap_behav.analysis.reference import reattach
from snap_behav.analysis.segments import resample_curves
from snap_behav.catalog import Venue
from snap_behav.io.trials import index_trials

MEASURES = ("frechet_m", "dtw_m", "hausdorff_m")


def resample_curve(points: np.ndarray, step: float) -> np.ndarray:
    """A polyline resampled every ``step`` m along its arc, both ends kept, ``(k, 2)``."""
    p = np.asarray(points, dtype=float).reshape(-1, 2)
    cum = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(p, axis=0).T))])
    if len(p) < 2 or cum[-1] <= 0:
        return p[:1].copy()
    k = max(1, int(np.ceil(cum[-1] / step)))
    s = np.linspace(0.0, cum[-1], k + 1)
    return np.column_stack([np.interp(s, cum, p[:, 0]), np.interp(s, cum, p[:, 1])])


def _batch(curves_a: Sequence[np.ndarray], curves_b: Sequence[np.ndarray]) -> np.ndarray:
    """``(B, 3)`` Frechet, DTW, Hausdorff of each pair (curves of >= 1 point each)."""
    B = len(curves_a)
    na = np.array([len(c) for c in curves_a])
    nb = np.array([len(c) for c in curves_b])
    n, m = int(na.max()), int(nb.max())
    P = np.zeros((B, n, 2))
    Q = np.zeros((B, m, 2))
    for b in range(B):  # padding copies, one per pair
        P[b, : na[b]] = curves_a[b]
        Q[b, : nb[b]] = curves_b[b]
    D = np.sqrt(((P[:, :, None, :] - Q[:, None, :, :]) ** 2).sum(-1))  # (B, n, m)
    vi = np.arange(n)[None, :] < na[:, None]
    vj = np.arange(m)[None, :] < nb[:, None]
    valid = vi[:, :, None] & vj[:, None, :]
    row_min = np.where(valid, D, np.inf).min(axis=2)
    col_min = np.where(valid, D, np.inf).min(axis=1)
    haus = np.maximum(np.where(vi, row_min, -np.inf).max(1), np.where(vj, col_min, -np.inf).max(1))
    # Tables in anti-diagonal form: row k holds the cells (i, k - i) of the padded (n+1, m+1)
    # table, indexed by i. Cell (i, j) needs (i-1, j) and (i, j-1) on diagonal k-1 and
    # (i-1, j-1) on diagonal k-2: plain shifted slices, vectorised over the batch.
    ii = np.arange(n + 1)
    Dpad = np.zeros((B, n + 1, m + 1))
    Dpad[:, 1:, 1:] = D
    f2 = np.full((B, n + 1), np.inf)  # diagonal k-2
    w2 = np.full((B, n + 1), np.inf)
    f1 = np.full((B, n + 1), np.inf)  # diagonal k-1 (k = 1: nothing valid)
    w1 = np.full((B, n + 1), np.inf)
    f2[:, 0] = 0.0  # diagonal 0 holds the origin (0, 0)
    w2[:, 0] = 0.0
    ans = np.full((B, 2), np.nan)
    end_k = na + nb
    inf_col = np.full((B, 1), np.inf)
    for k in range(2, n + m + 1):
        jj = k - ii
        ok = (ii >= 1) & (jj >= 1) & (jj <= m)
        d = np.where(ok, Dpad[:, ii, np.clip(jj, 0, m)], np.inf)
        up = np.concatenate([inf_col, f1[:, :-1]], axis=1)      # (i-1, j)
        diag = np.concatenate([inf_col, f2[:, :-1]], axis=1)    # (i-1, j-1)
        f0 = np.where(ok, np.maximum(d, np.minimum(np.minimum(up, f1), diag)), np.inf)
        up = np.concatenate([inf_col, w1[:, :-1]], axis=1)
        diag = np.concatenate([inf_col, w2[:, :-1]], axis=1)
        w0 = np.where(ok, d + np.minimum(np.minimum(up, w1), diag), np.inf)
        done = np.flatnonzero(end_k == k)
        if len(done):
            ans[done, 0] = f0[done, na[done]]
            ans[done, 1] = w0[done, na[done]]
        f2, f1, w2, w1 = f1, f0, w1, w0
    return np.column_stack([ans, haus])


def similarity(curves_a: Sequence[np.ndarray], curves_b: Sequence[np.ndarray], *,
               batch_cells: int = 4_000_000) -> np.ndarray:
    """Frechet, DTW and Hausdorff (columns, m) of each pair ``(curves_a[i], curves_b[i])``.

    Pairs are sorted by size and run in batches of about ``batch_cells`` table cells.
    """
    if len(curves_a) != len(curves_b):
        raise ValueError("need as many curves in a as in b")
    out = np.full((len(curves_a), 3), np.nan)
    if not len(curves_a):
        return out
    sizes = np.array([len(a) * len(b) for a, b in zip(curves_a, curves_b, strict=True)])
    order = np.argsort(sizes, kind="stable")
    lo = 0
    while lo < len(order):
        hi = lo + 1
        while hi < len(order) and sizes[order[hi]] * (hi - lo + 1) <= batch_cells:
            hi += 1
        sel = order[lo:hi]
        out[sel] = _batch([curves_a[i] for i in sel], [curves_b[i] for i in sel])
        lo = hi
    return out


def discrete_frechet(p: np.ndarray, q: np.ndarray) -> float:
    """Discrete Frechet distance (m) between two point sequences (module docstring)."""
    return float(similarity([np.asarray(p, float)], [np.asarray(q, float)])[0, 0])


def dtw(p: np.ndarray, q: np.ndarray) -> float:
    """Dynamic-time-warping cost (sum of coupled distances, m) of two point sequences."""
    return float(similarity([np.asarray(p, float)], [np.asarray(q, float)])[0, 1])


def hausdorff(p: np.ndarray, q: np.ndarray) -> float:
    """Hausdorff distance (m) between two point sets."""
    return float(similarity([np.asarray(p, float)], [np.asarray(q, float)])[0, 2])


def trial_curves(samples: pd.DataFrame, step: float) -> tuple[pd.DataFrame, list[np.ndarray]]:
    """Each trial's path resampled every ``step`` m (:func:`resample_curve`): (keys, curves)."""
    idx = index_trials(samples)
    return idx.keys, _curves(idx.take(samples["x"].to_numpy(dtype=float)),
                             idx.take(samples["y"].to_numpy(dtype=float)), idx.starts, step)


def _curves(x: np.ndarray, y: np.ndarray, starts: np.ndarray, step: float) -> list[np.ndarray]:
    """:func:`resample_curve` of every trial (flat samples, trial offsets), all at once."""
    pts, off = resample_curves(x, y, starts, step)
    return np.split(pts, off[1:-1])


def similarity_to_astar(samples: pd.DataFrame, venues: Mapping[str, Venue],
                        config: MetricsConfig = MetricsConfig(), *,
                        step: float = 0.5) -> pd.DataFrame:
    """Per trial: Frechet, DTW and Hausdorff between the path and its A* reference.

    The reference is the one of :func:`snap_behav.analysis.metrics.trial_metrics` (test-time
    layout, from the trial's own start). Both curves are resampled every ``step`` m.
    """
    keys, curves = trial_curves(samples, step)
    idx = index_trials(samples)
    start = np.array([c[0] for c in curves]).reshape(-1, 2)
    ta = _task_arrays(idx, start, reference_cache(venues, config.cell_size,
                                                  config.max_start_snap))
    return _to_astar(keys, curves, start, ta, step)


def _to_astar(keys: pd.DataFrame, curves: Sequence[np.ndarray], start: np.ndarray, ta,
              step: float) -> pd.DataFrame:
    """The rows of :func:`similarity_to_astar` from each trial's resampled curve, its start and
    its task arrays (:func:`snap_behav.analysis.metrics._task_arrays`). A reference curve is
    resampled once per distinct (reference, start)."""
    have = np.flatnonzero(ta.ref_id >= 0)
    vals = np.full((len(curves), 3), np.nan)
    if len(have):
        key = np.column_stack([ta.ref_id[have].astype(float), start[have]])
        uniq, inv = np.unique(key, axis=0, return_inverse=True)
        ref_curves = [resample_curve(reattach(ta.ref_points[int(r)], xy), step)
                      for r, *xy in uniq]
        inv = inv.reshape(-1)
        vals[have] = similarity([curves[i] for i in have], [ref_curves[j] for j in inv])
    out = keys.copy()
    for k, name in enumerate(MEASURES):
        out[name] = vals[:, k]
    return out


def similarity_from_metrics(internals, step: float = 0.5) -> pd.DataFrame:
    """:func:`similarity_to_astar` from what :func:`~snap_behav.analysis.metrics.trial_metrics`
    already computed on the same samples (trial index, samples, start points, A* references):
    the same numbers without indexing the trials and running the references a second time."""
    idx = internals.idx
    curves = _curves(internals.x, internals.y, idx.starts, step)
    return _to_astar(idx.keys, curves, internals.start_xy, internals.tasks, step)


def source_similarity(samples: pd.DataFrame, *, step: float = 0.5, max_pairs: int = 400,
                      seed: int = 0) -> pd.DataFrame:
    """Between-source path similarity per (layout, task) and pair of sources.

    For each (layout, task) and each unordered pair of sources (``agent``-``human``, and each
    source with itself as a baseline), up to ``max_pairs`` trial pairs are drawn without
    replacement (seeded) and the three measures are summarised by their mean and median.
    """
    keys, curves = trial_curves(samples, step)
    return pair_similarity(draw_source_pairs(keys, max_pairs=max_pairs, seed=seed),
                           curves.__getitem__)


def draw_source_pairs(keys: pd.DataFrame, *, max_pairs: int = 400, seed: int = 0
                      ) -> list[tuple[str, str, str, str, np.ndarray]]:
    """The trial pairs :func:`source_similarity` compares: ``(layout, task, a, b, pairs)``
    with ``pairs`` a ``(k, 2)`` array of row positions in ``keys`` (one trial per row, in the
    order the trials table lists them). Draws come from one generator seeded by ``seed``, in
    sorted (layout, task, a, b) order, so the same keys give the same pairs."""
    rng = np.random.default_rng(seed)
    keys = keys.reset_index(drop=True)
    out = []
    for (layout, task), grp in keys.groupby(["layout", "task"], sort=True):
        by_src = {s: g.index.to_numpy() for s, g in grp.groupby("source", sort=True)}
        names = sorted(by_src)
        for ai, a in enumerate(names):
            for b in names[ai:]:
                ia, ib = by_src[a], by_src[b]
                if a == b:
                    n_all = len(ia) * (len(ia) - 1) // 2
                else:
                    n_all = len(ia) * len(ib)
                if not n_all:
                    continue
                flat = (np.arange(n_all) if n_all <= max_pairs
                        else np.sort(rng.choice(n_all, max_pairs, replace=False)))
                if a == b:
                    u, v = _upper_pair(flat, len(ia))
                    pairs = np.column_stack([ia[u], ia[v]])
                else:
                    pairs = np.column_stack([ia[flat // len(ib)], ib[flat % len(ib)]])
                out.append((layout, task, a, b, pairs))
    return out


def _upper_pair(flat: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Row and column of the ``flat``-th cell (row-major) of the strict upper triangle of an
    ``n x n`` matrix: ``np.triu_indices(n, 1)[.][flat]`` without building the n^2 / 2 indices
    (100,000 trials of one source on one task would need 80 GB)."""
    f = np.asarray(flat, dtype=np.int64)
    if n < 2 or not len(f):
        return f[:0], f[:0]

    def offset(i):  # first flat index of row i
        return i * (2 * n - i - 1) // 2

    b = 2 * n - 1
    i = np.floor((b - np.sqrt(np.maximum(b * b - 8.0 * f, 0.0))) / 2).astype(np.int64)
    i = np.clip(i, 0, n - 2)
    for _ in range(4):  # float rounding: settle on the exact row
        i = np.where(offset(i) > f, i - 1, i)
        i = np.where(offset(i + 1) <= f, i + 1, i)
    return i, f - offset(i) + i + 1


def pair_similarity(groups: Sequence[tuple[str, str, str, str, np.ndarray]],
                    curve: Callable[[int], np.ndarray]) -> pd.DataFrame:
    """The rows of :func:`source_similarity` from :func:`draw_source_pairs`'s pairs and each
    trial's resampled curve (``curve(row)``)."""
    rows = []
    for layout, task, a, b, pairs in groups:
        vals = similarity([curve(u) for u in pairs[:, 0]], [curve(v) for v in pairs[:, 1]])
        row = {"layout": layout, "task": task, "pair": f"{a}-{b}", "n_pairs": len(pairs)}
        for k, name in enumerate(MEASURES):
            row[f"{name}_mean"] = float(np.mean(vals[:, k]))
            row[f"{name}_median"] = float(np.median(vals[:, k]))
        rows.append(row)
    return pd.DataFrame(rows)
