"""Turn a raw log DataFrame into our columns: ids, seconds, metres in the layout frame, radians.

Nothing is dropped here. Values that cannot be converted become NaN (numbers) or missing (ids),
and the per-row *type* problems are returned as masks for validation to report:
:func:`to_canonical` returns ``(frame, problems)``.

Transform (see :mod:`snap_behav.humans.mapping`)::

    world = offset + scale * R(rotation_deg) * M(mirror) * unit_factor * (ground_x, ground_y)
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pyarrow.compute as pc

from snap_behav.humans.mapping import ColumnMapping
from snap_behav.io import checks


@dataclass
class Canonical:
    """A log in our units, row-aligned with the raw file (row ``i`` = data row ``i + 1``).

    ``missing`` lists required columns the file lacks (then every row is unusable);
    ``bad`` maps t / x / y to a bool mask of rows whose value could not be converted;
    ids are held per *run* (``starts``: first row of each run of rows whose raw subject, task
    and trial values are equal; logs hold each trial in one run): ``block_codes`` gives subject
    and task as integer codes into ``uniques`` (-1 missing), ``block_trial`` the trial number and
    ``block_bad`` the runs whose id could not be converted. ``cols`` holds the numeric columns
    (t, x, y [+ z, heading]) and the event texts; :attr:`frame` builds the DataFrame of
    every column (with the id texts and the study) on first use only.
    """

    n: int
    cols: dict[str, Any] = field(default_factory=dict)
    missing: list[str] = field(default_factory=list)
    bad: dict[str, np.ndarray] = field(default_factory=dict)
    uniques: dict[str, np.ndarray] = field(default_factory=dict)  # subject, task -> texts
    starts: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    lengths: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    block_codes: dict[str, np.ndarray] = field(default_factory=dict)
    block_trial: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    block_bad: dict[str, np.ndarray] = field(default_factory=dict)
    #: ``ids.task_by_goal``: runs whose trial ended farther than ``within_m`` from every
    #: candidate goal (set aside as ``no_task_goal``), with that distance and the nearest task
    task_miss: np.ndarray | None = None
    task_miss_m: np.ndarray | None = None
    task_nearest: np.ndarray | None = None
    task_within_m: float | None = None
    study: str = ""
    _texts: dict[str, Callable[[], pd.Series]] = field(default_factory=dict, repr=False)
    _frame: pd.DataFrame | None = field(default=None, repr=False)

    @property
    def codes(self) -> dict[str, np.ndarray]:
        """Subject and task codes per row."""
        return {k: np.repeat(v, self.lengths) for k, v in self.block_codes.items()}

    def block_of(self, row: int) -> int:
        """The run that holds ``row``."""
        return int(np.searchsorted(self.starts, row, side="right")) - 1

    def trial(self, row: int) -> int:
        """The trial number of ``row`` (-1 where it is not a valid integer)."""
        return int(self.block_trial[self.block_of(row)])

    def text(self, name: str, row: int) -> str:
        """The subject or task text of ``row`` (a row whose id is valid)."""
        return self.uniques[name][self.block_codes[name][self.block_of(row)]]

    @property
    def frame(self) -> pd.DataFrame:
        """Our columns (``study, subject, task, trial, t, x, y`` [+ ``z, heading, event``])."""
        if self._frame is None:
            out: dict[str, object] = {name: self._texts[name]() for name in ("subject", "task")}
            out["trial"] = np.repeat(self.block_trial, self.lengths)
            out["study"] = _constant(self.study, self.n)
            out.update({c: self.cols[c] for c in ("t", "x", "y", "z", "heading", "event")
                        if c in self.cols})
            self._frame = pd.DataFrame(out, index=pd.RangeIndex(self.n), copy=False)
        return self._frame


def _numeric(col: pd.Series) -> tuple[np.ndarray, np.ndarray]:
    """Float values and a mask of rows whose non-empty value is not a number."""
    if pd.api.types.is_bool_dtype(col):
        return np.full(len(col), np.nan), np.ones(len(col), dtype=bool)
    if col.dtype == np.float64:  # the reader's floats: no copy
        return col.to_numpy(), np.zeros(len(col), dtype=bool)
    if pd.api.types.is_numeric_dtype(col):
        return col.to_numpy(dtype=float, na_value=np.nan), np.zeros(len(col), dtype=bool)
    vals = pd.to_numeric(col, errors="coerce")
    arr = np.array(vals.to_numpy(dtype=float, na_value=np.nan), dtype=float)
    if col.dtype == object:  # JSON true / false are not numbers (True would count as 1)
        isbool = col.map(lambda v: isinstance(v, bool | np.bool_)).to_numpy(dtype=bool)
        arr[isbool] = np.nan
    bad = np.isnan(arr) & col.notna().to_numpy()
    # text such as "nan"/"inf" is a number (non-finite), reported as such by validation
    if bad.any():
        txt = col[bad].astype(str).str.strip().str.lower()
        special = txt.isin(["nan", "inf", "-inf", "+inf", "infinity", "-infinity"]).to_numpy()
        idx = np.flatnonzero(bad)[special]
        arr[idx] = pd.to_numeric(txt[special].replace({"infinity": "inf", "-infinity": "-inf"}),
                                 errors="coerce").to_numpy(dtype=float)
        bad[idx] = False
    return arr, bad


def _seconds(col: pd.Series, m: ColumnMapping) -> tuple[np.ndarray, np.ndarray]:
    if m.time_unit == "iso":
        if pd.api.types.is_datetime64_any_dtype(col):
            ts = pd.to_datetime(col, utc=True)
        else:
            ts = pd.to_datetime(col.astype("string"), errors="coerce", utc=True, format="ISO8601")
        ok = ts.notna().to_numpy()
        # unit-safe (pandas may hold ns or us): a timedelta over one second
        secs = (ts - pd.Timestamp("1970-01-01", tz="UTC")) / pd.Timedelta(1, "s")
        out = np.array(secs.to_numpy(dtype=float, na_value=np.nan), dtype=float)
        return out, ~ok & col.notna().to_numpy()
    vals, bad = _numeric(col)
    factor = {"s": 1.0, "ms": 1e-3, "frames": 1.0 / float(m.frame_rate or 1.0)}[m.time_unit]
    return (vals if factor == 1.0 else vals * factor), bad


def _changes(col: pd.Series) -> np.ndarray | None:
    """``out[i]``: row ``i + 1`` differs from row ``i`` (missing values always differ); None for
    a column type that is not compared (then every row is its own run)."""
    dt = col.dtype
    if isinstance(dt, pd.StringDtype) and dt.storage == "pyarrow":
        a = col.array.__arrow_array__()
        ne = pc.fill_null(pc.not_equal(a.slice(1), a.slice(0, len(a) - 1)), True)
        return np.asarray(ne.to_numpy(zero_copy_only=False), dtype=bool)
    if isinstance(dt, np.dtype) and dt.kind in "iuf":
        v = col.to_numpy()
        return v[1:] != v[:-1]  # NaN differs from NaN
    return None


def _runs(columns: list[pd.Series], n: int) -> np.ndarray:
    """First row of each run of rows whose values in ``columns`` are all equal."""
    if n == 0:
        return np.zeros(0, dtype=np.int64)
    change = np.zeros(n, dtype=bool)
    change[0] = True
    for col in columns:
        c = _changes(col)
        if c is None:
            return np.arange(n, dtype=np.int64)
        change[1:] |= c
    return np.flatnonzero(change)


def _ids(raw: pd.DataFrame, m: ColumnMapping, path: Path, n: int, can: Canonical) -> None:
    """Subject, task and trial per run of equal raw ids (converted on the runs' first rows only:
    every conversion is per value, so a run's rows share the result)."""
    rx = m.filename_regex()
    found = rx.search(path.stem[:checks.MAX_SUBJECT]) if rx else None
    from_name = {k: v for k, v in (found.groupdict() if found else {}).items() if v is not None}
    sources: dict[str, Any] = {}  # a column of the file, or a function: rows -> constant column
    for name in ("subject", "task", "trial"):
        col = m.column(name)
        if col is not None and col in raw.columns:
            sources[name] = raw[col]
        elif name in from_name:
            sources[name] = lambda k, v=from_name[name]: _constant(v, k)
        elif name in m.id_defaults:
            v = m.id_defaults[name]
            sources[name] = (lambda k, v=v: _constant(v, k)) if name != "trial" else (
                lambda k, v=v: pd.Series(np.full(k, v)))
        elif name == "trial":
            sources[name] = lambda k: pd.Series(np.ones(k, dtype=np.int64))
        elif name == "task" and m.task_by_goal is not None:
            # set per trial from its last sample by assign_tasks_by_goal
            sources[name] = lambda k: _constant("", k)
        else:
            can.missing.append(col or name)
            sources[name] = lambda k: pd.Series([None] * k, dtype=object)
    starts = _runs([s for s in sources.values() if isinstance(s, pd.Series)], n)
    lengths = np.diff(np.append(starts, n))
    can.starts, can.lengths = starts, lengths
    for name, src in sources.items():
        heads = src.take(starts).reset_index(drop=True) if isinstance(src, pd.Series) else src(
            len(starts))
        if name == "trial":
            vals, bad = _numeric(heads)
            nonint = ~np.isfinite(vals) | (vals != np.round(vals)) | (np.abs(vals) >= 2.0**62)
            tbad = bad | (nonint & heads.notna().to_numpy()) | heads.isna().to_numpy()
            safe = np.where(tbad, -1.0, np.nan_to_num(vals, nan=-1.0)).astype(np.int64)
            can.block_bad["trial"] = tbad
            can.block_trial = safe
        else:
            codes, uniques, own = _text_ids(heads, m.task_map if name == "task" else None)
            can.block_codes[name] = codes
            can.block_bad[name] = codes < 0
            can.uniques[name] = uniques
            can._texts[name] = _text_builder(src, own, codes, lengths, uniques, n)
    can.study = str(from_name.get("study", m.study))


def _text_builder(src: Any, own: bool, codes: np.ndarray, lengths: np.ndarray,
                  uniques: np.ndarray, n: int) -> Callable[[], pd.Series]:
    """The id column as text, row for row: the file's own when it is already text (no copy),
    else one take."""
    def build() -> pd.Series:
        if own:
            full = src if isinstance(src, pd.Series) else src(n)
            return full.reset_index(drop=True)
        pool = pd.Series(uniques.tolist() or [""], dtype="str")
        return pool.take(np.maximum(np.repeat(codes, lengths), 0)).reset_index(drop=True)
    return build


def _constant(value: str, n: int) -> pd.Series:
    """A text column holding one value (an Arrow take: cheap for a million rows)."""
    return pd.Series([str(value)], dtype="str").take(np.zeros(n, dtype=np.intp)).reset_index(
        drop=True)


def _id_text(v: object) -> str:
    if isinstance(v, float | np.floating) and np.isfinite(v) and v == round(v) and abs(v) < 2**53:
        return str(int(v))  # 3.0 -> "3"
    return str(v)


def _text_ids(series: pd.Series, task_map: dict[str, str] | None,
              ) -> tuple[np.ndarray, np.ndarray, bool]:
    """Integer codes of an id column (-1 where missing), the codes' texts, and whether the
    column's own values are those texts (text already, no task map).

    Work is done on the distinct values only.
    """
    codes, uniques = pd.factorize(series, use_na_sentinel=True)
    codes = np.asarray(codes, dtype=np.int64)
    is_text = isinstance(series.dtype, pd.StringDtype)
    texts = [_id_text(u) for u in np.asarray(uniques, dtype=object)]
    if task_map:
        texts = [task_map.get(t, t) for t in texts]
    if is_text and not task_map:
        return codes, np.asarray(texts, dtype=object), True
    c2, u2 = pd.factorize(np.asarray(texts, dtype=object))
    c2 = np.append(np.asarray(c2, dtype=np.int64), -1)  # code -1 (missing) stays -1
    codes = c2[np.where(codes >= 0, codes, len(c2) - 1)]
    return codes, np.asarray(u2, dtype=object), False


def _rotate(x: np.ndarray, y: np.ndarray, m: ColumnMapping) -> tuple[np.ndarray, np.ndarray]:
    if m.mirror == "none" and not m.rotation_deg and m.scale == 1.0 and m.offset == (0.0, 0.0):
        return x, y
    if m.mirror == "x":
        x = -x
    elif m.mirror == "y":
        y = -y
    if m.rotation_deg:
        a = math.radians(m.rotation_deg)
        c, s = math.cos(a), math.sin(a)
        x, y = c * x - s * y, s * x + c * y
    return m.offset[0] + m.scale * x, m.offset[1] + m.scale * y


def heading_to_ours(h: np.ndarray, m: ColumnMapping) -> np.ndarray:
    """The file's heading -> radians counter-clockwise from +x (east) in the layout frame.

    MAGELLAN (degrees, 0 = north, counter-clockwise): ``radians(h) + pi/2``; Unity yaw
    (degrees, 0 = north (+z), clockwise): ``pi/2 - radians(h)``.
    """
    a = np.radians(h) if m.heading_unit == "deg" else np.asarray(h, dtype=float)
    a = a if m.heading_direction == "ccw" else -a
    if m.heading_zero == "north":
        a = a + math.pi / 2
    if m.mirror == "x":
        a = math.pi - a
    elif m.mirror == "y":
        a = -a
    a = a + math.radians(m.rotation_deg)
    return np.arctan2(np.sin(a), np.cos(a))


def to_canonical(raw: pd.DataFrame, m: ColumnMapping, path: Path) -> Canonical:
    """Convert a raw log to our columns (``study, subject, task, trial, t, x, y`` [+ ``z,
    heading, event``]), row for row. Seconds are absolute here; validation zeroes them per trial.
    """
    n = len(raw)
    can = Canonical(n)
    _ids(raw, m, path, n, can)
    tcol = m.column("t") or "t"
    gx, gy = m.ground_columns()
    for col in (tcol, gx, gy):
        if col not in raw.columns:
            can.missing.append(col)
    if can.missing and any(c not in raw.columns for c in (tcol, gx, gy)):
        nan = np.full(n, np.nan)
    t, tbad = _seconds(raw[tcol], m) if tcol in raw.columns else (nan, np.zeros(n, bool))
    xr, xbad = _numeric(raw[gx]) if gx in raw.columns else (nan, np.zeros(n, bool))
    yr, ybad = _numeric(raw[gy]) if gy in raw.columns else (nan, np.zeros(n, bool))
    can.bad.update(t=tbad, x=xbad, y=ybad)
    f = m.length_factor
    x, y = _rotate(xr * f, yr * f, m) if f != 1.0 else _rotate(xr, yr, m)
    can.cols.update(t=t, x=x, y=y)
    up = m.up_column()
    if up is not None and up in raw.columns:
        z, zbad = _numeric(raw[up])
        can.cols["z"] = m.scale * f * z
    hcol = m.column("heading")
    if hcol is not None and hcol in raw.columns:
        h, _ = _numeric(raw[hcol])
        can.cols["heading"] = heading_to_ours(h, m)
    ecol = m.column("event")
    if ecol is not None and ecol in raw.columns:
        can.cols["event"] = raw[ecol].fillna("").astype(str).reset_index(drop=True)
    can.missing = list(dict.fromkeys(can.missing))
    return can


def assign_tasks_by_goal(can: Canonical, goals: dict[str, tuple[float, float]],
                         within_m: float) -> None:
    """``ids.task_by_goal``: give every trial (subject, trial) the task whose goal lies nearest
    to the trial's last sample with finite coordinates (in file order), when within
    ``within_m`` metres; the runs of other trials get no task (``task_miss``: validation sets
    them aside as ``no_task_goal``). Trials with no finite sample get no task either (their rows
    fail the coordinate checks first). Ties between equally near goals go to the first task
    in ``goals`` order (the caller refuses coinciding goals).
    """
    nb = len(can.starts)
    ids = list(goals)
    can.task_within_m = float(within_m)
    can.uniques["task"] = np.asarray(ids, dtype=object)
    if nb == 0 or not ids:
        can.block_codes["task"] = np.full(nb, -1, dtype=np.int64)
        can.block_bad["task"] = np.zeros(nb, dtype=bool)
        can.task_miss = np.zeros(nb, dtype=bool)
        can.task_miss_m = np.full(nb, np.nan)
        can.task_nearest = np.zeros(nb, dtype=np.int64)
        return
    x, y = can.cols["x"], can.cols["y"]
    finite = np.isfinite(x) & np.isfinite(y)
    row = np.where(finite, np.arange(can.n), -1)
    last_b = np.maximum.reduceat(row, can.starts)  # last finite row of each run (-1: none)
    # one trial = one (subject, trial) however many runs it spans: its last run's last row
    key = pd.DataFrame({"s": can.block_codes["subject"], "t": can.block_trial, "r": last_b})
    last_t = key.groupby(["s", "t"], sort=False)["r"].transform("max").to_numpy()
    g = np.asarray([goals[k] for k in ids], dtype=float)
    has = last_t >= 0
    px = np.where(has, x[np.maximum(last_t, 0)], np.nan)
    py = np.where(has, y[np.maximum(last_t, 0)], np.nan)
    d = np.hypot(px[:, None] - g[None, :, 0], py[:, None] - g[None, :, 1])
    nearest = np.argmin(np.where(np.isfinite(d), d, np.inf), axis=1)
    dist = d[np.arange(nb), nearest]
    ok = has & (dist <= within_m)
    codes = np.where(ok, nearest, -1).astype(np.int64)
    can.block_codes["task"] = codes
    can.block_bad["task"] = np.zeros(nb, dtype=bool)
    can.task_miss = has & ~ok
    can.task_miss_m = dist
    can.task_nearest = nearest.astype(np.int64)
    pool = pd.Series([*ids, ""], dtype="str")
    lengths = can.lengths
    can._texts["task"] = lambda: pool.take(np.repeat(np.where(codes >= 0, codes, len(ids)),
                                                     lengths)).reset_index(drop=True)
    can._frame = None
