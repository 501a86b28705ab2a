"""Turn a raw log DataFrame into our columns: ids, seconds, metres in the layout frame, radians.

Nothing is dropped here. Values that cannot be converted become NaN (numbers) or missing (ids),
and the per-row *type* problems are returned as masks for validation to report:
:func:`to_canonical` returns ``(frame, problems)``.

Transform (see :mod:`snap_behav.humans.mapping`)::

    world = offset + scale * R(rotation_deg) * M(mirror) * unit_factor * (ground_x, ground_y)
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from snap_behav.humans.mapping import ColumnMapping


@dataclass
class Canonical:
    """A log in our units, row-aligned with the raw file (row ``i`` = data row ``i + 1``).

    ``missing`` lists required columns the file lacks (then every row is unusable);
    ``bad`` maps a field name to a bool mask of rows whose value could not be converted;
    ``codes`` / ``uniques`` give subject and task as integer codes and their texts.
    """

    frame: pd.DataFrame
    missing: list[str] = field(default_factory=list)
    bad: dict[str, np.ndarray] = field(default_factory=dict)
    codes: dict[str, np.ndarray] = field(default_factory=dict)    # subject, task -> int codes
    uniques: dict[str, np.ndarray] = field(default_factory=dict)  # their texts


def _numeric(col: pd.Series) -> tuple[np.ndarray, np.ndarray]:
    """Float values and a mask of rows whose non-empty value is not a number."""
    if pd.api.types.is_bool_dtype(col):
        return np.full(len(col), np.nan), np.ones(len(col), dtype=bool)
    if pd.api.types.is_numeric_dtype(col):
        return col.to_numpy(dtype=float, na_value=np.nan), np.zeros(len(col), dtype=bool)
    vals = pd.to_numeric(col, errors="coerce")
    arr = np.array(vals.to_numpy(dtype=float, na_value=np.nan), dtype=float)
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
    return vals * factor, bad


def _ids(raw: pd.DataFrame, m: ColumnMapping, path: Path, n: int, out: dict, can: Canonical,
         ) -> None:
    rx = m.filename_regex()
    found = rx.search(path.stem) if rx else None
    from_name = {k: v for k, v in (found.groupdict() if found else {}).items() if v is not None}
    for name in ("subject", "task", "trial"):
        col = m.column(name)
        if col is not None and col in raw.columns:
            series = raw[col]
        elif name in from_name:
            series = _constant(from_name[name], n)
        elif name in m.id_defaults:
            series = _constant(m.id_defaults[name], n) if name != "trial" else pd.Series(
                np.full(n, m.id_defaults[name]))
        elif name == "trial":
            series = pd.Series(np.ones(n, dtype=np.int64))
        else:
            can.missing.append(col or name)
            series = pd.Series([None] * n, dtype=object)
        if name == "trial":
            vals, bad = _numeric(series)
            nonint = ~np.isfinite(vals) | (vals != np.round(vals)) | (np.abs(vals) >= 2.0**62)
            can.bad["trial"] = bad | (nonint & series.notna().to_numpy()) | series.isna().to_numpy()
            safe = np.where(can.bad["trial"], -1.0, np.nan_to_num(vals, nan=-1.0))
            out["trial"] = safe.astype(np.int64)
        else:
            text, codes, uniques = _text_ids(series, m.task_map if name == "task" else None)
            can.bad[name] = codes < 0
            can.codes[name] = codes
            can.uniques[name] = uniques
            out[name] = text
    out["study"] = _constant(from_name.get("study", m.study), n)


def _constant(value: str, n: int) -> pd.Series:
    """A text column holding one value (an Arrow take: cheap for a million rows)."""
    return pd.Series([str(value)], dtype="str").take(np.zeros(n, dtype=np.intp)).reset_index(
        drop=True)


def _id_text(v: object) -> str:
    if isinstance(v, float | np.floating) and np.isfinite(v) and v == round(v) and abs(v) < 2**53:
        return str(int(v))  # 3.0 -> "3"
    return str(v)


def _text_ids(series: pd.Series, task_map: dict[str, str] | None,
              ) -> tuple[pd.Series, np.ndarray, np.ndarray]:
    """An id column as text, its integer codes (-1 where missing) and the code's texts.

    Work is done on the distinct values only; the text column is the file's own when it is
    already text (no copy), else built by one take.
    """
    codes, uniques = pd.factorize(series, use_na_sentinel=True)
    codes = np.asarray(codes, dtype=np.int64)
    is_text = isinstance(series.dtype, pd.StringDtype)
    texts = [_id_text(u) for u in np.asarray(uniques, dtype=object)]
    if task_map:
        texts = [task_map.get(t, t) for t in texts]
    if is_text and not task_map:
        return series.reset_index(drop=True), codes, np.asarray(texts, dtype=object)
    c2, u2 = pd.factorize(np.asarray(texts, dtype=object))
    c2 = np.append(np.asarray(c2, dtype=np.int64), -1)  # code -1 (missing) stays -1
    codes = c2[np.where(codes >= 0, codes, len(c2) - 1)]
    pool = pd.Series(np.asarray(u2, dtype=object).tolist() or [""], dtype="str")
    text = pool.take(np.maximum(codes, 0)).reset_index(drop=True)
    return text, codes, np.asarray(u2, dtype=object)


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
    can = Canonical(pd.DataFrame())
    out: dict[str, object] = {}
    _ids(raw, m, path, n, out, can)
    tcol = m.column("t") or "t"
    gx, gy = m.ground_columns()
    nan = np.full(n, np.nan)
    for col in (tcol, gx, gy):
        if col not in raw.columns:
            can.missing.append(col)
    t, tbad = _seconds(raw[tcol], m) if tcol in raw.columns else (nan, np.zeros(n, bool))
    xr, xbad = _numeric(raw[gx]) if gx in raw.columns else (nan, np.zeros(n, bool))
    yr, ybad = _numeric(raw[gy]) if gy in raw.columns else (nan, np.zeros(n, bool))
    can.bad.update(t=tbad, x=xbad, y=ybad)
    f = m.length_factor
    x, y = _rotate(xr * f, yr * f, m) if f != 1.0 else _rotate(xr, yr, m)
    out.update(t=t, x=x, y=y)
    up = m.up_column()
    if up is not None and up in raw.columns:
        z, zbad = _numeric(raw[up])
        out["z"] = m.scale * f * z
    hcol = m.column("heading")
    if hcol is not None and hcol in raw.columns:
        h, _ = _numeric(raw[hcol])
        out["heading"] = heading_to_ours(h, m)
    ecol = m.column("event")
    if ecol is not None and ecol in raw.columns:
        out["event"] = raw[ecol].fillna("").astype(str).reset_index(drop=True)
    can.frame = pd.DataFrame(out, index=pd.RangeIndex(n), copy=False)  # no block copies
    can.missing = list(dict.fromkeys(can.missing))
    return can
