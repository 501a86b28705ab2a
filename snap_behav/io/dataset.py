"""Partitioned trajectories datasets: a folder of Parquet files, hive-partitioned.

A trajectories table too large for one file (or one machine's memory) can be written as a
**dataset**: a folder whose files hold the same table, split by ``study / layout / source``
(hive-style folder names) and, within each partition, into files of at most
``trials_per_file`` trials (:data:`DEFAULT_TRIALS_PER_FILE`)::

    DIR/_dataset.json                                  manifest (format, files, metadata)
    DIR/study=S/layout=L/source=X/part-00000.parquet   samples of <= N whole trials
    DIR/study=S/layout=L/source=X/part-00000.trials.parquet   their trials table (if any)

Rules, checked when a dataset is read:

- every file passes the same schema checks as a single table (:func:`check_table`), and its
  study / layout / source columns hold the values its folder names;
- a trial never spans two files (so never two partitions): a trial found in two files is refused
  naming both;
- partition values are percent-encoded in folder names (``layout=my%2Fplan``), so no value can
  name a path outside the dataset.

A file of a dataset is the analysis's **work unit** (``--engine dask``): a worker holds one
file's samples at a time, never the whole dataset. The columns stay inside each file as well as
in the folder names, so one file is a complete trajectories table on its own.
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any
from urllib.parse import quote, unquote

import numpy as np
import pandas as pd
import pyarrow.parquet as pq

from snap_behav.errors import SchemaError, UsageError
from snap_behav.io.safe import atomic_dir, inside
from snap_behav.io.tables import KEY, check_table, read_table, write_table

__all__ = ["PARTITIONS", "MANIFEST", "DEFAULT_TRIALS_PER_FILE", "DatasetFile", "DatasetWriter",
           "is_dataset", "dataset_target", "list_dataset", "read_dataset_file", "read_dataset",
           "write_dataset", "partition_folder"]

#: The hive partition columns, outermost first.
PARTITIONS = ("study", "layout", "source")
#: The manifest a dataset written by snap-behav carries.
MANIFEST = "_dataset.json"
_FORMAT = "snap-behav dataset v1"
#: Trials per file when the writer is not told (a worker's memory is bounded by one file:
#: 5,000 trials of ~100 samples is ~0.5 M rows, ~40 MB of columns).
DEFAULT_TRIALS_PER_FILE = 5_000
_MAX_MANIFEST = 64 << 20


def is_dataset(path: str | Path) -> bool:
    """True when ``path`` is a folder (a dataset to read) rather than a ``.parquet`` file."""
    return Path(path).is_dir()


def dataset_target(path: str | Path) -> bool:
    """True when an output ``--out`` names a dataset folder: a name without ``.parquet``."""
    return not Path(path).name.endswith(".parquet")


def _encode(value: object) -> str:
    s = quote(str(value), safe="")
    # '.' and '..' (and a leading dot: hidden) are left alone by quote(); encode them
    if s.startswith("."):
        s = "%2E" + s[1:]
    return s


def partition_folder(values: Sequence[object]) -> str:
    """``study=S/layout=L/source=X`` (percent-encoded values) of a partition."""
    return "/".join(f"{k}={_encode(v)}" for k, v in zip(PARTITIONS, values, strict=True))


def _parse_partition(rel: Path, source: Path) -> dict[str, str]:
    parts = rel.parts[:-1]
    out: dict[str, str] = {}
    for p in parts:
        k, eq, v = p.partition("=")
        if not eq or k not in PARTITIONS or k in out:
            raise SchemaError(f"folder '{p}' is not a partition; expected "
                              f"{'/'.join(k + '=VALUE' for k in PARTITIONS)}",
                              source=source, field="partition")
        out[k] = unquote(v)
    return out


@dataclass(frozen=True)
class DatasetFile:
    """One file of a dataset (one work unit).

    Attributes
    ----------
    path
        The samples file.
    partition
        ``column -> value`` its folders name.
    rows, trials
        Sample rows and trials (``trials`` is -1 when no manifest says).
    trials_table
        Its trials table (``part-N.trials.parquet``), or None.
    """

    path: Path
    partition: dict[str, str] = field(default_factory=dict)
    rows: int = -1
    trials: int = -1
    trials_table: Path | None = None


def _trials_of(path: Path) -> Path:
    return path.with_name(path.name[: -len(".parquet")] + ".trials.parquet")


def _manifest(folder: Path) -> dict[str, Any] | None:
    mp = folder / MANIFEST
    if not mp.is_file():
        return None
    if mp.stat().st_size > _MAX_MANIFEST:
        raise SchemaError(f"larger than {_MAX_MANIFEST >> 20} MB; expected a dataset manifest",
                          source=mp)
    try:
        doc = json.loads(mp.read_text(encoding="utf-8"))
    except (ValueError, UnicodeDecodeError):
        raise SchemaError("not valid JSON; expected the manifest snap-behav writes",
                          source=mp) from None
    if not isinstance(doc, dict) or doc.get("format") != _FORMAT:
        raise SchemaError(f"expected format '{_FORMAT}'", source=mp, field="format")
    extra = sorted(set(doc) - {"format", "kind", "partitioning", "trials_per_file", "metadata",
                               "files"})
    if extra:
        raise SchemaError(f"unknown key(s) {extra}", source=mp, field=extra[0])
    if not isinstance(doc.get("files"), list) or not isinstance(doc.get("metadata", {}), dict):
        raise SchemaError("expected 'files' as a list and 'metadata' as an object", source=mp,
                          field="files")
    return doc


def list_dataset(folder: str | Path) -> tuple[list[DatasetFile], dict[str, Any]]:
    """The files of a dataset in a fixed order (sorted paths), and its table metadata.

    With a manifest (:data:`MANIFEST`) the files it lists (each must exist, inside the folder);
    without one, every ``*.parquet`` below the folder except ``*.trials.parquet`` (a dataset
    another tool wrote, hive-partitioned or not).

    Raises
    ------
    SchemaError
        A missing or foreign folder, a bad manifest, a file listed but absent, a folder name that
        is not ``study=`` / ``layout=`` / ``source=``, or no file at all.
    """
    folder = Path(folder)
    if not folder.is_dir():
        raise SchemaError("not a dataset folder (no such folder)", source=folder)
    doc = _manifest(folder)
    files: list[DatasetFile] = []
    meta: dict[str, Any] = {}
    if doc is not None:
        meta = dict(doc.get("metadata") or {})
        for i, rec in enumerate(doc["files"]):
            if not isinstance(rec, dict) or not isinstance(rec.get("path"), str):
                raise SchemaError("expected {path, rows, trials}", source=folder / MANIFEST,
                                  item=f"files[{i}]", field="path")
            p = inside(folder, rec["path"])
            if not p.is_file():
                raise SchemaError(f"lists {rec['path']}, which is missing",
                                  source=folder / MANIFEST, item=f"files[{i}]", field="path")
            rel = p.relative_to(folder.resolve())
            tp = _trials_of(p)
            files.append(DatasetFile(p, _parse_partition(rel, folder), int(rec.get("rows", -1)),
                                     int(rec.get("trials", -1)), tp if tp.is_file() else None))
    else:
        for root, dirs, names in os.walk(folder, followlinks=False):
            dirs.sort()
            for name in sorted(names):
                if not name.endswith(".parquet") or name.endswith(".trials.parquet") \
                        or name.startswith("."):
                    continue
                p = Path(root) / name
                rel = p.relative_to(folder)
                tp = _trials_of(p)
                files.append(DatasetFile(p, _parse_partition(rel, folder),
                                         pq.read_metadata(p).num_rows, -1,
                                         tp if tp.is_file() else None))
    files.sort(key=lambda f: str(f.path))
    if not files:
        raise SchemaError("holds no Parquet file; expected a dataset (study=/layout=/source= "
                          "folders of .parquet files)", source=folder)
    return files, meta


def read_dataset_file(f: DatasetFile, columns: Sequence[str] | None = None
                      ) -> tuple[pd.DataFrame, pd.DataFrame | None]:
    """Read and check one file of a dataset (schema, partition values); samples and trials.

    ``columns`` reads only those columns (plus the key, ``t``, ``x``, ``y``): the schema checks
    of the columns read still apply."""
    src = str(f.path)
    if columns is None:
        df, _ = read_table(f.path)
    else:
        want = list(dict.fromkeys([*KEY, "t", "x", "y", "synthetic", *columns]))
        have = pq.read_schema(f.path).names
        df = pq.read_table(f.path, columns=[c for c in want if c in have]).to_pandas()
    df = check_table(df, "trajectories", source=src, sort=False)
    for k, v in f.partition.items():
        if len(df) and not (df[k] == v).all():
            row = int(np.flatnonzero((df[k] != v).to_numpy())[0])
            raise SchemaError(f"expected {k} = '{v}' (its folder), got '{df[k].iloc[row]}'",
                              source=src, item=f"row {row}", field=k)
    trials = None
    if f.trials_table is not None:
        trials = check_table(read_table(f.trials_table)[0], "trials", source=str(f.trials_table),
                             sort=False)
    return df, trials


def read_dataset(folder: str | Path) -> tuple[pd.DataFrame, pd.DataFrame | None, dict[str, Any]]:
    """The whole dataset in memory (as :func:`~snap_behav.io.tables.read_trajectories` reads one
    file): samples, trials (None unless every file has one), metadata.

    Raises
    ------
    SchemaError
        Any file's schema check, or a trial present in two files (naming both).
    """
    files, meta = list_dataset(folder)
    parts, tparts, seen = [], [], {}
    for f in files:
        s, t = read_dataset_file(f)
        for k in s[list(KEY)].drop_duplicates().itertuples(index=False, name=None):
            if k in seen:
                raise SchemaError(f"trial {dict(zip(KEY, k, strict=True))} is also in "
                                  f"{seen[k]}; expected each trial in one file only",
                                  source=f.path, field="trial")
            seen[k] = str(f.path)
        parts.append(s)
        tparts.append(t)
    samples = pd.concat(parts, ignore_index=True)
    trials = (pd.concat(tparts, ignore_index=True) if all(t is not None for t in tparts)
              else None)
    return samples, trials, meta


class DatasetWriter:
    """Write a dataset in pieces (each piece whole trials), with bounded memory.

    Use inside :func:`snap_behav.io.safe.atomic_dir` (the folder appears when complete) or via
    :func:`write_dataset`. Pieces are split by partition and into files of at most
    ``trials_per_file`` trials; :meth:`close` writes the manifest.

    Parameters
    ----------
    folder
        The (temporary) dataset folder.
    metadata
        Table metadata, stored in every file and in the manifest.
    trials_per_file
        Most trials in one file.
    """

    def __init__(self, folder: str | Path, metadata: dict[str, Any] | None = None,
                 trials_per_file: int = DEFAULT_TRIALS_PER_FILE) -> None:
        if int(trials_per_file) < 1:
            raise UsageError(f"trials per file: expected >= 1, got {trials_per_file}")
        self.folder = Path(folder)
        self.metadata = dict(metadata or {})
        self.trials_per_file = int(trials_per_file)
        self._count: dict[tuple, int] = {}
        self._files: list[dict[str, Any]] = []
        self._seen: set[int] = set()

    def add(self, samples: pd.DataFrame, trials: pd.DataFrame | None = None,
            source: str = "<table>") -> None:
        """Write the trials of ``samples`` (and their rows of ``trials``).

        Raises
        ------
        SchemaError
            A schema check, or a trial already written by an earlier piece.
        """
        samples = check_table(samples, "trajectories", source=source)
        if trials is not None:
            trials = check_table(trials, "trials", source=source)
        if not len(samples):
            return
        keys = samples[list(KEY)]
        change = np.zeros(len(samples), dtype=bool)
        change[0] = True
        for c in KEY:  # a new trial where any key column changes (codes, not an object array)
            codes = pd.factorize(keys[c], sort=False)[0]
            change[1:] |= codes[1:] != codes[:-1]
        starts = np.append(np.flatnonzero(change), len(samples))
        tkeys = keys.iloc[starts[:-1]].reset_index(drop=True)
        for k in tkeys.itertuples(index=False, name=None):
            h = hash(k)
            if h in self._seen:
                raise SchemaError(f"trial {dict(zip(KEY, k, strict=True))} was written "
                                  "already; expected each trial in one piece only",
                                  source=source, field="trial")
            self._seen.add(h)
        cols = [tkeys[c].astype(str) for c in PARTITIONS]
        part = cols[0].str.cat(cols[1:], sep="\x00").to_numpy(dtype=object)
        trial_of = np.repeat(np.arange(len(tkeys)), np.diff(starts))
        order = np.argsort(part, kind="stable")
        for name in dict.fromkeys(part[order]):
            idx = np.flatnonzero(part == name)
            values = tuple(tkeys.loc[idx[0], list(PARTITIONS)])
            for lo in range(0, len(idx), self.trials_per_file):
                sel = idx[lo:lo + self.trials_per_file]
                rows = np.flatnonzero(np.isin(trial_of, sel))  # sel ascending: same order
                chunk = samples.iloc[rows].reset_index(drop=True)
                self._write(values, chunk, tkeys.iloc[sel], trials)

    def _write(self, values: tuple, chunk: pd.DataFrame, tkeys: pd.DataFrame,
               trials: pd.DataFrame | None) -> None:
        n = self._count.get(values, 0)
        self._count[values] = n + 1
        rel = f"{partition_folder(values)}/part-{n:05d}.parquet"
        path = inside(self.folder, rel)
        write_table(chunk, path, self.metadata)
        if trials is not None:
            sub = trials.merge(tkeys, on=list(KEY), how="inner")
            write_table(sub, _trials_of(path), self.metadata)
        self._files.append({"path": rel, "rows": len(chunk), "trials": len(tkeys)})

    def close(self) -> Path:
        """Write the manifest; the folder."""
        doc = {"format": _FORMAT, "kind": "trajectories", "partitioning": list(PARTITIONS),
               "trials_per_file": self.trials_per_file, "metadata": self.metadata,
               "files": sorted(self._files, key=lambda r: r["path"])}
        (self.folder / MANIFEST).write_text(json.dumps(doc, indent=1, sort_keys=True,
                                                       default=str) + "\n", encoding="utf-8")
        return self.folder


def write_dataset(samples: pd.DataFrame, folder: str | Path, trials: pd.DataFrame | None = None,
                  metadata: dict[str, Any] | None = None, *,
                  trials_per_file: int = DEFAULT_TRIALS_PER_FILE) -> Path:
    """Check and write a trajectories table (and its trials table) as a dataset folder.

    The folder appears only when complete and replaces an earlier output whole
    (:func:`~snap_behav.io.safe.atomic_dir`); same table, same bytes.
    """
    folder = Path(folder)
    with atomic_dir(folder) as tmp:
        w = DatasetWriter(tmp, metadata, trials_per_file)
        w.add(samples, trials, source=str(folder))
        w.close()
    return folder


def iter_dataset(folder: str | Path) -> Iterator[tuple[DatasetFile, pd.DataFrame]]:
    """Each file of a dataset with its checked samples, one at a time (bounded memory)."""
    files, _ = list_dataset(folder)
    for f in files:
        yield f, read_dataset_file(f)[0]
