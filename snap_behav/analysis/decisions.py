"""Where people decide: pauses, slow-downs, turns and route divergences, against subgoals.

:func:`decision_points` finds, on every trip (:func:`snap_behav.analysis.likeness.trip_samples`:
first sample to the first entry into the goal radius):

``pause`` / ``slow``
    A run of consecutive sample intervals whose speed is below ``slow_fraction`` of the trip's
    median interval speed, lasting at least ``min_pause_s``. Thresholds respect the log's
    sampling rate: the shortest run is ``max(1, round(min_pause_s / dt))`` intervals, ``dt``
    the trip's median sample interval (MAGELLAN logs at 2 Hz, so a 0.5 s stop is one
    interval). A run is a ``pause`` when its slowest interval is below ``stop_speed_mps``, else
    ``slow``; its point is the midpoint of that slowest interval. Runs touching the trip's first
    or last interval (setting off, arriving) are left out.
``turn``
    The trip resampled every ``step_m`` m along its arc (so neither the sampling rate nor
    standing still makes turns); the heading change at a point is the angle between the chord
    over the ``turn_window_m`` before it and the chord over the ``turn_window_m`` after it.
    Local maxima at or above ``turn_deg`` (no two within ``turn_window_m`` of arc) are turns.
``divergence``
    For every two participants' trips on the same (layout, task): the resampled points of one
    trip lying within ``diverge_m`` of the other's polyline run "together"; where a together
    stretch of at least ``min_shared_m`` of arc ends and an apart stretch of at least
    ``min_shared_m`` follows, the last together point is a divergence point of that trip.
    Points of one trip within ``diverge_m`` of arc of each other are merged (the first kept).

:func:`subgoal_test` compares the points with subgoals (e.g. SR-entropy and SR-options, paper
3.4): the mean geodesic distance (m, 8-connected grid, :func:`snap_behav.spatial.paths.
distance_field`) from each decision point to the nearest subgoal, against the same for points
drawn uniformly along the arc of the **same trips** (as many per trip as it has decision
points), a Monte Carlo permutation test. Random free cells would be an unfair null: on street
grids, turns sit at intersections for geometric reasons alone; points on the trips share that
geometry. ``p = (1 + #{null mean <= observed mean}) / (1 + n_perm)``, one-sided (decision points
nearer subgoals than chance).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
import pandas as pd

from snap_behav.analysis.likeness import TRIAL_KEY, trip_samples
from snap_behav.analysis.similarity import resample_curve
from snap_behav.catalog import Venue
from snap_behav.errors import UsageError
from snap_behav.spatial.grid import GridMap

KINDS = ("pause", "slow", "turn", "divergence")
POINT_COLUMNS = (*TRIAL_KEY, "kind", "x", "y", "s_m", "t_s", "value")


@dataclass(frozen=True)
class DecisionConfig:
    """Thresholds of the decision-point detectors (module docstring).

    Attributes
    ----------
    slow_fraction
        A sample interval is slow below this share of the trip's median interval speed.
    stop_speed_mps
        A slow run whose slowest interval is below this speed (m/s) is a pause.
    min_pause_s
        Shortest slow run (s); never shorter than one sample interval.
    turn_deg
        Smallest heading change (degrees) counted as a turn.
    turn_window_m
        Arc (m) before and after a point over which its heading change is measured.
    step_m
        Arc step (m) of the resampled trips (turns, divergences, the null points).
    diverge_m
        Two trips run together where one lies within this distance (m) of the other.
    min_shared_m
        Together (and afterwards apart) for at least this arc (m) before a divergence counts.
    """

    slow_fraction: float = 0.5
    stop_speed_mps: float = 0.2
    min_pause_s: float = 0.5
    turn_deg: float = 45.0
    turn_window_m: float = 2.0
    step_m: float = 0.5
    diverge_m: float = 2.0
    min_shared_m: float = 5.0

    def __post_init__(self) -> None:
        for name in ("slow_fraction", "min_pause_s", "turn_deg", "turn_window_m", "step_m",
                     "diverge_m", "min_shared_m"):
            if not getattr(self, name) > 0:
                raise UsageError(f"{name}: expected a positive value, got {getattr(self, name)}")


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """``[start, stop)`` of each run of True."""
    if not len(mask):
        return []
    d = np.diff(np.concatenate([[0], mask.astype(np.int8), [0]]))
    return list(zip(np.flatnonzero(d == 1), np.flatnonzero(d == -1), strict=True))


def pauses(xy: np.ndarray, t: np.ndarray, config: DecisionConfig = DecisionConfig()
           ) -> list[dict]:
    """Pause and slow-down points of one trip (module docstring): dicts of kind, x, y, s_m,
    t_s (time of the point) and value (the run's duration, s)."""
    if len(xy) < 4:
        return []
    dt = np.diff(t)
    step = np.hypot(*np.diff(xy, axis=0).T)
    ok = dt > 0
    if not ok.any():
        return []
    speed = np.where(ok, step / np.where(ok, dt, 1.0), np.nan)
    med_dt = float(np.median(dt[ok]))
    med_v = float(np.nanmedian(speed))
    if not med_v > 0:
        return []
    n_min = max(1, int(round(config.min_pause_s / med_dt)))
    arc = np.concatenate([[0.0], np.cumsum(step)])
    out = []
    for a, b in _runs(np.nan_to_num(speed, nan=np.inf) < config.slow_fraction * med_v):
        if b - a < n_min or a == 0 or b == len(speed):
            continue
        k = a + int(np.nanargmin(speed[a:b]))
        p = 0.5 * (xy[k] + xy[k + 1])
        out.append({"kind": "pause" if speed[k] < config.stop_speed_mps else "slow",
                    "x": p[0], "y": p[1], "s_m": 0.5 * (arc[k] + arc[k + 1]),
                    "t_s": 0.5 * (t[k] + t[k + 1]) - t[0], "value": float(dt[a:b].sum())})
    return out


def turns(xy: np.ndarray, config: DecisionConfig = DecisionConfig()) -> list[dict]:
    """Turn points of one trip (module docstring): dicts of kind, x, y, s_m, value (degrees)."""
    p = resample_curve(xy, config.step_m)
    if len(p) < 3:
        return []
    seg = float(np.hypot(*(p[1] - p[0])))
    w = max(1, int(round(config.turn_window_m / max(seg, 1e-12))))
    if len(p) < 2 * w + 1:
        return []
    v1 = p[w:-w] - p[:-2 * w]
    v2 = p[2 * w:] - p[w:-w]
    ang = np.degrees(np.abs(np.arctan2(v1[:, 0] * v2[:, 1] - v1[:, 1] * v2[:, 0],
                                       (v1 * v2).sum(1))))
    cand = np.flatnonzero(ang >= config.turn_deg)
    taken: list[int] = []
    for c in cand[np.argsort(-ang[cand], kind="stable")]:
        if all(abs(c - q) > w for q in taken):
            taken.append(int(c))
    out = []
    for c in sorted(taken):
        k = c + w
        out.append({"kind": "turn", "x": p[k, 0], "y": p[k, 1], "s_m": k * seg, "t_s": np.nan,
                    "value": float(ang[c])})
    return out


def _point_to_polyline(pts: np.ndarray, line: np.ndarray) -> np.ndarray:
    """Distance (m) of each point to a polyline."""
    if len(line) == 1:
        return np.hypot(*(pts - line[0]).T)
    a, b = line[:-1], line[1:]
    ab = b - a
    L2 = (ab * ab).sum(1)
    u = ((pts[:, None, :] - a[None]) * ab[None]).sum(-1) / np.where(L2 > 0, L2, 1.0)
    u = np.clip(np.where(L2 > 0, u, 0.0), 0.0, 1.0)
    near = a[None] + u[..., None] * ab[None]
    return np.sqrt(((pts[:, None, :] - near) ** 2).sum(-1)).min(1)


def divergences(curves: list[np.ndarray], config: DecisionConfig = DecisionConfig()
                ) -> list[list[dict]]:
    """Divergence points of each of several trips on one task (curves resampled at
    ``config.step_m``); one list per trip, ``value`` the other trip's position in ``curves``."""
    out: list[list[dict]] = [[] for _ in curves]
    for i, p in enumerate(curves):
        if len(p) < 2:
            continue
        seg = float(np.hypot(*(p[1] - p[0])))
        need = max(1, int(np.ceil(config.min_shared_m / max(seg, 1e-12))))
        found = []
        for j, q in enumerate(curves):
            if i == j:
                continue
            runs = _runs(_point_to_polyline(p, q) <= config.diverge_m)
            for r, (a, b) in enumerate(runs):
                nxt = runs[r + 1][0] if r + 1 < len(runs) else len(p)
                if b - a >= need and nxt - b >= need:
                    found.append((b - 1, j))
        kept: list[tuple[int, int]] = []
        for k, j in sorted(found):
            if all(abs(k - k0) * seg > config.diverge_m for k0, _ in kept):
                kept.append((k, j))
        out[i] = [{"kind": "divergence", "x": p[k, 0], "y": p[k, 1], "s_m": k * seg,
                   "t_s": np.nan, "value": float(j)} for k, j in kept]
    return out


def decision_points(samples: pd.DataFrame, venues: Mapping[str, Venue] | None = None,
                    config: DecisionConfig = DecisionConfig(), *,
                    kinds: tuple[str, ...] = KINDS) -> pd.DataFrame:
    """Decision points of every human trip (module docstring), one row each.

    Columns: :data:`TRIAL_KEY`, kind, x, y (m), s_m (arc from the trip's start), t_s (time since
    the trip's start; pauses only), value (pause: duration s; turn: degrees; divergence: index
    of the other trip among its task's trips). Trips end at the goal radius when ``venues`` are
    given.
    """
    bad = [k for k in kinds if k not in KINDS]
    if bad:
        raise UsageError(f"kinds: expected some of {list(KINDS)}, got {bad}")
    if "source" in samples.columns and (samples["source"] == "human").any():
        samples = samples[samples["source"] == "human"]
    keys, xys, ts = trip_samples(samples, venues, source="<humans>")
    per_trip: list[list[dict]] = [[] for _ in range(len(keys))]
    for i, (xy, t) in enumerate(zip(xys, ts, strict=True)):
        if "pause" in kinds or "slow" in kinds:
            per_trip[i] += [d for d in pauses(xy, t, config) if d["kind"] in kinds]
        if "turn" in kinds:
            per_trip[i] += turns(xy, config)
    if "divergence" in kinds:
        for _, rows in keys.groupby(["layout", "task"], sort=True).indices.items():
            curves = [resample_curve(xys[r], config.step_m) for r in rows]
            for r, found in zip(rows, divergences(curves, config), strict=True):
                per_trip[r] += found
    recs = keys[list(TRIAL_KEY)].to_dict("records")
    rows = [{**recs[i], **d} for i, found in enumerate(per_trip) for d in found]
    return pd.DataFrame(rows, columns=list(POINT_COLUMNS))


@dataclass(frozen=True)
class SubgoalDistance:
    """Geodesic distance (m) from any point to the nearest of a set of subgoals on a grid.

    Points in a wall cell or off the grid take the distance of the nearest free cell.
    """

    grid: GridMap
    field: np.ndarray
    nearest: tuple[np.ndarray, np.ndarray]

    @classmethod
    def build(cls, grid: GridMap, subgoals_xy: np.ndarray) -> SubgoalDistance:
        """Geodesic distance field on ``grid`` from the nearest of ``subgoals_xy``.

        Parameters
        ----------
        grid
            Occupancy grid the distances are taken on.
        subgoals_xy
            ``(k, 2)`` subgoal positions in world coordinates (m).

        Returns
        -------
        SubgoalDistance
            The field, with the nearest free cell of every cell (wall cells take its distance).
        """
        from scipy import ndimage

        from snap_behav.spatial.paths import distance_field

        f = distance_field(grid, np.asarray(subgoals_xy, dtype=float).reshape(-1, 2))
        _, inds = ndimage.distance_transform_edt(~grid.free, return_indices=True)
        return cls(grid, f, (inds[0], inds[1]))

    def __call__(self, xy: np.ndarray) -> np.ndarray:
        rc = self.grid.world_to_cell(np.asarray(xy, dtype=float).reshape(-1, 2))
        rows, cols = self.grid.shape
        r = np.clip(rc[:, 0], 0, rows - 1)
        c = np.clip(rc[:, 1], 0, cols - 1)
        return self.field[self.nearest[0][r, c], self.nearest[1][r, c]]


def subgoal_test(points: pd.DataFrame, samples: pd.DataFrame,
                 distances: Mapping[str, SubgoalDistance],
                 venues: Mapping[str, Venue] | None = None, *, step_m: float = 0.5,
                 n_perm: int = 2000, seed: int = 0, label: str = "") -> pd.DataFrame:
    """Permutation test: are decision points nearer subgoals than points along the same trips?

    Parameters
    ----------
    points
        :func:`decision_points` output.
    samples
        The trajectories the points came from (the trips, same ``venues`` rule).
    distances
        ``layout id -> SubgoalDistance`` to that layout's subgoals.
    label
        Written in the ``subgoals`` column (e.g. ``sr-entropy``).

    Returns
    -------
    pandas.DataFrame
        One row per kind and ``all``: subgoals, kind, n_points, n_trips, observed_mean_m,
        null_mean_m, null_sd_m, p_value, n_perm.
    """
    if "source" in samples.columns and (samples["source"] == "human").any():
        samples = samples[samples["source"] == "human"]
    keys, xys, _ = trip_samples(samples, venues, source="<humans>")
    trip_of = {tuple(r): i for i, r in enumerate(keys[list(TRIAL_KEY)].itertuples(index=False))}
    # the distance of every resampled point of every trip, once
    along: list[np.ndarray] = []
    for i, xy in enumerate(xys):
        lay = keys.at[i, "layout"]
        along.append(distances[lay](resample_curve(xy, step_m)) if lay in distances
                     else np.zeros(0))
    rng = np.random.default_rng(seed)
    rows = []
    groups = [("all", points)] + [(k, g) for k, g in points.groupby("kind", sort=True)]
    for kind, g in groups:
        obs, trip_ids = [], []
        for rec in g.itertuples(index=False):
            key = tuple(getattr(rec, c) for c in TRIAL_KEY)
            i = trip_of.get(key)
            if i is None or rec.layout not in distances or not len(along[i]):
                continue
            obs.append(float(distances[rec.layout](np.array([[rec.x, rec.y]]))[0]))
            trip_ids.append(i)
        row = {"subgoals": label, "kind": kind, "n_points": len(obs),
               "n_trips": len(set(trip_ids)), "observed_mean_m": np.nan, "null_mean_m": np.nan,
               "null_sd_m": np.nan, "p_value": np.nan, "n_perm": n_perm}
        obs_a = np.asarray(obs)
        finite = np.isfinite(obs_a)
        if finite.any():
            ids = np.asarray(trip_ids)[finite]
            null = np.zeros(n_perm)
            for i, cnt in zip(*np.unique(ids, return_counts=True), strict=True):
                d = along[i]
                null += d[rng.integers(0, len(d), (n_perm, cnt))].sum(1)
            null /= finite.sum()
            o = float(obs_a[finite].mean())
            row.update(observed_mean_m=o, null_mean_m=float(null.mean()),
                       null_sd_m=float(null.std(ddof=1)) if n_perm > 1 else np.nan,
                       p_value=float((1 + (null <= o).sum()) / (1 + n_perm)))
        rows.append(row)
    return pd.DataFrame(rows)


__all__ = ["KINDS", "DecisionConfig", "SubgoalDistance", "decision_points", "divergences",
           "pauses", "subgoal_test", "turns"]
