"""Safe output: atomic writes and file names built from data that cannot leave their folder."""

from __future__ import annotations

import contextlib
import os
import re
import shutil
import tempfile
from collections.abc import Iterator
from pathlib import Path

from snap_behav.errors import UnsafePathError


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


_BAD = re.compile(r"[^A-Za-z0-9._-]+")


def safe_filename(*values: object, suffix: str = "") -> str:
    """Build one file name from data values (participant, task ids ...).

    Every character outside ``[A-Za-z0-9._-]`` becomes ``_``, separators included, and leading
    dots are stripped, so the result is a single plain name: ``'../../etc/x'`` -> ``'etc_x'``.
    """
    parts = []
    for v in values:
        s = _BAD.sub("_", str(v)).strip("._") or "_"
        parts.append(s)
    name = "_".join(parts) + suffix
    if name in {"", ".", ".."}:
        name = "_"
    return name


def safe_child(folder: str | Path, *values: object, suffix: str = "") -> Path:
    """Path of a file named from data values inside ``folder``; refuses anything that escapes it."""
    folder = Path(folder).resolve()
    path = (folder / safe_filename(*values, suffix=suffix)).resolve()
    if path.parent != folder:
        raise UnsafePathError(f"refusing path {path}: it is not inside {folder}")
    return path


def inside(folder: str | Path, path: str | Path) -> Path:
    """Resolve ``path`` relative to ``folder`` and refuse it unless it stays inside ``folder``."""
    folder = Path(folder).resolve()
    p = (folder / path).resolve()
    if p != folder and folder not in p.parents:
        raise UnsafePathError(f"refusing path {path}: it leaves the output folder {folder}")
    return p


@contextlib.contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; rename it onto ``path`` if the block succeeds."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes 0600; give the file normal permissions
    tmp_path = Path(tmp)
    try:
        yield tmp_path
        os.replace(tmp_path, path)
    finally:
        if tmp_path.exists():
            tmp_path.unlink()


def write_text_atomic(path: str | Path, text: str) -> Path:
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding="utf-8")
    return Path(path)


@contextlib.contextmanager
def atomic_dir(path: str | Path) -> Iterator[Path]:
    """Yield a temporary folder beside ``path``; it replaces ``path`` only when the block succeeds.

    An interrupted or failed run leaves no ``path`` (and no temporary folder).
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{path.name}.", suffix=".partial", dir=path.parent))
    os.chmod(tmp, 0o777 & ~_umask())  # mkdtemp makes 0700
    try:
        yield tmp
        if path.exists():
            shutil.rmtree(path)
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            shutil.rmtree(tmp, ignore_errors=True)
