"""Partitioned datasets: round trip, partitions, file sizes, schema checks, spanning trials."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from snap_behav.errors import SchemaError
from snap_behav.io.dataset import (
    MANIFEST,
    list_dataset,
    partition_folder,
    read_dataset,
    write_dataset,
)
from snap_behav.io.tables import KEY, check_table, read_trajectories, trials_from_samples


def table(n_subjects: int = 7, seed: int = 0) -> pd.DataFrame:
    """SYNTHETIC samples: two studies, two sources, two tasks, 5 samples per trial."""
    rng = np.random.default_rng(seed)
    rows = []
    for study in ("s1", "s/2"):
        for source in ("human", "agent"):
            for subj in range(n_subjects):
                for task in ("T1", "T2"):
                    for t in range(5):
                        rows.append((study, "deepmind", task, source, f"p{subj:02d}", 0,
                                     float(t), *rng.uniform(0, 10, 2), source == "human"))
    return pd.DataFrame(rows, columns=[*KEY, "t", "x", "y", "synthetic"])


def test_round_trip_partitions_and_file_sizes(tmp_path):
    df = table()
    out = write_dataset(df, tmp_path / "ds", trials_from_samples(df), {"seed": 3},
                        trials_per_file=4)
    files, meta = list_dataset(out)
    assert meta == {"seed": 3}
    # 2 studies x 2 sources partitions; 14 trials each -> files of 4, 4, 4, 2
    assert len(files) == 4 * 4
    assert all(0 < f.trials <= 4 for f in files)
    assert {f.path.parent.relative_to(out.resolve()).as_posix() for f in files} == {
        partition_folder((s, "deepmind", src)) for s in ("s1", "s/2")
        for src in ("human", "agent")}
    assert "study=s%2F2" in {f.path.parts[-4] for f in files}  # a slash never makes a folder
    back, trials, _ = read_trajectories(out)
    pd.testing.assert_frame_equal(check_table(back), check_table(df))
    assert len(trials) == df.groupby(list(KEY)).ngroups


def test_same_table_same_bytes(tmp_path):
    df = table()
    a = write_dataset(df, tmp_path / "a", trials_per_file=5)
    b = write_dataset(df.sample(frac=1, random_state=1), tmp_path / "b", trials_per_file=5)
    fa, _ = list_dataset(a)
    fb, _ = list_dataset(b)
    assert [f.path.read_bytes() for f in fa] == [f.path.read_bytes() for f in fb]
    assert (a / MANIFEST).read_bytes() == (b / MANIFEST).read_bytes()


def test_trial_in_two_files_is_refused(tmp_path):
    df = table(n_subjects=2)
    out = write_dataset(df, tmp_path / "ds", trials_per_file=1)
    files, _ = list_dataset(out)
    dup = pd.read_parquet(files[0].path)
    dup.to_parquet(files[1].path.with_name("part-99999.parquet"))
    doc = json.loads((out / MANIFEST).read_text())
    doc["files"].append({"path": files[1].path.with_name("part-99999.parquet")
                         .relative_to(out.resolve()).as_posix(), "rows": len(dup), "trials": 1})
    (out / MANIFEST).write_text(json.dumps(doc))
    with pytest.raises(SchemaError, match="is also in .*expected each trial in one file only"):
        read_dataset(out)


def test_partition_value_must_match_its_folder(tmp_path):
    df = table(n_subjects=1)
    out = write_dataset(df, tmp_path / "ds")
    files, _ = list_dataset(out)
    bad = pd.read_parquet(files[0].path)
    bad["source"] = "robot"
    bad.to_parquet(files[0].path)
    with pytest.raises(SchemaError, match=r"field 'source': expected source = "):
        read_dataset(out)


def test_schema_checks_apply_to_every_file(tmp_path):
    df = table(n_subjects=1)
    out = write_dataset(df, tmp_path / "ds")
    files, _ = list_dataset(out)
    bad = pd.read_parquet(files[-1].path)
    bad.loc[2, "x"] = np.inf
    bad.to_parquet(files[-1].path)
    with pytest.raises(SchemaError, match=r"part-00000.parquet: row 2: field 'x': expected a "
                                          "finite number"):
        read_dataset(out)


def test_foreign_folders_are_refused(tmp_path):
    (tmp_path / "empty").mkdir()
    with pytest.raises(SchemaError, match="holds no Parquet file"):
        list_dataset(tmp_path / "empty")
    (tmp_path / "odd" / "year=2020").mkdir(parents=True)
    table(n_subjects=1).to_parquet(tmp_path / "odd" / "year=2020" / "a.parquet")
    with pytest.raises(SchemaError, match="folder 'year=2020' is not a partition"):
        list_dataset(tmp_path / "odd")
    (tmp_path / "bad").mkdir()
    (tmp_path / "bad" / MANIFEST).write_text('{"format": "snap-behav dataset v1", '
                                             '"files": [{"path": "../x.parquet"}]}')
    with pytest.raises(Exception, match="leaves the output folder"):
        list_dataset(tmp_path / "bad")


def test_compare_reads_a_dataset_and_records_its_hash(tmp_path):
    from snap_behav.study.compare import read_side

    df = table(n_subjects=2)
    out = write_dataset(df, tmp_path / "ds", trials_per_file=3)
    side = read_side([out], "humans")
    pd.testing.assert_frame_equal(check_table(side.samples), check_table(df))
    again = read_side([write_dataset(df, tmp_path / "ds2", trials_per_file=3)], "humans")
    assert side.inputs[0].sha256 == again.inputs[0].sha256
    smaller = read_side([write_dataset(df.iloc[:-1], tmp_path / "ds3", trials_per_file=3)],
                        "humans")
    assert smaller.inputs[0].sha256 != side.inputs[0].sha256
