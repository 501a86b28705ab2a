"""run_analysis and ``snap-behav analyze`` end to end on a small SYNTHETIC fixture."""

from __future__ import annotations

import pandas as pd
import pytest

from snap_behav.analysis.pipeline import AnalysisConfig, run_analysis
from snap_behav.analysis.testing import noisy_walks
from snap_behav.cli import main
from snap_behav.io.tables import read_table, write_trajectories

FAST = AnalysisConfig(n_boot=500, figures=False)


@pytest.fixture(scope="module")
def samples(deepmind) -> pd.DataFrame:
    a = noisy_walks(deepmind, 6, source="agent", noise=0.1, seed=1)
    h = noisy_walks(deepmind, 6, source="human", noise=0.3, detour_share=0.5, seed=2)
    return pd.concat([a, h], ignore_index=True)


def test_run_analysis_writes_every_table_and_is_deterministic(samples, deepmind, tmp_path):
    a = run_analysis(samples, {"deepmind": deepmind}, tmp_path / "a", FAST)
    b = run_analysis(samples, {"deepmind": deepmind}, tmp_path / "b", FAST)
    assert len(a.trials) == 60 and a.synthetic
    for name in ("table2_path_length", "table3_astar_overlap", "rates", "stats_path_length",
                 "stats_overlap", "mixed_model_deepmind", "similarity_sources"):
        for fmt in ("csv", "md", "tex"):
            pa, pb = a.files[f"{name}.{fmt}"], b.files[f"{name}.{fmt}"]
            assert pa.read_bytes() == pb.read_bytes(), (name, fmt)
    assert a.files["trials"].read_bytes() == b.files["trials"].read_bytes()
    trials, meta = read_table(a.files["trials"])
    assert meta["synthetic"] is True and "overlap_pct" in meta["definitions"]
    assert {"frechet_m", "dtw_m", "hausdorff_m"} <= set(trials.columns)
    assert "SYNTHETIC" in a.files["table2_path_length.md"].read_text()
    # agents walk A* with little noise: nearly full overlap, shorter than the humans here
    t2 = a.tables["table2_path_length"].data.set_index(["task", "source"])
    assert t2.loc[("Average", "agent"), "mean"] < t2.loc[("Average", "human"), "mean"]
    assert not list((tmp_path / "a").rglob("*.tmp"))


def test_cli_analyze_into_a_relative_folder_prints_its_paths(samples, tmp_path, capsys,
                                                            monkeypatch):
    ag = write_trajectories(samples[samples.source == "agent"], tmp_path / "agents.parquet")
    monkeypatch.chdir(tmp_path)
    assert main(["analyze", "agents.parquet", "--out", "rel", "--no-figures", "--n-boot", "50",
                 "--no-similarity", "--tasks", "T1"]) == 0
    out = capsys.readouterr().out
    assert "rel/tables/table2_path_length.md" in out and ".partial" not in out
    assert (tmp_path / "rel" / "tables" / "table2_path_length.md").is_file()
    assert ag.is_file()


def test_cli_analyze(samples, deepmind, tmp_path, capsys):
    ag = write_trajectories(samples[samples.source == "agent"], tmp_path / "agents.parquet")
    hu = write_trajectories(samples[samples.source == "human"], tmp_path / "humans.parquet")
    out = tmp_path / "out"
    rc = main(["analyze", "--layout", "deepmind", str(ag), str(hu), "--out", str(out),
               "--formats", "png", "--n-boot", "200", "--no-similarity", "--tasks", "T1,T5"])
    assert rc == 0
    assert "SYNTHETIC" in capsys.readouterr().out
    assert (out / "trials.parquet").exists()
    assert (out / "tables" / "table2_path_length.tex").exists()
    assert (out / "figures" / "trajectories_deepmind.png").stat().st_size > 10_000
    trials, _ = read_table(out / "trials.parquet")
    assert sorted(trials["task"].unique()) == ["T1", "T5"]
    # a second run into the same folder replaces it whole: no figure of the first run is left
    assert main(["analyze", "--layout", "deepmind", str(ag), "--out", str(out), "--no-figures",
                 "--n-boot", "50", "--no-similarity", "--tasks", "T1"]) == 0
    assert not (out / "figures").exists()
    assert sorted(read_table(out / "trials.parquet")[0]["task"].unique()) == ["T1"]


def test_cli_errors_are_one_line(samples, tmp_path, capsys):
    ag = write_trajectories(samples[samples.source == "agent"], tmp_path / "agents.parquet")
    assert main(["analyze", str(ag), str(ag), "--out", str(tmp_path / "o")]) == 1
    assert "also in" in capsys.readouterr().err
    other = samples[samples.source == "agent"].assign(layout="mall")
    p = write_trajectories(other, tmp_path / "mall.parquet")
    assert main(["analyze", str(p), "--out", str(tmp_path / "o")]) == 1
    assert "mall" in capsys.readouterr().err
    assert main(["analyze", str(ag), "--out", str(tmp_path / "o"), "--tolerance", "0"]) == 1
    assert "--tolerance" in capsys.readouterr().err
    # a --layout the tables do not name is refused, not silently ignored
    assert main(["analyze", str(ag), "--layout", "fep", "--out", str(tmp_path / "o")]) == 1
    assert "no trials on layout 'fep'" in capsys.readouterr().err
    empty = write_trajectories(samples.iloc[:0], tmp_path / "empty.parquet")
    assert main(["analyze", str(empty), "--out", str(tmp_path / "o")]) == 1
    assert "no sample rows" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()
