"""Validation of imported human logs: every row is kept or quarantined with one reason.

Checks, applied in this order to the rows that passed the earlier ones (the first failing check is
a row's reason; ``REASONS`` below):

``missing_column``
    a required column (time, the two ground axes, subject / task when no file-name pattern or
    default gives them) is absent: every row of the file is unusable.
``bad_value``
    a value that is not of its type: a time or coordinate that is not a number (or an ISO
    datetime when ``time.unit`` is ``iso``), an empty subject / task, a non-integer trial.
``non_finite``
    NaN or infinite time or coordinate.
``unknown_task``
    a task id the layout does not define.
``trial_repeated``
    a trial (subject, task, trial) already read from an earlier file.
``duplicate``
    the same trial, time and position as an earlier row.
``time_not_increasing``
    a time not after the latest earlier time of its trial (file order).
``outside_layout`` / ``inside_wall``
    a position beyond the plan's extent, or in a wall cell of the task's test-time layout, by more
    than ``wall_tolerance`` metres: a raster lookup on a fine :class:`GridMap` whose walls within
    the tolerance of free space count as free (a Euclidean distance transform), never a polygon
    test per sample.
``teleport``
    the speed from the previous kept sample of the trial exceeds ``max_speed`` (m/s).
``short_trial``
    the trial keeps a single sample (a trial needs two to have a path). A trial that keeps none is
    reported as *empty*.

Row accounting is exact per file: ``read = kept + quarantined`` and every quarantined row has one
reason. Messages for single rows (``raise`` mode, the quarantine file's ``detail``) are built only
for rows that failed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd
from scipy import ndimage

from snap_behav.catalog import Venue
from snap_behav.humans.frame import Canonical
from snap_behav.humans.mapping import ColumnMapping
from snap_behav.spatial.grid import GridMap, rasterize

REASONS = ("ok", "missing_column", "bad_value", "non_finite", "unknown_task", "trial_repeated",
           "duplicate", "time_not_increasing", "outside_layout", "inside_wall", "teleport",
           "short_trial")
CODE = {name: i for i, name in enumerate(REASONS)}
_EXPECT = {"t": "a number (time)", "x": "a number (position)", "y": "a number (position)",
           "subject": "a participant id", "task": "a task id", "trial": "an integer trial number"}


@dataclass(frozen=True)
class ValidationConfig:
    """Thresholds of the checks.

    Parameters
    ----------
    max_speed
        m/s above which a step is a teleport. 5 m/s is well above brisk walking (about 1.3 m/s,
        Bohannon 1997) and jogging (about 3 m/s), below sprinting; VR joystick locomotion is
        usually capped near 3 m/s. Raise it for driving or running studies.
    wall_tolerance
        metres a sample may lie inside a wall or outside the plan: about half a shoulder width
        (0.25 m) plus tracking error.
    raster_cell
        cell edge (m) of the lookup raster; ``None`` picks ``min(0.1, tolerance / 2)``, coarsened
        so that the raster has at most ``max_cells`` cells.
    """

    max_speed: float = 5.0
    wall_tolerance: float = 0.3
    raster_cell: float | None = None
    max_cells: int = 4_000_000

    @classmethod
    def from_mapping(cls, m: ColumnMapping, **overrides: float | None) -> ValidationConfig:
        vals: dict[str, float] = {}
        if m.max_speed is not None:
            vals["max_speed"] = float(m.max_speed)
        if m.wall_tolerance is not None:
            vals["wall_tolerance"] = float(m.wall_tolerance)
        vals.update({k: v for k, v in overrides.items() if v is not None})
        return cls(**vals)


@dataclass(frozen=True)
class WallRaster:
    """Where samples may lie for one task: a fine grid, ``free`` widened by the tolerance."""

    grid: GridMap
    bounds: tuple[float, float, float, float]
    layout: str
    task: str


class RasterCache:
    """Builds and keeps one :class:`WallRaster` per (layout, door states, tolerance).

    Layouts are immutable, so one process-wide cache (:data:`RASTERS`) serves every import.
    """

    def __init__(self, max_items: int = 32) -> None:
        self._store: dict[tuple, WallRaster] = {}
        self.max_items = max_items

    def get(self, venue: Venue, task_id: str, cfg: ValidationConfig) -> WallRaster:
        """The raster of the task's test-time layout (shared by tasks with the same doors)."""
        lay = venue.task(task_id).test_layout(venue.layout)
        doors = tuple((d.name, d.is_open) for d in lay.doors)
        key = (venue.name, id(venue.layout), doors, cfg.wall_tolerance, cfg.raster_cell)
        if key not in self._store:
            if len(self._store) >= self.max_items:
                self._store.clear()
            self._store[key] = (build_wall_raster(venue, task_id, cfg), venue.layout)
        return self._store[key][0]  # the layout is kept so that its id stays unique


RASTERS = RasterCache()


def build_wall_raster(venue: Venue, task_id: str, cfg: ValidationConfig) -> WallRaster:
    """Rasterise the task's test-time layout finely and widen its free cells by the tolerance."""
    task = venue.task(task_id)
    layout = task.test_layout(venue.layout)
    tol = cfg.wall_tolerance
    xmin, ymin, xmax, ymax = layout.walkable.bounds
    if "extent" in layout.metadata:
        ex = layout.metadata["extent"]
        xmin, ymin = min(xmin, ex[0]), min(ymin, ex[1])
        xmax, ymax = max(xmax, ex[2]), max(ymax, ex[3])
    h = cfg.raster_cell or min(0.1, max(tol / 2, 1e-3))
    area = max((xmax - xmin) * (ymax - ymin), 1e-9)
    h = max(h, math.sqrt(area / cfg.max_cells))
    grid = rasterize(layout, h, seal=False)  # the tolerance band makes sealing moot
    free = grid.free
    if tol > 0 and not free.all():
        # wall cell centre -> nearest free cell's edge (centre distance less half a cell)
        dist = ndimage.distance_transform_edt(~free) * h - h / 2
        free = free | (dist <= tol + 1e-9)
    return WallRaster(GridMap(free, h, grid.origin, name=layout.name),
                      (xmin - tol, ymin - tol, xmax + tol, ymax + tol), venue.name, task_id)


@dataclass
class FileCheck:
    """Per-row outcome of validating one file.

    ``order`` lists the rows that reached the per-trial checks, sorted by trial and then file
    order; ``group`` is their trial number within the file (``0..n_groups-1``), and
    ``group_rows`` the first such row of each trial. The importer builds its output from them.
    """

    path: Path
    code: np.ndarray                      # int8 reason code per row (0 = kept)
    fields: dict[int, str] = field(default_factory=dict)  # reason code -> column at fault
    bad_field: np.ndarray | None = None   # per-row column (bad_value / non_finite only)
    extra: np.ndarray | None = None       # per-row number for messages (prev time, speed)
    rasters: dict[str, WallRaster] = field(default_factory=dict)
    colname: dict[str, str] = field(default_factory=dict)  # our field -> the file's column
    time_unit: str = "s"
    order: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    group: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    group_rows: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    gid_all: np.ndarray | None = None     # trial id of every row with usable ids (-1 else)

    @property
    def kept(self) -> np.ndarray:
        return self.code == 0

    def counts(self) -> dict[str, int]:
        c = np.bincount(self.code, minlength=len(REASONS))
        return {REASONS[i]: int(c[i]) for i in range(1, len(REASONS)) if c[i]}


def _group_ids(can: Canonical, trial: np.ndarray, rows: np.ndarray) -> np.ndarray:
    """Trial number (0..k-1) of each row of ``rows`` from the subject / task codes and trial."""
    a = can.codes["subject"][rows]
    b = can.codes["task"][rows]
    tr = trial[rows]
    lo, hi = (int(tr.min()), int(tr.max())) if len(tr) else (0, 0)
    if hi - lo < 1_000_000:
        c = tr - lo
    else:
        c = pd.factorize(tr)[0].astype(np.int64)
    combo = (a * (b.max(initial=0) + 1) + b) * (c.max(initial=0) + 1) + c
    if len(combo) == 0:
        return combo
    # logs usually hold each trial in one block: then the block number is the trial id
    change = np.empty(len(combo), dtype=bool)
    change[0] = True
    np.not_equal(combo[1:], combo[:-1], out=change[1:])
    heads = combo[change]
    if len(np.unique(heads)) == len(heads):
        return np.cumsum(change) - 1
    return pd.factorize(combo)[0].astype(np.int64)


def check_file(can: Canonical, path: Path, venue: Venue, m: ColumnMapping, cfg: ValidationConfig,
               seen: dict[tuple, str], cache: RasterCache) -> FileCheck:
    """Run every check on one converted file; see the module docstring for the order.

    Vectorised over rows: ids work on integer codes, per-trial checks on rows sorted by trial
    (a stable argsort keeps file order), walls on a raster; only trials with a too-fast step
    are walked sample by sample (the teleport rule needs the previous *kept* sample).
    """
    f = can.frame
    n = len(f)
    code = np.zeros(n, dtype=np.int8)
    chk = FileCheck(path, code)
    gx, gy = m.ground_columns()
    colname = {"t": m.column("t") or "t", "x": gx, "y": gy, "subject": m.column("subject"),
               "task": m.column("task"), "trial": m.column("trial")}
    chk.colname = {k: v for k, v in colname.items() if v}
    chk.time_unit = m.time_unit
    chk.fields.update({CODE["unknown_task"]: colname["task"] or "task",
                       CODE["trial_repeated"]: colname["trial"] or "trial",
                       CODE["duplicate"]: colname["t"], CODE["time_not_increasing"]: colname["t"],
                       CODE["outside_layout"]: f"{gx},{gy}", CODE["inside_wall"]: f"{gx},{gy}",
                       CODE["teleport"]: f"{gx},{gy}", CODE["short_trial"]: colname["trial"] or
                       "trial"})
    if can.missing:
        code[:] = CODE["missing_column"]
        chk.fields[CODE["missing_column"]] = can.missing[0]
        return chk
    chk.bad_field = np.empty(n, dtype=object)
    # row checks run on the (few) failing rows only: one combined mask per family of checks
    id_bad = can.bad["subject"] | can.bad["task"] | can.bad["trial"]
    any_bad = id_bad | can.bad["t"] | can.bad["x"] | can.bad["y"]
    if any_bad.any():
        for name in ("subject", "task", "trial", "t", "x", "y"):
            mask = can.bad[name] & (code == 0)
            code[mask] = CODE["bad_value"]
            chk.bad_field[mask] = name
    t = f["t"].to_numpy()
    x = f["x"].to_numpy()
    y = f["y"].to_numpy()
    finite = np.isfinite(t + x + y)  # NaN/inf in any of the three
    if not finite.all():
        for name, arr in (("t", t), ("x", x), ("y", y)):
            mask = ~np.isfinite(arr) & (code == 0)
            code[mask] = CODE["non_finite"]
            chk.bad_field[mask] = name
    known = {tk.id for tk in venue.tasks}
    known_u = np.array([u in known for u in can.uniques["task"]] + [False], dtype=bool)
    tcode = can.codes["task"]
    if not known_u[:-1].all() or (tcode < 0).any():
        mask = (code == 0) & ~known_u[tcode]  # code -1 (missing) indexes the trailing False
        code[mask] = CODE["unknown_task"]
    chk.extra = np.full(n, np.nan)

    trial = f["trial"].to_numpy()
    idrows = np.flatnonzero(~id_bad) if id_bad.any() else np.arange(n)
    chk.gid_all = np.full(n, -1, dtype=np.int64)
    if len(idrows):
        chk.gid_all[idrows] = _group_ids(can, trial, idrows)
    flagged = code != 0
    rows = np.flatnonzero(~flagged) if flagged.any() else np.arange(n)
    if len(rows) == 0:
        return chk
    gid = chk.gid_all[rows]
    first = np.full(int(chk.gid_all.max()) + 1, -1, dtype=np.int64)
    first[gid[::-1]] = rows[::-1]  # first row of each trial (-1: no row left)
    if seen:
        subj_u, task_u = can.uniques["subject"], can.uniques["task"]
        rep = np.array([r >= 0 and (subj_u[can.codes["subject"][r]], task_u[tcode[r]],
                                    int(trial[r])) in seen for r in first], dtype=bool)
        if rep.any():
            hit = rep[gid]
            code[rows[hit]] = CODE["trial_repeated"]
            rows, gid = rows[~hit], gid[~hit]
    if (gid[1:] >= gid[:-1]).all():  # trials already contiguous (logs usually are)
        rs, gs = rows, gid
    else:  # rows sorted by trial, file order within a trial
        order = np.argsort(gid, kind="stable")
        rs, gs = rows[order], gid[order]
    chk.order, chk.group, chk.group_rows = rs, gs, first
    same = np.zeros(len(rs), dtype=bool)
    same[1:] = gs[1:] == gs[:-1]
    # time: t <= the latest earlier time of its trial. Such a row is a duplicate when an
    # earlier row of the trial has the same time and position (every duplicate is among them).
    ts = t[rs]
    if (same[1:] & (ts[1:] <= ts[:-1])).any():  # else every trial's time increases
        cm = pd.Series(ts).groupby(gs, sort=False).cummax().to_numpy()
        prev = np.full(len(cm), -np.inf)
        prev[1:] = cm[:-1]
        late = np.flatnonzero(same & (ts <= prev))
        _time_or_duplicate(chk, rs, gs, late, prev, t, x, y)
    alive = code[rs] == 0
    rs, gs = rs[alive], gs[alive]
    # outside the plan / inside walls, per task (raster lookup)
    outside, wall_ok = _wall_lookup(chk, can, venue, cfg, cache, tcode[rs], x[rs], y[rs])
    bad = outside | ~wall_ok
    if bad.any():
        code[rs[outside]] = CODE["outside_layout"]
        code[rs[~wall_ok]] = CODE["inside_wall"]
        rs, gs = rs[~bad], gs[~bad]
    _teleports(chk, rs, gs, t, x, y, cfg.max_speed)
    # short trials: one kept sample
    alive = code[rs] == 0
    cnt = np.bincount(gs[alive], minlength=len(first))
    short = alive & (cnt[gs] == 1)
    code[rs[short]] = CODE["short_trial"]
    return chk


def _wall_lookup(chk: FileCheck, can: Canonical, venue: Venue, cfg: ValidationConfig,
                 cache: RasterCache, tks: np.ndarray, px: np.ndarray, py: np.ndarray,
                 ) -> tuple[np.ndarray, np.ndarray]:
    """(outside the plan, on free ground) per sample: one raster lookup per distinct raster.

    Tasks with the same door states share a raster; all rasters of a venue share the grid
    geometry, so the cell index of every sample is computed once.
    """
    if len(tks) == 0:
        return np.zeros(0, dtype=bool), np.ones(0, dtype=bool)
    present = np.flatnonzero(np.bincount(tks, minlength=1))
    rasters = []
    for tc in present:
        tid = str(can.uniques["task"][tc])
        chk.rasters[tid] = cache.get(venue, tid, cfg)
        rasters.append(chk.rasters[tid])
    g0 = rasters[0].grid
    b = rasters[0].bounds
    outside = (px < b[0]) | (px > b[2]) | (py < b[1]) | (py > b[3])
    rows, cols = g0.shape
    fx = (px - g0.origin[0]) / g0.cell_size
    fy = (py - g0.origin[1]) / g0.cell_size
    inside = (fx >= 0) & (fx < cols) & (fy >= 0) & (fy < rows)
    flat = fy.astype(np.intp) * cols + fx.astype(np.intp)  # truncation = floor where inside
    flat[~inside] = 0
    distinct = list({id(ras): ras for ras in rasters}.values())
    if len(distinct) == 1:
        free = g0.free.ravel()[flat]
    else:
        stack = np.stack([ras.grid.free.ravel() for ras in distinct])
        which = np.zeros(int(present.max()) + 1, dtype=np.intp)
        for tc, ras in zip(present, rasters, strict=True):
            which[tc] = next(i for i, d in enumerate(distinct) if d is ras)
        free = stack[which[tks], flat]
    return outside, (free & inside) | outside


def _time_or_duplicate(chk: FileCheck, rs, gs, late, prev, t, x, y) -> None:
    """Classify rows whose time is not after their trial's latest earlier time: a duplicate
    when an earlier row of the trial has the same time and position, else time not increasing.
    """
    firsts: dict[int, dict] = {}
    for i in late:
        g = int(gs[i])
        if g not in firsts:
            first: dict = {}
            for r in rs[gs == g]:  # file order
                first.setdefault((t[r], x[r], y[r]), int(r))
            firsts[g] = first
        r = int(rs[i])
        if firsts[g][(t[r], x[r], y[r])] < r:
            chk.code[r] = CODE["duplicate"]
        else:
            chk.code[r] = CODE["time_not_increasing"]
            chk.extra[r] = prev[i]


def _teleports(chk: FileCheck, rs: np.ndarray, gs: np.ndarray, t: np.ndarray, x: np.ndarray,
               y: np.ndarray, vmax: float) -> None:
    """Flag samples whose speed from the previous *kept* sample of the trial exceeds ``vmax``."""
    if len(rs) < 2:
        return
    same = gs[1:] == gs[:-1]
    dist = np.hypot(np.diff(x[rs]), np.diff(y[rs]))
    with np.errstate(divide="ignore", invalid="ignore"):  # dt across trials is not used
        speed = dist / np.diff(t[rs])
    hit = np.flatnonzero(same & (speed > vmax)) + 1
    if len(hit) == 0:
        return
    for g in np.unique(gs[hit]):  # exact rule, only on the (few) trials with a fast step
        idx = rs[gs == g]
        last = idx[0]
        for r in idx[1:]:
            v = math.hypot(x[r] - x[last], y[r] - y[last]) / (t[r] - t[last])
            if v > vmax:
                chk.code[r] = CODE["teleport"]
                chk.extra[r] = v
            else:
                last = r


def _fmt(val: object) -> str:
    """A raw cell value for a message: text quoted, numbers plain."""
    if isinstance(val, np.generic):
        val = val.item()
    return repr(val) if isinstance(val, str) else str(val)


def describe(chk: FileCheck, row: int, can: Canonical, raw: pd.DataFrame, venue: Venue,
             cfg: ValidationConfig) -> tuple[str, str]:
    """(column, message) for one failed row: what was found and what was expected."""
    c = int(chk.code[row])
    reason = REASONS[c]
    f = can.frame
    if reason == "missing_column":
        col = chk.fields[c]
        return col, (f"missing required column '{col}'; the file's columns are "
                     f"{list(raw.columns)} (map it in the mapping file's columns / position)")
    if reason in ("bad_value", "non_finite"):
        ours = str(chk.bad_field[row])
        col = chk.colname.get(ours) or ours
        val = raw[col].iloc[row] if col in raw.columns else None
        if reason == "non_finite":
            return col, f"expected a finite number, got {_fmt(val)}"
        if val is None or (isinstance(val, float) and math.isnan(val)):
            return col, f"expected {_EXPECT[ours]}, found an empty cell"
        expect = _EXPECT[ours]
        if ours == "t" and chk.time_unit == "iso":
            expect = "an ISO-8601 date-time"
        return col, f"expected {expect}, got {_fmt(val)}"
    if reason == "unknown_task":
        return chk.fields[c], (f"task {f['task'].iloc[row]!r} is not a task of layout "
                              f"'{venue.name}'; expected one of {[t.id for t in venue.tasks]}")
    key = (f["subject"].iloc[row], f["task"].iloc[row], int(f["trial"].iloc[row]))
    who = f"trial (subject {key[0]!r}, task {key[1]!r}, trial {key[2]})"
    if reason == "trial_repeated":
        return chk.fields[c], f"{who} was already read from an earlier file; expected each trial " \
                             "in one file"
    if reason == "duplicate":
        return chk.fields[c], (f"duplicate sample of {who}: same time {f['t'].iloc[row]:.6g} s and "
                              "position as an earlier row; expected each sample once")
    if reason == "time_not_increasing":
        return chk.fields[c], (f"time {f['t'].iloc[row]:.6g} s is not after the previous sample's "
                              f"{chk.extra[row]:.6g} s in {who}; expected increasing time")
    xy = f"({f['x'].iloc[row]:.3f}, {f['y'].iloc[row]:.3f}) m"
    if reason == "outside_layout":
        ras = chk.rasters[str(key[1])]
        b = ras.bounds
        return chk.fields[c], (f"position {xy} lies outside layout '{venue.name}' (x "
                              f"{b[0]:.2f}..{b[2]:.2f}, y {b[1]:.2f}..{b[3]:.2f} m with the "
                              f"{cfg.wall_tolerance} m tolerance); expected a point on the plan")
    if reason == "inside_wall":
        return chk.fields[c], (f"position {xy} lies inside a wall of layout '{venue.name}' "
                              f"(task {key[1]}'s layout) by more than the {cfg.wall_tolerance} m "
                              "tolerance; expected walkable ground")
    if reason == "teleport":
        return chk.fields[c], (f"speed {chk.extra[row]:.3g} m/s from the previous sample of {who} "
                              f"exceeds the plausible maximum {cfg.max_speed} m/s (teleport)")
    return chk.fields[c], f"{who} has only one valid sample; expected at least two"
