"""`snap-behav simulate` and `snap-behav train` end to end (tiny runs)."""

import numpy as np
import pandas as pd

from snap_behav.cli import main
from snap_behav.io.tables import read_trajectories, write_trajectories


def test_simulate_writes_both_tables(tmp_path):
    out = tmp_path / "agents.parquet"
    assert main(["simulate", "--layout", "deepmind", "--tasks", "T2", "--n", "3", "--seed", "1",
                 "--out", str(out), "--quiet"]) == 0
    s, t, meta = read_trajectories(out)
    assert set(s["task"]) == {"T2"} and len(t) == 3 and meta["seed"] == 1


def test_simulate_like_uses_the_tables_starts(tmp_path):
    human = pd.DataFrame({
        "study": "s", "layout": "deepmind", "task": ["T1"] * 2 + ["T2"] * 2, "source": "human",
        "subject": ["p1", "p1", "p2", "p2"], "trial": 0, "t": [0.0, 1.0, 0.0, 1.0],
        "x": [8.5, 8.6, 3.5, 3.6], "y": [20.5, 20.4, 2.5, 2.6], "synthetic": True})
    hp = write_trajectories(human, tmp_path / "h.parquet")
    out = tmp_path / "a.parquet"
    assert main(["simulate", "--layout", "deepmind", "--like", str(hp), "--n", "2",
                 "--out", str(out), "--quiet"]) == 0
    s, t, _ = read_trajectories(out)
    assert sorted(set(s["task"])) == ["T1", "T2"]
    first = s.sort_values("t").groupby("task").head(1).set_index("task")
    assert np.allclose(first.loc["T2", ["x", "y"]].to_numpy(float), [3.5, 2.5])
    assert set(t["like_subject"]) == {"p1", "p2"}


def test_simulate_bad_input_is_one_line_error(tmp_path, capsys):
    bad = tmp_path / "h.parquet"
    human = pd.DataFrame({"study": "s", "layout": "deepmind", "task": "T9", "source": "human",
                          "subject": "p1", "trial": 0, "t": [0.0], "x": [8.5], "y": [20.5],
                          "synthetic": True})
    write_trajectories(human, bad)
    assert main(["simulate", "--layout", "deepmind", "--like", str(bad), "--out",
                 str(tmp_path / "a.parquet"), "--quiet"]) == 1
    err = capsys.readouterr().err
    assert "T9" in err and "task" in err
    assert main(["simulate", "--layout", "deepmind", "--out", str(tmp_path / "a.csv")]) == 1


def test_train_tiny_run_resumes_and_exports(tmp_path):
    out = tmp_path / "run"
    args = ["train", "--suite", "none", "--layout", "fourroom", "--timesteps", "512",
            "--bc-samples", "200", "--n-per-world", "4", "--seed", "0", "--out", str(out),
            "--quiet", "--dagger-rounds", "1", "--wall-variants", "1"]
    assert main(args) == 0
    assert (out / "controller.safetensors").exists() and (out / "checkpoint.pt").exists()
    import json

    phases = [r["phase"] for r in json.loads((out / "train_log.json").read_text())]
    assert phases[:2] == ["warm_start", "dagger"]
    assert main([*args[:6], "1024", *args[7:], "--resume"]) == 0
    from snap_behav.agent.policy import Controller

    c = Controller.load(out / "controller.safetensors")
    assert c.meta["timesteps"] >= 1024
    assert c.meta["training_layouts"] == ["fourroom", "fourroom~wall0"]
    assert c.observation == "portable"
    assert main([*args[:-1], "-1"]) == 1  # a negative count is refused
    assert main(["train", "--suite", "none", "--out", str(tmp_path / "y")]) == 1  # nothing
    assert main(["train", "--suite", "nope", "--layout", "fourroom",
                 "--out", str(tmp_path / "y")]) == 1


def test_train_incremental_trains_and_writes_controllers(tmp_path):
    out = tmp_path / "alg1"
    assert main(["train", "--incremental", "--layout", "fourroom", "--episodes", "2",
                 "--max-steps", "80", "--ppo-steps", "64", "--seed", "0", "--out", str(out),
                 "--quiet"]) == 0
    log = pd.read_csv(out / "incremental_log.csv")
    assert set(log["run"]) == {"sr-entropy", "sr-options", "sr-entropy, no planner"}
    assert (log.groupby("run")["ppo_steps_total"].min() >= 64).all()
    for png in ("fig5_arr_mse", "fig8_subgoal_methods", "fig9_planner", "fig_controller_success"):
        assert (out / f"{png}.png").stat().st_size > 0
    from snap_behav.agent.policy import Controller

    c = Controller.load(out / "sr-entropy_no_planner" / "controller.safetensors")
    assert c.meta["incremental_config"]["ppo_steps"] == 64
    assert c.meta["incremental_config"]["max_steps"] == 80
    # the bare command is the paper's Algorithm 1: a fresh policy with the paper's observation
    # (issue 14: no shipped weights, so no given-map knowledge)
    assert c.meta["incremental_config"]["controller_init"] == "scratch"
    assert c.observation == "paper"


def test_train_incremental_bad_values_are_one_line_errors(tmp_path, capsys):
    base = ["train", "--incremental", "--layout", "fourroom", "--out", str(tmp_path / "x")]
    for extra, words in ((["--ppo-steps", "0"], "--ppo-steps"),
                         (["--max-steps", "-5"], "--max-steps"),
                         (["--controller-init", "pretrained"], "--controller-init"),
                         (["--controller-init", "scratch", "--no-controller-training"],
                          "scratch"),
                         (["--ppo-steps", "ten"], "integer")):
        assert main([*base, *extra]) == 1
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and words in err and err.startswith("error:")
    assert main(["train", "--layout", "fourroom", "--ppo-steps", "64", "--out",
                 str(tmp_path / "y")]) == 1
    assert "only with --incremental" in capsys.readouterr().err
    assert not (tmp_path / "x").exists() and not (tmp_path / "y").exists()
