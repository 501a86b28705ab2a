"""benchmarks/section4.py: the assembled Figure 7 / Table 1 tables' shape (not their values)."""


import pandas as pd
import pytest

from tests.conftest import load_benchmark


def _bench():
    return load_benchmark("section4")


def test_assemble_labels_rows_and_puts_the_paper_beside(tmp_path):
    bench = _bench()
    pd.DataFrame({"method": "her", "layout": "fourroom", "seed": 0, "steps": [2000, 4000],
                  "success": [0.0, 0.1], "wall_s": [1.0, 2.0]}).to_csv(
        tmp_path / "curve_her_fourroom_s0.csv", index=False)
    pd.DataFrame({"method": "her", "map": "learned-map", "distance_m": [20, 40, 60, 80],
                  "mean": 0.0, "std": 0.0, "n": 10, "train_steps": 4000, "max_steps": 400,
                  "seed": 0}).to_csv(tmp_path / "table1_her_antmaze_s0.csv", index=False)
    (tmp_path / "meta_her_fourroom_s0.json").write_text('{"config": {"max_steps": 400}}')
    (tmp_path / "limit400").mkdir()  # a SNAP run tested with the baselines' limit
    pd.DataFrame({"method": "snap", "layout": "fourroom", "seed": 0, "steps": [3000],
                  "success": [0.2], "wall_s": [1.0]}).to_csv(
        tmp_path / "limit400" / "curve_snap_fourroom_s0.csv", index=False)
    (tmp_path / "limit400" / "meta_snap_fourroom_s0.json").write_text('{"eval_max_steps": 400}')
    bench.assemble(tmp_path)
    fig7 = pd.read_csv(tmp_path / "figure7.csv")
    assert list(fig7.columns) == ["method", "layout", "map", "seed", "steps", "success", "wall_s",
                                  "test_limit", "folder"]
    assert fig7.groupby("method")["test_limit"].first().to_dict() == {"her": 400, "snap": 400}
    assert set(fig7["folder"]) == {".", "limit400"}
    t1 = pd.read_csv(tmp_path / "table1.csv")
    assert set(t1["map"]) == {"learned-map", "learned-map (paper)"}
    paper = t1[t1["map"] == "learned-map (paper)"].set_index(["method", "distance_m"])["mean"]
    assert paper[("SNAP (paper, learned-map)", 80)] == 0.307
    assert paper[("MAP-UGR (paper, learned-map)", 40)] == 0.907


@pytest.mark.slow
def test_tiny_version_of_every_benchmark_command(tmp_path):
    """CI's tiny run of benchmarks/section4.py (issue 14, item 5): MAP-UGR with Table 1, SNAP
    learned-map (the three Algorithm 1 runs, Table 1), SNAP given-map, --assemble and the
    report, at a few thousand steps. Shapes and labels only, not values."""
    import json

    from snap_behav.study.section4 import reproduce_section4

    bench = _bench()
    out = tmp_path / "results"
    bench.train_one("mapugr", "antmaze", 2000, 0, out, table1=True, n_goals=1)
    bench.snap_learned("antmaze", out, seed=0, episodes=2, max_steps=100, ppo_steps=128,
                       eval_every=1, eval_max_steps=60, table1=True, n_goals=1,
                       table1_at=20_000, runs=bench.SNAP_RUNS, agent_out=None)
    bench.snap_table1(out, n_goals=1, seed=0)
    bench.assemble(out)
    fig7 = pd.read_csv(out / "figure7.csv")
    assert set(fig7["method"]) == {"mapugr", "snap"} and (fig7["test_limit"] > 0).all()
    assert fig7.loc[fig7["method"] == "snap", "test_limit"].eq(60).all()
    assert len(fig7[fig7["method"] == "snap"]) == 2  # one checkpoint per episode
    t1 = pd.read_csv(out / "table1.csv")
    for method, mp in (("mapugr", "learned-map"), ("snap", "learned-map"), ("snap", "given-map")):
        rows = t1[(t1["method"] == method) & (t1["map"] == mp)]
        assert sorted(set(rows["distance_m"])) == [20, 40, 60, 80], (method, mp)
        assert rows["mean"].between(0, 1).all()
    logs = sorted(p.name for p in out.glob("alg1log_*.csv"))
    assert len(logs) == 3
    meta = json.loads((out / "meta_snap_antmaze_s0.json").read_text())
    assert meta["eval_max_steps"] == 60 and set(meta["runs"]) == set(bench.SNAP_RUNS)
    res = reproduce_section4(tmp_path / "report", out)
    assert (tmp_path / "report" / "report.html").stat().st_size > 0
    ca = pd.read_csv(tmp_path / "report" / "tables" / "claim_a.csv")
    assert list(ca["baseline"]) == ["MAP-UGR"] and not ca["equal_limit"].any()  # 60 vs 400
    assert any(c.startswith("antmaze: no SNAP curve with the baselines' 400-step")
               for c in res.claims)
    for f in ("fig5_arr_mse.png", "fig6_distance.png", "fig7_success.png",
              "fig8_subgoal_methods.png", "fig9_planner.png"):
        assert (tmp_path / "report" / "figures" / f).stat().st_size > 0
