"""Random and truncated CSVs only ever give our own errors or a valid, fully accounted table."""

from __future__ import annotations

import string

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from snap_behav.errors import SnapBehavError
from snap_behav.humans.importer import import_logs
from snap_behav.io.tables import check_table

CELL = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True, width=32),
    st.integers(-5, 40),
    st.sampled_from(["T1", "T2", "T9", "P1", "", "nan", "inf", "1e400", "x", '"', "1,2"]),
    st.text(alphabet=string.printable, max_size=6),
)
HEADER = ["subject", "task", "trial", "t", "x", "y"]


def _accounted(res) -> None:
    for f in res.report["files"]:
        assert f["rows_read"] == f["rows_kept"] + f["rows_quarantined"]
        assert f["rows_quarantined"] == sum(f["reasons"].values())
    assert len(res.samples) == res.report["totals"]["rows_kept"]
    check_table(res.samples, "trajectories")
    assert np.isfinite(res.samples[["t", "x", "y"]].to_numpy()).all()


@settings(max_examples=60, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
@given(rows=st.lists(st.lists(CELL, min_size=6, max_size=6), max_size=12),
       header=st.permutations(HEADER), cut=st.integers(0, 400), drop_header=st.booleans())
def test_random_csv_gives_our_error_or_a_valid_table(deepmind, tmp_path_factory, rows, header,
                                                      cut, drop_header):
    lines = [] if drop_header else [",".join(header)]
    lines += [",".join(str(c) for c in r) for r in rows]
    text = "\n".join(lines)
    text = text[: max(cut, 0)] if cut < len(text) else text  # truncated file
    path = tmp_path_factory.mktemp("fz") / "log.csv"
    path.write_text(text)
    for mode in ("quarantine", "raise"):
        try:
            res = import_logs([path], deepmind, on_error=mode)
        except SnapBehavError:
            continue
        _accounted(res)


@settings(max_examples=25, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_row_accounting_invariant(clean_log, deepmind, tmp_path_factory, data):
    """Damage random rows of a clean log: read = kept + quarantined, per file, always."""
    df = clean_log.copy().astype({"x": object, "t": object})
    n = len(df)
    for _ in range(data.draw(st.integers(0, 15))):
        i = data.draw(st.integers(0, n - 1))
        kind = data.draw(st.sampled_from(["nan", "text", "back", "jump", "wall", "dup", "task"]))
        if kind == "nan":
            df.loc[i, "x"] = np.nan
        elif kind == "text":
            df.loc[i, "t"] = "soon"
        elif kind == "back":
            df.loc[i, "t"] = -1.0
        elif kind == "jump":
            df.loc[i, "y"] = float(df.loc[i, "y"]) + 3.0
        elif kind == "wall":
            df.loc[i, ["x", "y"]] = (0.5, 0.5)
        elif kind == "dup":
            df = df.iloc[list(range(i + 1)) + [i] + list(range(i + 1, len(df)))].reset_index(
                drop=True)
        else:
            df.loc[i, "task"] = "T7"
    folder = tmp_path_factory.mktemp("acc")
    half = len(df) // 2
    df.iloc[:half].to_csv(folder / "a.csv", index=False)
    df.iloc[half:].to_csv(folder / "b.csv", index=False)
    res = import_logs([str(folder / "*.csv")], deepmind)
    _accounted(res)
    assert res.report["totals"]["rows_read"] == len(df)
    assert len(res.quarantine) == res.report["totals"]["rows_quarantined"]
