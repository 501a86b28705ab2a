"""``snap-behav likeness`` end to end on the shipped Four Room plan with SYNTHETIC routes.

Humans and "agents" are SYNTHETIC noisy A* walks (:func:`snap_behav.analysis.testing.
noisy_walks`), the agents passed with ``--agents`` (linked to the human trials through
``like_subject`` / ``like_trial`` in their trials table), so the test never runs an agent.
"""

from __future__ import annotations

import json

import pandas as pd
import pytest

from snap_behav.analysis.testing import noisy_walks
from snap_behav.catalog import load_venue
from snap_behav.cli import main
from snap_behav.io.tables import KEY, trials_from_samples, write_trajectories


@pytest.fixture(scope="module")
def tables(tmp_path_factory):
    d = tmp_path_factory.mktemp("likeness")
    venue = load_venue("fourroom")
    people = noisy_walks(venue, 4, source="human", noise=0.6, seed=1, dt=0.5)
    agents = noisy_walks(venue, 12, source="agent", noise=0.6, seed=2, dt=0.5)
    trials = trials_from_samples(agents)
    num = trials["subject"].str[1:].astype(int)
    trials["like_subject"] = [f"h{i % 4:03d}" for i in num]
    trials["like_trial"] = 0
    write_trajectories(people, d / "people.parquet")
    write_trajectories(agents, d / "agents.parquet", trials)
    return d


def test_likeness_writes_scores_difference_and_decisions(tables, capsys):
    out = tables / "out"
    rc = main(["likeness", "--layout", "fourroom", "--humans", str(tables / "people.parquet"),
               "--agents", str(tables / "agents.parquet"), "--out", str(out), "--n-boot", "500",
               "--subgoals-k", "4", "--n-perm", "199", "--seed", "3",
               "--coverage-reps", "50"])
    assert rc == 0, capsys.readouterr().err
    text = capsys.readouterr().out
    assert "snap - astar" in text and "35 distinct resamples of 4 participants" in text
    scores = pd.read_csv(out / "tables" / "likeness_scores.csv")
    assert set(scores["model"]) == {"snap", "astar"}
    assert (scores.groupby("model")["n_routes"].max() == 3).all()  # 12 agents / 4 trials
    assert scores["score_m"].notna().all() and len(scores) == 4 * 2 * 2
    diff = pd.read_csv(out / "tables" / "likeness_difference.csv")
    assert list(diff["measure"]) == ["dtw_m", "frechet_m"]
    assert (diff["boot_distinct_resamples"] == 35).all()
    cover = pd.read_csv(out / "tables" / "bootstrap_coverage.csv")
    assert sorted(cover["n_participants"]) == [4, 20]
    test = pd.read_csv(out / "tables" / "decision_subgoal_test.csv")
    assert set(test["subgoals"]) == {"sr-entropy", "sr-options"}
    assert (out / "figures" / "decisions_fourroom.png").stat().st_size > 0
    man = json.loads((out / "manifest.json").read_text())
    assert man["routes_per_model"] == 3 and man["participants"] == 4
    assert not man["agents_simulated"] and man["command"].startswith("snap-behav likeness")
    assert set(KEY) - {"source"} <= set(scores.columns)


def test_likeness_refuses_a_layout_the_humans_do_not_name(tables, capsys):
    rc = main(["likeness", "--layout", "deepmind", "--humans", str(tables / "people.parquet"),
               "--agents", str(tables / "agents.parquet"), "--out", str(tables / "bad")])
    assert rc == 1
    assert "no rows for layout 'deepmind'" in capsys.readouterr().err


def test_likeness_scores_the_synthetic_human_model_as_a_third_candidate(tables, capsys):
    """``--human-model indoor``: 3 SYNTHETIC walks of the human model per human trial, linked
    to the trial, scored beside SNAP and A*, with its two paired differences."""
    out = tables / "with-model"
    rc = main(["likeness", "--layout", "fourroom", "--humans", str(tables / "people.parquet"),
               "--agents", str(tables / "agents.parquet"), "--out", str(out), "--n-boot", "200",
               "--subgoals-k", "0", "--coverage-reps", "20", "--n-per-trial", "3",
               "--human-model", "indoor", "--quiet"])
    assert rc == 0, capsys.readouterr().err
    scores = pd.read_csv(out / "tables" / "likeness_scores.csv")
    assert set(scores["model"]) == {"snap", "astar", "human-model"}
    model = scores[scores["model"] == "human-model"]
    assert len(model) == 4 * 2 and model["score_m"].notna().all()
    assert (model["n_available"] == 3).all()  # linked by like_subject / like_trial
    diff = pd.read_csv(out / "tables" / "likeness_difference.csv")
    assert set(zip(diff["model_a"], diff["model_b"], strict=True)) == {
        ("snap", "astar"), ("snap", "human-model"), ("human-model", "astar")}
    man = json.loads((out / "manifest.json").read_text())
    assert man["human_model"]["parameter_set"] == "indoor"
    assert "--human-model indoor" in man["command"]


def test_likeness_refuses_an_unknown_human_model_before_any_work(tables, capsys):
    rc = main(["likeness", "--layout", "fourroom", "--humans", str(tables / "people.parquet"),
               "--agents", str(tables / "agents.parquet"), "--out", str(tables / "bad-model"),
               "--human-model", "nonsense"])
    assert rc == 1
    assert "--human-model: expected indoor or fitted-magellan" in capsys.readouterr().err
