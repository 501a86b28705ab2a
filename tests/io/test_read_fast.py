"""check_table's fast path (issue 18.5): columns that already have the schema's dtype are kept,
with the same result as coercing them, and every check still runs."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from snap_behav.errors import SchemaError
from snap_behav.io.tables import check_table, read_trajectories, write_trajectories


def _samples(n_trials: int = 6, n: int = 40) -> pd.DataFrame:
    rng = np.random.default_rng(1)
    parts = []
    for k in range(n_trials):
        parts.append(pd.DataFrame({
            "study": "synthetic-fast", "layout": "deepmind", "task": f"T{k % 3 + 1}",
            "source": "agent", "subject": f"agent{k:03d}", "trial": k % 2,
            "t": np.arange(n) * 0.5, "x": rng.uniform(0, 20, n), "y": rng.uniform(0, 20, n),
            "synthetic": True, "heading": rng.uniform(-3, 3, n), "note": "extra"}))
    return pd.concat(parts, ignore_index=True)


def test_read_equals_the_coercing_path(tmp_path):
    """What a Parquet read gives equals the full coercion of the same values held as Python
    objects (columns, order, dtypes, values)."""
    path = write_trajectories(_samples(), tmp_path / "a.parquet")
    got, _, _ = read_trajectories(path)
    raw = pq.read_table(path).to_pandas()
    schema_cols = [c for c in raw.columns if c != "note"]  # extra columns are kept as read
    slow = check_table(raw.astype(dict.fromkeys(schema_cols, object)), "trajectories",
                       sort=False)
    pd.testing.assert_frame_equal(got, slow, check_exact=True)
    assert list(got.dtypes) == list(slow.dtypes)
    assert list(got.columns)[:10] == ["study", "layout", "task", "source", "subject", "trial",
                                      "t", "x", "y", "synthetic"]


def test_a_shuffled_index_and_column_order_are_made_canonical():
    df = _samples(2, 5)
    shuffled = df[list(reversed(df.columns))].sample(frac=1.0, random_state=0)
    got = check_table(shuffled, sort=False)
    assert isinstance(got.index, pd.RangeIndex) and got.index[0] == 0
    assert list(got.columns)[:3] == ["study", "layout", "task"]
    np.testing.assert_array_equal(got["x"], shuffled["x"].to_numpy())


def test_the_callers_frame_is_never_changed_through_the_result():
    df = _samples(1, 5)
    before = df.copy()
    got = check_table(df, sort=False)
    got.loc[0, "x"] = 99.0
    got.loc[1, "subject"] = "changed"
    pd.testing.assert_frame_equal(df, before)


def _parquet(tmp_path, **cols) -> str:
    base = _samples(1, 4)
    table = pa.Table.from_pandas(base, preserve_index=False)
    for name, arr in cols.items():
        table = table.set_column(table.schema.get_field_index(name), name, arr)
    path = tmp_path / "t.parquet"
    pq.write_table(table, path)
    return str(path)


def test_other_parquet_types_are_still_coerced(tmp_path):
    got, _, _ = read_trajectories(_parquet(tmp_path, trial=pa.array([0.0, 1.0, 2.0, 3.0]),
                                           subject=pa.array([7, 7, 8, 8])))
    assert got["trial"].dtype == np.int64 and list(got["trial"]) == [0, 1, 2, 3]
    assert list(got["subject"]) == ["7", "7", "8", "8"]


@pytest.mark.parametrize("cols, words", [
    ({"trial": pa.array([0.0, 1.5, 2.0, 3.0])}, ["integer", "row 1", "trial"]),
    ({"subject": pa.array(["a", None, "b", "c"])}, ["missing", "row 1", "subject"]),
    ({"x": pa.array([0.0, 1.0, float("nan"), 2.0])}, ["finite", "row 2", "x"]),
    ({"synthetic": pa.array([True, None, False, True])}, ["true/false", "synthetic"]),
])
def test_bad_values_are_refused_on_the_fast_path_too(tmp_path, cols, words):
    with pytest.raises(SchemaError) as err:
        read_trajectories(_parquet(tmp_path, **cols))
    for w in words:
        assert w in str(err.value)
