"""Regression tests for the bugs the fuzz suite found (issue 20): each failed before its fix."""

from __future__ import annotations

import json

import pytest

from snap_behav.catalog import load_venue
from snap_behav.errors import InputError
from snap_behav.humans.importer import import_logs


def _rows(**override) -> list[dict]:
    rows = [{"subject": "h000", "task": "T1", "trial": 0, "t": 0.5 * k, "x": 1.5 + 0.1 * k,
             "y": 11.5} for k in range(5)]
    rows[3].update(override)
    return rows


@pytest.mark.parametrize(("field", "value", "kind"), [
    ("subject", [[0, 0], [1e308, 1e308]], "an array"),   # was: TypeError unhashable 'list'
    ("task", ["T1"], "an array"),
    ("x", {"m": 1.0}, "an object"),
])
def test_jsonl_array_or_object_value_is_refused_in_one_line(tmp_path, field, value, kind):
    p = tmp_path / "log.jsonl"
    p.write_text("\n".join(json.dumps(r) for r in _rows(**{field: value})) + "\n")
    with pytest.raises(InputError) as exc:
        import_logs([p], load_venue("fourroom"))
    msg = str(exc.value)
    assert "\n" not in msg
    assert msg == f"{p}: row 4: field '{field}': expected a JSON string, number or null, got {kind}"


def test_library_messages_spanning_lines_become_one_line():
    # was: read_trajectories of a corrupt Parquet page printed pyarrow's two-line message
    from snap_behav.errors import LayoutError, SchemaError

    exc = SchemaError("not a readable Parquet file: Couldn't deserialize thrift\nDeserializing "
                      "page header failed.\n", source="t.parquet")
    assert str(exc) == ("t.parquet: not a readable Parquet file: Couldn't deserialize thrift "
                        "Deserializing page header failed.")
    assert str(LayoutError("x", source="a\nb.txt", item="row\r\n2")) == "a b.txt: row 2: x"


def test_corrupt_parquet_pages_are_refused_in_one_line(tmp_path):
    from snap_behav.analysis.testing import noisy_walks
    from snap_behav.errors import SchemaError
    from snap_behav.io.tables import read_trajectories, write_trajectories

    p = write_trajectories(noisy_walks(load_venue("fourroom"), 1, seed=2),
                           tmp_path / "t.parquet")
    data = bytearray(p.read_bytes())
    lines = set()
    for start in range(8, len(data) // 2, max(1, len(data) // 40)):
        bad = bytearray(data)
        bad[start:start + 64] = b"\xff" * 64  # page headers and data hit, footer kept
        p.write_bytes(bytes(bad))
        try:
            read_trajectories(p)
        except SchemaError as exc:
            assert "\n" not in str(exc), str(exc)
            lines.add(str(exc).split(":")[1].strip())
    assert lines  # at least one corruption was refused


def test_obj_with_a_two_coordinate_vertex_is_refused_in_one_line(tmp_path):
    # was: IndexError in load_mesh (trimesh reads every vertex as 2D when one 'v' line has two
    # numbers)
    from snap_behav.catalog import load_layout_file
    from snap_behav.errors import LayoutError
    from tests.layouts.test_mesh_layout import room

    lines = room().export(file_type="obj").splitlines()
    k = next(i for i, ln in enumerate(lines) if ln.startswith("v "))
    lines[k] = " ".join(lines[k].split()[:3])  # "v x y"
    p = tmp_path / "room.obj"
    p.write_text("\n".join(lines) + "\n")
    with pytest.raises(LayoutError) as exc:
        load_layout_file(p)
    assert str(exc.value) == (f"{p}: field 'vertices': the vertices have 2 coordinates; "
                              "expected 3D vertices (x y z)")


def test_parquet_log_with_damaged_pandas_metadata_is_refused_in_one_line(tmp_path):
    # was: KeyError 'index_columns' from pyarrow's pandas_compat (benchmark seed 1, case 88:
    # one flipped byte turned the key into 'index_Columns')
    import pandas as pd
    import pyarrow as pa
    import pyarrow.parquet as pq

    df = pd.DataFrame(_rows())
    table = pa.Table.from_pandas(df, preserve_index=False)
    meta = dict(table.schema.metadata)
    meta[b"pandas"] = meta[b"pandas"].replace(b'"index_columns"', b'"index_Columns"')
    p = tmp_path / "log.parquet"
    pq.write_table(table.replace_schema_metadata(meta), p)
    with pytest.raises(InputError) as exc:
        import_logs([p], load_venue("fourroom"))
    assert str(exc.value) == (f"{p}: field 'metadata': its pandas metadata lacks the key "
                              "'index_columns'; expected a Parquet file as pandas or pyarrow "
                              "write it")
