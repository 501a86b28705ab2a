"""Import human logs: read, convert, validate, (optionally) clean, and build the output tables.

:func:`import_logs` returns an :class:`ImportResult` (samples, trials, report, quarantined rows);
:func:`write_import` writes ``OUT.parquet`` + ``OUT.trials.parquet`` (through
:func:`snap_behav.io.tables.write_trajectories`), ``OUT.report.json``, ``OUT.report.txt`` and, if
any row was quarantined, ``OUT.quarantine.csv`` (the raw rows with file, row, reason, column,
detail).

``on_error="raise"`` stops at the first failing row of the first file that has one, with a
:class:`~snap_behav.errors.ValidationError` naming the file, the row (data rows count from 1, the
header excluded), the column and the expectation; nothing is written.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.compute as pc

from snap_behav.catalog import Venue
from snap_behav.errors import InputError, ValidationError
from snap_behav.humans.clean import CleaningConfig, apply_cleaning
from snap_behav.humans.frame import assign_tasks_by_goal, to_canonical
from snap_behav.humans.mapping import ColumnMapping, load_mapping
from snap_behav.humans.readers import expand_files, read_log
from snap_behav.humans.validate import RASTERS, REASONS, ValidationConfig, check_file, describe
from snap_behav.io.checks import ON_ERROR_DEFAULT, check_on_error
from snap_behav.io.safe import write_text_atomic
from snap_behav.io.tables import KEY, check_table, trials_path, write_trajectories

__all__ = ["ON_ERROR_DEFAULT", "ImportResult", "check_on_error", "import_logs", "write_import"]

SAMPLE_COLS = ("study", "layout", "task", "source", "subject", "trial", "t", "x", "y",
               "synthetic", "z", "heading", "event")


@dataclass
class ImportResult:
    """What an import produced. ``report`` is JSON-ready; ``quarantine`` holds the failed rows."""

    samples: pd.DataFrame
    trials: pd.DataFrame
    report: dict[str, Any]
    quarantine: pd.DataFrame = field(default_factory=pd.DataFrame)


def import_logs(files: list[str | Path], venue: Venue, mapping: str | Path | dict |
                ColumnMapping | None = None, *, on_error: str = ON_ERROR_DEFAULT,
                config: ValidationConfig | None = None,
                cleaning: CleaningConfig | None = None) -> ImportResult:
    """Read, validate and convert human logs for ``venue`` (see the module docstring).

    Parameters
    ----------
    files
        Paths or glob patterns (CSV/TSV, Parquet, JSON Lines).
    venue
        The layout and tasks the logs were recorded on (``snap_behav.catalog.load_venue``).
    mapping
        Column mapping (file, preset name, dict); None: our own column names, metres, seconds.
    on_error
        ``raise`` (stop at the first problem) or ``quarantine`` (set bad rows aside, go on;
        :data:`ON_ERROR_DEFAULT`).
    config, cleaning
        Validation thresholds (default from the mapping's ``validation`` block) and opt-in
        cleaning steps.

    Examples
    --------
    A four-row log in our own column names; its last row lies off the plan and is set aside:

    >>> import tempfile
    >>> from pathlib import Path
    >>> from snap_behav.catalog import load_venue
    >>> from snap_behav.humans.importer import import_logs
    >>> log = ("subject,task,trial,t,x,y\\n"
    ...        "P01,T1,1,0.0,1.5,11.5\\nP01,T1,1,0.5,2.5,11.5\\n"
    ...        "P01,T1,1,1.0,3.5,11.5\\nP01,T1,1,1.5,30.5,11.5\\n")
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     path = Path(tmp) / "P01.csv"
    ...     _ = path.write_text(log)
    ...     result = import_logs([path], load_venue("fourroom"), on_error="quarantine")
    >>> len(result.samples), len(result.trials), result.report["reasons"]
    (3, 1, {'outside_layout': 1})
    >>> result.quarantine[["row", "reason", "column"]]
       row          reason column
    0    4  outside_layout    x,y
    """
    check_on_error(on_error)
    m = load_mapping(mapping)
    cfg = config or ValidationConfig.from_mapping(m)
    cleaning = cleaning or CleaningConfig()
    paths = expand_files(list(files))
    cache = RASTERS
    seen: dict[tuple, str] = {}
    parts: list[_Part] = []
    quarantine_parts: list[pd.DataFrame] = []
    file_reports = []
    empty_trials: list[dict] = []
    rule_goals = task_goals(venue, m)  # ids.task_by_goal candidates (None without the rule)
    for path in paths:
        raw = read_log(path, m.format, m.delimiter, text_columns=m.text_columns(), names=m.names,
                       comment=m.comment)
        can = to_canonical(raw, m, path)
        if rule_goals is not None:
            assign_tasks_by_goal(can, rule_goals, m.task_by_goal.within_m)
        chk = check_file(can, path, venue, m, cfg, seen, cache)
        bad = np.flatnonzero(chk.code != 0)
        if on_error == "raise" and len(bad):
            row = int(bad[0])
            col, msg = describe(chk, row, can, raw, venue, cfg)
            if chk.code[row] == 1:  # missing column: a file-level problem
                raise ValidationError(msg, source=path, field=col)
            raise ValidationError(msg, source=path, item=f"row {row + 1}", field=col)
        n_kept = int(chk.kept.sum())
        if len(bad):
            quarantine_parts.append(_quarantine_rows(chk, bad, can, raw, venue, cfg, path))
        empty_trials += _empty_trials(can, chk, path, bad)
        part = _kept_part(can, chk)
        if part is not None:
            seen.update(dict.fromkeys(zip(part.subject_u[part.subject].tolist(),
                                          part.task_u[part.task].tolist(), part.trial.tolist(),
                                          strict=True), str(path)))
            parts.append(part)
        file_reports.append({
            "file": str(path), "rows_read": int(len(raw)), "rows_kept": n_kept,
            "rows_quarantined": int(len(bad)), "reasons": chk.counts(),
            "trials_kept": 0 if part is None else int(len(part.starts)),
        })
        assert len(raw) == n_kept + len(bad)  # the row-accounting invariant
    if parts:
        samples, starts, heads, goals, keys = _assemble(parts, venue, m)
    else:
        samples, starts, heads, goals, keys = (_empty_samples(), np.zeros(0, dtype=np.int64),
                                               None, None, None)
    samples = check_table(samples, "trajectories", source="<import>", sort=False)
    n_validated = len(samples)
    if cleaning.active and len(samples):
        samples = check_table(apply_cleaning(samples, venue, cleaning), "trajectories",
                              source="<import>")
        trials = goal_facts(samples, venue)
    elif heads is not None:
        trials = heads.assign(layout=venue.name, source="human", synthetic=m.synthetic)
        trials = trials[list(KEY) + ["synthetic"]]
        facts = _facts(starts, goals, *(samples[c].to_numpy() for c in ("t", "x", "y")),
                       increasing=True)  # validation: time increases within a trial
        for k, v in facts.items():
            trials[k] = v
        # key order (layout and source are constant; codes follow the texts' order)
        trials = trials.take(np.lexsort(keys[::-1])).reset_index(drop=True)
    else:
        trials = goal_facts(samples, venue)
    quarantine = pd.concat(quarantine_parts, ignore_index=True) if quarantine_parts else \
        pd.DataFrame(columns=["file", "row", "reason", "column", "detail"])
    if rule_goals is not None:
        trials["task_by_rule"] = True
    report = _report(file_reports, trials, empty_trials, venue, m, cfg, cleaning, on_error)
    if rule_goals is not None:
        report["task_by_goal"] = {
            "within_m": m.task_by_goal.within_m, "tasks": list(rule_goals),
            "trials_assigned": int(len(trials)),
            "per_task": {str(k): int(v) for k, v in trials.groupby("task").size().items()},
            "rows_without_goal": int(report["reasons"].get("no_task_goal", 0))}
    record_written(report, n_validated, len(samples), cleaning.active)
    hint = frame_rate_hint(samples, m)
    if hint:
        report["hints"].append(hint)
    return ImportResult(samples, trials, report, quarantine)


def task_goals(venue: Venue, m: ColumnMapping) -> dict[str, tuple[float, float]] | None:
    """The candidate goals of ``ids.task_by_goal`` (task id -> goal), None without the rule.

    Raises
    ------
    InputError
        A listed task the layout lacks, or two candidate tasks with the same goal (one task per
        destination: the rule could not tell them apart), naming the mapping field.
    """
    rule = m.task_by_goal
    if rule is None:
        return None
    known = {t.id: t for t in venue.tasks}
    ids = list(rule.tasks) if rule.tasks else list(known)
    unknown = [t for t in ids if t not in known]
    if unknown:
        raise InputError(f"task {unknown[0]!r} is not a task of layout '{venue.name}'; expected "
                         f"some of {list(known)}", source=m.source, field="ids/task_by_goal/tasks")
    goals = {t: (float(known[t].goal[0]), float(known[t].goal[1])) for t in ids}
    seen: dict[tuple[float, float], str] = {}
    for t, g in goals.items():
        key = (round(g[0], 6), round(g[1], 6))
        if key in seen:
            raise InputError(f"tasks {seen[key]} and {t} share the goal ({g[0]:g}, {g[1]:g}); "
                             "the rule needs one task per destination: list one of them in "
                             "ids.task_by_goal.tasks", source=m.source,
                             field="ids/task_by_goal/tasks")
        seen[key] = t
    return goals


#: Walking speeds (m/s) a ``time: {unit: frames}`` import is expected to give; outside them the
#: import warns and names the frame rate that would give :data:`TYPICAL_SPEED`.
PLAUSIBLE_SPEED = (0.3, 3.0)
TYPICAL_SPEED = 1.3


def median_speed(samples: pd.DataFrame) -> float:
    """Median over trials of (path length / duration), m/s; NaN when no trial lasts.

    The rows of each trial must be contiguous and in time order (as :func:`import_logs` builds
    them)."""
    if not len(samples):
        return float("nan")
    gid = samples.groupby(list(KEY), sort=False, observed=True).ngroup().to_numpy()
    t, x, y = (samples[c].to_numpy(dtype=float) for c in ("t", "x", "y"))
    same = gid[1:] == gid[:-1]
    step = np.where(same, np.hypot(np.diff(x), np.diff(y)), 0.0)
    n = int(gid.max()) + 1
    length = np.bincount(gid[1:], weights=step, minlength=n)
    t0 = np.full(n, np.inf)
    t1 = np.full(n, -np.inf)
    np.minimum.at(t0, gid, t)
    np.maximum.at(t1, gid, t)
    dur = t1 - t0
    ok = dur > 0
    return float(np.median(length[ok] / dur[ok])) if ok.any() else float("nan")


def frame_rate_hint(samples: pd.DataFrame, m: ColumnMapping) -> str | None:
    """With ``time: {unit: frames, rate: N}``, a warning when the median walking speed lies
    outside :data:`PLAUSIBLE_SPEED`, naming the frame rate that would give 1.3 m/s (speed is
    proportional to the rate, so that rate is ``N * 1.3 / median``); None otherwise."""
    if m.time_unit != "frames" or not m.frame_rate:
        return None
    v = median_speed(samples)
    lo, hi = PLAUSIBLE_SPEED
    if not np.isfinite(v) or lo <= v <= hi or v <= 0:
        return None
    better = m.frame_rate * TYPICAL_SPEED / v
    return (f"{m.source}: median walking speed {v:.3g} m/s at time.rate {m.frame_rate:g} "
            f"frames/s is outside {lo:g}-{hi:g} m/s; time.rate {better:.3g} would give "
            f"{TYPICAL_SPEED:g} m/s (check time.rate and position.unit)")


#: Per quarantine reason, what to check when it takes most of a file's rows.
HINTS = {
    "time_not_increasing": "check time.unit (s / ms / frames) and that the id columns split the "
                           "trials",
    "duplicate": "check time.unit (s / ms / frames) and that the id columns split the trials",
    "teleport": "check time.unit and position.unit (a unit off by 1000 looks like teleports)",
    "outside_layout": "check position.unit, position.ground and the transform (rotation, "
                      "mirror, offset)",
    "inside_wall": "check position.unit, position.ground and the transform (rotation, mirror, "
                   "offset)",
    "bad_value": "check the column mapping and time.unit",
    "non_finite": "check the column mapping",
    "unknown_task": "check the task column or ids.task_map",
}


def record_written(report: dict[str, Any], validated: int, written: int, cleaned: bool) -> None:
    """Record the rows written after cleaning, and hints for files that lost most rows.

    ``totals.rows_written`` is the row count of the samples table; with cleaning it may differ
    from ``rows_kept`` (trimming at the goal drops samples after arrival, resampling makes new
    ones) and the difference is reported, never silent.
    """
    report["totals"]["rows_written"] = int(written)
    report["cleaning_rows"] = ({"rows_validated": int(validated), "rows_written": int(written),
                                "rows_removed": int(max(validated - written, 0)),
                                "rows_added": int(max(written - validated, 0))}
                               if cleaned else None)
    hints = []
    for f in report.get("files", []):
        read, q = f.get("rows_read", 0), f.get("rows_quarantined", 0)
        if read and q * 2 > read and f.get("reasons"):
            top = max(f["reasons"].items(), key=lambda kv: kv[1])[0]
            hints.append(f"{f['file']}: {q} of {read} rows quarantined, mostly {top}; "
                         f"{HINTS.get(top, 'check the column mapping')}")
    report["hints"] = hints


def _facts(starts: np.ndarray, goals: np.ndarray, t: np.ndarray, x: np.ndarray,
           y: np.ndarray, increasing: bool = False) -> dict[str, np.ndarray]:
    """Per-trial facts from rows sorted by trial (``starts``: first row of each trial) and
    ``goals`` (per trial: goal x, goal y, radius, time limit). ``increasing``: time does not
    decrease within a trial (then first and last rows give the extremes)."""
    n = len(t)
    counts = np.diff(np.append(starts, n))
    g3 = goals[:, :3]
    if len(g3) and (g3 == g3[0]).all():  # one goal for every trial: no per-row copies
        gx, gy, rad = (float(v) for v in g3[0])
    else:
        gx, gy, rad = (np.repeat(goals[:, i], counts) for i in range(3))
    r = goals[:, 2]
    if len(r) and np.isfinite(r).all() and 1e-100 < r.min() and r.max() < 1e100:
        # screen on squared distances (with a margin), the exact test on the candidates only
        d2 = x - gx
        d2 *= d2
        dy2 = y - gy
        dy2 *= dy2
        d2 += dy2
        del dy2
        one = np.isscalar(rad)
        lim = r * r * (1.0 + 1e-6)
        cand = np.flatnonzero(d2 <= (float(lim[0]) if one else np.repeat(lim, counts)))
        if one:
            hit = cand[np.hypot(x[cand] - gx, y[cand] - gy) <= rad]
        else:
            hit = cand[np.hypot(x[cand] - gx[cand], y[cand] - gy[cand]) <= rad[cand]]
    else:
        hit = np.flatnonzero(np.hypot(x - gx, y - gy) <= rad)
    if increasing:
        t0 = t[starts]
        t1 = t[starts + counts - 1]
        arrival = np.full(len(starts), np.inf)
        tr = np.searchsorted(starts, hit, side="right") - 1
        first = np.flatnonzero(np.r_[True, tr[1:] != tr[:-1]]) if len(tr) else tr
        arrival[tr[first]] = t[hit[first]]  # the earliest sample within the goal radius
    else:
        at = np.full(n, np.inf)
        at[hit] = t[hit]
        t0 = np.minimum.reduceat(t, starts)
        t1 = np.maximum.reduceat(t, starts)
        arrival = np.minimum.reduceat(at, starts)
    reached = np.isfinite(arrival)
    arrival_s = np.where(reached, arrival - t0, np.nan)
    duration = t1 - t0
    timed_out = np.where(reached, arrival_s > goals[:, 3], duration >= goals[:, 3])
    return {"n_samples": counts.astype(np.int64), "duration_s": duration,
            "reached_goal": reached, "arrival_s": arrival_s, "timed_out": timed_out}


def _goal_table(venue: Venue, task_ids) -> np.ndarray:
    goals = {t.id: (t.goal[0], t.goal[1], t.goal_radius, t.time_limit) for t in venue.tasks}
    return np.array([goals[str(k)] for k in task_ids], dtype=float).reshape(-1, 4)


def goal_facts(samples: pd.DataFrame, venue: Venue) -> pd.DataFrame:
    """Per trial: n_samples, duration_s, reached_goal, arrival_s, timed_out (task time limit).

    A trial reaches the goal when a sample comes within the task's goal radius (DESIGN.md); it
    timed out when it arrived after the time limit, or never arrived and lasted at least as long.
    Rows of a trial need not be contiguous; the result is in key order.
    """
    cols = [*KEY, "synthetic", "n_samples", "duration_s", "reached_goal", "arrival_s",
            "timed_out"]
    if len(samples) == 0:
        return pd.DataFrame(columns=cols)
    gid = samples.groupby(list(KEY), sort=True, observed=True).ngroup().to_numpy()
    order = np.argsort(gid, kind="stable")
    g = gid[order]
    starts = np.flatnonzero(np.r_[True, g[1:] != g[:-1]])
    first = order[starts]
    head = samples.iloc[first][list(KEY)].reset_index(drop=True)
    goals = _goal_table(venue, head["task"])
    facts = _facts(starts, goals, *(samples[c].to_numpy()[order] for c in ("t", "x", "y")))
    head["synthetic"] = np.logical_or.reduceat(samples["synthetic"].to_numpy()[order], starts)
    for k, v in facts.items():
        head[k] = v
    return head[cols]


def _str_column(codes: np.ndarray | None, texts: np.ndarray | list, n: int = 0,
                counts: np.ndarray | None = None) -> pd.Series:
    """A text column: ``texts[codes[k]]`` repeated ``counts[k]`` times for each run ``k`` (an
    Arrow run-end decode: fast); ``codes=None``: ``n`` rows of the one text, built from Arrow
    buffers directly."""
    if codes is None:
        one = str(texts[0]).encode()
        offsets = np.arange(0, (n + 1) * len(one), len(one), dtype=np.int32)
        arr = pa.StringArray.from_buffers(n, pa.py_buffer(offsets), pa.py_buffer(one * n))
        return pd.Series(pd.array(arr, dtype="str"))
    dictionary = pa.array([str(v) for v in texts], type=pa.string())
    keep = counts > 0
    ends = np.cumsum(counts[keep])
    ends = ends.astype(np.int32 if len(ends) == 0 or ends[-1] < 2**31 else np.int64)
    runs = pa.RunEndEncodedArray.from_arrays(
        pa.array(ends), dictionary.take(pa.array(np.asarray(codes, dtype=np.int32)[keep])))
    return pd.Series(pd.array(pc.run_end_decode(runs), dtype="str"))


@dataclass
class _Part:
    """The kept rows of one file, sorted by trial then time: numbers per row, ids per trial."""

    numbers: dict[str, np.ndarray]   # t, x, y (+ z, heading) of the kept rows
    texts: dict[str, pd.Series]      # event (if any), taken by the kept rows
    subject: np.ndarray              # per trial: codes into subject_u
    task: np.ndarray                 # per trial: codes into task_u
    trial: np.ndarray                # per trial: the trial number
    subject_u: np.ndarray
    task_u: np.ndarray
    study: str
    starts: np.ndarray               # first kept row of each trial

    @property
    def n(self) -> int:
        """Number of kept rows."""
        return len(self.numbers["t"])

    @property
    def heads(self) -> pd.DataFrame:
        """One row per trial: study, task, subject, trial (texts)."""
        return pd.DataFrame({"study": self.study, "task": self.task_u[self.task],
                             "subject": self.subject_u[self.subject], "trial": self.trial})


def _kept_part(can, chk) -> _Part | None:
    if chk.gid_all is None:  # a missing column or no rows
        return None
    if chk.order is None and chk.kept_counts is not None:  # trials in blocks, kept counted
        cnt = chk.kept_counts
        tg = np.flatnonzero(cnt > 0)
        if len(tg) == 0:
            return None
        sel = chk.code == 0  # a boolean compress, no gather
        starts = np.r_[0, np.cumsum(cnt[tg][:-1])].astype(np.int64)
    else:
        if chk.order is None:  # trials contiguous in the file
            sel = chk.code == 0
            g = chk.gid_all[sel]
        else:
            alive = chk.code[chk.order] == 0
            sel = chk.order[alive]
            g = chk.gid_all[sel]
        if len(g) == 0:
            return None
        change = np.empty(len(g), dtype=bool)
        change[0] = True
        np.not_equal(g[1:], g[:-1], out=change[1:])
        starts = np.flatnonzero(change)
        tg = g[starts]
    numbers = {c: can.cols[c][sel] for c in ("t", "x", "y", "z", "heading") if c in can.cols}
    texts = {}
    if "event" in can.cols:
        idx = np.flatnonzero(sel) if chk.order is None else sel
        texts["event"] = can.cols["event"].take(idx).reset_index(drop=True)
    return _Part(numbers, texts, chk.trial_subject[tg], chk.trial_task[tg], chk.trial_number[tg],
                 np.asarray(can.uniques["subject"], dtype=object),
                 np.asarray(can.uniques["task"], dtype=object), can.study, starts)


def _assemble(parts: list[_Part], venue: Venue, m: ColumnMapping,
              ) -> tuple[pd.DataFrame, np.ndarray, pd.DataFrame, np.ndarray, tuple]:
    """Concatenate the parts: each trial's rows contiguous and in time order, trials in file
    order (the writer, :func:`snap_behav.io.tables.write_trajectories`, sorts by key).

    Text columns are built once, at the end, from integer codes per trial.
    Returns the samples, the first row of each trial, the trials' head rows (row order),
    each trial's goal (x, y, radius, time limit) and its sort keys (study, task and subject
    codes in text order, trial number).
    """
    heads = pd.concat([p.heads for p in parts], ignore_index=True)
    sizes = [p.n for p in parts]
    n = int(sum(sizes))
    offsets = np.cumsum([0] + sizes)[:-1]
    starts = np.concatenate([p.starts + o for p, o in zip(parts, offsets, strict=True)])
    counts = np.diff(np.append(starts, n))

    def cat(arrays):
        return arrays[0] if len(arrays) == 1 else np.concatenate(arrays)

    data: dict[str, Any] = {}
    subjects = np.unique(np.concatenate([p.subject_u for p in parts]).astype(str))
    tasks = np.unique(np.concatenate([p.task_u for p in parts]).astype(str))
    studies = sorted({p.study for p in parts})
    sc = cat([np.searchsorted(subjects, p.subject_u.astype(str))[p.subject] for p in parts])
    tc = cat([np.searchsorted(tasks, p.task_u.astype(str))[p.task] for p in parts])
    sc, tc = sc.astype(np.int32), tc.astype(np.int32)
    yc = cat([np.full(len(p.starts), studies.index(p.study)) for p in parts])
    if len(studies) > 1:
        data["study"] = _str_column(yc, studies, counts=counts)
    else:
        data["study"] = _str_column(None, studies, n)
    data["layout"] = _str_column(None, [venue.name], n)
    data["task"] = _str_column(tc, tasks, counts=counts)
    data["source"] = _str_column(None, ["human"], n)
    data["subject"] = _str_column(sc, subjects, counts=counts)
    trial = cat([p.trial for p in parts])
    data["trial"] = np.repeat(trial, counts)
    for c in parts[0].numbers:
        data[c] = cat([p.numbers[c] for p in parts])
    for c in parts[0].texts:
        data[c] = pd.concat([p.texts[c] for p in parts], ignore_index=True)
    if m.time_zero == "trial":
        data["t"] -= np.repeat(data["t"][starts], counts)  # our own copy of the kept rows
    data["synthetic"] = np.full(n, m.synthetic, dtype=bool)  # the mapping's 'synthetic' key
    df = pd.DataFrame({c: data[c] for c in SAMPLE_COLS if c in data}, copy=False)
    used = np.unique(tc)  # the file's other task ids (unknown ones) have no goal
    goals = np.full((len(tasks), 4), np.nan)
    goals[used] = _goal_table(venue, tasks[used])
    return df, starts, heads, goals[tc], (yc, tc, sc, trial)


def _empty_samples() -> pd.DataFrame:
    return pd.DataFrame({c: pd.Series(dtype="str") for c in ("study", "layout", "task", "source",
                                                            "subject")}
                        | {"trial": pd.Series(dtype=np.int64), "t": pd.Series(dtype=float),
                           "x": pd.Series(dtype=float), "y": pd.Series(dtype=float),
                           "synthetic": pd.Series(dtype=bool)})


def _empty_trials(can, chk, path, bad: np.ndarray | None = None) -> list[dict]:
    """Trials (with usable ids) none of whose rows was kept (``bad``: the failed rows)."""
    if can.missing:
        return []
    if chk.gid_all is None:
        return []
    if bad is None:
        bad = np.flatnonzero(chk.code != 0)
    gb = chk.gid_all[bad]
    gb = gb[gb >= 0]
    if len(gb) == 0:  # a trial can only be empty if it lost a row
        return []
    lost = np.bincount(gb, minlength=len(chk.trial_rows))
    empty = np.flatnonzero((lost > 0) & (lost == chk.trial_rows))
    if len(empty) == 0:
        return []
    su, tu = can.uniques["subject"], can.uniques["task"]
    out = [{"file": str(path), "subject": str(su[chk.trial_subject[g]]),
            "task": str(tu[chk.trial_task[g]]), "trial": int(chk.trial_number[g])}
           for g in empty]
    return sorted(out, key=lambda e: (e["subject"], e["task"], e["trial"]))


def _quarantine_rows(chk, bad, can, raw, venue, cfg, path) -> pd.DataFrame:
    q = raw.iloc[bad].reset_index(drop=True).copy()
    reasons = np.array(REASONS, dtype=object)[chk.code[bad]]
    cols, details = [], []
    cache: dict[int, tuple[str, str]] = {}
    for r in bad:
        c = int(chk.code[r])
        if c == 1:  # missing column: one message for the whole file
            if c not in cache:
                cache[c] = describe(chk, int(r), can, raw, venue, cfg)
            col, msg = cache[c]
        else:
            col, msg = describe(chk, int(r), can, raw, venue, cfg)
        cols.append(col)
        details.append(msg)
    meta = pd.DataFrame({"file": str(path), "row": bad + 1, "reason": reasons, "column": cols,
                         "detail": details})
    return pd.concat([meta, q.add_prefix("raw:")], axis=1)


def _report(files, trials, empty, venue, m, cfg, cleaning, on_error) -> dict[str, Any]:
    not_reached = trials.loc[~trials["reached_goal"], ["subject", "task", "trial"]] if len(
        trials) else pd.DataFrame(columns=["subject", "task", "trial"])
    totals = {k: sum(f[k] for f in files) for k in ("rows_read", "rows_kept", "rows_quarantined")}
    reasons: dict[str, int] = {}
    for f in files:
        for k, v in f["reasons"].items():
            reasons[k] = reasons.get(k, 0) + v
    return {
        "layout": venue.name, "mapping": m.source, "on_error": on_error,
        "synthetic": bool(m.synthetic),
        "validation": {"max_speed_m_s": cfg.max_speed, "wall_tolerance_m": cfg.wall_tolerance},
        "cleaning": cleaning.record() if cleaning.active else None,
        "files": files, "totals": totals, "reasons": reasons,
        "trials": int(len(trials)),
        "trials_not_reaching_goal": [
            {"subject": str(s), "task": str(t), "trial": int(k)}
            for s, t, k in not_reached.itertuples(index=False)],
        "empty_trials": empty,
    }


def summary_text(report: dict[str, Any]) -> str:
    """A readable summary of an import report."""
    lines = [f"Import onto layout '{report['layout']}' (mapping {report['mapping']}, "
             f"on-error {report['on_error']})"]
    for f in report["files"]:
        why = ", ".join(f"{k} {v}" for k, v in f["reasons"].items()) or "none"
        other = f" + not seek (forage) {f['rows_not_seek']}" if "rows_not_seek" in f else ""
        lines.append(f"  {f['file']}: read {f['rows_read']} = kept {f['rows_kept']} + "
                     f"quarantined {f['rows_quarantined']} ({why}){other}; trials "
                     f"{f['trials_kept']}")
    tt = report["totals"]
    other = f" + not seek (forage) {tt['rows_not_seek']}" if "rows_not_seek" in tt else ""
    lines.append(f"Total: read {tt['rows_read']} = kept {tt['rows_kept']} + quarantined "
                 f"{tt['rows_quarantined']}{other}")
    lines.append(f"Trials kept: {report['trials']}; not reaching the goal (kept, flagged): "
                 f"{len(report['trials_not_reaching_goal'])}; empty (no valid sample): "
                 f"{len(report['empty_trials'])}")
    v = report["validation"]
    lines.append(f"Checks: max speed {v['max_speed_m_s']} m/s, wall tolerance "
                 f"{v['wall_tolerance_m']} m; cleaning: {report['cleaning'] or 'none'}")
    cr = report.get("cleaning_rows")
    if cr:
        lines.append(f"Written after cleaning: {cr['rows_written']} rows from "
                     f"{cr['rows_validated']} kept ({cr['rows_removed']} removed, "
                     f"{cr['rows_added']} added by the cleaning steps)")
    tb = report.get("task_by_goal")
    if tb:
        per = ", ".join(f"{k} {v}" for k, v in tb["per_task"].items()) or "none"
        lines.append(f"Tasks assigned by rule (ids.task_by_goal: the task whose goal is nearest "
                     f"to a trial's last sample, within {tb['within_m']:g} m): "
                     f"{tb['trials_assigned']} trials ({per}), flagged task_by_rule; "
                     f"{tb['rows_without_goal']} rows set aside (no_task_goal). Their "
                     "reached-goal rate is high by construction.")
    for h in report.get("hints", []):
        lines.append(f"Hint: {h}")
    return "\n".join(lines) + "\n"


def side_paths(out: str | Path) -> dict[str, Path]:
    """The files an import writes beside ``OUT.parquet``."""
    out = Path(out)
    stem = out.name[: -len(".parquet")] if out.name.endswith(".parquet") else out.name
    return {"samples": out, "trials": trials_path(out),
            "report_json": out.with_name(f"{stem}.report.json"),
            "report_txt": out.with_name(f"{stem}.report.txt"),
            "quarantine": out.with_name(f"{stem}.quarantine.csv")}


def out_is_dataset(out: str | Path) -> bool:
    """An ``--out`` without ``.parquet`` names a dataset folder."""
    return not Path(out).name.endswith(".parquet")


def require_kept_rows(result: ImportResult) -> None:
    """Refuse an import that kept no row (e.g. a required column missing from every file).

    Raises
    ------
    InputError
        Naming the rows read and quarantined, the reasons, and the first quarantined row's file,
        row, column and expectation.
    """
    if len(result.samples):
        return
    totals = result.report.get("totals", {})
    reasons = ", ".join(f"{k} {v}" for k, v in sorted(result.report.get("reasons", {}).items())
                        if v and k != "ok")
    msg = (f"no row was kept: {totals.get('rows_quarantined', 0)} of "
           f"{totals.get('rows_read', 0)} rows quarantined" + (f" ({reasons})" if reasons else ""))
    top = max(((k, v) for k, v in result.report.get("reasons", {}).items() if k != "ok"),
              key=lambda kv: kv[1], default=None)
    hint = f"; hint: {HINTS[top[0]]}" if top and top[0] in HINTS else ""
    q = result.quarantine
    if len(q):
        first = q.iloc[0]
        raise InputError(f"{msg}; first: {first.get('detail', first.get('reason'))}{hint}",
                         source=first.get("file"), item=f"row {first.get('row')}",
                         field=first.get("column"))
    raise InputError(msg + "; the files hold no sample rows")


#: Largest share of the rows read that an import may quarantine; above it the import is refused
#: and nothing is written (``--max-quarantined-share``; 1 turns the check off). A wrong unit or
#: transform sign quarantines nearly every row (the stranger check s8: 97 %).
MAX_QUARANTINED_SHARE = 0.5


def require_quarantine_share(result: ImportResult,
                             max_share: float = MAX_QUARANTINED_SHARE) -> None:
    """Refuse an import that quarantined more than ``max_share`` of the rows it read.

    Raises
    ------
    InputError
        Naming the mapping, the share quarantined and the limit, the commonest reason with its
        hint, the first quarantined row (file, row, column, expectation) and the option that
        overrides the limit.
    """
    totals = result.report.get("totals", {})
    read, q = int(totals.get("rows_read", 0)), int(totals.get("rows_quarantined", 0))
    if not read or q <= max_share * read:
        return
    share = q / read
    reasons = {k: v for k, v in result.report.get("reasons", {}).items() if k != "ok" and v}
    top = max(reasons.items(), key=lambda kv: kv[1])[0] if reasons else None
    why = f", mostly {top} ({reasons[top]})" if top else ""
    hint = f"; hint: {HINTS[top]}" if top in HINTS else ""
    first = ""
    if len(result.quarantine):
        r = result.quarantine.iloc[0]
        first = (f"; first: {r.get('file')}: row {r.get('row')}: field '{r.get('column')}': "
                 f"{r.get('detail')}")
    allow = math.ceil(share * 100) / 100
    raise InputError(
        f"{q} of {read} rows ({100 * share:.1f}%) were quarantined{why}; expected at most "
        f"{100 * max_share:g}% of the rows read, so nothing was written{first}{hint}; to "
        f"import the {read - q} rows kept anyway, pass --max-quarantined-share {allow:g}",
        source=result.report.get("mapping"))


def write_import(result: ImportResult, out: str | Path,
                 extra_metadata: dict[str, Any] | None = None) -> dict[str, Path]:
    """Write the tables, the report (JSON + text) and the quarantine file (if any rows).

    An import that kept no row is refused (:func:`require_kept_rows`) and nothing is written.
    """
    require_kept_rows(result)
    p = side_paths(out)
    meta = {"kind": "human-import", "report": {k: result.report[k] for k in (
        "layout", "mapping", "on_error", "validation", "cleaning", "totals")}}
    meta.update(extra_metadata or {})
    if out_is_dataset(out):  # a folder name: hive-partitioned study/layout/source (issue 16)
        from snap_behav.io.dataset import write_dataset

        write_dataset(result.samples, p["samples"], result.trials, meta)
    else:
        write_trajectories(result.samples, p["samples"], result.trials, meta)
    write_text_atomic(p["report_json"], json.dumps(result.report, indent=2, sort_keys=True,
                                                   default=str) + "\n")
    write_text_atomic(p["report_txt"], summary_text(result.report))
    if len(result.quarantine):
        write_text_atomic(p["quarantine"], result.quarantine.to_csv(index=False))
    elif p["quarantine"].exists():
        p["quarantine"].unlink()
    return p
