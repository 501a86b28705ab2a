"""Hostile and careless input to ``import`` (issue 20): each case with its oracle.

Every case either refuses with one line naming the file / option, the row or field and the
expectation (exit 1, nothing written), or accepts with exact counts (read = kept + quarantined).
"""

from __future__ import annotations

import json
import time

import pandas as pd
import pytest

from snap_behav.cli import main
from snap_behav.errors import InputError
from snap_behav.humans.clean import CleaningConfig
from snap_behav.humans.importer import import_logs
from snap_behav.humans.mapping import load_mapping, parse_mapping
from snap_behav.humans.validate import ValidationConfig
from tests.humans.conftest import walk, walk_log


def _one_line_error(capsys, code) -> str:
    err = capsys.readouterr().err
    assert code == 1, err
    assert err.startswith("error: ") and err.count("\n") == 1, err
    return err


def _log(venue, subjects, tid="T1") -> pd.DataFrame:
    return walk_log(venue, subjects, (tid,))


@pytest.mark.parametrize("sep,ext", [(",", "csv"), ("\t", "tsv")])
def test_ids_that_look_like_numbers_stay_distinct(deepmind, tmp_path, sep, ext):
    """``007``, ``07`` and ``7`` were read as the number 7: three participants merged and their
    rows quarantined as time_not_increasing. ``1``, ``1.0``, ``1e0`` likewise."""
    ids = ["007", "07", "7", "1", "1.0", "1e0"]
    df = _log(deepmind, ids)
    path = tmp_path / f"log.{ext}"
    df.to_csv(path, index=False, sep=sep)
    res = import_logs([path], deepmind)
    assert res.report["totals"]["rows_quarantined"] == 0
    assert res.report["totals"]["rows_kept"] == len(df)
    assert sorted(res.samples["subject"].unique()) == sorted(ids)
    assert len(res.trials) == 6


def test_na_null_none_are_ids_not_missing_values(deepmind, tmp_path):
    df = _log(deepmind, ["NA", "null", "None", "n/a"])
    path = tmp_path / "log.csv"
    df.to_csv(path, index=False)
    res = import_logs([path], deepmind)
    assert sorted(res.samples["subject"].unique()) == ["NA", "None", "n/a", "null"]
    assert res.report["totals"] == {"rows_read": len(df), "rows_kept": len(df),
                                    "rows_quarantined": 0, "rows_written": len(df)}
    # an empty id is still missing, and reported per row
    path.write_text("subject,task,trial,t,x,y\n,T1,1,0,1,1\n")
    with pytest.raises(InputError, match="row 1: field 'subject'"):
        import_logs([path], deepmind, on_error="raise")


def test_a_json_boolean_is_not_a_time(deepmind, tmp_path):
    w = walk(deepmind, "T1").iloc[:5]
    rows = [{"subject": "P1", "task": "T1", "trial": 1, "t": float(r.t), "x": float(r.x),
             "y": float(r.y)} for r in w.itertuples()]
    rows[2]["t"] = True
    path = tmp_path / "log.jsonl"
    path.write_text("".join(json.dumps(r) + "\n" for r in rows))
    res = import_logs([path], deepmind)
    assert res.report["files"][0]["reasons"] == {"bad_value": 1}
    assert res.report["totals"]["rows_kept"] == 4
    assert res.quarantine["row"].tolist() == [3]


@pytest.mark.parametrize("flag,value,expect", [
    ("--max-speed", "nan", "--max-speed must be a finite number > 0"),
    ("--max-speed", "0", "--max-speed must be a finite number > 0"),
    ("--wall-tolerance", "nan", "--wall-tolerance must be a finite number >= 0"),
    ("--wall-tolerance", "-1", "--wall-tolerance must be a finite number >= 0"),
    ("--resample-hz", "0", "--resample-hz must be a finite number > 0 and <= 1000"),
    ("--resample-hz", "nan", "--resample-hz must be a finite number > 0"),
    ("--resample-hz", "1e9", "--resample-hz must be a finite number > 0 and <= 1000"),
    ("--smooth-s", "0", "--smooth-s must be a finite number > 0"),
    ("--smooth-s", "inf", "--smooth-s must be a finite number > 0"),
])
def test_numeric_options_that_would_switch_a_check_off_are_refused(clean_log, tmp_path, capsys,
                                                                     flag, value, expect):
    path = tmp_path / "log.csv"
    clean_log.to_csv(path, index=False)
    out = tmp_path / "h.parquet"
    code = main(["import", str(path), "--layout", "deepmind", flag, value, "--out", str(out)])
    err = _one_line_error(capsys, code)
    assert expect in err and f"got {float(value)!r}" in err
    assert list(tmp_path.iterdir()) == [path]


def test_configs_refuse_nan_and_zero_through_the_api():
    for kw in ({"max_speed": float("nan")}, {"wall_tolerance": float("nan")},
               {"max_speed": 0.0}, {"max_speed": True}):
        with pytest.raises(InputError, match="expected a finite number"):
            ValidationConfig(**kw)
    for kw in ({"resample_hz": 0.0}, {"smooth_window_s": 0.0}, {"resample_hz": float("nan")},
               {"trim_at_goal": "maybe"}):
        with pytest.raises(InputError, match="cleaning"):
            CleaningConfig(**kw)


def test_trimming_at_the_goal_reports_the_rows_it_removed(clean_log, tmp_path, capsys):
    path = tmp_path / "log.csv"
    clean_log.to_csv(path, index=False)
    out = tmp_path / "h.parquet"
    assert main(["import", str(path), "--layout", "deepmind", "--trim-at-goal", "--out",
                 str(out)]) == 0
    rep = json.loads((tmp_path / "h.report.json").read_text())
    written = len(pd.read_parquet(out))
    assert rep["totals"]["rows_written"] == written
    cr = rep["cleaning_rows"]
    assert cr["rows_validated"] == len(clean_log)
    assert cr["rows_validated"] - cr["rows_removed"] + cr["rows_added"] == written
    assert cr["rows_removed"] > 0  # the walks end inside the goal radius
    assert f"Written after cleaning: {written} rows" in capsys.readouterr().out


def test_a_wrong_time_unit_gets_a_hint(clean_log, tmp_path, capsys):
    """``time: ms`` on data in seconds: most rows quarantined; the import says what to check."""
    good, bad = tmp_path / "good.csv", tmp_path / "bad.csv"
    clean_log.assign(t=clean_log["t"] * 1000.0).to_csv(good, index=False)
    # seconds, read as ms: 1000 times too fast (other participants, so no trial repeats)
    clean_log.assign(subject="Q" + clean_log["subject"]).to_csv(bad, index=False)
    mapping = tmp_path / "m.yaml"
    mapping.write_text("time: {unit: ms}\n")
    out = tmp_path / "h.parquet"
    assert main(["import", str(good), str(bad), "--layout", "deepmind", "--mapping",
                 str(mapping), "--out", str(out)]) == 0
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert err.startswith(f"warning: {bad}: 596 of 596 rows quarantined, mostly teleport; "
                          "check time.unit")
    # every row set aside: the refusal carries the hint
    code = main(["import", str(bad), "--layout", "deepmind", "--mapping", str(mapping),
                 "--out", str(out)])
    assert "hint: check time.unit" in _one_line_error(capsys, code)


@pytest.mark.parametrize("text,field", [
    ("transform: {rotation_deg: .inf}\n", "transform/rotation_deg"),
    ("transform: {scale: .nan}\n", "transform/scale"),
    ("transform: {offset: [0, 1e308]}\n", "transform/offset/1"),
    ("validation: {max_speed: .nan}\n", "validation/max_speed"),
    ("validation: {wall_tolerance: .inf}\n", "validation/wall_tolerance"),
    ("time: {unit: frames, rate: .inf}\n", "time/rate"),
    ("ids: {defaults: [1, 2]}\n", "ids/defaults"),
    ("ids: {filename: '(?P<subject>a+)+$'}\n", "ids/filename"),
    ("ids: {filename: '(?P<subject>x)(?P=subject)'}\n", "ids/filename"),
    ("bogus: 1\n", "(top level)"),
])
def test_bad_mapping_values_name_the_field(tmp_path, text, field):
    p = tmp_path / "m.yaml"
    p.write_text(text)
    with pytest.raises(InputError) as exc:
        load_mapping(p)
    assert str(exc.value).startswith(f"{p}: field '{field}': ")
    assert "\n" not in str(exc.value)


def test_mapping_files_that_are_not_text_yaml_or_a_file(tmp_path, capsys, clean_log):
    p = tmp_path / "m.yaml"
    p.write_bytes("study: caf\xe9\n".encode("latin-1"))
    with pytest.raises(InputError, match=r"m.yaml: byte 10 \(line 1\) is not valid UTF-8"):
        load_mapping(p)
    p.write_text("a: &x [1, 2]\nb: *x\n")
    with pytest.raises(InputError, match=r"not valid YAML: YAML aliases .* \(line 2\)"):
        load_mapping(p)
    p.write_text("study: [\n  1,\n")
    with pytest.raises(InputError, match="not valid YAML") as exc:
        load_mapping(p)
    assert "\n" not in str(exc.value)
    j = tmp_path / "m.json"
    j.write_text("[" * 100_000 + "]" * 100_000)
    with pytest.raises(InputError, match="nested deeper"):
        load_mapping(j)
    log = tmp_path / "log.csv"
    clean_log.to_csv(log, index=False)
    code = main(["import", str(log), "--layout", "deepmind", "--mapping", str(tmp_path),
                 "--out", str(tmp_path / "h.parquet")])
    assert "is a folder; expected a file" in _one_line_error(capsys, code)


def test_a_filename_pattern_cannot_hang(tmp_path):
    """``(a+)+$`` against a long name took exponential time; such patterns are refused, and a
    fine pattern is only searched in the first 255 characters of a name."""
    t0 = time.perf_counter()
    with pytest.raises(InputError, match="can make matching hang"):
        parse_mapping({"ids": {"filename": "(?P<subject>a|aa)*$"}}, "m.yaml")
    m = parse_mapping({"ids": {"filename": r"(?P<subject>P\d+)"}}, "m.yaml")
    assert m.filename_regex().search("P12_" + "a" * 10_000)
    assert time.perf_counter() - t0 < 1.0


def test_out_at_a_device_or_a_folder_is_refused_before_any_work(clean_log, tmp_path, capsys):
    path = tmp_path / "log.csv"
    clean_log.to_csv(path, index=False)
    folder = tmp_path / "x.parquet"
    folder.mkdir()
    code = main(["import", str(path), "--layout", "deepmind", "--out", str(folder)])
    assert "refusing to replace a folder" in _one_line_error(capsys, code)
    code = main(["synth-humans", "--layout", "deepmind", "--n", "1", "--out",
                 str(path / "x.parquet")])
    assert "is a file, not a folder" in _one_line_error(capsys, code)
    target = tmp_path / "keep.parquet"
    target.write_text("not mine to replace")
    link = tmp_path / "link.parquet"
    link.symlink_to(target)
    code = main(["import", str(path), "--layout", "deepmind", "--out", str(link)])
    assert "refusing to replace a symbolic link" in _one_line_error(capsys, code)
    assert target.read_text() == "not mine to replace" and link.is_symlink()
    code = main(["import", str(path), "--layout", "deepmind", "--out", "/dev/null"])
    assert "--out must name a .parquet file" in _one_line_error(capsys, code)
