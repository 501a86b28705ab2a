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
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pyarrow as pa

from snap_behav.catalog import Venue
from snap_behav.errors import UsageError, ValidationError
from snap_behav.humans.clean import CleaningConfig, apply_cleaning
from snap_behav.humans.frame import to_canonical
from snap_behav.humans.mapping import ColumnMapping, load_mapping
from snap_behav.humans.readers import expand_files, read_log
from snap_behav.humans.validate import RASTERS, REASONS, ValidationConfig, check_file, describe
from snap_behav.io.safe import write_text_atomic
from snap_behav.io.tables import KEY, check_table, trials_path, write_trajectories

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
                ColumnMapping | None = None, *, on_error: str = "quarantine",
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
        ``raise`` (stop at the first problem) or ``quarantine`` (set bad rows aside, go on).
    config, cleaning
        Validation thresholds (default from the mapping's ``validation`` block) and opt-in
        cleaning steps.
    """
    if on_error not in ("raise", "quarantine"):
        raise UsageError(f"--on-error must be 'raise' or 'quarantine', got {on_error!r}")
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
    for path in paths:
        raw = read_log(path, m.format, m.delimiter)
        can = to_canonical(raw, m, path)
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
        empty_trials += _empty_trials(can, chk, path)
        part = _kept_part(can, chk)
        if part is not None:
            st = part.starts
            for k in zip(part.subject_u[part.subject[st]], part.task_u[part.task[st]],
                         part.numbers["trial"][st].tolist(), strict=True):
                seen[k] = str(path)
            parts.append(part)
        file_reports.append({
            "file": str(path), "rows_read": int(len(raw)), "rows_kept": n_kept,
            "rows_quarantined": int(len(bad)), "reasons": chk.counts(),
            "trials_kept": 0 if part is None else int(len(part.starts)),
        })
        assert len(raw) == n_kept + len(bad)  # the row-accounting invariant
    if parts:
        samples, starts, heads = _assemble(parts, venue, m)
    else:
        samples, starts, heads = _empty_samples(), np.zeros(0, dtype=np.int64), None
    samples = check_table(samples, "trajectories", source="<import>", sort=False)
    if cleaning.active and len(samples):
        samples = check_table(apply_cleaning(samples, venue, cleaning), "trajectories",
                              source="<import>")
        trials = goal_facts(samples, venue)
    elif heads is not None:
        trials = heads.assign(layout=venue.name, source="human", synthetic=False)
        trials = trials[list(KEY) + ["synthetic"]]
        facts = _facts(starts, _goal_table(venue, trials["task"]),
                       *(samples[c].to_numpy() for c in ("t", "x", "y")))
        for k, v in facts.items():
            trials[k] = v
        trials = trials.sort_values(list(KEY), kind="mergesort").reset_index(drop=True)
    else:
        trials = goal_facts(samples, venue)
    quarantine = pd.concat(quarantine_parts, ignore_index=True) if quarantine_parts else \
        pd.DataFrame(columns=["file", "row", "reason", "column", "detail"])
    report = _report(file_reports, trials, empty_trials, venue, m, cfg, cleaning, on_error)
    return ImportResult(samples, trials, report, quarantine)


def _facts(starts: np.ndarray, goals: np.ndarray, t: np.ndarray, x: np.ndarray,
           y: np.ndarray) -> dict[str, np.ndarray]:
    """Per-trial facts from rows sorted by trial (``starts``: first row of each trial) and
    ``goals`` (per trial: goal x, goal y, radius, time limit)."""
    n = len(t)
    counts = np.diff(np.append(starts, n))
    gx, gy, rad, _ = (np.repeat(goals[:, i], counts) for i in range(4))
    at = np.where(np.hypot(x - gx, y - gy) <= rad, t, np.inf)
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


def _str_column(codes: np.ndarray | None, texts: np.ndarray | list, n: int = 0) -> pd.Series:
    """A text column from integer codes into ``texts`` (an Arrow dictionary cast: fast);
    ``codes=None``: ``n`` rows of the one text, built from Arrow buffers directly."""
    if codes is None:
        one = str(texts[0]).encode()
        offsets = (np.arange(n + 1, dtype=np.int64) * len(one)).astype(np.int32)
        arr = pa.StringArray.from_buffers(n, pa.py_buffer(offsets), pa.py_buffer(one * n))
        return pd.Series(pd.array(arr, dtype="str"))
    dictionary = pa.array([str(v) for v in texts], type=pa.string())
    arr = pa.DictionaryArray.from_arrays(pa.array(np.asarray(codes, dtype=np.int32)),
                                         dictionary).cast(pa.string())
    return pd.Series(pd.array(arr, dtype="str"))


@dataclass
class _Part:
    """The kept rows of one file, sorted by trial then time, as codes and numbers."""

    numbers: dict[str, np.ndarray]   # t, x, y, trial (+ z, heading) of the kept rows
    texts: dict[str, pd.Series]      # event (if any), taken by the kept rows
    subject: np.ndarray              # codes into subject_u
    task: np.ndarray                 # codes into task_u
    subject_u: np.ndarray
    task_u: np.ndarray
    study: str
    group: np.ndarray                # trial (0..k-1) of each kept row
    starts: np.ndarray               # first kept row of each trial

    @property
    def heads(self) -> pd.DataFrame:
        """One row per trial: study, task, subject, trial (texts)."""
        st = self.starts
        return pd.DataFrame({"study": self.study, "task": self.task_u[self.task[st]],
                             "subject": self.subject_u[self.subject[st]],
                             "trial": self.numbers["trial"][st]})


def _kept_part(can, chk) -> _Part | None:
    n = len(chk.code)
    in_file_order = len(chk.order) == n and (n == 0 or (chk.order[0] == 0 and (
        chk.order[-1] == n - 1)) and bool((np.diff(chk.order) == 1).all()))
    if in_file_order:  # trials contiguous in the file: a boolean compress, no gather
        sel = chk.code == 0
        g = chk.group[sel]
    else:
        alive = chk.code[chk.order] == 0
        sel = chk.order[alive]
        g = chk.group[alive]
    if len(g) == 0:
        return None
    change = np.empty(len(g), dtype=bool)
    change[0] = True
    np.not_equal(g[1:], g[:-1], out=change[1:])
    group = np.cumsum(change) - 1
    f = can.frame
    numbers = {c: f[c].to_numpy()[sel] for c in ("t", "x", "y", "trial", "z", "heading")
               if c in f.columns}
    idx = np.flatnonzero(sel) if in_file_order else sel
    texts = {c: f[c].take(idx).reset_index(drop=True) for c in ("event",) if c in f.columns}
    return _Part(numbers, texts, can.codes["subject"][sel], can.codes["task"][sel],
                 np.asarray(can.uniques["subject"], dtype=object),
                 np.asarray(can.uniques["task"], dtype=object), str(f["study"].iloc[0]),
                 group.astype(np.int64), np.flatnonzero(change))


def _group_permutation(row_rank: np.ndarray) -> np.ndarray:
    """The stable sort of ``row_rank`` when each rank's rows are contiguous: O(n), no argsort.

    Lays the contiguous blocks out in rank order (``argsort`` of the few block ranks only).
    """
    n = len(row_rank)
    starts = np.flatnonzero(np.r_[True, row_rank[1:] != row_rank[:-1]])
    lengths = np.diff(np.append(starts, n))
    ranks = row_rank[starts]
    if len(np.unique(ranks)) != len(ranks):  # a rank split in two blocks: sort the rows
        return np.argsort(row_rank, kind="stable")
    blk = np.argsort(ranks, kind="stable")
    new_starts = np.cumsum(np.r_[0, lengths[blk][:-1]])
    return np.repeat(starts[blk] - new_starts, lengths[blk]) + np.arange(n)


def _assemble(parts: list[_Part], venue: Venue, m: ColumnMapping, canonical: bool = False,
              ) -> tuple[pd.DataFrame, np.ndarray, pd.DataFrame]:
    """Concatenate the parts: each trial's rows contiguous and in time order.

    Trials come in file order, or with ``canonical`` in the table's key order (trials never
    span files, so ordering the few trials orders the rows, without a sort of the rows); the
    writer (:func:`snap_behav.io.tables.write_trajectories`) sorts by key in any case.
    Text columns are built once, at the end, from integer codes.
    Returns the samples, the first row of each trial and the trials' head rows (row order).
    """
    heads = pd.concat([p.heads for p in parts], ignore_index=True)
    offsets = np.cumsum([0] + [len(p.starts) for p in parts])[:-1]
    order_t = heads.sort_values(["study", "task", "subject", "trial"], kind="mergesort").index
    rank = np.empty(len(heads), dtype=np.int64)
    rank[order_t.to_numpy()] = np.arange(len(heads))
    row_rank = np.concatenate([rank[o + p.group] for o, p in zip(offsets, parts, strict=True)])
    monotonic = not canonical or bool((row_rank[1:] >= row_rank[:-1]).all())
    order = None if monotonic else _group_permutation(row_rank)

    def arrange(arr):
        return arr if order is None else arr[order]

    n = len(row_rank)
    data: dict[str, Any] = {}
    subjects = np.unique(np.concatenate([p.subject_u for p in parts]).astype(str))
    tasks = np.unique(np.concatenate([p.task_u for p in parts]).astype(str))
    studies = sorted({p.study for p in parts})
    sc = np.concatenate([np.searchsorted(subjects, p.subject_u.astype(str))[p.subject]
                         for p in parts])
    tc = np.concatenate([np.searchsorted(tasks, p.task_u.astype(str))[p.task] for p in parts])
    yc = np.concatenate([np.full(len(p.group), studies.index(p.study)) for p in parts])
    data["study"] = _str_column(arrange(yc) if len(studies) > 1 else None, studies, n)
    data["layout"] = _str_column(None, [venue.name], n)
    data["task"] = _str_column(arrange(tc), tasks)
    data["source"] = _str_column(None, ["human"], n)
    data["subject"] = _str_column(arrange(sc), subjects)
    for c in parts[0].numbers:
        data[c] = arrange(np.concatenate([p.numbers[c] for p in parts]))
    for c in parts[0].texts:
        col = pd.concat([p.texts[c] for p in parts], ignore_index=True)
        data[c] = col if order is None else col.take(order).reset_index(drop=True)
    g = arrange(row_rank)
    starts = np.flatnonzero(np.r_[True, g[1:] != g[:-1]])
    if m.time_zero == "trial":
        data["t"] = data["t"] - np.repeat(data["t"][starts], np.diff(np.append(starts, n)))
    data["synthetic"] = np.zeros(n, dtype=bool)
    df = pd.DataFrame({c: data[c] for c in SAMPLE_COLS if c in data}, copy=False)
    if order is None:  # trials in row order
        return df, starts, heads
    return df, starts, heads.iloc[order_t].reset_index(drop=True)


def _empty_samples() -> pd.DataFrame:
    return pd.DataFrame({c: pd.Series(dtype="str") for c in ("study", "layout", "task", "source",
                                                            "subject")}
                        | {"trial": pd.Series(dtype=np.int64), "t": pd.Series(dtype=float),
                           "x": pd.Series(dtype=float), "y": pd.Series(dtype=float),
                           "synthetic": pd.Series(dtype=bool)})


def _empty_trials(can, chk, path) -> list[dict]:
    """Trials (with usable ids) none of whose rows was kept."""
    if can.missing:
        return []
    if chk.gid_all is None:
        return []
    lost = np.unique(chk.gid_all[(chk.code != 0) & (chk.gid_all >= 0)])
    if len(lost) == 0:  # a trial can only be empty if it lost a row
        return []
    rows = np.flatnonzero(np.isin(chk.gid_all, lost))
    trial = can.frame["trial"].to_numpy()
    gid = chk.gid_all[rows]
    kept = np.bincount(gid, weights=chk.kept[rows], minlength=int(gid.max()) + 1)
    empty = lost[kept[lost] == 0]
    if len(empty) == 0:
        return []
    first = np.full(len(kept), -1, dtype=np.int64)
    first[gid[::-1]] = rows[::-1]
    out = [{"file": str(path), "subject": str(can.uniques["subject"][can.codes["subject"][r]]),
            "task": str(can.uniques["task"][can.codes["task"][r]]), "trial": int(trial[r])}
           for r in first[empty]]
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
    return "\n".join(lines) + "\n"


def side_paths(out: str | Path) -> dict[str, Path]:
    """The files an import writes beside ``OUT.parquet``."""
    out = Path(out)
    stem = out.name[: -len(".parquet")] if out.name.endswith(".parquet") else out.name
    return {"samples": out, "trials": trials_path(out),
            "report_json": out.with_name(f"{stem}.report.json"),
            "report_txt": out.with_name(f"{stem}.report.txt"),
            "quarantine": out.with_name(f"{stem}.quarantine.csv")}


def write_import(result: ImportResult, out: str | Path,
                 extra_metadata: dict[str, Any] | None = None) -> dict[str, Path]:
    """Write the tables, the report (JSON + text) and the quarantine file (if any rows)."""
    p = side_paths(out)
    meta = {"kind": "human-import", "report": {k: result.report[k] for k in (
        "layout", "mapping", "on_error", "validation", "cleaning", "totals")}}
    meta.update(extra_metadata or {})
    write_trajectories(result.samples, p["samples"], result.trials, meta)
    write_text_atomic(p["report_json"], json.dumps(result.report, indent=2, sort_keys=True,
                                                   default=str) + "\n")
    write_text_atomic(p["report_txt"], summary_text(result.report))
    if len(result.quarantine):
        write_text_atomic(p["quarantine"], result.quarantine.to_csv(index=False))
    elif p["quarantine"].exists():
        p["quarantine"].unlink()
    return p
