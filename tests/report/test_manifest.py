"""manifest.json: hashes, fixed time, same inputs -> same bytes."""

from __future__ import annotations

import hashlib
import json
from datetime import UTC, datetime

from snap_behav import __version__
from snap_behav.report.manifest import DEFAULT_TIME, InputRecord, Manifest, fixed_time


def _manifest(path):
    return Manifest(command="c", seeds={"seed": 1}, parameters={"a": (1, 2)},
                    inputs=(InputRecord.from_file("humans", path, synthetic=True),),
                    flags={"human_synthetic": True})


def test_manifest_records_hash_version_and_flags(tmp_path):
    f = tmp_path / "x.parquet"
    f.write_bytes(b"abc")
    data = json.loads(_manifest(f).write(tmp_path / "m.json").read_text())
    assert data["inputs"][0]["sha256"] == hashlib.sha256(b"abc").hexdigest()
    assert data["inputs"][0]["synthetic"] is True
    assert data["version"] == __version__
    assert data["seeds"] == {"seed": 1}
    assert data["parameters"] == {"a": [1, 2]}
    assert data["created"] == DEFAULT_TIME.isoformat()


def test_same_inputs_same_bytes(tmp_path):
    f = tmp_path / "x.parquet"
    f.write_bytes(b"abc")
    a = _manifest(f).write(tmp_path / "a.json").read_bytes()
    b = _manifest(f).write(tmp_path / "b.json").read_bytes()
    assert a == b
    f.write_bytes(b"abd")
    assert _manifest(f).write(tmp_path / "c.json").read_bytes() != a


def test_source_date_epoch_sets_the_time(monkeypatch):
    monkeypatch.setenv("SOURCE_DATE_EPOCH", "86400")
    assert fixed_time() == datetime(1970, 1, 2, tzinfo=UTC)
    monkeypatch.setenv("SOURCE_DATE_EPOCH", "not a number")
    assert fixed_time() == DEFAULT_TIME
