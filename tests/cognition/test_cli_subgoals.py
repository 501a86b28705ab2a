"""``snap-behav subgoals`` and the cognition figures."""

from __future__ import annotations

import csv

import numpy as np

from snap_behav.cli import main
from snap_behav.plots.cognition import save_subgoal_figure
from snap_behav.spatial.grid import GridMap


def test_subgoals_command_writes_the_table_and_same_seed_gives_same_bytes(tmp_path):
    a, b = tmp_path / "a.csv", tmp_path / "b.csv"
    assert main(["subgoals", "--layout", "fourroom", "--k", "10", "--seed", "3",
                 "--out", str(a)]) == 0
    assert main(["subgoals", "--layout", "fourroom", "--k", "10", "--seed", "3",
                 "--out", str(b)]) == 0
    assert a.read_bytes() == b.read_bytes()
    rows = list(csv.DictReader(a.open()))
    assert len(rows) == 10
    assert list(rows[0]) == ["x", "y", "cell", "row", "col", "cluster", "entropy"]
    assert sorted(int(r["cluster"]) for r in rows) == list(range(10))
    for r in rows:  # a cell centre, on the 1 m grid
        assert float(r["x"]) % 1.0 == 0.5 and float(r["entropy"]) > 0
    assert not list(tmp_path.glob(".*.tmp"))  # atomic write leaves no temp file


def test_subgoals_command_draws_figure_4(tmp_path):
    out, png = tmp_path / "s.csv", tmp_path / "s.png"
    assert main(["subgoals", "--layout", "fourroom", "--k", "6", "--method", "sr-options",
                 "--out", str(out), "--plot", str(png)]) == 0
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_subgoals_command_rejects_bad_input(tmp_path, capsys):
    out = tmp_path / "x.csv"
    assert main(["subgoals", "--layout", "fourroom", "--k", "0", "--out", str(out)]) == 1
    assert "--k" in capsys.readouterr().err
    assert main(["subgoals", "--layout", "fourroom", "--k", "3", "--method", "centroid",
                 "--out", str(out)]) == 1
    assert "--method" in capsys.readouterr().err
    assert main(["subgoals", "--layout", "no-such-layout", "--k", "3", "--out", str(out)]) == 1
    assert not out.exists()


def test_subgoal_figure_is_byte_stable(tmp_path):
    grid = GridMap(np.ones((6, 8), dtype=bool))
    values = np.linspace(0.0, 1.0, grid.n_free)
    paths = [tmp_path / "f1.png", tmp_path / "f2.png"]
    for p in paths:
        save_subgoal_figure(p, grid, values, entropy_xy=grid.xy_of_state([3, 20]),
                            options_xy=grid.xy_of_state([5]), arr_values=values[::-1],
                            arr_target=(0.5, 0.5), edges=[(0, 1, 2.0)])
    assert paths[0].read_bytes() == paths[1].read_bytes()
