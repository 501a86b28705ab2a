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
``no_task_goal``
    with ``ids.task_by_goal``: a trial whose last sample lies farther than ``within_m`` from
    every candidate task's goal (checked after ``non_finite``; listed last in ``REASONS`` so the
    older codes keep their numbers).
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
from snap_behav.io import checks
from snap_behav.spatial.grid import GridMap, rasterize

REASONS = ("ok", "missing_column", "bad_value", "non_finite", "unknown_task", "trial_repeated",
           "duplicate", "time_not_increasing", "outside_layout", "inside_wall", "teleport",
           "short_trial", "no_task_goal")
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

    def __post_init__(self) -> None:
        # NaN would switch a check off silently (every comparison with NaN is False)
        src = "validation"
        checks.number(self.max_speed, source=src, field="max_speed", positive=True,
                      maximum=1e6)
        checks.number(self.wall_tolerance, source=src, field="wall_tolerance", minimum=0.0,
                      maximum=1e3)
        if self.raster_cell is not None:
            checks.number(self.raster_cell, source=src, field="raster_cell", positive=True,
                          maximum=1e3)
        checks.number(self.max_cells, source=src, field="max_cells", minimum=1,
                      maximum=1e9, integer=True)

    @classmethod
    def from_mapping(cls, m: ColumnMapping, **overrides: float | None) -> ValidationConfig:
        """The limits of a column mapping (``max_speed``, ``wall_tolerance``), then ``overrides``.

        Parameters
        ----------
        m
            The mapping; fields it leaves as None keep the defaults.
        **overrides
            Limits to set instead (None values are ignored).
        """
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
    """Finds one :class:`WallRaster` per (layout, door states, tolerance), and keeps the checks
    made on sets of them.

    The wall rasters themselves are kept with the venue's other rasters
    (:meth:`~snap_behav.catalog.Venue.derived`, one in-process cache); layouts are immutable,
    so one process-wide instance (:data:`RASTERS`) serves every import.
    """

    def __init__(self, max_items: int = 32) -> None:
        self._stacks: dict[tuple, tuple[np.ndarray, list[WallRaster]]] = {}
        self._within: dict[tuple, tuple[bool, list[WallRaster]]] = {}
        self.max_items = max_items

    def get(self, venue: Venue, task_id: str, cfg: ValidationConfig) -> WallRaster:
        """The raster of the task's test-time layout (shared by tasks with the same doors)."""
        kind = ("wall-raster", cfg.wall_tolerance, cfg.raster_cell, cfg.max_cells)
        return venue.derived(kind, lambda: build_wall_raster(venue, task_id, cfg),
                             task=venue.task(task_id))

    def border_closed(self, rasters: list[WallRaster]) -> bool:
        """Whether no raster has a free cell on the grid's border."""
        key = ("border", tuple(id(r) for r in rasters))
        hit = self._within.get(key)
        if hit is None or any(a is not c for a, c in zip(hit[1], rasters, strict=True)):
            ok = True
            for r in rasters:
                f = r.grid.free
                ok &= not (f[0].any() or f[-1].any() or f[:, 0].any() or f[:, -1].any())
            if len(self._within) >= self.max_items:
                self._within.clear()
            hit = (ok, list(rasters))
            self._within[key] = hit
        return hit[0]

    def free_within(self, rasters: list[WallRaster], b: tuple[float, ...]) -> bool:
        """Whether every free cell of the rasters lies, with a cell to spare, inside ``b``."""
        key = (tuple(id(r) for r in rasters), tuple(b))
        hit = self._within.get(key)
        if hit is None or any(a is not c for a, c in zip(hit[1], rasters, strict=True)):
            ok = True
            for r in rasters:
                g = r.grid
                rr = np.flatnonzero(g.free.any(axis=1))
                cc = np.flatnonzero(g.free.any(axis=0))
                if len(rr) == 0:
                    continue
                h = g.cell_size
                ok &= bool(g.origin[0] + (cc[0] - 1) * h > b[0]
                           and g.origin[0] + (cc[-1] + 2) * h < b[2]
                           and g.origin[1] + (rr[0] - 1) * h > b[1]
                           and g.origin[1] + (rr[-1] + 2) * h < b[3])
            if len(self._within) >= self.max_items:
                self._within.clear()
            hit = (ok, list(rasters))
            self._within[key] = hit
        return hit[0]

    def stack(self, rasters: list[WallRaster]) -> np.ndarray:
        """The free cells of several rasters (same grid), one after the other, flat."""
        key = tuple(id(r) for r in rasters)
        hit = self._stacks.get(key)
        if hit is None or any(a is not b for a, b in zip(hit[1], rasters, strict=True)):
            if len(self._stacks) >= self.max_items:
                self._stacks.clear()
            hit = (np.concatenate([r.grid.free.ravel() for r in rasters]), list(rasters))
            self._stacks[key] = hit
        return hit[0]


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

    ``gid_all`` is the trial number within the file (``0..n_groups-1``, in order of first
    appearance) of every row with usable ids (-1 else). ``order`` lists the rows that reached the
    per-trial checks, sorted by trial and then file order, or is None when the file's rows are
    already in that order (each trial in one block: the usual case). The importer builds its
    output from them; ``trial_subject``, ``trial_task`` (codes) and ``trial_number`` describe
    each trial.
    """

    path: Path
    code: np.ndarray                      # int8 reason code per row (0 = kept)
    fields: dict[int, str] = field(default_factory=dict)  # reason code -> column at fault
    bad_field: dict[int, str] | None = None  # row -> column (bad_value / non_finite only)
    extra: np.ndarray | None = None       # per-row number for messages (prev time, speed)
    rasters: dict[str, WallRaster] = field(default_factory=dict)
    colname: dict[str, str] = field(default_factory=dict)  # our field -> the file's column
    time_unit: str = "s"
    order: np.ndarray | None = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    gid_all: np.ndarray | None = None     # trial id of every row with usable ids (-1 else)
    trial_subject: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    trial_task: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    trial_number: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    kept_counts: np.ndarray | None = None  # kept rows per trial (rows in trial order only)
    trial_rows: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))

    @property
    def kept(self) -> np.ndarray:
        """Boolean mask of the rows kept (reason code 0)."""
        return self.code == 0

    def counts(self) -> dict[str, int]:
        """Rows dropped per reason, ``{reason: count}``, for the reasons that dropped any row."""
        c = np.bincount(self.code[np.flatnonzero(self.code)], minlength=len(REASONS))
        return {REASONS[i]: int(c[i]) for i in range(1, len(REASONS)) if c[i]}

    def set_extra(self, rows, values) -> None:
        """Set :attr:`extra` (the number quoted in messages) at ``rows``, making it on first use."""
        if self.extra is None:
            self.extra = np.full(len(self.code), np.nan)
        self.extra[rows] = values


def _trial_ids(a: np.ndarray, b: np.ndarray, tr: np.ndarray) -> np.ndarray:
    """Trial number (0..k-1, in order of first appearance) of each (subject, task, trial)."""
    if len(tr) == 0:
        return np.zeros(0, dtype=np.int64)
    c = pd.factorize(tr)[0].astype(np.int64)
    ab = pd.factorize(a * (int(b.max()) + 1) + b)[0].astype(np.int64)
    return pd.factorize(ab * (int(c.max()) + 1) + c)[0].astype(np.int64)


def _set_bad_field(chk: FileCheck, mask: np.ndarray, name: str) -> None:
    """Record the column at fault for the (few) rows of ``mask``."""
    if chk.bad_field is None:
        chk.bad_field = {}
    chk.bad_field.update(dict.fromkeys(np.flatnonzero(mask).tolist(), name))


def check_file(can: Canonical, path: Path, venue: Venue, m: ColumnMapping, cfg: ValidationConfig,
               seen: dict[tuple, str], cache: RasterCache) -> FileCheck:
    """Run every check on one converted file; see the module docstring for the order.

    Vectorised over rows: ids work on integer codes per run of equal ids, per-trial checks on
    rows in trial order (the file's order when each trial is one block, else a stable argsort),
    walls on a raster; only trials with a too-fast step are walked sample by sample (the
    teleport rule needs the previous *kept* sample).
    """
    n = can.n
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
    if n == 0:
        return chk
    lens = can.lengths
    bb = can.block_bad
    # row checks run on the (few) failing rows only: one combined mask per family of checks
    id_bad_b = bb["subject"] | bb["task"] | bb["trial"]
    if id_bad_b.any() or can.bad["t"].any() or can.bad["x"].any() or can.bad["y"].any():
        for name in ("subject", "task", "trial", "t", "x", "y"):
            bad = np.repeat(bb[name], lens) if name in bb else can.bad[name]
            mask = bad & (code == 0)
            code[mask] = CODE["bad_value"]
            _set_bad_field(chk, mask, name)
    t, x, y = can.cols["t"], can.cols["x"], can.cols["y"]
    with np.errstate(invalid="ignore"):
        finite = t + x
        finite += y
        finite = np.isfinite(finite)  # NaN/inf in any of the three
    if not finite.all():
        for name, arr in (("t", t), ("x", x), ("y", y)):
            mask = ~np.isfinite(arr) & (code == 0)
            code[mask] = CODE["non_finite"]
            _set_bad_field(chk, mask, name)
    if can.task_miss is not None and can.task_miss.any():  # ids.task_by_goal found no goal
        mask = (code == 0) & np.repeat(can.task_miss, lens)
        code[mask] = CODE["no_task_goal"]
        chk.fields[CODE["no_task_goal"]] = f"{gx},{gy}"
    known = {tk.id for tk in venue.tasks}
    known_u = np.array([u in known for u in can.uniques["task"]] + [False], dtype=bool)
    tcode_b = can.block_codes["task"]
    scode_b = can.block_codes["subject"]
    trial_b = can.block_trial
    if not known_u[:-1].all() or (tcode_b < 0).any():
        unknown = ~known_u[tcode_b]  # code -1 (missing) indexes the trailing False
        if unknown.any():
            mask = (code == 0) & np.repeat(unknown, lens)
            code[mask] = CODE["unknown_task"]

    # trials: one id per distinct (subject, task, trial) among the runs with usable ids
    gid_b = np.full(len(lens), -1, dtype=np.int64)
    good = np.flatnonzero(~id_bad_b)
    gid_b[good] = _trial_ids(scode_b[good], tcode_b[good], trial_b[good])
    gid_b = gid_b.astype(np.int32)
    ng = int(gid_b.max(initial=-1)) + 1
    chk.gid_all = np.repeat(gid_b, lens)
    first_b = np.full(ng, -1, dtype=np.int64)  # first run of each trial
    first_b[gid_b[good][::-1]] = good[::-1]
    fb = np.maximum(first_b, 0)
    chk.trial_subject, chk.trial_task = scode_b[fb], tcode_b[fb]
    chk.trial_number = trial_b[fb]
    chk.trial_rows = np.bincount(gid_b[good], weights=lens[good], minlength=ng).astype(np.int64)
    alive = code == 0
    all_alive = bool(alive.all())
    if not all_alive and not alive.any():
        return chk
    alive_b = lens > 0 if all_alive else np.add.reduceat(alive, can.starts) > 0
    if seen:
        subj_u, task_u = can.uniques["subject"], can.uniques["task"]
        has = np.zeros(ng, dtype=bool)
        has[gid_b[alive_b]] = True
        rep = np.array([bool(h) and (subj_u[s], task_u[k], int(r)) in seen for h, s, k, r in zip(
            has, chk.trial_subject, chk.trial_task, chk.trial_number, strict=True)], dtype=bool)
        if rep.any():
            hit = alive & np.repeat(rep[np.maximum(gid_b, 0)] & (gid_b >= 0), lens)
            code[hit] = CODE["trial_repeated"]
            alive &= ~hit
            all_alive = False
            if not alive.any():
                return chk
            alive_b = np.add.reduceat(alive, can.starts) > 0
    ga = gid_b[alive_b]
    present = np.unique(chk.trial_task[ga])  # tasks of the trials still alive
    contiguous = bool((ga[1:] >= ga[:-1]).all())  # trials in blocks (logs usually are)
    if contiguous and _checks_in_place(chk, can, venue, cfg, cache, alive, present, ng, gid_b):
        chk.order = None
        return chk
    if contiguous:
        chk.order = None
        rs = None if all_alive else np.flatnonzero(alive)
    else:  # rows sorted by trial, file order within a trial
        rows = np.flatnonzero(alive)
        rs = rows[np.argsort(chk.gid_all[rows], kind="stable")]
        chk.order = rs
    if rs is None:
        ts, xs, ys, gs = t, x, y, chk.gid_all
    elif chk.order is None:
        ts, xs, ys, gs = t[alive], x[alive], y[alive], chk.gid_all[alive]
    else:
        ts, xs, ys, gs = t[rs], x[rs], y[rs], chk.gid_all[rs]
    same = gs[1:] == gs[:-1]
    # time: t <= the latest earlier time of its trial. Such a row is a duplicate when an
    # earlier row of the trial has the same time and position (every duplicate is among them).
    if (same & (ts[1:] <= ts[:-1])).any():  # else every trial's time increases
        rsa = np.arange(n) if rs is None else rs
        sm = np.r_[False, same]
        cm = pd.Series(ts).groupby(gs, sort=False).cummax().to_numpy()
        prev = np.full(len(cm), -np.inf)
        prev[1:] = cm[:-1]
        late = np.flatnonzero(sm & (ts <= prev))
        _time_or_duplicate(chk, rsa, gs, late, prev, t, x, y)
        rs, ts, xs, ys, gs = _drop_flagged(code, rsa, ts, xs, ys, gs)
    # outside the plan / inside walls, per task (raster lookup)
    outside, wall_ok = _wall_lookup(chk, can, venue, cfg, cache, gs, xs, ys, present)
    if outside.any() or not wall_ok.all():
        rsa = np.arange(n) if rs is None else rs
        code[rsa[outside]] = CODE["outside_layout"]
        code[rsa[~wall_ok]] = CODE["inside_wall"]
        rs, ts, xs, ys, gs = _drop_flagged(code, rsa, ts, xs, ys, gs)
    _teleports(chk, rs, gs, ts, xs, ys, cfg.max_speed)
    # short trials: one kept sample
    keep = code == 0 if rs is None else code[rs] == 0
    if not keep.all():
        rs, gs = (np.flatnonzero(keep) if rs is None else rs[keep]), gs[keep]
    cnt = np.bincount(gs, minlength=ng)
    one = np.flatnonzero(cnt == 1)
    if len(one):
        pos = np.searchsorted(gs, one)  # gs is sorted: the trial's one row
        code[pos if rs is None else rs[pos]] = CODE["short_trial"]
    return chk


def _bridges(alive: np.ndarray, gid: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(j, i): consecutive alive rows of one trial with flagged rows between them (trials in
    blocks)."""
    na = np.flatnonzero(~alive)
    if len(na) == 0:
        return na, na
    brk = np.flatnonzero(np.diff(na) != 1)
    j = na[np.r_[0, brk + 1]] - 1
    i = na[np.r_[brk, len(na) - 1]] + 1
    ok = (j >= 0) & (i < len(alive))
    j, i = j[ok], i[ok]
    ok = gid[j] == gid[i]
    return j[ok], i[ok]


def _checks_in_place(chk: FileCheck, can: Canonical, venue: Venue, cfg: ValidationConfig,
                     cache: RasterCache, alive: np.ndarray, present: np.ndarray, ng: int,
                     gid_b: np.ndarray) -> bool:
    """The per-trial checks on the file's rows where they are (each trial in one block), with no
    copy: consecutive alive rows are neighbours, or the few pairs either side of flagged rows.

    Returns False, changing nothing, when some trial's time does not increase (the general path
    then classifies those rows).
    """
    code, gid = chk.code, chk.gid_all
    t, x, y = can.cols["t"], can.cols["x"], can.cols["y"]
    same = gid[1:] == gid[:-1]
    adj = same & alive[1:] & alive[:-1]
    j, i = _bridges(alive, gid)
    if (adj & (t[1:] <= t[:-1])).any() or (t[i] <= t[j]).any():
        return False
    with np.errstate(invalid="ignore"):  # rows already flagged may hold NaN
        outside, wall_ok = _wall_lookup(chk, can, venue, cfg, cache, gid, x, y, present,
                                        (gid_b, can.lengths))
    bad = (outside | ~wall_ok) & alive
    if bad.any():  # (outside rows count as on the ground in wall_ok)
        code[outside & alive] = CODE["outside_layout"]
        code[~wall_ok & alive] = CODE["inside_wall"]
        alive = alive & ~bad
        adj = same & alive[1:] & alive[:-1]
        j, i = _bridges(alive, gid)
    # trial row ranges (for the few trials walked sample by sample)
    lens, starts = can.lengths, can.starts
    good = np.flatnonzero(gid_b >= 0)
    lo = np.zeros(ng, dtype=np.int64)
    hi = np.zeros(ng, dtype=np.int64)
    lo[gid_b[good][::-1]] = starts[good][::-1]
    hi[gid_b[good]] = starts[good] + lens[good]

    def rows_of(g: int) -> np.ndarray:
        a, b = int(lo[g]), int(hi[g])
        return a + np.flatnonzero((code[a:b] == 0) & (gid[a:b] == g))

    vmax = cfg.max_speed
    hit = _fast_steps(t, x, y, adj, vmax) + 1
    if len(j):
        with np.errstate(divide="ignore", invalid="ignore"):
            v = np.hypot(x[i] - x[j], y[i] - y[j]) / (t[i] - t[j])
        hit = np.concatenate([hit, i[v > vmax]])
    for g in np.unique(gid[hit]):  # exact rule, only on the (few) trials with a fast step
        idx = rows_of(int(g))
        last = idx[0]
        for r in idx[1:]:
            v = math.hypot(x[r] - x[last], y[r] - y[last]) / (t[r] - t[last])
            if v > vmax:
                code[r] = CODE["teleport"]
                chk.set_extra(r, v)
            else:
                last = r
    # short trials: one kept sample
    flagged = gid[np.flatnonzero(code)]
    cnt = chk.trial_rows - np.bincount(flagged[flagged >= 0], minlength=ng)
    for g in np.flatnonzero(cnt == 1):
        code[rows_of(int(g))[0]] = CODE["short_trial"]
        cnt[g] = 0
    chk.kept_counts = cnt
    return True


def _fast_steps(t: np.ndarray, x: np.ndarray, y: np.ndarray, pair: np.ndarray,
                vmax: float) -> np.ndarray:
    """Positions ``k`` where ``pair[k]`` and the step from sample ``k`` to ``k + 1`` is faster
    than ``vmax`` (``np.hypot(dx, dy) / dt > vmax``). Steps are screened on squared distances
    with a safety margin; the (few) candidates get the exact test."""
    with np.errstate(divide="ignore", invalid="ignore", over="ignore", under="ignore"):
        if 1e-100 < vmax < 1e100:
            # squared speed: where dt * dt underflows the ratio is inf (a candidate), where it
            # overflows the step is a candidate too; 0 / 0 (NaN) is a step of length 0
            d2 = np.diff(x)
            d2 *= d2
            dt2 = np.diff(y)  # dy first, then the buffer holds dt
            dt2 *= dt2
            d2 += dt2
            np.subtract(t[1:], t[:-1], out=dt2)
            dt2 *= dt2
            d2 /= dt2
            cand = np.flatnonzero(((d2 > vmax * vmax * (1.0 - 1e-6)) | (dt2 == np.inf)) & pair)
            c1 = cand + 1
            speed = np.hypot(x[c1] - x[cand], y[c1] - y[cand]) / (t[c1] - t[cand])
            return cand[speed > vmax]
        speed = np.hypot(np.diff(x), np.diff(y)) / np.diff(t)
        return np.flatnonzero(pair & (speed > vmax))


def _drop_flagged(code, rs, ts, xs, ys, gs):
    """Keep the rows (and their values) that no check has flagged yet."""
    keep = code[rs] == 0
    return rs[keep], ts[keep], xs[keep], ys[keep], gs[keep]


def _wall_lookup(chk: FileCheck, can: Canonical, venue: Venue, cfg: ValidationConfig,
                 cache: RasterCache, gs: np.ndarray, px: np.ndarray, py: np.ndarray,
                 present: np.ndarray, blocks: tuple[np.ndarray, np.ndarray] | None = None,
                 ) -> tuple[np.ndarray, np.ndarray]:
    """(outside the plan, on free ground or outside) per sample: one raster lookup.

    ``gs`` is each sample's trial, ``present`` the task codes of the trials (``blocks``: the
    trial and length of each run of rows, when the samples are the file's rows). Tasks with the
    same door states share a raster; all rasters of a venue share the grid geometry, so the cell
    index of every sample is computed once. When every free cell lies well inside the plan's
    extent, only the samples off free ground are tested against the extent.
    """
    if len(gs) == 0:
        return np.zeros(0, dtype=bool), np.ones(0, dtype=bool)
    rasters = []
    for tc in present:
        tid = str(can.uniques["task"][tc])
        chk.rasters[tid] = cache.get(venue, tid, cfg)
        rasters.append(chk.rasters[tid])
    g0 = rasters[0].grid
    b = rasters[0].bounds
    rows, cols = g0.shape
    distinct = list({id(ras): ras for ras in rasters}.values())
    fx = px - g0.origin[0]
    fx /= g0.cell_size
    fy = py - g0.origin[1]
    fy /= g0.cell_size
    closed = cache.border_closed(distinct)
    with np.errstate(invalid="ignore"):  # values off the grid are masked or clamped below
        flat = fy.astype(np.int32)  # truncation = floor where inside
        if closed:  # off the grid -> a border cell, never free: as good as the mask
            np.clip(flat, 0, rows - 1, out=flat)
            ix = fx.astype(np.int32)
            np.clip(ix, 0, cols - 1, out=ix)
        else:
            inside = (fx >= 0) & (fx < cols) & (fy >= 0) & (fy < rows)
            ix = fx.astype(np.int32)
    flat *= cols
    flat += ix
    if not closed:
        flat[~inside] = 0
    if len(distinct) == 1:
        free = g0.free.ravel()[flat]
    else:
        stack = cache.stack(distinct)
        which = np.zeros(int(present.max()) + 1, dtype=np.int32)
        for tc, ras in zip(present, rasters, strict=True):
            which[tc] = next(i for i, d in enumerate(distinct) if d is ras)
        per_trial = which[np.minimum(chk.trial_task, len(which) - 1)] * (rows * cols)
        if blocks is not None:
            flat += np.repeat(per_trial[blocks[0]], blocks[1])
        else:
            flat += per_trial[gs]
        free = stack[flat]
    if not closed:
        free &= inside
    if cache.free_within(distinct, b):
        outside = np.zeros(len(px), dtype=bool)
        off = np.flatnonzero(~free)
        outside[off] = (px[off] < b[0]) | (px[off] > b[2]) | (py[off] < b[1]) | (py[off] > b[3])
    else:
        outside = (px < b[0]) | (px > b[2]) | (py < b[1]) | (py > b[3])
    free |= outside
    return outside, free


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
            chk.set_extra(r, prev[i])


def _teleports(chk: FileCheck, rs: np.ndarray | None, gs: np.ndarray, t: np.ndarray,
               x: np.ndarray, y: np.ndarray, vmax: float) -> None:
    """Flag samples whose speed from the previous *kept* sample of the trial exceeds ``vmax``.

    ``t, x, y, gs`` are the samples in trial order (rows ``rs``; None: the file's rows). Steps
    are screened on squared distances with a safety margin; the (few) candidates get the exact
    speed test, and only trials with a too-fast step are walked.
    """
    if len(gs) < 2:
        return
    hit = _fast_steps(t, x, y, gs[1:] == gs[:-1], vmax) + 1  # dt across trials is not used
    if len(hit) == 0:
        return
    for g in np.unique(gs[hit]):  # exact rule, only on the (few) trials with a fast step
        lo, hi = np.searchsorted(gs, g), np.searchsorted(gs, g, side="right")
        last = lo
        for i in range(lo + 1, hi):
            v = math.hypot(x[i] - x[last], y[i] - y[last]) / (t[i] - t[last])
            if v > vmax:
                r = i if rs is None else int(rs[i])
                chk.code[r] = CODE["teleport"]
                chk.set_extra(r, v)
            else:
                last = i


def _finite(val: object) -> bool:
    """Whether a raw cell holds a finite number (text that parses as one counts)."""
    try:
        return math.isfinite(float(val))  # type: ignore[arg-type]
    except (TypeError, ValueError):
        return False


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
    if reason == "missing_column":
        col = chk.fields[c]
        return col, (f"missing required column '{col}'; the file's columns are "
                     f"{list(raw.columns)} (map it in the mapping file's columns / position)")
    if reason in ("bad_value", "non_finite"):
        ours = str(chk.bad_field[row])
        col = chk.colname.get(ours) or ours
        val = raw[col].iloc[row] if col in raw.columns else None
        if reason == "non_finite":
            if ours in ("x", "y") and _finite(val):
                # a transform's rotation mixes the position columns: name the one that is not
                # a finite number (the check ran on the transformed x / y)
                for other in ("x", "y"):
                    oc = chk.colname.get(other) or other
                    if oc in raw.columns and not _finite(raw[oc].iloc[row]):
                        col, val = oc, raw[oc].iloc[row]
                        break
            return col, f"expected a finite number, got {_fmt(val)}"
        if val is None or (isinstance(val, float) and math.isnan(val)):
            return col, f"expected {_EXPECT[ours]}, found an empty cell"
        expect = _EXPECT[ours]
        if ours == "t" and chk.time_unit == "iso":
            expect = "an ISO-8601 date-time"
        return col, f"expected {expect}, got {_fmt(val)}"
    if reason == "unknown_task":
        return chk.fields[c], (f"task {can.text('task', row)!r} is not a task of layout "
                              f"'{venue.name}'; expected one of {[t.id for t in venue.tasks]}")
    if reason == "no_task_goal":
        b = can.block_of(row)
        return chk.fields[c], (
            f"trial (subject {can.text('subject', row)!r}, trial {can.trial(row)}) ends "
            f"{can.task_miss_m[b]:.2f} m from the nearest task goal (task "
            f"{can.uniques['task'][can.task_nearest[b]]}); ids.task_by_goal assigns a task only "
            f"within {can.task_within_m:g} m")
    t, x, y = can.cols["t"][row], can.cols["x"][row], can.cols["y"][row]
    key = (can.text("subject", row), can.text("task", row), can.trial(row))
    who = f"trial (subject {key[0]!r}, task {key[1]!r}, trial {key[2]})"
    if reason == "trial_repeated":
        return chk.fields[c], f"{who} was already read from an earlier file; expected each trial " \
                             "in one file"
    if reason == "duplicate":
        return chk.fields[c], (f"duplicate sample of {who}: same time {t:.6g} s and "
                              "position as an earlier row; expected each sample once")
    if reason == "time_not_increasing":
        return chk.fields[c], (f"time {t:.6g} s is not after the previous sample's "
                              f"{chk.extra[row]:.6g} s in {who}; expected increasing time")
    xy = f"({x:.3f}, {y:.3f}) m"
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
