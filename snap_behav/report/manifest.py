"""``manifest.json``: what a report was built from, so anyone can rebuild it byte for byte.

The manifest records the package version, the seeds, every parameter, the sha256 of each input
file, whether each side of the comparison is synthetic or a stand-in, and one *fixed* timestamp.
The timestamp is not the wall clock: it is ``SOURCE_DATE_EPOCH`` when set (the reproducible-builds
convention) and otherwise :data:`DEFAULT_TIME`, so two runs with the same inputs and seed write
the same manifest, and the PDF's ``CreationDate`` is taken from it.
"""

from __future__ import annotations

import hashlib
import json
import os
from dataclasses import asdict, dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from snap_behav import __version__
from snap_behav.io.jsonable import json_default
from snap_behav.io.safe import write_text_atomic

#: Fixed report time used when ``SOURCE_DATE_EPOCH`` is not set (reproducible outputs).
DEFAULT_TIME = datetime(2026, 1, 1, tzinfo=UTC)


def fixed_time() -> datetime:
    """The report's fixed time: ``SOURCE_DATE_EPOCH`` (seconds, UTC) or :data:`DEFAULT_TIME`."""
    raw = os.environ.get("SOURCE_DATE_EPOCH", "").strip()
    if raw.isdigit():
        return datetime.fromtimestamp(int(raw), tz=UTC)
    return DEFAULT_TIME


def sha256_file(path: str | Path, chunk: int = 1 << 20) -> str:
    """Hex sha256 of a file's bytes (of a dataset folder: of its files' paths and bytes, in
    sorted order)."""
    h = hashlib.sha256()
    if Path(path).is_dir():
        for f in sorted(p for p in Path(path).rglob("*") if p.is_file()
                        and p.name != ".snap-behav-output"):
            h.update(f.relative_to(path).as_posix().encode() + b"\x00")
            h.update(sha256_file(f, chunk).encode())
        return h.hexdigest()
    with open(path, "rb") as fh:
        while block := fh.read(chunk):
            h.update(block)
    return h.hexdigest()


@dataclass(frozen=True)
class InputRecord:
    """One input of a report: a file (hashed) or a generated table (described).

    Parameters
    ----------
    role
        What it is in the comparison (``humans``, ``agents``, ``layout deepmind`` ...).
    path
        Where it was read from, as the user gave it (or ``None`` for generated data).
    sha256
        Hash of the file's bytes (or of the generated table's Parquet file).
    synthetic
        True when the data were generated (synthetic humans), never for real logs or agents.
    note
        One line a reader needs (e.g. ``"simulated by snap-behav, 100 agents, seed 0"``).
    """

    role: str
    path: str | None
    sha256: str | None
    synthetic: bool = False
    note: str = ""

    @classmethod
    def from_file(cls, role: str, path: str | Path, *, synthetic: bool = False,
                  note: str = "", shown_as: str | None = None) -> InputRecord:
        """Hash ``path``; ``shown_as`` replaces the recorded path (e.g. a shipped resource name)."""
        return cls(role, shown_as or str(path), sha256_file(path), synthetic, note)


@dataclass(frozen=True)
class Manifest:
    """Everything a report depends on (see module docstring)."""

    command: str
    seeds: dict[str, int]
    parameters: dict[str, Any]
    inputs: tuple[InputRecord, ...]
    flags: dict[str, Any]
    created: datetime = field(default_factory=fixed_time)
    version: str = __version__

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-ready dict (keys sorted when written)."""
        return {
            "package": "snap-behav",
            "version": self.version,
            "command": self.command,
            "created": self.created.isoformat(),
            "created_note": "fixed time (SOURCE_DATE_EPOCH or the package default), not the "
                            "wall clock, so identical inputs give identical outputs",
            "seeds": dict(self.seeds),
            "parameters": self.parameters,
            "inputs": [asdict(r) for r in self.inputs],
            "flags": self.flags,
        }

    def write(self, path: str | Path) -> Path:
        """Write ``manifest.json`` atomically (sorted keys, 2-space indent, trailing newline)."""
        text = json.dumps(self.to_dict(), indent=2, sort_keys=True, default=json_default) + "\n"
        return write_text_atomic(path, text)
