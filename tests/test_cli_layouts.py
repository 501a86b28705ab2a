"""``snap-behav layouts list|show``: output, --help with examples, one-line errors, exit 1."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from snap_behav.cli import main


def test_list_shows_every_shipped_layout(capsys):
    assert main(["layouts", "list"]) == 0
    out = capsys.readouterr().out
    lines = {ln.split()[0]: ln for ln in out.splitlines() if ln.strip()}
    assert set(lines) >= {"fourroom", "antmaze", "deepmind", "fep"}
    assert "T1,T2,T3,T4,T5" in lines["deepmind"] and "D20,D40,D60,D80" in lines["antmaze"]
    assert "[stand-in]" in lines["fep"] and "[stand-in]" not in lines["deepmind"]
    assert "599 free cells" in lines["deepmind"]


@pytest.mark.parametrize("args", [["layouts", "show", "fep", "--task", "T3"],
                                  ["layouts", "show", "antmaze"]])
def test_show_writes_a_png(tmp_path, capsys, args):
    out = tmp_path / "fig.png"
    assert main([*args, "--out", str(out)]) == 0
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert capsys.readouterr().out.strip() == str(out)


def test_show_accepts_a_layout_file_with_options(tmp_path):
    doc = {"type": "FeatureCollection", "features": [
        {"type": "Feature", "properties": {"role": "walkable"}, "geometry": {
            "type": "Polygon", "coordinates": [[[0, 0], [6, 0], [6, 3], [0, 3], [0, 0]]]}}]}
    plan = tmp_path / "plan.geojson"
    plan.write_text(json.dumps(doc))
    out = tmp_path / "plan.svg"
    assert main(["layouts", "show", str(plan), "-o", "door_depth=0.4", "--out", str(out)]) == 0
    assert out.read_text().lstrip().startswith("<?xml")


@pytest.mark.parametrize("cmd", [["layouts", "--help"], ["layouts", "list", "--help"],
                                 ["layouts", "show", "--help"]])
def test_help(cmd, capsys):
    assert main(cmd) == 0
    out = capsys.readouterr().out
    assert "Usage" in out
    if cmd[-2] != "layouts":
        assert "snap-behav layouts" in out.split("Usage", 1)[1]  # an example


@pytest.mark.parametrize("args, message", [
    (["layouts", "show", "nowhere", "--out", "x.png"], "neither a shipped layout"),
    (["layouts", "show", "deepmind", "--task", "T9", "--out", "x.png"], "has no task 'T9'"),
    (["layouts", "show", "deepmind", "-o", "height", "--out", "x.png"], "expects KEY=VALUE"),
    (["layouts", "show", "deepmind"], "Missing parameter: out"),
    (["layouts", "frobnicate"], "No such command"),
])
def test_errors_are_one_line_and_exit_1(args, message, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(args) == 1
    err = capsys.readouterr().err.strip()
    assert message in err and len(err.splitlines()) == 1 and err.startswith("error:")


def test_bad_layout_file_error_through_the_console_script(tmp_path):
    bad = tmp_path / "ragged.txt"
    bad.write_text("#####\n#...#\n###\n")
    exe = Path(sys.executable).with_name("snap-behav")
    proc = subprocess.run([str(exe), "layouts", "show", str(bad), "--out",
                           str(tmp_path / "x.png")], capture_output=True, text=True, cwd=tmp_path)
    assert proc.returncode == 1
    assert proc.stderr.count("\n") == 1 and "Traceback" not in proc.stderr
    assert "ragged.txt: line 3: ragged row" in proc.stderr


def test_show_draws_a_tasks_trajectories_and_names_a_missing_task(tmp_path, capsys):
    traj = tmp_path / "a.parquet"
    assert main(["simulate", "--layout", "fourroom", "--tasks", "T1", "--n", "2", "--seed", "0",
                 "--out", str(traj), "--quiet"]) == 0
    png = tmp_path / "t1.png"
    assert main(["layouts", "show", "fourroom", "--task", "T1", "--trajectories", str(traj),
                 "--out", str(png)]) == 0
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # a plain show of the same task draws another picture (no paths)
    plain = tmp_path / "plain.png"
    assert main(["layouts", "show", "fourroom", "--task", "T1", "--out", str(plain)]) == 0
    assert plain.read_bytes() != png.read_bytes()
    capsys.readouterr()
    assert main(["layouts", "show", "fourroom", "--task", "T2", "--trajectories", str(traj),
                 "--out", str(tmp_path / "t2.png")]) == 1
    err = capsys.readouterr().err
    assert "no trips of layout 'fourroom' task 'T2'; the table holds fourroom T1" in err
    assert not (tmp_path / "t2.png").exists()
    assert main(["layouts", "show", "fourroom", "--trajectories", str(traj),
                 "--out", str(tmp_path / "x.png")]) == 1
    assert "give --task too" in capsys.readouterr().err
