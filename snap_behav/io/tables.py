"""The trajectories and trials tables: schema checks, Parquet read/write through temp files.

``X.parquet`` holds the samples (one row per sample); its trials table is ``X.trials.parquet``.
Schemas: ``data/schemas/trajectories.schema.json`` and ``trials.schema.json``. Table-level
metadata (cleaning steps, seeds, provenance) travels in the Parquet schema under ``snap_behav``.
"""

from __future__ import annotations

import json
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from snap_behav.errors import SchemaError
from snap_behav.io.safe import atomic_path
from snap_behav.resources import resource_dir

KEY = ("study", "layout", "task", "source", "subject", "trial")
META_KEY = b"snap_behav"


@cache
def load_schema(name: str) -> dict[str, Any]:
    """Load ``data/schemas/{name}.schema.json``."""
    return json.loads((resource_dir("schemas") / f"{name}.schema.json").read_text())


#: The pandas dtype ``astype(str)`` gives (pandas >= 3: the default string dtype).
_STR = pd.Series([], dtype=str).dtype


def _already(col: pd.Series, dtype: str) -> bool:
    """Whether ``col`` is already what :func:`_coerce` would make of it."""
    want = _CANONICAL.get(dtype)
    if want is None or col.dtype != want:
        return False
    if dtype == "string":  # text, no missing value (pandas < 3: object columns checked)
        return not col.hasnans and (want != np.dtype(object) or pd.api.types.infer_dtype(
            col, skipna=False) == "string")
    return True


def _coerce(col: pd.Series, dtype: str, source: str, name: str) -> pd.Series:
    """``col`` as the schema's ``dtype``; a column that already has it is returned as it is
    (a table read from Parquet, whose schema carries the types: no copy, no per-value pass)."""
    if _already(col, dtype):
        return col
    return _convert(col, dtype, source, name)


def _convert(col: pd.Series, dtype: str, source: str, name: str) -> pd.Series:
    """``col`` converted to the schema's ``dtype`` (every value checked, a new column made).

    Raises :class:`~snap_behav.errors.SchemaError` naming the source, the row and the field
    when a value cannot be converted.
    """
    try:
        if dtype == "string":
            if col.isna().any():
                row = int(np.flatnonzero(col.isna().to_numpy())[0])
                raise SchemaError("expected a text value, found a missing value",
                                  source=source, item=f"row {row}", field=name)
            return col.astype(str)
        if dtype == "int64":
            vals = pd.to_numeric(col, errors="raise")
            if not np.all(np.isfinite(vals)) or not np.all(np.asarray(vals) == np.round(vals)):
                bad = ~(np.isfinite(vals) & (np.asarray(vals) == np.round(vals)))
                row = int(np.flatnonzero(np.asarray(bad))[0])
                raise SchemaError(f"expected an integer, got {col.iloc[row]!r}",
                                  source=source, item=f"row {row}", field=name)
            return vals.astype(np.int64)
        if dtype == "float64":
            return pd.to_numeric(col, errors="raise").astype(np.float64)
        if dtype == "bool":
            if col.dtype == bool:
                return col
            ok = col.isin([True, False, 0, 1])
            if not ok.all():
                row = int(np.flatnonzero(~ok.to_numpy())[0])
                raise SchemaError(f"expected true/false, got {col.iloc[row]!r}",
                                  source=source, item=f"row {row}", field=name)
            return col.astype(bool)
    except (ValueError, TypeError) as exc:
        raise SchemaError(f"expected {dtype}: {exc}", source=source, field=name) from None
    raise SchemaError(f"schema names unknown dtype {dtype!r}", source=source, field=name)


_COPY_ON_WRITE = int(pd.__version__.split(".")[0]) >= 3

#: Schema dtype -> the pandas dtype :func:`_coerce` returns (a column already of it is kept).
_CANONICAL = {"string": _STR, "int64": np.dtype(np.int64), "float64": np.dtype(np.float64),
              "bool": np.dtype(bool)}

#: Columns of a trajectories table that must hold finite numbers, and their largest magnitude
#: (metres for x, y: the largest plan extent a layout accepts; seconds for t: file times kept as
#: epoch seconds fit).
FINITE_LIMITS = {"t": 1e12, "x": 1e9, "y": 1e9}


def _check_finite(col: pd.Series, name: str, limit: float, source: str) -> None:
    """Refuse a NaN, infinite or absurdly large value in ``col`` (one line: file, row, column)."""
    v = col.to_numpy(dtype=np.float64, copy=False)
    with np.errstate(invalid="ignore"):
        ok = np.abs(v) <= limit  # False for NaN and +-inf
    if ok.all():
        return
    row = int(np.flatnonzero(~ok)[0])
    raise SchemaError(f"expected a finite number of magnitude at most {limit:g}, got "
                      f"{v[row]!r}", source=source, item=f"row {row}", field=name)


def check_table(df: pd.DataFrame, kind: str = "trajectories", source: str = "<table>",
                sort: bool = True) -> pd.DataFrame:
    """Check ``df`` against the ``kind`` schema and return it with canonical dtypes and order.

    Required columns must be present; known optional columns are coerced; other columns are kept
    (after the schema's columns). In a trajectories table ``t``, ``x`` and ``y`` must be finite
    (and within :data:`FINITE_LIMITS`): a NaN or infinite value is refused with one line naming
    the source, the row (counted from 0, as in the table) and the column. Rows are sorted by the
    key (and ``t`` for trajectories).

    Examples
    --------
    >>> import pandas as pd
    >>> samples = pd.DataFrame({"study": "demo", "layout": "fourroom", "task": "T1",
    ...                         "source": "human", "subject": "P01", "trial": 1,
    ...                         "t": [0.5, 0.0, 1.0], "x": [2.5, 1.5, 3.5], "y": 11.5,
    ...                         "synthetic": True})
    >>> from snap_behav.io.tables import check_table
    >>> check_table(samples)[["t", "x"]]
         t    x
    0  0.0  1.5
    1  0.5  2.5
    2  1.0  3.5
    >>> samples.loc[1, "x"] = float("nan")
    >>> check_table(samples, source="demo.parquet")
    Traceback (most recent call last):
    ...
    snap_behav.errors.SchemaError: demo.parquet: row 1: field 'x': expected a finite number ...
    """
    schema = load_schema(kind)
    cols = schema["x-columns"]
    missing = [c for c, spec in cols.items() if spec.get("required") and c not in df.columns]
    if missing:
        raise SchemaError(f"missing required column(s) {missing}; columns present: "
                          f"{list(df.columns)}", source=source, field=missing[0])
    plain = isinstance(df.index, pd.RangeIndex) and df.index.start == 0 and df.index.step == 1

    def column(c: str) -> pd.Series:
        return df[c] if plain else df[c].reset_index(drop=True)

    out = {}
    for c, spec in cols.items():
        if c in df.columns:
            out[c] = _coerce(column(c), spec["dtype"], source, c)
    for c in df.columns:
        if c not in cols:
            out[c] = column(c)
    if kind == "trajectories":
        for c, limit in FINITE_LIMITS.items():
            if c in out:
                _check_finite(out[c], c, limit, source)
    # pandas >= 3 copies on write: the kept columns need no copy (the caller's df is safe)
    table = pd.DataFrame(out, copy=not _COPY_ON_WRITE)
    if sort:
        order = [c for c in schema["x-order"] if c in table.columns]
        table = table.sort_values(order, kind="mergesort").reset_index(drop=True)
    return table


def trials_path(path: str | Path) -> Path:
    """``X.parquet`` -> ``X.trials.parquet``."""
    path = Path(path)
    stem = path.name[: -len(".parquet")] if path.name.endswith(".parquet") else path.name
    return path.with_name(f"{stem}.trials.parquet")


def write_table(df: pd.DataFrame, path: str | Path, metadata: dict[str, Any] | None = None) -> Path:
    """Write one DataFrame as Parquet atomically, with JSON ``metadata`` in the file schema."""
    table = pa.Table.from_pandas(df, preserve_index=False)
    meta = dict(table.schema.metadata or {})
    meta[META_KEY] = json.dumps(metadata or {}, sort_keys=True, default=str).encode()
    table = table.replace_schema_metadata(meta)
    with atomic_path(path) as tmp:
        pq.write_table(table, tmp)
    return Path(path)


def read_table(path: str | Path) -> tuple[pd.DataFrame, dict[str, Any]]:
    """Read a Parquet table and its ``snap_behav`` metadata."""
    path = Path(path)
    if not path.exists():
        raise SchemaError("file not found", source=path)
    try:
        table = pq.read_table(path)
    except (pa.ArrowInvalid, OSError) as exc:
        raise SchemaError(f"not a readable Parquet file: {exc}", source=path) from None
    raw = (table.schema.metadata or {}).get(META_KEY)
    try:
        meta = json.loads(raw) if raw else {}
    except (ValueError, RecursionError):
        raise SchemaError("its snap_behav metadata is not valid JSON; expected a table written "
                          "by snap-behav (or none)", source=path, field="metadata") from None
    if not isinstance(meta, dict):
        raise SchemaError(f"its snap_behav metadata is a {type(meta).__name__}; expected a JSON "
                          "object", source=path, field="metadata")
    try:
        df = table.to_pandas()
    except (pa.ArrowInvalid, pa.ArrowTypeError, ValueError, TypeError, KeyError) as exc:
        # e.g. a hand-edited pandas metadata block
        raise SchemaError(f"not a readable table: {' '.join(str(exc).split())[:200]}",
                          source=path) from None
    return df, meta


def write_trajectories(samples: pd.DataFrame, path: str | Path, trials: pd.DataFrame | None = None,
                       metadata: dict[str, Any] | None = None) -> Path:
    """Check and write a trajectories table (and its trials table beside it).

    The trials table goes to :func:`trials_path` (``NAME.trials.parquet``).

    Examples
    --------
    >>> import pandas as pd
    >>> samples = pd.DataFrame({"study": "demo", "layout": "fourroom", "task": "T1",
    ...                         "source": "human", "subject": "P01", "trial": 1,
    ...                         "t": [0.5, 0.0, 1.0], "x": [2.5, 1.5, 3.5], "y": 11.5,
    ...                         "synthetic": True})
    >>> import tempfile
    >>> from pathlib import Path
    >>> from snap_behav.io.tables import trials_from_samples, write_trajectories
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     path = write_trajectories(samples, Path(tmp) / "demo.parquet",
    ...                               trials=trials_from_samples(samples))
    ...     print(sorted(p.name for p in Path(tmp).iterdir()))
    ['demo.parquet', 'demo.trials.parquet']
    """
    samples = check_table(samples, "trajectories", source=str(path))
    if trials is not None:
        trials = check_table(trials, "trials", source=str(trials_path(path)))
    write_table(samples, path, metadata)
    if trials is not None:
        write_table(trials, trials_path(path), metadata)
    return Path(path)


def read_trajectories(path: str | Path) -> tuple[pd.DataFrame, pd.DataFrame | None, dict[str, Any]]:
    """Read a trajectories table, its trials table if present, and the table metadata.

    A folder is read as a partitioned dataset (:func:`snap_behav.io.dataset.read_dataset`).

    Examples
    --------
    >>> import pandas as pd
    >>> samples = pd.DataFrame({"study": "demo", "layout": "fourroom", "task": "T1",
    ...                         "source": "human", "subject": "P01", "trial": 1,
    ...                         "t": [0.5, 0.0, 1.0], "x": [2.5, 1.5, 3.5], "y": 11.5,
    ...                         "synthetic": True})
    >>> import tempfile
    >>> from pathlib import Path
    >>> from snap_behav.io.tables import read_trajectories, write_trajectories
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     path = write_trajectories(samples, Path(tmp) / "demo.parquet",
    ...                               metadata={"note": "example"})
    ...     back, trials, meta = read_trajectories(path)
    >>> back["t"].tolist(), trials, meta
    ([0.0, 0.5, 1.0], None, {'note': 'example'})
    """
    if Path(path).is_dir():
        from snap_behav.io.dataset import read_dataset

        return read_dataset(path)
    df, meta = read_table(path)
    df = check_table(df, "trajectories", source=str(path), sort=False)
    tp = trials_path(path)
    trials = None
    if tp.exists():
        trials = check_table(read_table(tp)[0], "trials", source=str(tp), sort=False)
    return df, trials, meta


def trials_from_samples(samples: pd.DataFrame) -> pd.DataFrame:
    """The minimal trials table (keys + synthetic) of a trajectories table."""
    return (samples.groupby(list(KEY), sort=True, observed=True)["synthetic"].any()
            .reset_index())
