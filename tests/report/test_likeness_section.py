"""The compare report's human-likeness section (issue 19): the report renders the scores the
comparison computed (the same numbers as the analysis's likeness on the same routes), escaped.
SYNTHETIC stand-in routes (noisy A* paths) on the four-room plan; no agent is simulated."""

from __future__ import annotations

import pandas as pd
import pytest

from snap_behav.catalog import load_venue
from snap_behav.io.tables import write_trajectories
from snap_behav.study.compare import compare

from .standins import noisy_astar_table

ODD = "<b>p&1</b>"


@pytest.fixture(scope="module")
def inputs(tmp_path_factory):
    d = tmp_path_factory.mktemp("lk")
    venue = load_venue("fourroom")
    h = noisy_astar_table(venue, ["p1", "p2", "p3"], source="human", seed=1, noise=0.3,
                          study=ODD)  # a study name that is HTML: shown in the summary table
    a = noisy_astar_table(venue, [f"agent{i:03d}" for i in range(4)], source="agent", seed=2,
                          noise=0.3).assign(synthetic=False)
    return venue, h, a, write_trajectories(h, d / "h.parquet"), write_trajectories(
        a, d / "a.parquet")


def test_the_section_shows_what_the_study_computed(inputs, tmp_path):
    from snap_behav.analysis.likeness import LikenessConfig, astar_routes, likeness

    venue, h, a, hp, ap = inputs
    res = compare("fourroom", [hp], tmp_path / "out", agents=[ap], quiet=True,
                  likeness_routes=3, analysis_overrides={"formats": ("png",)})
    got = pd.read_csv(res.out / "tables" / "likeness_summary.csv")
    want = likeness(h, {"snap": a, "astar": astar_routes(h, {venue.name: venue})},
                    {venue.name: venue}, LikenessConfig(n_routes=3, seed=0, n_boot=2000)).summary
    assert got["model"].tolist() == want["model"].tolist()
    assert got["mean_score_m"].round(4).tolist() == want["mean_score_m"].round(4).tolist()
    assert got["win_pct"].round(4).tolist() == (100 * want["win_share"]).round(4).tolist()
    diff = pd.read_csv(res.out / "tables" / "likeness_difference.csv")
    assert (diff["n_participants"] == 3).all() and (diff["boot_distinct_resamples"] == 10).all()
    html = (res.out / "report.html").read_text()
    assert '<section id="likeness">' in html and "4b. Human-likeness" in html
    assert f"{want['mean_score_m'].iloc[0]:.2f}"[:4] in html
    assert ODD not in html and "&lt;b&gt;p&amp;1&lt;/b&gt;" in html  # cells escaped
    assert "likeness routes per model" in html


def test_no_section_unless_asked(inputs, tmp_path):
    venue, h, a, hp, ap = inputs
    res = compare("fourroom", [hp], tmp_path / "out", agents=[ap], quiet=True,
                  analysis_overrides={"formats": ("png",)})
    assert not (res.out / "tables" / "likeness_summary.csv").exists()
    assert 'id="likeness"' not in (res.out / "report.html").read_text()


def test_cli_refuses_more_routes_than_agents(tmp_path, capsys):
    from snap_behav.cli import main

    assert main(["compare", "--layout", "fourroom", "--humans", "x.parquet", "--n-agents", "3",
                 "--likeness", "5", "--out", str(tmp_path / "o")]) == 1
    assert "--likeness 5 exceeds the 3 agents simulated per task" in capsys.readouterr().err
