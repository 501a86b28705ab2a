"""``reproduce --study section4`` (issue 14): tables / figures / report from a results folder.

The inputs here are tiny made-up result files (labelled as such in their names), so the test
checks the outputs' shape and labels, not the values of any real run."""

import json

import pandas as pd
import pytest

from snap_behav.errors import InputError
from snap_behav.report.section4 import figure7_final, reproduce_section4, section4_data_dir, table1


def _fake_results(folder):
    folder.mkdir()
    for m, plan, seed, succ in (("her", "fourroom", 0, [0.0, 0.2]),
                                ("her", "fourroom", 1, [0.1, 0.3]),
                                ("snap", "fourroom", 0, [0.5, 0.9, 1.0]),
                                ("mapugr", "antmaze", 0, [0.0, 0.1]),
                                ("snap", "antmaze", 0, [0.2, 0.4])):
        pd.DataFrame({"method": m, "layout": plan, "seed": seed,
                      "steps": [2000 * (i + 1) for i in range(len(succ))], "success": succ,
                      "wall_s": [10.0 * (i + 1) for i in range(len(succ))]}).to_csv(
            folder / f"curve_{m}_{plan}_s{seed}.csv", index=False)
    for m, mp in (("mapugr", "learned-map"), ("snap", "learned-map"), ("snap", "given-map")):
        pd.DataFrame({"method": m, "map": mp, "distance_m": [20, 40, 60, 80],
                      "mean": [1.0, 0.5, 0.2, 0.1], "std": 0.0, "n": 10, "train_steps": 4000,
                      "max_steps": 400, "seed": 0}).to_csv(
            folder / f"table1_{m}_{mp}_fake.csv", index=False)
    log = pd.DataFrame({"episode": [0, 1, 2] * 3, "arr_mse": [0.3, 0.2, 0.1] * 3,
                        "cumulative_reward": [-1.0, 0.0, 1.0] * 3, "length": [300, 200, 100] * 3,
                        "run": ["sr-entropy"] * 3 + ["sr-options"] * 3
                        + ["sr-entropy, no planner"] * 3, "layout": "fourroom", "seed": 0})
    log.to_csv(folder / "alg1log_snap_fourroom_s0.csv", index=False)
    (folder / "meta_snap_fourroom_s0.json").write_text(json.dumps(
        {"episodes": 3, "max_steps_per_episode": 300, "ppo_steps_per_episode": 256,
         "eval_max_steps": 1200}))
    return folder


def test_writes_labelled_tables_figures_and_report(tmp_path):
    src = _fake_results(tmp_path / "fake_results")
    res = reproduce_section4(tmp_path / "out", src, command="snap-behav reproduce ...")
    out = res.out
    for f in ("tables/table1.csv", "tables/figure7_final.csv", "figures/fig7_success.png",
              "figures/fig6_distance.png", "figures/fig5_arr_mse.png",
              "figures/fig8_subgoal_methods.png", "figures/fig9_planner.png", "report.html",
              "manifest.json"):
        assert (out / f).stat().st_size > 0, f
    t1 = pd.read_csv(out / "tables" / "table1.csv")
    assert set(t1["source"]) == {"ours", "paper"}
    assert set(t1.loc[t1["source"] == "ours", "map"]) == {"learned-map", "given-map"}
    paper = t1[t1["source"] == "paper"].set_index(["method", "distance_m"])["mean"]
    assert paper[("SNAP", 60)] == 0.835 and paper[("MAP-UGR", 80)] == 0.0
    assert (t1.loc[t1["source"] == "ours", "train_steps"] == 4000).all()
    html = (out / "report.html").read_text()
    assert "given-map" in html and "not the paper's measurement" in html
    assert any("claim (b)" in c for c in res.claims)
    assert any(c.startswith("fourroom") for c in res.claims)


def test_figure7_final_compares_at_the_common_budget(tmp_path):
    src = _fake_results(tmp_path / "fake_results")
    from snap_behav.report.section4 import _curves

    final = figure7_final(_curves(src)).set_index(["method", "layout"])
    # fourroom: HER reached 4000 steps, SNAP 6000: compared at 4000
    assert final.loc[("SNAP", "fourroom"), "common_steps"] == 4000
    assert final.loc[("SNAP", "fourroom"), "success_at_common_steps"] == 0.9
    assert final.loc[("SNAP", "fourroom"), "steps_reached"] == 6000
    assert final.loc[("HER", "fourroom"), "seeds"] == 2
    assert final.loc[("HER", "fourroom"), "final_success"] == pytest.approx(0.25)


def test_bad_inputs_are_named(tmp_path):
    (tmp_path / "empty").mkdir()
    with pytest.raises(InputError, match="no curve_"):
        reproduce_section4(tmp_path / "o", tmp_path / "empty")
    bad = _fake_results(tmp_path / "bad")
    pd.DataFrame({"method": ["her"], "x": [1]}).to_csv(bad / "table1_broken.csv", index=False)
    with pytest.raises(InputError, match="table1_broken.csv.*missing"):
        table1(bad)


def test_the_shipped_results_are_found():
    folder = section4_data_dir()
    assert any(folder.glob("curve_*.csv")) and any(folder.glob("table1_*.csv"))


def test_reproduce_study_section4_cli(tmp_path, capsys):
    from snap_behav.cli import main

    out = tmp_path / "s4"
    assert main(["reproduce", "--study", "section4", "--out", str(out)]) == 0
    said = capsys.readouterr().out
    assert "learned-map unless labelled given-map" in said and "paper rows: 1 M steps" in said
    t1 = pd.read_csv(out / "tables" / "table1.csv")
    assert {"ours", "paper"} <= set(t1["source"])
    assert (out / "figures" / "fig7_success.png").stat().st_size > 0
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["study"] == "section4" and manifest["inputs"]
    assert main(["reproduce", "--study", "section4", "--tasks", "T1", "--out",
                 str(tmp_path / "x")]) == 1
    assert "--tasks" in capsys.readouterr().err
