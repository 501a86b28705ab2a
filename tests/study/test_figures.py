"""The analysis writes trials and tables only; the study draws the figures (issue 17)."""

from __future__ import annotations

import pandas as pd
import pytest

from snap_behav.analysis.pipeline import AnalysisConfig, run_analysis
from snap_behav.analysis.testing import noisy_walks
from snap_behav.catalog import load_venue
from snap_behav.study.figures import analyse_and_draw


@pytest.fixture(scope="module")
def case():
    venue = load_venue("deepmind")
    a = noisy_walks(venue, 2, source="agent", tasks=["T1", "T5"], noise=0.1, seed=1)
    h = noisy_walks(venue, 2, source="human", tasks=["T1", "T5"], noise=0.3, seed=2)
    return pd.concat([a, h], ignore_index=True), {"deepmind": venue}


CFG = AnalysisConfig(n_boot=100, similarity=False, formats=("png", "svg"))


def _files(folder):
    return {p.relative_to(folder).as_posix(): p.read_bytes()
            for p in sorted(folder.rglob("*")) if p.is_file()}


def test_analysis_draws_nothing_the_study_draws_every_figure(case, tmp_path):
    samples, venues = case
    res = run_analysis(samples, venues, tmp_path / "a", CFG)  # figures=True: still none
    assert not (tmp_path / "a" / "figures").exists()
    assert not [k for k in res.files if k.endswith((".png", ".svg"))]
    drawn = analyse_and_draw(samples, venues, tmp_path / "b", CFG)
    figs = sorted(p.name for p in (tmp_path / "b" / "figures").iterdir())
    assert figs == [f"{kind}_deepmind.{fmt}" for kind in ("departures", "distributions",
                                                         "trajectories")
                    for fmt in ("png", "svg")]
    assert {f"trajectories_deepmind.{f}" for f in ("png", "svg")} <= set(drawn.files)
    # the same trials and tables either way: drawing changes no number
    a, b = _files(tmp_path / "a"), _files(tmp_path / "b")
    assert a == {k: v for k, v in b.items() if not k.startswith("figures/")}


def test_no_figures_when_the_config_says_so(case, tmp_path):
    samples, venues = case
    cfg = AnalysisConfig(n_boot=100, similarity=False, figures=False)
    res = analyse_and_draw(samples, venues, tmp_path / "c", cfg)
    assert not (tmp_path / "c" / "figures").exists() and "trials" in res.files
