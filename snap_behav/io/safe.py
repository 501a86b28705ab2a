"""Safe output: atomic writes and file names built from data that cannot leave their folder."""

from __future__ import annotations

import contextlib
import json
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


#: Written into every folder :func:`atomic_dir` makes; only such a folder (or an empty one) is
#: ever replaced, so ``--out .`` or ``--out ~/thesis`` cannot delete a user's files.
OUTPUT_MARKER = ".snap-behav-output"


def check_replaceable(path: str | Path) -> None:
    """Refuse to replace ``path`` unless it is absent, an empty folder or an earlier output.

    Raises
    ------
    UnsafePathError
        ``path`` is a file, or a folder with content that snap-behav did not write.
    """
    path = Path(path)
    if not path.exists():
        return
    if not path.is_dir():
        raise UnsafePathError(f"{path}: the output folder is an existing file; name a folder")
    if (path / OUTPUT_MARKER).is_file() or not any(path.iterdir()) or _older_output(path):
        return
    raise UnsafePathError(f"{path}: the output folder exists and holds files snap-behav did not "
                          f"write (no {OUTPUT_MARKER}); name a new or empty folder, or one an "
                          "earlier run wrote (it is replaced whole)")


def _older_output(path: Path) -> bool:
    """A report folder written before the marker existed: its manifest names a snap-behav
    command."""
    manifest = path / "manifest.json"
    if not manifest.is_file():
        return False
    try:
        command = json.loads(manifest.read_text(encoding="utf-8")).get("command", "")
    except (ValueError, OSError, AttributeError):
        return False
    return isinstance(command, str) and command.startswith("snap-behav ")


@contextlib.contextmanager
def atomic_dir(path: str | Path) -> Iterator[Path]:
    """Yield a temporary folder beside ``path``; it replaces ``path`` only when the block succeeds.

    An interrupted or failed run leaves no ``path`` (and no temporary folder). The new folder
    replaces the old one whole, so no file of an earlier run is left beside the new ones; an
    existing ``path`` that snap-behav did not write is refused first (:func:`check_replaceable`).
    """
    path = Path(path)
    check_replaceable(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{path.name}.", suffix=".partial", dir=path.parent))
    os.chmod(tmp, 0o777 & ~_umask())  # mkdtemp makes 0700
    try:
        (tmp / OUTPUT_MARKER).write_text("written by snap-behav; this folder is replaced whole "
                                         "when a run writes here again\n")
        yield tmp
        check_replaceable(path)
        if path.exists():
            shutil.rmtree(path)
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            shutil.rmtree(tmp, ignore_errors=True)
