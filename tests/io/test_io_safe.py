"""Safe output names and atomic files."""

from __future__ import annotations

import pytest

from snap_behav.errors import UnsafePathError
from snap_behav.io.safe import (
    OUTPUT_MARKER,
    atomic_dir,
    inside,
    safe_child,
    safe_filename,
    write_text_atomic,
)


@pytest.mark.parametrize("value", ["../../etc/x", "/etc/passwd", "..", ".", "a/../../b",
                                   "..\\..\\win", "p 01\x00", ""])
def test_safe_child_never_leaves_the_folder(tmp_path, value):
    p = safe_child(tmp_path, value, "T1", suffix=".png")
    assert p.parent == tmp_path.resolve()
    assert "/" not in p.name and not p.name.startswith(".")


def test_safe_filename_examples():
    assert safe_filename("../../etc/x") == "etc_x"
    assert safe_filename("p01", "T3", suffix=".csv") == "p01_T3.csv"


def test_inside_refuses_escapes(tmp_path):
    with pytest.raises(UnsafePathError, match="leaves the output folder"):
        inside(tmp_path, "../../etc/x")
    assert inside(tmp_path, "sub/f.txt") == tmp_path.resolve() / "sub" / "f.txt"


def test_write_text_atomic_and_atomic_dir(tmp_path):
    p = write_text_atomic(tmp_path / "a" / "f.txt", "hello")
    assert p.read_text() == "hello"
    with pytest.raises(RuntimeError):
        with atomic_dir(tmp_path / "out") as d:
            (d / "partial.txt").write_text("x")
            raise RuntimeError("interrupted")
    assert not (tmp_path / "out").exists()
    assert [x.name for x in tmp_path.iterdir()] == ["a"]
    with atomic_dir(tmp_path / "out") as d:
        (d / "done.txt").write_text("y")
    assert (tmp_path / "out" / "done.txt").read_text() == "y"


def test_atomic_dir_replaces_only_its_own_output(tmp_path):
    """An earlier run's folder is replaced whole (no stale file stays); a folder of the user's
    own files, or a file, is refused before anything is written, and left untouched."""
    out = tmp_path / "out"
    with atomic_dir(out) as d:
        (d / "old_figure.png").write_text("1")
    with atomic_dir(out) as d:
        (d / "table.csv").write_text("2")
    assert sorted(p.name for p in out.iterdir()) == [OUTPUT_MARKER, "table.csv"]
    mine = tmp_path / "thesis"
    mine.mkdir()
    (mine / "chapter1.tex").write_text("precious")
    with pytest.raises(UnsafePathError, match="did not write"):
        with atomic_dir(mine) as d:
            pytest.fail("the block must not run")
    assert [p.name for p in mine.iterdir()] == ["chapter1.tex"]
    (tmp_path / "f.txt").write_text("x")
    with pytest.raises(UnsafePathError, match="existing file"):
        with atomic_dir(tmp_path / "f.txt"):
            pass
    empty = tmp_path / "empty"
    empty.mkdir()
    with atomic_dir(empty) as d:
        (d / "a.txt").write_text("3")
    assert (empty / "a.txt").exists()
    assert not list(tmp_path.glob(".*.partial"))


def test_a_report_folder_from_before_the_marker_is_still_replaceable(tmp_path):
    old = tmp_path / "old"
    old.mkdir()
    (old / "manifest.json").write_text('{"command": "snap-behav reproduce --out OUT"}')
    (old / "report.html").write_text("<html></html>")
    with atomic_dir(old) as d:
        (d / "report.html").write_text("new")
    assert (old / "report.html").read_text() == "new" and not (old / "manifest.json").exists()
    other = tmp_path / "other"
    other.mkdir()
    (other / "manifest.json").write_text('{"command": "some-other-tool"}')
    with pytest.raises(UnsafePathError):
        with atomic_dir(other):
            pass
