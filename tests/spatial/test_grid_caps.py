"""Grid caps (issue 20): a plan / resolution that would rasterise to an absurd number of cells is
refused up front, in one line naming the layout, the count, the cap and ``--max-cells``, before
any array is made (checked under an address-space limit), never an out-of-memory crash."""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
from shapely.geometry import box

from snap_behav.analysis.testing import noisy_walks
from snap_behav.catalog import load_venue
from snap_behav.cli import main
from snap_behav.io.tables import write_trajectories
from snap_behav.layouts.model import Layout
from snap_behav.spatial import grid as G
from snap_behav.spatial.grid import cell_cap, check_cells, rasterize
from tests.conftest import refused

ROOT = Path(__file__).resolve().parents[2]


def _plan(w: float, h: float, **meta) -> Layout:
    return Layout("big", box(0, 0, w, h), metadata=meta)


def test_a_plan_over_the_analysis_cap_is_refused_naming_count_cap_and_flag():
    msg = refused(rasterize, _plan(2500, 2000))
    assert msg == ("big: field 'extent': the plan spans 2,500 x 2,000 m, 5,000,000 cells of 1 m; "
                   "at most 4,000,000 are accepted for analysis (a smaller plan, or raise the "
                   "cap with --max-cells)")
    # a plan at the cap passes (checked without building its 4 M cells)
    assert check_cells(_plan(2000, 2000), 1.0) == (2000, 2000)


def test_the_cap_in_force_is_the_commands_and_it_is_restored():
    lay = _plan(40, 30)
    with cell_cap(1000, "simulate", "--max-cells"):
        assert "at most 1,000 are accepted for simulate" in refused(rasterize, lay)
        with cell_cap(5000):
            assert rasterize(lay).n_free == 1200
        assert "for simulate" in refused(rasterize, lay)
    assert rasterize(lay).n_free == 1200
    assert rasterize(lay, max_cells=1200).n_free == 1200
    assert "at most 1,199" in refused(rasterize, lay, max_cells=1199)


def test_fine_rasters_count_the_plan_in_metres_and_the_grid_in_cells():
    lay = _plan(100, 100)
    # 0.1 m over 100 x 100 m: 1 M grid cells, a 10,000 m^2 plan -- inside both limits
    assert check_cells(lay, 0.1) == (1000, 1000)
    with cell_cap(5000, "simulate"):
        assert "10,000 cells of 1 m; at most 5,000" in refused(check_cells, lay, 0.1)
    msg = refused(check_cells, lay, 0.001)
    assert msg == ("big: field 'cell_size': at 0.001 m cells the plan's grid would be 100,000 x "
                   "100,000 = 10,000,000,000 cells; at most 16,000,000 are built (expected a "
                   "coarser cell size)")
    # coarse cells count as themselves (a MAGELLAN town at 100 m per cell)
    assert check_cells(_plan(20_000, 20_000), 100.0) == (200, 200)


@pytest.mark.parametrize("cell", [0.0, -1.0, float("nan"), float("inf"), True, "1"])
def test_a_bad_cell_size_is_refused(cell):
    assert "field 'cell_size': expected a positive finite cell size" in refused(
        rasterize, _plan(10, 10), cell)


@pytest.mark.parametrize("extent", [[0, 0, float("inf"), 10], [0, 0, 1e300, 1e300], "big",
                                    [0, 0, 10], [0, 0, True, 10]])
def test_a_bad_or_huge_extent_in_metadata_is_refused(extent):
    msg = refused(rasterize, _plan(10, 10, extent=extent))
    assert "field 'metadata.extent'" in msg or "field 'extent'" in msg or \
        "field 'cell_size'" in msg, msg


def test_refusal_comes_before_any_allocation():
    # under a 1 GiB address-space limit a 20 km x 20 km plan (400 M cells at 1 m, ~6 GB of cell
    # centres) and a 1 mm grid of a 100 m plan (even with the cap raised) are refused in one
    # line each, with no MemoryError
    code = textwrap.dedent("""
        import resource
        from shapely.geometry import box
        from snap_behav.errors import LayoutError
        from snap_behav.layouts.model import Layout
        from snap_behav.spatial.grid import cell_cap, rasterize
        huge, fine = Layout("huge", box(0, 0, 20_000, 20_000)), Layout("fine", box(0, 0, 100, 100))
        resource.setrlimit(resource.RLIMIT_AS, (1 << 30, 1 << 30))
        for lay, cell, cap in ((huge, 1.0, None), (fine, 0.001, 10**9)):
            try:
                with cell_cap(cap or 4_000_000):
                    rasterize(lay, cell)
            except LayoutError as exc:
                print("REFUSED", exc)
    """)
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=120)
    assert res.returncode == 0, res.stderr[-2000:]
    lines = res.stdout.splitlines()
    assert lines[0].startswith("REFUSED huge: field 'extent': the plan spans 20,000 x 20,000 m, "
                               "400,000,000 cells of 1 m; at most 4,000,000"), lines
    assert lines[1].startswith("REFUSED fine: field 'cell_size': at 0.001 m cells the plan's "
                               "grid would be 100,000 x 100,000"), lines


# --- commands --------------------------------------------------------------------------------
def _big_geojson(tmp_path, side: float) -> str:
    feats = [{"type": "Feature", "properties": {"role": "walkable"},
              "geometry": {"type": "Polygon", "coordinates": [[[0, 0], [side, 0], [side, side],
                                                               [0, side], [0, 0]]]}}]
    p = tmp_path / "square.geojson"
    p.write_text(json.dumps({"type": "FeatureCollection", "features": feats}))
    (tmp_path / "square.tasks.yaml").write_text(
        f"tasks:\n  - {{id: T1, start: [1, 1], goal: [{side - 1:g}, {side - 1:g}]}}\n")
    return str(p)


def _one_line_refusal(capsys, rc: int, *expected: str) -> None:
    err = capsys.readouterr().err.strip()
    assert rc == 1, err
    assert len(err.splitlines()) == 1 and err.startswith("error: "), err
    for e in expected:
        assert e in err, err


def test_simulate_refuses_a_plan_over_its_lower_cap(tmp_path, capsys):
    plan = _big_geojson(tmp_path, 400.0)  # 160,000 m^2: fine for analysis, not for simulate
    out = tmp_path / "a.parquet"
    rc = main(["simulate", "--layout", plan, "--n", "1", "--out", str(out), "--quiet"])
    _one_line_refusal(capsys, rc, "square: field 'extent': the plan spans 400 x 400 m, 160,000 "
                      "cells of 1 m; at most 100,000 are accepted for simulate",
                      "--max-cells")
    assert not out.exists()
    assert G.MAX_SIMULATE_CELLS == 100_000 < 160_000 <= G.MAX_CELLS


def test_simulate_and_analyze_max_cells_flags(tmp_path, capsys):
    out = tmp_path / "a.parquet"
    plan = tmp_path / "fourroom"  # a folder: loaded afresh (the shipped venue keeps its grids,
    plan.mkdir()  # so whether it is refused would depend on what ran before in the process)
    for f in ("layout.txt", "tasks.yaml"):
        (plan / f).write_bytes((ROOT / "layouts" / "fourroom" / f).read_bytes())
    rc = main(["simulate", "--layout", str(plan), "--n", "1", "--max-cells", "100",
               "--out", str(out), "--quiet"])  # fourroom is 13 x 13 = 169 cells
    _one_line_refusal(capsys, rc, "field 'extent'", "169 cells of 1 m; at most 100 "
                      "are accepted for simulate")
    rc = main(["simulate", "--layout", "fourroom", "--n", "1", "--max-cells", "0",
               "--out", str(out), "--quiet"])
    _one_line_refusal(capsys, rc, "--max-cells must be a finite number >= 1")
    venue = load_venue("fourroom")
    table = write_trajectories(noisy_walks(venue, 1, source="human", seed=1),
                               tmp_path / "h.parquet")
    rc = main(["analyze", str(table), "--no-figures", "--no-similarity", "--n-boot", "20",
               "--layout", str(plan), "--max-cells", "150", "--out", str(tmp_path / "an")])
    _one_line_refusal(capsys, rc, "at most 150 are accepted for analysis")
    assert not (tmp_path / "an").exists()


def test_cli_defaults_are_the_library_caps():
    import inspect

    from snap_behav.cli import agent, analyze, compare

    def default(fn):
        return inspect.signature(fn).parameters["max_cells"].default.default

    assert default(analyze.analyze) == G.MAX_CELLS
    assert default(agent.simulate) == G.MAX_SIMULATE_CELLS
    assert default(compare.compare_command) == G.MAX_SIMULATE_CELLS
