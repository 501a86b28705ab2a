"""``import`` options (issue 15 item 6): ``--source logs|magellan`` (``--format`` is the mapping's
file format; the old CLI name still works, with a warning), MAGELLAN without file arguments, and
one ``--on-error`` default shared with ``compare``."""

from __future__ import annotations

import inspect

import numpy as np
import pandas as pd
import pytest

from snap_behav.analysis.testing import noisy_walks
from snap_behav.catalog import load_venue
from snap_behav.cli import main
from snap_behav.cli.compare import compare_command
from snap_behav.cli.humans import import_command
from snap_behav.humans.magellan import shipped_participants
from snap_behav.io.checks import ON_ERROR_DEFAULT
from snap_behav.io.tables import read_trajectories, write_trajectories


def _default(fn, name):
    return inspect.signature(fn).parameters[name].default.default


def test_import_and_compare_share_the_on_error_default():
    assert _default(import_command, "on_error") == _default(compare_command, "on_error") \
        == ON_ERROR_DEFAULT == "quarantine"
    from snap_behav.humans.importer import import_logs
    from snap_behav.humans.magellan import import_magellan
    from snap_behav.study.compare import compare, import_side

    for fn in (import_logs, import_magellan, compare, import_side):
        assert inspect.signature(fn).parameters["on_error"].default == ON_ERROR_DEFAULT, fn


@pytest.fixture()
def one_participant(monkeypatch):
    mag = [p for p in shipped_participants() if p.stem == "MAG099"]
    monkeypatch.setattr("snap_behav.humans.magellan.shipped_participants", lambda: mag)
    return mag[0]


def test_import_source_magellan_without_files_reads_the_shipped_participants(
        one_participant, tmp_path, capsys):
    out = tmp_path / "mag.parquet"
    assert main(["import", "--source", "magellan", "--quiet", "--out", str(out)]) == 0
    samples, trials, _ = read_trajectories(out)
    assert len(trials) == 120 and set(samples["subject"]) == {"MAG099"}
    assert capsys.readouterr().err == ""


def test_old_format_flag_still_works_with_a_warning(one_participant, tmp_path, capsys):
    out = tmp_path / "mag.parquet"
    assert main(["import", "--format", "magellan", "--quiet", "--out", str(out)]) == 0
    assert "warning: --format is now --source" in capsys.readouterr().err
    assert main(["import", "--format", "magellan", "--source", "logs", "--quiet", "--out",
                 str(out)]) == 0  # logs is the default: --format decides
    rc = main(["import", "--format", "logs", "--source", "magellan", "--out", str(out)])
    assert rc == 1 and "disagree" in capsys.readouterr().err


@pytest.mark.parametrize(("args", "expected"), [
    (["--source", "csv"], "--source must be 'logs' or 'magellan', got 'csv'"),
    (["--on-error", "stop"], "--on-error must be 'raise' or 'quarantine', got 'stop'"),
    ([], "give the log files"),
])
def test_import_usage_errors_are_one_line(args, expected, tmp_path, capsys):
    rc = main(["import", *args, "--layout", "deepmind", "--out", str(tmp_path / "h.parquet")])
    err = capsys.readouterr().err.strip()
    assert rc == 1 and len(err.splitlines()) == 1 and expected in err, err


def test_compare_quarantines_bad_raw_rows_by_default(tmp_path, capsys):
    venue = load_venue("fourroom")
    h = noisy_walks(venue, 2, source="human", seed=1, tasks=["T1"])
    a = write_trajectories(noisy_walks(venue, 2, source="agent", seed=2, tasks=["T1"]),
                           tmp_path / "agents.parquet")
    log = h[["subject", "task", "trial", "t", "x", "y"]].copy()
    log.loc[3, "x"] = np.nan
    log.to_csv(tmp_path / "log.csv", index=False)
    (tmp_path / "plain.yaml").write_text("study: plain\n")
    out = tmp_path / "cmp"
    rc = main(["compare", "--layout", "fourroom", "--humans", str(tmp_path / "log.csv"),
               "--mapping", str(tmp_path / "plain.yaml"), "--agents", str(a), "--tasks", "T1",
               "--quiet", "--out", str(out)])
    assert rc == 0, capsys.readouterr().err
    imported, _, _ = read_trajectories(out / "trajectories" / "humans.parquet")
    assert len(imported) == len(log) - 1
    rc = main(["compare", "--layout", "fourroom", "--humans", str(tmp_path / "log.csv"),
               "--mapping", str(tmp_path / "plain.yaml"), "--agents", str(a), "--tasks", "T1",
               "--on-error", "raise", "--quiet", "--out", str(tmp_path / "cmp2")])
    err = capsys.readouterr().err
    assert rc == 1 and "log.csv: row 4: field 'x'" in err, err
    assert isinstance(pd.read_parquet(out / "trials.parquet"), pd.DataFrame)
