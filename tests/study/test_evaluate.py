"""`snap-behav evaluate`: agents and stand-ins on plans, trips measured alike (tiny runs)."""

import pandas as pd
import pytest

from snap_behav.catalog import load_venue
from snap_behav.cli import main
from snap_behav.study.evaluate import EvalConfig, evaluate, summary_table, targets_report


def test_evaluate_runs_every_agent_and_writes_its_tables(tmp_path, capsys):
    out = tmp_path / "ev"
    assert main(["evaluate", "--layout", "gen:office:7", "--n", "2", "--local-n", "6",
                 "--agents", "snap,random", "--out", str(out), "--quiet"]) == 0
    for name in ("summary.md", "summary.csv", "overall.csv", "local_targets.csv",
                 "targets.csv", "trials.parquet", "evaluate.png"):
        assert (out / name).is_file(), name
    trials = pd.read_parquet(out / "trials.parquet")
    venue = load_venue("gen:office:7")
    assert set(trials["agent"]) == {"snap", "random"}
    assert len(trials) == 2 * 2 * len(venue.tasks)
    assert set(trials["plan_kind"]) == {"office"}
    overall = pd.read_csv(out / "overall.csv")
    assert set(overall["kind"]) <= {"shortest", "detour", "shortcut"}
    local = pd.read_csv(out / "local_targets.csv")
    assert set(local["controller"]) == {"controller", "straight"}
    assert (local["episodes"] == 6).all()
    err = capsys.readouterr().err
    # random headings reach nothing in a building: the shortfall is named, not hidden
    assert "warning:" in err


def test_same_seed_same_trials():
    venue = load_venue("fourroom")
    cfg = EvalConfig(n=2, agents=("snap", "straight"), local_n=0)
    a = evaluate([venue], cfg).trials
    b = evaluate([venue], cfg).trials
    pd.testing.assert_frame_equal(a, b)


def test_summary_counts_time_outs_and_targets_fail_when_missed():
    tr = pd.DataFrame({
        "agent": "snap", "plan": "p", "plan_kind": "office", "task": ["S1", "S1", "D1", "D1"],
        "kind": ["shortest", "shortest", "detour", "detour"],
        "reached_goal": [True, False, True, True], "detour_success": [None, None, True, False],
        "shortcut_taken": None, "excess_ratio": [1.0, 3.0, 1.5, 2.5]})
    s = summary_table(tr).set_index("kind")
    assert s.loc["shortest", "reached_pct"] == 50.0 and s.loc["shortest", "timeouts"] == 1
    assert s.loc["detour", "detour_success_pct"] == 50.0
    assert s.loc["detour", "median_excess"] == 2.0
    rep = {w: met for w, _, _, met in targets_report(tr, pd.DataFrame())}
    assert rep["shortest tasks reached %"] is False
    assert rep["detour success %"] is False


def test_evaluate_needs_one_source_of_plans(tmp_path, capsys):
    assert main(["evaluate", "--out", str(tmp_path / "x")]) == 1
    assert "exactly one of --suite or --layout" in capsys.readouterr().err


def test_ablation_scores_pair_tasks_and_keep_only_what_earns_its_place():
    """Hand-built trials: three tasks, two trials each, per agent. The score is the mean of
    reached % over all tasks, detour success % and shortcut taken %; a tie drops the
    extension."""
    from snap_behav.study.evaluate import KEEP_POINTS, ablation_table

    def rows(agent, reached, detour, shortcut):
        out = []
        for kind, task, vals, col in (("shortest", "S1", reached, None),
                                      ("detour", "D1", detour, "detour_success"),
                                      ("shortcut", "C1", shortcut, "shortcut_taken")):
            for i, v in enumerate(vals):
                r = {"agent": agent, "plan": "p", "task": task, "kind": kind,
                     "subject": f"a{i}", "reached_goal": True if col else v,
                     "detour_success": None, "shortcut_taken": None}
                if col:
                    r[col] = v
                out.append(r)
        return out

    t = pd.DataFrame(rows("snap", [1, 1], [1, 0], [1, 1])
                     + rows("snap-no-a", [1, 0], [0, 0], [1, 1])
                     + rows("snap-no-b", [1, 1], [1, 0], [1, 1]))
    ab = ablation_table(t, n_boot=50).set_index("extension")
    # full: reached over tasks (100 + 100 + 100) / 3 = 100, detour 50, shortcut 100 -> 83.33
    # no-a: reached (50 + 100 + 100) / 3 = 83.33, detour 0, shortcut 100 -> 61.11
    assert ab.loc["a", "full_score"] == pytest.approx(250 / 3)
    assert ab.loc["a", "score"] == pytest.approx((250 / 3 + 100) / 3)
    assert ab.loc["a", "difference"] == pytest.approx(250 / 3 - (250 / 3 + 100) / 3)
    assert bool(ab.loc["a", "kept"])
    assert ab.loc["b", "difference"] == 0.0 and not bool(ab.loc["b", "kept"])  # a tie: dropped
    assert KEEP_POINTS > 0


def test_candidate_agents_switch_extensions_on_top_of_the_default():
    from snap_behav.study.evaluate import _agent_setup

    config = EvalConfig(agents=("snap", "snap-with-leg_budget+dwell"))
    _, sim = _agent_setup("snap-with-leg_budget+dwell", config, None, None)
    assert sim.planner.leg_step_factor < 1e9 and sim.planner.dwell_radius is not None
    assert set(sim.planner.extensions_on()) == set(config.sim.planner.extensions_on()) | {
        "leg_budget", "dwell"}
    for bad in ("snap-with-nope", "snap-with-", "snap-with-dwell+nope"):
        with pytest.raises(Exception, match="unknown"):
            EvalConfig(agents=(bad,))


def test_evaluate_names_every_task_the_full_agent_failed(tmp_path, capsys):
    # as simulate and compare do: a task where fewer than 95 % of the snap agents reached the
    # goal is named on stderr (here made to fail by editing a finished run, then merged)
    out = tmp_path / "ev"
    assert main(["evaluate", "--layout", "fourroom", "--n", "2", "--local-n", "0",
                 "--agents", "snap", "--out", str(out), "--quiet"]) == 0
    assert "snap agents reached the goal" not in capsys.readouterr().err
    trials = pd.read_parquet(out / "trials.parquet")
    first = trials["task"].iloc[0]
    trials.loc[trials.index[0], "reached_goal"] = False
    trials.to_parquet(out / "trials.parquet", index=False)
    assert main(["evaluate", "--merge", str(out), "--out", str(tmp_path / "merged")]) == 0
    err = capsys.readouterr().err
    assert "warning: snap agents reached the goal in fewer than 95% of trials" in err
    assert f"fourroom {first} 50% of 2" in err
