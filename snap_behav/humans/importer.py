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

from snap_behav.catalog import Venue
from snap_behav.errors import UsageError, ValidationError
from snap_behav.humans.clean import CleaningConfig, apply_cleaning
from snap_behav.humans.frame import to_canonical
from snap_behav.humans.mapping import ColumnMapping, load_mapping
from snap_behav.humans.readers import expand_files, read_log
from snap_behav.humans.validate import REASONS, RasterCache, ValidationConfig, check_file, describe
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


def goal_facts(samples: pd.DataFrame, venue: Venue) -> pd.DataFrame:
    """Per trial: n_samples, duration_s, reached_goal, arrival_s, timed_out (task time limit).

    A trial reaches the goal when a sample comes within the task's goal radius (DESIGN.md); it
    timed out when it arrived after the time limit, or never arrived and lasted at least as long.
    """
    if len(samples) == 0:
        return pd.DataFrame(columns=[*KEY, "synthetic", "n_samples", "duration_s",
                                     "reached_goal", "arrival_s", "timed_out"])
    goals = {t.id: (t.goal[0], t.goal[1], t.goal_radius, t.time_limit) for t in venue.tasks}
    g = np.array([goals[str(k)] for k in samples["task"].to_numpy()]) if len(goals) else None
    d = np.hypot(samples["x"].to_numpy() - g[:, 0], samples["y"].to_numpy() - g[:, 1])
    at = np.where(d <= g[:, 2], samples["t"].to_numpy(), np.inf)
    df = samples[list(KEY)].copy()
    df["synthetic"] = samples["synthetic"].to_numpy()
    df["_t"] = samples["t"].to_numpy()
    df["_at"] = at
    df["_lim"] = g[:, 3]
    agg = df.groupby(list(KEY), sort=True, observed=True).agg(
        synthetic=("synthetic", "any"), n_samples=("_t", "size"), t0=("_t", "min"),
        t1=("_t", "max"), arrival=("_at", "min"), limit=("_lim", "first")).reset_index()
    agg["duration_s"] = agg["t1"] - agg["t0"]
    agg["reached_goal"] = np.isfinite(agg["arrival"])
    agg["arrival_s"] = np.where(agg["reached_goal"], agg["arrival"] - agg["t0"], np.nan)
    agg["timed_out"] = np.where(agg["reached_goal"], agg["arrival_s"] > agg["limit"],
                                agg["duration_s"] >= agg["limit"])
    agg["n_samples"] = agg["n_samples"].astype(np.int64)
    return agg.drop(columns=["t0", "t1", "arrival", "limit"])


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
    cache = RasterCache()
    seen: dict[tuple, str] = {}
    kept_parts: list[pd.DataFrame] = []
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
        kept = can.frame[chk.kept]
        if len(bad):
            quarantine_parts.append(_quarantine_rows(chk, bad, can, raw, venue, cfg, path))
        # empty trials: all rows failed (counted once, among rows with usable ids)
        ids_ok = np.zeros(len(raw), dtype=bool) if can.missing else ~(
            can.bad["subject"] | can.bad["task"] | can.bad["trial"])
        if ids_ok.any():
            f = can.frame[ids_ok]
            alive = chk.kept[ids_ok]
            per = pd.DataFrame({"subject": f["subject"].to_numpy(), "task": f["task"].to_numpy(),
                                "trial": f["trial"].to_numpy(), "alive": alive})
            ag = per.groupby(["subject", "task", "trial"], sort=True)["alive"].any()
            for key, ok in ag.items():
                if not ok:
                    empty_trials.append({"file": str(path), "subject": str(key[0]),
                                         "task": str(key[1]), "trial": int(key[2])})
        keys = kept[["subject", "task", "trial"]].drop_duplicates()
        for k in zip(keys["subject"], keys["task"], keys["trial"], strict=True):
            seen[k] = str(path)
        counts = chk.counts()
        file_reports.append({
            "file": str(path), "rows_read": int(len(raw)), "rows_kept": int(len(kept)),
            "rows_quarantined": int(len(bad)), "reasons": counts,
            "trials_kept": int(len(keys)),
        })
        assert len(raw) == len(kept) + len(bad)  # the row-accounting invariant
        kept_parts.append(kept)
    samples = _finish_samples(kept_parts, venue, m)
    if cleaning.active:
        samples = apply_cleaning(samples, venue, cleaning)
    samples = check_table(samples, "trajectories", source="<import>")
    trials = goal_facts(samples, venue)
    quarantine = pd.concat(quarantine_parts, ignore_index=True) if quarantine_parts else \
        pd.DataFrame(columns=["file", "row", "reason", "column", "detail"])
    report = _report(file_reports, trials, empty_trials, venue, m, cfg, cleaning, on_error)
    return ImportResult(samples, trials, report, quarantine)


def _finish_samples(parts: list[pd.DataFrame], venue: Venue, m: ColumnMapping) -> pd.DataFrame:
    if parts:
        df = pd.concat(parts, ignore_index=True)
    else:
        df = pd.DataFrame({c: pd.Series(dtype=object) for c in ("study", "subject", "task")}
                          | {"trial": pd.Series(dtype=np.int64), "t": pd.Series(dtype=float),
                             "x": pd.Series(dtype=float), "y": pd.Series(dtype=float)})
    df["layout"] = venue.name
    df["source"] = "human"
    df["synthetic"] = False
    if m.time_zero == "trial" and len(df):
        t0 = df.groupby(["study", "subject", "task", "trial"], sort=False)["t"].transform("min")
        df["t"] = df["t"] - t0
    return df[[c for c in SAMPLE_COLS if c in df.columns]]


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
