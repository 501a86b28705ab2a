"""Read human log files (CSV/TSV, Parquet, JSON Lines) into raw DataFrames; expand globs.

Readers never drop a row: the number of rows returned is the number of data rows in the file,
which is what the import's row accounting counts as *read*. Anything a reader cannot parse at all
(a corrupt Parquet file, a CSV with a malformed quote, bad UTF-8) raises :class:`InputError`
naming the file.
"""

from __future__ import annotations

import contextlib
import glob
import io
from pathlib import Path

import pandas as pd

from snap_behav.errors import InputError

FORMATS = {
    ".csv": "csv", ".txt": "csv", ".tsv": "tsv", ".tab": "tsv",
    ".parquet": "parquet", ".pq": "parquet", ".jsonl": "jsonl", ".ndjson": "jsonl",
}
#: Compressed text logs, told by their last extension (``P01.csv.gz``, ``log.tsv.zst``); the
#: extension before it gives the format. Parquet compresses inside the file and is not accepted
#: compressed again.
COMPRESSIONS = {".gz": "gzip", ".gzip": "gzip", ".zst": "zstd", ".zstd": "zstd"}
#: Limits on a compressed log (issue "Hostile and careless input"): bytes it may inflate to, and
#: the inflation ratio above 1 MiB (a gzip or zstd bomb stops with one line, never fills memory).
MAX_INFLATED_BYTES = 4 << 30
MAX_RATIO = 200

_NAMES = {"csv": "CSV", "tsv": "TSV", "parquet": "Parquet", "jsonl": "JSON Lines"}


def expand_files(specs: list[str | Path]) -> list[Path]:
    """Expand file names and glob patterns (``logs/*.csv``, ``logs/**/P*.tsv``) in order given.

    Each pattern's matches are sorted; a file named twice is read once. A pattern that matches
    nothing, or a missing file, raises :class:`InputError`.
    """
    out: list[Path] = []
    seen: set[Path] = set()
    for spec in specs:
        s = str(spec)
        if any(ch in s for ch in "*?["):
            matches = sorted(Path(p) for p in glob.glob(s, recursive=True) if Path(p).is_file())
            if not matches:
                raise InputError("glob pattern matches no file", source=s)
        else:
            p = Path(s)
            if not p.is_file():
                raise InputError("file not found", source=s)
            matches = [p]
        for p in matches:
            key = p.resolve()
            if key not in seen:
                seen.add(key)
                out.append(p)
    return out


def compression_of(path: Path) -> str | None:
    """``gzip`` / ``zstd`` for a compressed log (by its last extension), else None."""
    return COMPRESSIONS.get(Path(path).suffix.lower())


def detect_format(path: Path, declared: str = "auto") -> str:
    """The format of ``path``: ``declared`` unless ``auto``, else by extension (the extension
    before ``.gz`` / ``.zst`` for a compressed file)."""
    path = Path(path)
    packed = compression_of(path)
    if declared != "auto":
        fmt = declared
    else:
        suffix = Path(path.stem).suffix if packed else path.suffix
        fmt = FORMATS.get(suffix.lower())
        if fmt is None:
            raise InputError(f"cannot tell the format from the extension '{suffix}'; expected one "
                             f"of {sorted(FORMATS)} (optionally + {sorted(COMPRESSIONS)}) or set "
                             "'format' in the mapping", source=path)
    if packed and fmt == "parquet":
        raise InputError(f"a {packed}-compressed Parquet file is not accepted (Parquet compresses "
                         "its own columns); give the .parquet file", source=path)
    return fmt


class _Inflating(io.RawIOBase):
    """A compressed file read as its inflated bytes, stopped (one-line :class:`InputError`) past
    :data:`MAX_INFLATED_BYTES` or the :data:`MAX_RATIO` inflation ratio."""

    def __init__(self, path: Path, codec: str):
        import pyarrow as pa

        self.path = path
        self.packed = max(path.stat().st_size, 1)
        self.stream = pa.CompressedInputStream(pa.OSFile(str(path), "rb"), codec)
        self.total = 0

    def readable(self) -> bool:
        """Always True: the wrapper is readable."""
        return True

    def readinto(self, buffer) -> int:
        """Fill ``buffer`` with inflated bytes; :class:`InputError` on a bad or oversized stream."""
        try:
            data = self.stream.read(len(buffer))
        except (OSError, ValueError) as exc:  # pyarrow.ArrowInvalid / ArrowIOError among them
            raise InputError(f"cannot be decompressed: {' '.join(str(exc).split())[:200]}",
                             source=self.path) from None
        n = len(data)
        self.total += n
        if self.total > MAX_INFLATED_BYTES or (
                self.total > (1 << 20) and self.total > MAX_RATIO * self.packed):
            raise InputError(f"inflates to more than {min(self.total, MAX_INFLATED_BYTES)} bytes "
                             f"from {self.packed}; at most {MAX_INFLATED_BYTES} bytes and a ratio "
                             f"of {MAX_RATIO} are accepted", source=self.path)
        buffer[:n] = data
        return n

    def close(self) -> None:
        """Close the decompressing stream and this wrapper."""
        if not self.closed:
            self.stream.close()
        super().close()


class _SkipComments(io.TextIOBase):
    """Text lines of ``stream`` without those that start with ``prefix`` (after blanks)."""

    def __init__(self, stream, prefix: str):
        self.stream, self.prefix, self.rest = stream, prefix, ""

    def readable(self) -> bool:
        """Always True: the wrapper is readable."""
        return True

    def _line(self) -> str:
        while True:
            line = self.stream.readline()
            if not line or not line.lstrip(" \t").startswith(self.prefix):
                return line

    def read(self, size: int | None = -1) -> str:
        """Up to ``size`` characters (all if negative or None) of the text, comments left out."""
        parts, have = [self.rest], len(self.rest)
        while size is None or size < 0 or have < size:
            line = self._line()
            if not line:
                break
            parts.append(line)
            have += len(line)
        text = "".join(parts)
        if size is None or size < 0:
            self.rest = ""
            return text
        self.rest = text[size:]
        return text[:size]

    def readline(self, size: int | None = -1) -> str:
        """The next line of the text without comment lines (``size`` is ignored)."""
        if self.rest:
            head, nl, tail = self.rest.partition("\n")
            if nl:
                self.rest = tail
                return head + nl
            self.rest = ""
            return head + self._line()
        return self._line()

    def close(self) -> None:
        """Close the wrapped stream and this wrapper."""
        self.stream.close()
        super().close()


def _open_text(path: Path, comment: str | None):
    """A text stream of ``path`` (inflated if compressed; comment lines dropped), or the path
    itself when neither applies (pandas reads it fastest)."""
    codec = compression_of(path)
    if codec is None and not comment:
        return contextlib.nullcontext(path)
    raw = _Inflating(path, codec) if codec else open(path, "rb")  # noqa: SIM115 - closed below
    text = io.TextIOWrapper(io.BufferedReader(raw, 1 << 20) if codec else raw,
                            encoding="utf-8", newline="")
    return contextlib.closing(_SkipComments(text, comment) if comment else text)


#: Texts read as missing in a CSV/TSV number column (pandas' defaults). An id column treats only
#: the empty cell as missing: ``NA``, ``null`` and ``None`` are ids like any other.
NUMBER_NA = ["", "#N/A", "#N/A N/A", "#NA", "-1.#IND", "-1.#QNAN", "-NaN", "-nan", "1.#IND",
             "1.#QNAN", "<NA>", "N/A", "NA", "NULL", "NaN", "None", "n/a", "nan", "null"]


def read_log(path: Path, fmt: str = "auto", delimiter: str | None = None,
             text_columns: tuple[str, ...] | list[str] = (), *,
             names: tuple[str, ...] | list[str] | None = None,
             comment: str | None = None) -> pd.DataFrame:
    """Read one log file into a DataFrame of its raw columns (one row per data row).

    CSV/TSV are read with pandas' C parser. The ``text_columns`` (the id columns: subject, task,
    event) are read as text, exactly as written: ``007``, ``07`` and ``7`` stay three ids, and
    ``NA`` / ``null`` / ``None`` are ids (only an empty cell is missing). The other columns' types
    are inferred (a column with a stray text value stays text and is flagged per row by
    validation). Parquet via pyarrow; JSON Lines via ``pandas.read_json(lines=True)`` (JSON
    types are kept: a JSON string id stays text).

    Parameters
    ----------
    delimiter
        One character, or ``whitespace`` (runs of blanks and tabs); default ``,`` (``\\t`` for
        TSV).
    names
        The file has no header line: these are its column names, in order (the file must have
        exactly as many columns).
    comment
        Lines starting with this prefix (after blanks) are not data rows (CSV/TSV, JSON Lines).

    Files ending in ``.gz`` / ``.zst`` are inflated as they are read, within
    :data:`MAX_INFLATED_BYTES` and :data:`MAX_RATIO`.
    """
    fmt = detect_format(path, fmt)
    try:
        if fmt in ("csv", "tsv"):
            return _read_delimited(path, fmt, delimiter, text_columns, names, comment)
        if fmt == "parquet":
            try:
                return pd.read_parquet(path)
            except KeyError as exc:  # pyarrow's pandas_compat on a damaged 'pandas' block
                raise InputError(f"its pandas metadata lacks the key {exc}; expected a Parquet "
                                 "file as pandas or pyarrow write it", source=path,
                                 field="metadata") from None
        if fmt == "jsonl":
            if path.stat().st_size == 0:
                return pd.DataFrame()
            with _open_text(path, comment) as src:
                if not isinstance(src, Path):
                    text = src.read()
                    if not text.strip():
                        return pd.DataFrame()
                    src = io.StringIO(text)
                return _scalars_only(pd.read_json(src, lines=True, dtype=False), path)
    except InputError:
        raise
    except (pd.errors.ParserError, UnicodeDecodeError, ValueError, OSError, TypeError,
            OverflowError) as exc:
        msg = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise InputError(f"cannot be read as {_NAMES[fmt]}: {msg}", source=path) from None
    except Exception as exc:  # pyarrow raises its own types for corrupt Parquet files
        if type(exc).__module__.startswith("pyarrow"):
            raise InputError(f"cannot be read as {_NAMES[fmt]}: {exc}", source=path) from None
        raise
    raise InputError(f"unknown format {fmt!r}", source=path)


def _scalars_only(df: pd.DataFrame, path: Path) -> pd.DataFrame:
    """Refuse a JSON Lines value that is an array or object (a log cell holds one value)."""
    for col in df.columns:
        if df[col].dtype != object:
            continue
        nested = df[col].map(lambda v: isinstance(v, list | dict)).to_numpy(dtype=bool)
        if nested.any():
            row = int(nested.argmax())
            kind = "an array" if isinstance(df[col].iat[row], list) else "an object"
            raise InputError(f"expected a JSON string, number or null, got {kind}",
                             source=path, item=f"row {row + 1}", field=str(col))
    return df


def _read_delimited(path: Path, fmt: str, delimiter: str | None, text_columns,
                    names, comment: str | None) -> pd.DataFrame:
    if delimiter == "whitespace":
        sep = r"\s+"
    else:
        sep = delimiter or ("\t" if fmt == "tsv" else ",")
    if names is None:
        try:
            with _open_text(path, comment) as src:
                header = list(pd.read_csv(src, sep=sep, nrows=0).columns)
        except pd.errors.EmptyDataError:
            return pd.DataFrame()
        labels = header
    else:
        try:
            with _open_text(path, comment) as src:
                first = pd.read_csv(src, sep=sep, header=None, nrows=1, dtype=str,
                                    keep_default_na=False)
        except pd.errors.EmptyDataError:
            return pd.DataFrame(columns=list(names))
        if first.shape[1] != len(names):
            raise InputError(f"the first data row has {first.shape[1]} columns; the mapping's "
                             f"'names' lists {len(names)} ({list(names)})", source=path,
                             item="row 1", field="names")
        labels = list(range(len(names)))
        header = list(names)
    ids = {lab for lab, name in zip(labels, header, strict=True) if name in set(text_columns)}
    na = {lab: ([""] if lab in ids else NUMBER_NA) for lab in labels}
    try:
        with _open_text(path, comment) as src:
            df = pd.read_csv(src, sep=sep, dtype=dict.fromkeys(ids, str), keep_default_na=False,
                             na_values=na, header=None if names is not None else "infer")
    except pd.errors.EmptyDataError:
        return pd.DataFrame(columns=header if names is not None else None)
    if names is not None:
        if df.shape[1] != len(names):  # pragma: no cover - pandas refuses ragged rows first
            raise InputError(f"the file has {df.shape[1]} columns; the mapping's 'names' lists "
                             f"{len(names)}", source=path, field="names")
        df.columns = list(names)
    return df
