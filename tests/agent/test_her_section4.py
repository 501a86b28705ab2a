"""benchmarks/section4.py: the assembled Figure 7 / Table 1 tables' shape (not their values)."""

import importlib.util
from pathlib import Path

import pandas as pd

ROOT = Path(__file__).resolve().parents[2]


def _bench():
    spec = importlib.util.spec_from_file_location("section4", ROOT / "benchmarks" / "section4.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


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
