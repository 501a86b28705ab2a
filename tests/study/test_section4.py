"""``reproduce --study section4`` (issue 14): tables / figures / report from a results folder.

The inputs here are tiny made-up result files (labelled as such in their names), so the test
checks the outputs' shape and labels, not the values of any real run."""

import json

import pandas as pd
import pytest

from snap_behav.analysis.section4 import claim_a, figure7_curves, figure7_final, table1
from snap_behav.errors import InputError
from snap_behav.study.section4 import reproduce_section4, section4_data_dir


def _curve(folder, m, plan, seed, succ, steps=None, limit=None):
    steps = steps or [2000 * (i + 1) for i in range(len(succ))]
    pd.DataFrame({"method": m, "layout": plan, "seed": seed, "steps": steps, "success": succ,
                  "wall_s": [10.0 * (i + 1) for i in range(len(succ))]}).to_csv(
        folder / f"curve_{m}_{plan}_s{seed}.csv", index=False)
    if limit is not None:  # the run's meta file: where the report reads its test limit
        meta = ({"eval_max_steps": limit, "episodes": 3} if m == "snap" else
                {"method": m, "plan": plan, "seed": seed, "steps": steps[-1],
                 "config": {"max_steps": limit}})
        (folder / f"meta_{m}_{plan}_s{seed}.json").write_text(json.dumps(meta))


def _fake_results(folder):
    folder.mkdir()
    _curve(folder, "her", "fourroom", 0, [0.0, 0.2], limit=400)
    _curve(folder, "her", "fourroom", 1, [0.1, 0.3], limit=400)
    _curve(folder, "snap", "fourroom", 0, [0.5, 0.9, 1.0], limit=1200)
    _curve(folder, "mapugr", "antmaze", 0, [0.0, 0.1], limit=400)
    _curve(folder, "snap", "antmaze", 0, [0.2, 0.4], limit=1200)
    # the same SNAP fourroom run tested with the baselines' 400 steps, at off-grid steps
    (folder / "limit400").mkdir()
    _curve(folder / "limit400", "snap", "fourroom", 0, [0.2, 0.2, 0.6], steps=[3000, 4000, 6000],
           limit=400)
    for m, mp in (("mapugr", "learned-map"), ("snap", "learned-map"), ("snap", "given-map")):
        pd.DataFrame({"method": m, "map": mp, "distance_m": [20, 40, 60, 80],
                      "mean": [1.0, 0.5, 0.2, 0.1], "std": 0.0, "n": 10, "train_steps": 4000,
                      "max_steps": 400, "seed": 0}).to_csv(
            folder / f"table1_{m}_{mp}_fake.csv", index=False)
    pd.DataFrame({"method": "snap", "map": "learned-map", "distance_m": [20, 40, 60, 80],
                  "mean": [0.5, 0.5, 0.5, 0.5], "std": 0.0, "n": 10, "train_steps": 4000,
                  "max_steps": 1200, "seed": 0}).to_csv(
        folder / "limit400" / "table1_snap_limit1200_fake.csv", index=False)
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
    # Table 1: the two test limits of SNAP learned-map are two rows, not two pooled seeds
    snap = t1[(t1["source"] == "ours") & (t1["method"] == "SNAP") & (t1["map"] == "learned-map")]
    assert sorted(snap.loc[snap["distance_m"] == 80, "max_steps"]) == [400, 1200]
    assert (snap["seeds"] == 1).all()
    b = [c for c in res.claims if "claim (b)" in c and "learned-map" in c]
    assert any("400-step test limit" in c and "does not hold" in c for c in b)  # 0.1 / 1.0
    assert any("1,200-step test limit" in c and "claim (b) holds" in c for c in b)  # 0.5 / 0.5
    assert "claim (b): holds in 1 of 2 learned-map readings" in res.claims
    assert (out / "tables" / "claim_a.csv").stat().st_size > 0
    manifest = json.loads((out / "manifest.json").read_text())
    assert "limit400/curve_snap_fourroom_s0.csv" in manifest["inputs"]


def test_claim_a_is_read_at_equal_test_limits_first(tmp_path):
    """The fake fourroom SNAP is above HER with its own 1,200-step tests and not with the
    baselines' 400: the primary verdict is the equal-limit one; the other is labelled."""
    src = _fake_results(tmp_path / "fake_results")
    res = reproduce_section4(tmp_path / "out", src)
    ca = pd.read_csv(tmp_path / "out" / "tables" / "claim_a.csv").set_index(
        ["layout", "baseline", "snap_test_limit"])
    eq = ca.loc[("fourroom", "HER", 400)]
    assert bool(eq["equal_limit"]) and eq["checkpoint_steps"] == "3000 4000"
    # HER's seed mean (0.05, 0.25 at 2,000 / 4,000) interpolated at SNAP's 3,000 steps: 0.15
    assert eq["baseline_success"] == "0.15 0.25" and eq["snap_success"] == "0.20 0.20"
    assert eq["above"] == 1 and not bool(eq["most"])
    own = ca.loc[("fourroom", "HER", 1200)]
    assert not bool(own["equal_limit"]) and own["above"] == 2 and bool(own["most"])
    lines = list(res.claims)
    first = next(i for i, c in enumerate(lines) if c.startswith("fourroom"))
    assert "equal limits" in lines[first] and "does not hold" in lines[first]
    assert any(c.startswith("fourroom") and "NOT an equal comparison" in c
               and "claim (a) holds" in c for c in lines)
    assert "claim (a) at equal test limits: holds on 0 of 1 plans; does not hold on fourroom" \
        in lines
    assert any(c.startswith("antmaze: no SNAP curve with the baselines' 400-step") for c in lines)
    html = (tmp_path / "out" / "report.html").read_text()
    assert html.index("equal test limits (the primary reading)") < html.index(
        "not an equal comparison)")
    # a curve of the same run and limit in two files is refused, naming both
    (src / "limit400" / "curve_snap_fourroom_s0.csv").rename(
        src / "limit400" / "curve_snap_fourroom_s9.csv")
    _curve(src / "limit400", "snap", "fourroom", 0, [0.1], limit=1200)
    with pytest.raises(InputError, match="the same curve.*more than one file"):
        figure7_curves(src)


def test_figure7_final_compares_at_the_common_budget(tmp_path):
    src = _fake_results(tmp_path / "fake_results")
    final = figure7_final(figure7_curves(src)).set_index(["method", "layout", "test_limit"])
    # fourroom: HER reached 4000 steps, SNAP 6000: compared at 4000
    assert final.loc[("SNAP", "fourroom", 1200), "common_steps"] == 4000
    assert final.loc[("SNAP", "fourroom", 1200), "success_at_common_steps"] == 0.9
    assert final.loc[("SNAP", "fourroom", 1200), "steps_reached"] == 6000
    assert not final.loc[("SNAP", "fourroom", 1200), "equal_limit"]
    assert final.loc[("SNAP", "fourroom", 400), "equal_limit"]
    assert final.loc[("SNAP", "fourroom", 400), "success_at_common_steps"] == 0.2
    assert final.loc[("HER", "fourroom", 400), "seeds"] == 2
    assert final.loc[("HER", "fourroom", 400), "final_success"] == pytest.approx(0.25)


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
    # every plan's SNAP curve is shipped at the baselines' test limit too (claim (a)'s reading)
    ca = claim_a(figure7_curves(folder))
    eq = ca[ca["equal_limit"]]
    assert set(eq["layout"]) == set(ca["layout"]) == {"fourroom", "antmaze", "deepmind"}
    assert (eq["checkpoints"] > 0).all()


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


def test_claim_a_pools_snap_seeds_at_their_own_checkpoints():
    """Two SNAP seeds with checkpoints at different steps: each (seed, checkpoint) is compared
    as measured (SNAP is not interpolated), against the baseline interpolated there."""
    rows = [("her", 0, 2000, 0.0), ("her", 0, 4000, 0.4), ("her", 0, 6000, 0.4),
            ("snap", 0, 3000, 0.3), ("snap", 0, 5000, 0.3), ("snap", 0, 7000, 1.0),
            ("snap", 1, 2500, 0.0), ("snap", 1, 4500, 0.5), ("snap", 1, 6500, 0.5)]
    curves = pd.DataFrame(rows, columns=["method", "seed", "steps", "success"]).assign(
        layout="fourroom", wall_s=1.0, test_limit=400.0)
    r = claim_a(curves).iloc[0]
    assert r["snap_seeds"] == 2 and r["checkpoints"] == 4  # past HER's 6,000: not read
    assert r["checkpoint_steps"] == "seed 0: 3000 5000; seed 1: 2500 4500"
    assert r["snap_success"] == "0.30 0.30 0.00 0.50"
    assert r["baseline_success"] == "0.20 0.40 0.10 0.40"
    assert r["above"] == 2 and not r["most"]  # 2 of 4 is not more than half
    assert r["mean_difference"] == pytest.approx((0.1 - 0.1 - 0.1 + 0.1) / 4)


def test_claim_a_reads_equal_limits_on_the_own_limit_seeds_too():
    """SNAP at 400 steps with seeds 0 and 1, at 1,200 with seed 0 only: beside the primary
    reading (both seeds, 400) and the own-limit one (seed 0, 1,200), the equal-limit reading on
    seed 0 alone, which differs from the own-limit one by the limit only."""
    her = [("her", 0, 400.0, st, v) for st, v in ((2000, 0.2), (4000, 0.2))]
    snap = [("snap", 0, 1200.0, 3000, 0.9), ("snap", 0, 400.0, 3000, 0.5),
            ("snap", 1, 400.0, 3000, 0.0)]
    curves = pd.DataFrame(her + snap, columns=["method", "seed", "test_limit", "steps",
                                               "success"]).assign(layout="deepmind", wall_s=1.0)
    ca = claim_a(curves).set_index("reading")
    assert list(ca.index) == ["equal limits", "own limit", "equal limits, own-limit seeds"]
    assert ca.loc["equal limits", "seeds_used"] == "0 1" and not ca.loc["equal limits", "most"]
    assert ca.loc["own limit", "seeds_used"] == "0" and ca.loc["own limit", "most"]
    same = ca.loc["equal limits, own-limit seeds"]
    assert same["seeds_used"] == "0" and same["snap_test_limit"] == 400 and same["most"]
    assert bool(same["equal_limit"]) and not bool(ca.loc["own limit", "equal_limit"])
