"""Importers: the Unity preset, formats, globs, ids from file names, cleaning, the CLI."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from snap_behav.cli import main
from snap_behav.errors import InputError
from snap_behav.humans.clean import CleaningConfig
from snap_behav.humans.importer import import_logs, write_import
from snap_behav.humans.mapping import load_mapping, preset_names
from snap_behav.io.tables import read_trajectories
from tests.humans.conftest import walk


def _unity_log(venue, tid="T1", subject="P07", t0_ms=5000.0) -> tuple[pd.DataFrame, pd.DataFrame]:
    w = walk(venue, tid)
    yaw_cw_from_north = np.full(len(w), 90.0)  # facing east
    df = pd.DataFrame({
        "time_ms": t0_ms + w["t"] * 1000.0, "participant": subject, "task": tid, "trial": 2,
        "pos_x": w["x"] * 100.0, "pos_y": 170.0, "pos_z": w["y"] * 100.0,
        "rot_y": yaw_cw_from_north,
    })
    return df, w


def test_unity_preset_y_up_ms_cm_to_metres_and_seconds(deepmind, tmp_path):
    df, w = _unity_log(deepmind)
    path = tmp_path / "unity.csv"
    df.to_csv(path, index=False)
    res = import_logs([path], deepmind, "unity")
    s = res.samples
    assert len(s) == len(w) and res.report["totals"]["rows_quarantined"] == 0
    np.testing.assert_allclose(s["t"], w["t"], atol=1e-9)  # seconds from the trial's start
    np.testing.assert_allclose(s["x"], w["x"], atol=1e-9)  # cm -> m, Unity x -> east
    np.testing.assert_allclose(s["y"], w["y"], atol=1e-9)  # Unity z -> north
    np.testing.assert_allclose(s["z"], 1.7)               # Unity y (up) -> z
    np.testing.assert_allclose(s["heading"], 0.0, atol=1e-12)  # 90 deg cw from north = east
    assert set(s["subject"]) == {"P07"} and set(s["trial"]) == {2}
    assert set(s["study"]) == {"unity-vr"} and not s["synthetic"].any()
    assert "unity" in preset_names()


def test_transform_mirror_rotation_scale_offset(deepmind, tmp_path):
    w = walk(deepmind, "T2")
    # the file's frame: mirrored in x, rotated by -90 deg, in millimetres, offset by (-3, 2) m
    x, y = w["x"], w["y"]
    # build file coordinates so that world = offset + R(90) * M(x) * file
    gx, gy = x + 3.0, y - 2.0          # undo offset (scale 1)
    rx, ry = gy, -gx                    # undo R(+90): R(-90) (x, y) = (y, -x)
    fx, fy = -rx, ry                    # undo mirror x
    df = pd.DataFrame({"t": w["t"], "subject": "A", "task": "T2", "trial": 1,
                       "px": fx * 1000.0, "py": fy * 1000.0})
    path = tmp_path / "m.tsv"
    df.to_csv(path, sep="\t", index=False)
    mapping = {"position": {"columns": {"x": "px", "y": "py"}, "unit": "mm"},
               "transform": {"mirror": "x", "rotation_deg": 90, "offset": [-3.0, 2.0]}}
    res = import_logs([path], deepmind, mapping)
    np.testing.assert_allclose(res.samples["x"], w["x"], atol=1e-9)
    np.testing.assert_allclose(res.samples["y"], w["y"], atol=1e-9)


@pytest.mark.parametrize("fmt", ["parquet", "jsonl", "csv"])
def test_formats_glob_and_ids_from_file_names(deepmind, tmp_path, fmt):
    for subject in ("S01", "S02"):
        w = walk(deepmind, "T1")
        df = w.assign(time=pd.Timestamp("2024-05-01T10:00:00Z") + pd.to_timedelta(w["t"], "s"))
        df = df.drop(columns=["t"])
        df["time"] = df["time"].dt.strftime("%Y-%m-%dT%H:%M:%S.%fZ")
        path = tmp_path / f"{subject}_T1_run3.{fmt}"
        if fmt == "parquet":
            df.to_parquet(path)
        elif fmt == "jsonl":
            df.to_json(path, orient="records", lines=True)
        else:
            df.to_csv(path, index=False)
    mapping = {"study": "glob-study", "columns": {"t": "time"}, "time": {"unit": "iso"},
               "ids": {"filename": r"(?P<subject>S\d+)_(?P<task>T\d)_run(?P<trial>\d+)"}}
    res = import_logs([str(tmp_path / f"*.{fmt}")], deepmind, mapping)
    assert sorted(set(res.samples["subject"])) == ["S01", "S02"]
    assert set(res.samples["trial"]) == {3} and set(res.samples["task"]) == {"T1"}
    np.testing.assert_allclose(res.samples.groupby("subject")["t"].max(), w["t"].iloc[-1],
                               atol=1e-5)
    assert len(res.report["files"]) == 2


def test_frames_with_rate(deepmind, tmp_path):
    w = walk(deepmind, "T2", dt=1 / 90)
    df = pd.DataFrame({"frame": np.arange(len(w)) + 100, "x": w["x"], "y": w["y"],
                       "subject": "A", "task": "T2"})
    path = tmp_path / "f.csv"
    df.to_csv(path, index=False)
    res = import_logs([path], deepmind, {"columns": {"t": "frame", "subject": "subject",
                                                     "task": "task"},
                                         "time": {"unit": "frames", "rate": 90}})
    np.testing.assert_allclose(res.samples["t"], np.arange(len(w)) / 90, atol=1e-9)
    assert set(res.samples["trial"]) == {1}  # no trial column, name or default: trial 1


def test_mapping_schema_errors_name_the_key(tmp_path):
    bad = tmp_path / "m.yaml"
    bad.write_text("position: {columns: {x: a, y: b}, unit: inch}\n")
    with pytest.raises(InputError, match=r"m.yaml: field 'position/unit': does not match the "
                                         r"mapping schema: 'inch' is not one of"):
        load_mapping(bad)
    bad.write_text("time: {unit: frames}\n")
    with pytest.raises(InputError, match=r"field 'time/rate': time.unit 'frames' needs"):
        load_mapping(bad)
    bad.write_text("colums: {}\n")
    with pytest.raises(InputError, match=r"'colums' was unexpected"):
        load_mapping(bad)
    with pytest.raises(InputError, match=r"not a preset"):
        load_mapping("no-such-preset")


def test_cleaning_is_opt_in_and_recorded(clean_log, deepmind, tmp_path):
    path = tmp_path / "log.csv"
    clean_log.to_csv(path, index=False)
    cfg = CleaningConfig(resample_hz=5.0, smooth_window_s=1.0, trim_at_goal=True)
    res = import_logs([path], deepmind, cleaning=cfg)
    g = res.samples[(res.samples.subject == "P1") & (res.samples.task == "T1")]
    np.testing.assert_allclose(np.diff(g["t"]), 0.2, atol=1e-9)
    goal = np.asarray(deepmind.task("T1").goal)
    d = np.hypot(g["x"] - goal[0], g["y"] - goal[1]).to_numpy()
    assert d[-1] <= 1.0 and (d[:-1] > 1.0).all()  # trimmed at the first arrival
    out = write_import(res, tmp_path / "c.parquet")
    _, _, meta = read_trajectories(out["samples"])
    assert meta["report"]["cleaning"] == cfg.record()
    plain = import_logs([path], deepmind)
    assert plain.report["cleaning"] is None and len(plain.samples) == len(clean_log)


def test_cli_import_writes_tables_and_report(clean_log, tmp_path, capsys):
    path = tmp_path / "log.csv"
    clean_log.to_csv(path, index=False)
    out = tmp_path / "o" / "h.parquet"
    assert main(["import", str(path), "--layout", "deepmind", "--out", str(out)]) == 0
    samples, trials, _ = read_trajectories(out)
    assert len(samples) == len(clean_log) and len(trials) == 4
    rep = json.loads((tmp_path / "o" / "h.report.json").read_text())
    assert rep["totals"] == {"rows_read": len(clean_log), "rows_kept": len(clean_log),
                             "rows_quarantined": 0, "rows_written": len(clean_log)}
    n = len(clean_log)
    assert f"read {n} = kept {n} + quarantined 0" in (tmp_path / "o" / "h.report.txt").read_text()


def test_cli_import_keeping_no_row_is_an_error_not_an_empty_table(clean_log, tmp_path, capsys):
    """Quarantine sets bad rows aside; an import that set every row aside (a required column
    missing) stops with one line naming the file, row and column, and writes nothing."""
    path = tmp_path / "log.csv"
    clean_log.drop(columns=["y"]).to_csv(path, index=False)
    out = tmp_path / "h.parquet"
    assert main(["import", str(path), "--layout", "deepmind", "--out", str(out)]) == 1
    err = capsys.readouterr().err
    n = len(clean_log)
    assert err.startswith(f"error: {path}: row 1: field 'y': no row was kept: {n} of {n} rows "
                          f"quarantined (missing_column {n})")
    assert err.count("\n") == 1
    assert list(tmp_path.iterdir()) == [path]


def test_cli_raise_prints_one_line_and_leaves_no_output(clean_log, tmp_path, capsys):
    df = clean_log.copy()
    df.loc[4, "y"] = np.nan
    path = tmp_path / "log.csv"
    df.to_csv(path, index=False)
    out = tmp_path / "h.parquet"
    code = main(["import", str(path), "--layout", "deepmind", "--on-error", "raise",
                 "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 1
    assert err == f"error: {path}: row 5: field 'y': expected a finite number, got nan\n"
    assert list(tmp_path.iterdir()) == [path]


def test_an_empty_position_cell_is_named_by_its_column_under_a_rotation(deepmind, tmp_path):
    """The finite-number check runs on the transformed x / y, which a rotation mixes: the
    error still names the file's empty column, not the other one."""
    w = walk(deepmind, "T2")
    df = pd.DataFrame({"t": w["t"], "subject": "A", "task": "T2", "trial": 1,
                       "px": w["y"] - 2.0, "py": -(w["x"] + 3.0)})
    df["py"] = df["py"].astype(object)
    df.loc[6, "py"] = None
    path = tmp_path / "r.csv"
    df.to_csv(path, index=False)
    mapping = {"position": {"columns": {"x": "px", "y": "py"}},
               "transform": {"rotation_deg": 90, "offset": [-3.0, 2.0]}}
    with pytest.raises(InputError, match=r"row 7: field 'py': expected a finite number, "
                                         r"got nan"):
        import_logs([path], deepmind, mapping, on_error="raise")
