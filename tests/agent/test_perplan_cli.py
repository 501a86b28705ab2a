"""CLI of the per-plan agent (issue 14, item 1): ``train --incremental --controller-init scratch
--observation paper`` writes agents; ``simulate --agent`` runs one on its plan, refuses others."""

import json

from snap_behav.cli import main
from snap_behav.io.tables import read_trajectories


def test_train_writes_per_plan_agents_that_simulate_runs_on_their_plan_only(tmp_path, capsys):
    out = tmp_path / "alg1"
    assert main(["train", "--incremental", "--layout", "deepmind", "--controller-init", "scratch",
                 "--observation", "paper", "--episodes", "2", "--max-steps", "60",
                 "--ppo-steps", "64", "--seed", "0", "--out", str(out), "--quiet"]) == 0
    agent = out / "sr-entropy"
    info = json.loads((agent / "agent.json").read_text())
    assert info["layout"] == "deepmind" and info["observation"] == "paper"
    assert info["incremental_config"]["controller_init"] == "scratch"
    assert (agent / "knowledge.npz").stat().st_size > 0
    table = tmp_path / "pp.parquet"
    assert main(["simulate", "--layout", "deepmind", "--agent", str(agent), "--tasks", "T2",
                 "--n", "2", "--seed", "1", "--out", str(table), "--quiet"]) == 0
    samples, trials, meta = read_trajectories(table)
    assert len(trials) == 2 and set(trials["task"]) == {"T2"}
    assert set(trials["study"]) == {"snap-agent-per-plan"}
    assert meta["plan_geometry_key"] == info["plan_geometry_key"]
    capsys.readouterr()
    # another plan: one clear line, nothing written
    assert main(["simulate", "--layout", "fourroom", "--agent", str(agent), "--out",
                 str(tmp_path / "no.parquet"), "--quiet"]) == 1
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "refuses plan 'fourroom'" in err
    assert not (tmp_path / "no.parquet").exists()
    # its controller given alone to the portable simulation refuses the other plan as well
    assert main(["simulate", "--layout", "fourroom", "--controller",
                 str(agent / "controller.safetensors"), "--out", str(tmp_path / "no.parquet"),
                 "--quiet"]) == 1
    assert "refuses plan" in capsys.readouterr().err


def test_bad_combinations_are_one_line_errors(tmp_path, capsys):
    base = ["train", "--incremental", "--layout", "fourroom", "--out", str(tmp_path / "x")]
    # the shipped controller is portable: it cannot take the paper's observation
    assert main([*base, "--controller-init", "shipped", "--observation", "paper"]) == 1
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "--controller-init scratch" in err
    assert main(["simulate", "--layout", "fourroom", "--agent", str(tmp_path), "--out",
                 str(tmp_path / "a.parquet")]) == 1
    assert "not a per-plan agent folder" in capsys.readouterr().err
    assert not (tmp_path / "x").exists()
