"""benchmarks/bench_invariance.py: the map-clustered TOST (issue 13) on hand-built tables."""

import math

import numpy as np
import pandas as pd
import pytest
from scipy.stats import t as student_t

from tests.conftest import load_benchmark


@pytest.fixture(scope="module")
def bench():
    return load_benchmark("bench_invariance")


def test_cluster_variance_by_hand(bench):
    # equal maps: the per-map shares 0.8, 0.2, 0.5 have sample variance 0.09; / 3 maps = 0.03
    assert bench.cluster_variance(np.array([8, 2, 5]), np.array([10, 10, 10])) == \
        pytest.approx(0.03, abs=1e-15)
    # unequal maps: p = 6 / 15; 2 / 1 * ((1 - 0.4 * 5)^2 + (5 - 0.4 * 10)^2) / 15^2 = 4 / 225
    assert bench.cluster_variance(np.array([1, 5]), np.array([5, 10])) == \
        pytest.approx(4 / 225, abs=1e-15)
    assert math.isnan(bench.cluster_variance(np.array([3]), np.array([10])))
    with pytest.raises(ValueError, match="0 <= x_j <= n_j"):
        bench.cluster_variance(np.array([11]), np.array([10]))


def test_clustered_tost_by_hand(bench):
    # original: maps at 80 % and 20 % (p 0.5); moved: two maps at 50 % (p 0.5)
    c = bench.clustered_tost(np.array([8, 2]), np.array([10, 10]), np.array([5, 5]),
                             np.array([10, 10]), 0.03)
    # original: cluster variance 2 * 18 / 400 = 0.09 over binomial 0.25 / 20: deff 7.2; its
    # Agresti-Caffo variance 0.25 / 22 x 7.2 = 1.8 / 22. Moved: no between-map spread (deff 0),
    # the Agresti-Caffo floor 0.25 / 22, which carries no map degrees of freedom
    assert c["deff1"] == pytest.approx(7.2, rel=1e-12)
    assert c["deff2"] == pytest.approx(0.0, abs=1e-15)
    assert c["deff"] == pytest.approx(0.09 / 0.025, rel=1e-12)
    assert c["d"] == 0.0
    assert c["se"] == pytest.approx(math.sqrt(2.05 / 22), rel=1e-12)
    assert c["df"] == pytest.approx((2.05 / 1.8) ** 2, rel=1e-12)
    assert c["p"] == pytest.approx(student_t(c["df"]).sf(0.03 / c["se"]), rel=1e-12)
    q = student_t((2.05 / 1.8) ** 2).ppf(0.95)
    assert (c["lo"], c["hi"]) == pytest.approx((-q * c["se"], q * c["se"]), rel=1e-12)


def test_map_clustered_se_is_wider_than_agent_level_when_maps_differ(bench):
    rng = np.random.default_rng(3)
    n = np.full(10, 20)
    # the same maps' shares in another order: equal pooled shares, wide between-map spread
    x0 = np.round(rng.uniform(0.1, 0.9, 10) * n).astype(int)
    x1 = rng.permutation(x0)
    d, se_agent, p_agent = bench.tost(int(x0.sum()), 200, int(x1.sum()), 200, 0.1)
    c = bench.clustered_tost(x0, n, x1, n, 0.1)
    assert d == 0.0 and c["d"] == 0.0
    assert c["deff"] > 2
    assert c["se"] > 1.4 * se_agent
    assert p_agent < 0.05 < c["p"]  # equivalent within 10 points only if agents were independent
    assert c["hi"] - c["lo"] > 1.4 * 2 * 1.645 * se_agent
    assert c["df"] == pytest.approx(18.0, rel=1e-12)  # equal variances: 2 x (10 maps - 1)


def test_map_clustered_se_is_the_agent_level_one_without_map_spread(bench):
    # every map at the same share: no design effect, the Agresti-Caffo interval unchanged
    x, n = np.array([3, 3, 3, 3]), np.array([10, 10, 10, 10])
    d, se, p = bench.tost(12, 40, 12, 40, 0.1)
    c = bench.clustered_tost(x, n, x, n, 0.1)
    assert c["se"] == pytest.approx(se, rel=1e-12) and c["df"] == math.inf
    assert c["p"] == pytest.approx(p, rel=1e-12)
    # all agents reached: finite error, the agent-level one
    c = bench.clustered_tost(n, n, n, n, 0.03)
    assert c["se"] == pytest.approx(bench.tost(40, 40, 40, 40, 0.03)[1], rel=1e-12)
    assert math.isnan(c["deff"])


def test_one_agent_per_map_gives_design_effect_m_over_m_minus_1(bench):
    x = np.array([1, 0, 1, 1, 0, 0, 1, 0, 1, 1])
    c = bench.clustered_tost(x, np.ones(10), x[::-1], np.ones(10), 0.03)
    assert c["deff1"] == pytest.approx(10 / 9, rel=1e-12)
    assert c["deff"] == pytest.approx(10 / 9, rel=1e-12)
    assert c["df"] == pytest.approx(18.0, rel=1e-12)  # equal variances: 2 (M - 1)


def test_per_map_counts_and_compare(bench):
    subj = [f"agent{i:03d}" for i in range(4)]
    metrics = pd.DataFrame({"task": ["T5"] * 4, "subject": subj, "trial": 0,
                            "reached_goal": [True, True, True, False],
                            "detour_success": np.nan,
                            "shortcut_taken": [True, False, False, np.nan]})
    trials = pd.DataFrame({"task": ["T5"] * 4, "subject": subj, "trial": 0,
                           "subgoal_seed": [0, 1, 0, 1]})
    c = bench.per_map_counts(metrics, trials)
    assert c.to_dict("list") == {
        "task": ["T5"] * 4, "measure": ["reached_goal"] * 2 + ["shortcut_taken"] * 2,
        "map": [0, 1, 0, 1], "agents": [2, 2, 2, 1], "successes": [2, 1, 1, 0]}
    moved = c.assign(successes=c["agents"])
    df = bench.compare(c, moved, 3.0)
    assert df[["task", "measure", "maps"]].to_dict("list") == {
        "task": ["T5", "T5"], "measure": ["reached_goal", "shortcut_taken"],
        "maps": ["2/2", "2/2"]}
    assert df["original_pct"].tolist() == pytest.approx([75.0, 100 / 3])
    assert df["diff_points"].tolist() == pytest.approx([25.0, 200 / 3])
    assert not df["equivalent"].any()
    with pytest.raises(ValueError, match="T5 shortcut_taken: no agents on the moved plan"):
        bench.compare(c, moved[moved["measure"] == "reached_goal"], 3.0)


def test_maps_above_n_is_refused(bench, capsys):
    with pytest.raises(SystemExit):
        bench.main(["--n", "4", "--maps", "5"])
    assert "--maps: expected 1 <= maps <= n (4), got 5" in capsys.readouterr().err


@pytest.mark.slow
def test_tiny_run_prints_the_problem_size_and_the_same_bytes_twice(bench, capsys):
    args = ["--n", "3", "--maps", "2", "--tasks", "T5"]
    bench.main(args)
    first = capsys.readouterr()
    bench.main(args)
    second = capsys.readouterr()
    assert first.out == second.out
    lines = first.out.splitlines()
    assert lines[0].startswith("problem: deepmind, 1 tasks x 3 agents on 2 cognitive maps per plan")
    table = [ln.split() for ln in lines[2:4]]
    assert [r[:3] for r in table] == [["T5", "reached_goal", "2/2"],
                                      ["T5", "shortcut_taken", "2/2"]]
    assert "wall" in first.err and "CPU" in first.err


def test_carried_maps_are_the_original_maps_turned():
    """benchmarks/invariance_sources.py: the original's maps moved onto the turned plan cell for
    cell (its carried-maps check rests on this)."""
    from snap_behav.agent.simulate import SimConfig, agent_maps

    src = load_benchmark("invariance_sources")
    base, turned = src.plans(nudge=True)
    t0, t1 = base.task("T5"), turned.task("T5")
    np.testing.assert_allclose(np.array(t0.start) @ src.TURN.T + src.OFFSET, t1.start,
                               atol=1e-9)
    maps = agent_maps(base, SimConfig(n_maps=2), 0)
    carried = src.carried_maps(base, turned, maps)
    for m0, m1 in zip(maps, carried, strict=True):
        np.testing.assert_allclose(m0.subgoals.xy @ src.TURN.T + src.OFFSET, m1.subgoals.xy)
        assert sorted(round(w, 9) for *_, w in m0.graph.edges) == \
            sorted(round(w, 9) for *_, w in m1.graph.edges)
