"""Every validation check: its exact message in raise mode, its reason and count in quarantine."""

from __future__ import annotations

import re

import numpy as np
import pandas as pd
import pytest

from snap_behav.errors import InputError, ValidationError
from snap_behav.humans.importer import import_logs


def _write(df: pd.DataFrame, tmp_path, name="log.csv"):
    path = tmp_path / name
    df.to_csv(path, index=False)
    return path


def _raise(df, tmp_path, venue, **kw):
    path = _write(df, tmp_path)
    with pytest.raises(ValidationError) as info:
        import_logs([path], venue, on_error="raise", **kw)
    return str(info.value), path


def _quarantine(df, tmp_path, venue, **kw):
    return import_logs([_write(df, tmp_path)], venue, **kw)


def test_clean_log_keeps_every_row(clean_log, deepmind, tmp_path):
    res = _quarantine(clean_log, tmp_path, deepmind)
    f = res.report["files"][0]
    assert f["rows_read"] == f["rows_kept"] == len(clean_log)
    assert f["rows_quarantined"] == 0 and len(res.quarantine) == 0
    assert res.trials["reached_goal"].all() and len(res.trials) == 4


def test_missing_required_column(clean_log, deepmind, tmp_path):
    msg, path = _raise(clean_log.drop(columns=["y"]), tmp_path, deepmind)
    assert msg.startswith(f"{path}: field 'y': missing required column 'y'")
    assert "'subject', 'task', 'trial', 't', 'x'" in msg
    res = _quarantine(clean_log.drop(columns=["y"]), tmp_path, deepmind)
    assert res.report["files"][0]["reasons"] == {"missing_column": len(clean_log)}


def test_bad_value_names_row_and_column(clean_log, deepmind, tmp_path):
    df = clean_log.astype({"x": object})
    df.loc[7, "x"] = "abc"
    msg, path = _raise(df, tmp_path, deepmind)
    assert msg == f"{path}: row 8: field 'x': expected a number (position), got 'abc'"


def test_non_integer_trial_and_empty_subject(clean_log, deepmind, tmp_path):
    df = clean_log.astype({"trial": float, "subject": object})
    df.loc[3, "trial"] = 1.5
    msg, path = _raise(df, tmp_path, deepmind)
    assert msg == f"{path}: row 4: field 'trial': expected an integer trial number, got 1.5"
    df = clean_log.astype({"subject": object})
    df.loc[2, "subject"] = None
    msg, path = _raise(df, tmp_path, deepmind)
    assert msg == f"{path}: row 3: field 'subject': expected a participant id, found an empty cell"


@pytest.mark.parametrize("value, text", [(np.nan, "nan"), (np.inf, "inf")])
def test_non_finite_coordinate(clean_log, deepmind, tmp_path, value, text):
    df = clean_log.copy()
    df.loc[4, "y"] = value
    msg, path = _raise(df, tmp_path, deepmind)
    assert msg == f"{path}: row 5: field 'y': expected a finite number, got {text}"


def test_unknown_task(clean_log, deepmind, tmp_path):
    df = clean_log.copy()
    df.loc[df["task"] == "T2", "task"] = "T9"
    first = int(np.flatnonzero(df["task"] == "T9")[0]) + 1
    msg, path = _raise(df, tmp_path, deepmind)
    assert msg == (f"{path}: row {first}: field 'task': task 'T9' is not a task of layout "
                   "'deepmind'; expected one of ['T1', 'T2', 'T3', 'T4', 'T5']")
    res = _quarantine(df, tmp_path, deepmind)
    assert res.report["files"][0]["reasons"] == {"unknown_task": int((df["task"] == "T9").sum())}
    assert [(e["subject"], e["task"]) for e in res.report["empty_trials"]] == [
        ("P1", "T9"), ("P2", "T9")]


def test_duplicate_sample(clean_log, deepmind, tmp_path):
    df = pd.concat([clean_log.iloc[:11], clean_log.iloc[[10]], clean_log.iloc[11:]],
                   ignore_index=True)
    msg, path = _raise(df, tmp_path, deepmind)
    assert re.fullmatch(rf"{re.escape(str(path))}: row 12: field 't': duplicate sample of trial "
                        r"\(subject 'P1', task 'T1', trial 1\): same time [\d.]+ s and position "
                        r"as an earlier row; expected each sample once", msg)


def test_time_not_increasing(clean_log, deepmind, tmp_path):
    df = clean_log.copy()
    df.loc[6, "t"] = df.loc[2, "t"]
    msg, path = _raise(df, tmp_path, deepmind)
    assert msg == (f"{path}: row 7: field 't': time 0.2 s is not after the previous sample's "
                   "0.5 s in trial (subject 'P1', task 'T1', trial 1); expected increasing time")


def test_teleport(clean_log, deepmind, tmp_path):
    df = clean_log.copy()
    df.loc[9, "x"] += 4.0  # 4 m in 0.1 s, inside the same free room
    msg, path = _raise(df, tmp_path, deepmind)
    assert re.fullmatch(rf"{re.escape(str(path))}: row 10: field 'x,y': speed [\d.]+ m/s from the "
                        r"previous sample of trial \(subject 'P1', task 'T1', trial 1\) exceeds "
                        r"the plausible maximum 5.0 m/s \(teleport\)", msg)
    res = _quarantine(df, tmp_path, deepmind)  # only the jump itself, not the way back
    assert res.report["files"][0]["reasons"] == {"teleport": 1}


def test_outside_layout_and_inside_wall(clean_log, deepmind, tmp_path):
    df = clean_log.copy()
    df.loc[3, ["x", "y"]] = (-5.0, 10.0)
    msg, path = _raise(df, tmp_path, deepmind)
    assert msg == (f"{path}: row 4: field 'x,y': position (-5.000, 10.000) m lies outside layout "
                   "'deepmind' (x -0.30..31.30, y -0.30..28.30 m with the 0.3 m tolerance); "
                   "expected a point on the plan")
    df = clean_log.copy()
    df.loc[3, ["x", "y"]] = (3.5, 10.5)  # the middle of a wall column in the west of the plan
    msg, path = _raise(df, tmp_path, deepmind)
    assert msg == (f"{path}: row 4: field 'x,y': position (3.500, 10.500) m lies inside a wall of "
                   "layout 'deepmind' (task T1's layout) by more than the 0.3 m tolerance; "
                   "expected walkable ground")


def test_wall_tolerance_accepts_a_grazing_sample(clean_log, deepmind, tmp_path):
    df = clean_log.copy()
    df.loc[3, ["x", "y"]] = (8.5, 24.2)  # 0.2 m into the wall north of S1 (y = 24)
    fast = {"validation": {"max_speed": 1000.0}}
    assert _quarantine(df, tmp_path, deepmind, mapping=fast).report["reasons"] == {}
    strict = {"validation": {"max_speed": 1000.0, "wall_tolerance": 0.05}}
    res = _quarantine(df, tmp_path, deepmind, mapping=strict)
    assert res.report["reasons"] == {"inside_wall": 1}


def test_closed_door_is_a_wall_for_its_task(deepmind, tmp_path):
    from tests.humans.conftest import walk

    w = walk(deepmind, "T1")  # T1 goes through west_door, which T3 closes
    w.insert(0, "subject", "P1")
    w.insert(1, "task", "T3")
    w.insert(2, "trial", 1)
    res = _quarantine(w, tmp_path, deepmind)
    assert res.report["reasons"].get("inside_wall", 0) > 0


def test_one_sample_trial_and_goal_not_reached(clean_log, deepmind, tmp_path):
    one = clean_log.iloc[[0]].assign(trial=2)
    never = clean_log[(clean_log.subject == "P1") & (clean_log.task == "T1")].iloc[:20]
    df = pd.concat([clean_log, one, never.assign(trial=3)], ignore_index=True)
    msg, path = _raise(df, tmp_path, deepmind)
    assert msg == (f"{path}: row {len(clean_log) + 1}: field 'trial': trial (subject 'P1', task "
                   "'T1', trial 2) has only one valid sample; expected at least two")
    res = _quarantine(df, tmp_path, deepmind)
    assert res.report["reasons"] == {"short_trial": 1}
    assert res.report["trials_not_reaching_goal"] == [{"subject": "P1", "task": "T1", "trial": 3}]
    row = res.trials[res.trials.trial == 3].iloc[0]
    assert not row["reached_goal"] and len(res.samples[res.samples.trial == 3]) == 20


def test_trial_repeated_across_files(clean_log, deepmind, tmp_path):
    a = _write(clean_log, tmp_path, "a.csv")
    b = _write(clean_log[clean_log.subject == "P2"], tmp_path, "b.csv")
    res = import_logs([a, b], deepmind)
    assert res.report["files"][1]["reasons"] == {"trial_repeated": int(
        (clean_log.subject == "P2").sum())}
    with pytest.raises(ValidationError, match=r"b.csv: row 1: field 'trial': trial \(subject "
                                              r"'P2', task 'T1', trial 1\) was already read"):
        import_logs([a, b], deepmind, on_error="raise")


def test_quarantine_file_holds_raw_rows_with_reasons(clean_log, deepmind, tmp_path):
    from snap_behav.humans.importer import write_import

    df = clean_log.copy()
    df.loc[4, "y"] = np.nan
    df.loc[9, "x"] = 99.0
    res = _quarantine(df, tmp_path, deepmind)
    paths = write_import(res, tmp_path / "out.parquet")
    q = pd.read_csv(paths["quarantine"])
    assert list(q["row"]) == [5, 10]
    assert list(q["reason"]) == ["non_finite", "outside_layout"]
    assert q.loc[1, "raw:x"] == 99.0 and q.loc[0, "raw:subject"] == "P1"


def test_unreadable_file_is_our_error(deepmind, tmp_path):
    p = tmp_path / "bad.parquet"
    p.write_bytes(b"PAR1 not really")
    with pytest.raises(InputError, match=r"bad.parquet: cannot be read as Parquet"):
        import_logs([p], deepmind)
    with pytest.raises(InputError, match=r"glob pattern matches no file"):
        import_logs([str(tmp_path / "*.tsv")], deepmind)
