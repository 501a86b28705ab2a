"""Opt-in cleaning of validated trajectories: resampling, Savitzky-Golay smoothing, goal trimming.

Each step works trial by trial on a trajectories table and returns a new table; the importer
records the steps, in order, with their parameters, in the output's metadata (``cleaning``).
Order when several are asked for: resample, then smooth, then trim at goal arrival.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
import pandas as pd
from scipy.signal import savgol_filter

from snap_behav.catalog import Venue
from snap_behav.io import checks
from snap_behav.io.tables import KEY


@dataclass(frozen=True)
class CleaningConfig:
    """Which cleaning steps to run (all off by default: the import keeps the logged samples).

    Parameters
    ----------
    resample_hz
        Resample each trial to this fixed rate (linear interpolation of x, y, z; heading along
        the shortest arc). None: keep the logged times.
    smooth_window_s
        Savitzky-Golay window in seconds (rounded to an odd number of samples). None: no smoothing.
    smooth_polyorder
        Polynomial order of the Savitzky-Golay filter (2 keeps turns and removes tracker jitter).
    trim_at_goal
        Cut each trial after its first sample within the task's goal radius.
    """

    resample_hz: float | None = None
    smooth_window_s: float | None = None
    smooth_polyorder: int = 2
    trim_at_goal: bool = False

    #: Highest resampling rate accepted (Hz): far above any tracker, and it bounds the rows made.
    MAX_HZ = 1000.0

    def __post_init__(self) -> None:
        # a zero or NaN step must not switch cleaning off silently, nor crash it later
        src = "cleaning"
        if self.resample_hz is not None:
            checks.number(self.resample_hz, source=src, field="resample_hz", positive=True,
                          maximum=self.MAX_HZ)
        if self.smooth_window_s is not None:
            checks.number(self.smooth_window_s, source=src, field="smooth_window_s",
                          positive=True, maximum=3600.0)
        checks.number(self.smooth_polyorder, source=src, field="smooth_polyorder", minimum=0,
                      maximum=5, integer=True)
        checks.flag(self.trim_at_goal, source=src, field="trim_at_goal")

    @property
    def active(self) -> bool:
        """True when any step (resampling, smoothing or trimming at the goal) is switched on.

        Examples
        --------
        >>> from snap_behav.humans.clean import CleaningConfig
        >>> CleaningConfig().active
        False
        >>> CleaningConfig(resample_hz=50.0).active
        True
        """
        return (self.resample_hz is not None or self.smooth_window_s is not None
                or self.trim_at_goal)

    def record(self) -> dict:
        """The settings as a plain dict (for a run's metadata).

        Examples
        --------
        >>> from snap_behav.humans.clean import CleaningConfig
        >>> CleaningConfig(trim_at_goal=True).record()["trim_at_goal"]
        True
        """
        return asdict(self)


def _trials(samples: pd.DataFrame):
    keys = [k for k in KEY if k in samples.columns]
    return samples.groupby(keys, sort=False, observed=True)


def resample(samples: pd.DataFrame, rate_hz: float) -> pd.DataFrame:
    """Resample every trial to ``rate_hz`` from its first to its last time (inclusive start)."""
    parts = []
    step = 1.0 / rate_hz
    for _, g in _trials(samples):
        t = g["t"].to_numpy()
        n = max(int(np.floor((t[-1] - t[0]) / step + 1e-9)) + 1, 1)
        tn = t[0] + np.arange(n) * step
        out = {c: np.repeat(g[c].iloc[0], n) for c in g.columns
               if c not in ("t", "x", "y", "z", "heading", "event")}
        out["t"] = tn
        for c in ("x", "y", "z"):
            if c in g.columns:
                out[c] = np.interp(tn, t, g[c].to_numpy())
        if "heading" in g.columns:
            h = np.unwrap(g["heading"].to_numpy())
            hn = np.interp(tn, t, h)
            out["heading"] = np.arctan2(np.sin(hn), np.cos(hn))
        parts.append(pd.DataFrame(out)[[c for c in g.columns if c != "event"]])
    return pd.concat(parts, ignore_index=True) if parts else samples.iloc[:0]


def smooth(samples: pd.DataFrame, window_s: float, polyorder: int = 2) -> pd.DataFrame:
    """Savitzky-Golay smoothing of x, y (and z) per trial.

    The window is ``window_s`` over the trial's median sampling interval, made odd and at least
    ``polyorder + 2`` samples; trials shorter than the window are left as they are.
    """
    out = samples.copy()
    for _, g in _trials(samples):
        if len(g) < 3:
            continue
        dt = float(np.median(np.diff(g["t"].to_numpy())))
        w = int(round(window_s / dt)) if dt > 0 else 0
        w = max(w | 1, polyorder + 2 + ((polyorder + 2) % 2 == 0))
        if w > len(g):
            continue
        for c in ("x", "y", "z"):
            if c in g.columns:
                out.loc[g.index, c] = savgol_filter(g[c].to_numpy(), w, polyorder, mode="interp")
    return out


def trim_at_goal(samples: pd.DataFrame, venue: Venue) -> pd.DataFrame:
    """Drop each trial's samples after its first arrival within the task's goal radius."""
    keep = np.ones(len(samples), dtype=bool)
    pos = np.arange(len(samples))
    s = samples.reset_index(drop=True)
    for (_, _, task, *_), g in _trials(s):
        tk = venue.task(str(task))
        d = np.hypot(g["x"].to_numpy() - tk.goal[0], g["y"].to_numpy() - tk.goal[1])
        hit = np.flatnonzero(d <= tk.goal_radius)
        if len(hit):
            keep[pos[g.index[hit[0] + 1:]]] = False
    return s[keep].reset_index(drop=True)


def apply_cleaning(samples: pd.DataFrame, venue: Venue, cfg: CleaningConfig) -> pd.DataFrame:
    """Run the configured steps in the documented order."""
    if cfg.resample_hz is not None:
        samples = resample(samples, cfg.resample_hz)
    if cfg.smooth_window_s is not None:
        samples = smooth(samples, cfg.smooth_window_s, cfg.smooth_polyorder)
    if cfg.trim_at_goal:
        samples = trim_at_goal(samples, venue)
    return samples
