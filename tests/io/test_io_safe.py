"""Safe output names and atomic files."""

from __future__ import annotations

import pytest

from snap_behav.errors import UnsafePathError
from snap_behav.io.safe import atomic_dir, inside, safe_child, safe_filename, write_text_atomic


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
