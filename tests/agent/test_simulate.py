"""The optimal SR/ARR agent (paper 5): tables, determinism, knowledge, detours and shortcuts."""

import numpy as np
import pandas as pd
import pytest
import shapely
from shapely.geometry import LineString

from snap_behav.agent.simulate import SimConfig, agent_maps, make_planners, simulate_agents
from snap_behav.cognition.arr import OptimalARR
from snap_behav.io.tables import read_trajectories, write_trajectories


@pytest.fixture(scope="module")
def dm_runs(deepmind, controller):
    samples, trials = simulate_agents(deepmind, deepmind.select("T3,T4,T5"), n=12, seed=5,
                                      controller=controller)
    return samples, trials


def test_tables_follow_the_schema_and_policy_share_is_one(dm_runs, tmp_path):
    samples, trials = dm_runs
    path = write_trajectories(samples, tmp_path / "a.parquet", trials)
    s2, t2, _ = read_trajectories(path)
    assert set(s2["source"]) == {"agent"} and not s2["synthetic"].any()
    assert set(s2["study"]) == {"snap-agent"}
    assert len(t2) == 3 * 12 and set(t2["subject"]) == {f"agent{i:03d}" for i in range(12)}
    for col in ("reached_goal", "steps", "policy_step_share", "mode_switches", "edges_removed",
                "replans", "time_to_first_replan"):
        assert col in t2.columns
    assert (t2["policy_step_share"] == 1.0).all()
    # every trial starts at its task's start, time steps of 0.5 s
    first = s2.groupby(["task", "subject"]).head(1)
    assert np.allclose(first["t"], 0.0)
    one = s2[(s2.subject == "agent000") & (s2.task == "T3")]
    assert np.allclose(np.diff(one["t"]), 0.5)


def test_same_seed_identical_bytes(deepmind, controller, tmp_path):
    def run(seed, name):
        s, t = simulate_agents(deepmind, deepmind.select("T1"), n=4, seed=seed,
                               controller=controller)
        return write_trajectories(s, tmp_path / name, t, {"seed": seed})

    a, b, c = run(3, "a.parquet"), run(3, "b.parquet"), run(4, "c.parquet")
    assert a.read_bytes() == b.read_bytes()
    assert a.with_suffix(".trials.parquet").exists()
    sa, _, _ = read_trajectories(a)
    sc, _, _ = read_trajectories(c)
    assert not (len(sa) == len(sc) and np.allclose(sa[["x", "y"]], sc[["x", "y"]]))


def test_knowledge_is_the_training_layout(deepmind):
    cfg = SimConfig()
    maps = agent_maps(deepmind, cfg, seed=0)
    train = deepmind.grid()
    ref = OptimalARR(train)
    for task in deepmind.select("T3,T4,T5"):
        test_grid = deepmind.grid(task)
        assert not np.array_equal(test_grid.free, train.free)
        for p in make_planners(maps, task, 3, cfg):
            assert np.array_equal(p.cmap.grid.free, train.free)
            # the ARR it plans with: geodesics of the TRAINING layout
            s = p.graph.states
            np.testing.assert_allclose(p.arr.distance(s, s), ref.distance(s, s))
    # T5: the opened shortcut door is unknown to the map (its cell is a wall there)
    door = deepmind.layout.door("shortcut_door").centre
    assert train.state_of_xy(np.array([door]))[0] < 0
    assert deepmind.grid(deepmind.task("T5")).state_of_xy(np.array([door]))[0] >= 0


def test_detour_trials_that_reach_the_goal_learnt_the_door_was_shut(dm_runs, deepmind):
    samples, trials = dm_runs
    det = trials[trials.task.isin(["T3", "T4"]) & trials.reached_goal]
    assert len(det) >= 12
    # every successful trial that came near the blocked door got round it by learning it was
    # shut: edges removed for their RPE, or states blocked where the BVCs sensed it
    # (revaluation) ...
    door = np.array(deepmind.layout.door("west_door").centre)
    met = []
    for _, r in det.iterrows():
        g = samples[(samples.task == r.task) & (samples.subject == r.subject)]
        met.append(np.hypot(g.x - door[0], g.y - door[1]).min() < 1.5)
    met = np.array(met)
    assert met.sum() >= len(det) // 2
    learnt = (det["edges_removed"] > 0) | (det["revaluations"] > 0)
    assert learnt[met].all()
    # ... and most of them did (a few walk by the south door in vector mode, never blocked)
    assert learnt.mean() >= 0.8


def _crosses_door(samples, door_geom):
    area = door_geom.buffer(0.05)
    out = {}
    for subj, g in samples.groupby("subject"):
        line = LineString(g[["x", "y"]].to_numpy()) if len(g) > 1 else None
        out[subj] = bool(line is not None and line.intersects(area))
    return pd.Series(out)


def test_shortcut_needs_vector_navigation_or_a_sensed_opening(deepmind, controller, dm_runs):
    # section 3.5: the shortcut is taken by vector navigation; with the ``openings`` extension
    # (session 12) the BVCs that see through the opened door also revalue the map, so
    # topological navigation takes it too, and only then
    door = deepmind.layout.door("shortcut_door").geometry
    samples, _ = dm_runs
    with_vector = _crosses_door(samples[samples.task == "T5"], door).mean()
    from dataclasses import replace
    base = SimConfig()
    no_vector = replace(base.planner, vector_navigation=False)
    s2, t2 = simulate_agents(deepmind, deepmind.select("T5"), n=40, seed=0,
                             config=replace(base, planner=no_vector.without("openings")),
                             controller=controller)
    without = _crosses_door(s2, door).mean()
    assert (t2["vector_share"] == 0).all()
    assert without <= 0.05
    assert with_vector > without
    s3, t3 = simulate_agents(deepmind, deepmind.select("T5"), n=40, seed=0,
                             config=replace(base, planner=no_vector), controller=controller)
    crossed = _crosses_door(s3, door)
    assert (t3["vector_share"] == 0).all()
    assert crossed.mean() >= 0.5
    learnt = t3.set_index("subject")["revaluations"] > 0
    assert learnt[crossed[crossed].index].all()  # every agent through the door sensed it open
    # (the route aim's own justification, the previous controller taking the opened door when
    # aimed at a subgoal round the corner, is an ablation: `snap-behav evaluate --ablation`)


def test_straight_run_to_a_visible_goal_is_vector_navigation_only(open_room, controller):
    s, t = simulate_agents(open_room, n=6, seed=0, controller=controller)
    assert t["reached_goal"].all()
    assert (t["vector_share"] == 1.0).all() and (t["mode_switches"] == 0).all()
    assert (t["edges_removed"] == 0).all()
    assert set(s["event"]) <= {"vector", "end"}


def test_agent_trajectories_stay_in_the_free_area(dm_runs, deepmind):
    samples, _ = dm_runs
    for task_id, g in samples.groupby("task"):
        area = deepmind.task(task_id).test_layout(deepmind.layout).free_area
        shapely.prepare(area)
        assert shapely.contains_xy(area, g["x"].to_numpy(), g["y"].to_numpy()).all()
        for _, tr in g.groupby("subject"):
            xy = tr[["x", "y"]].to_numpy()
            moved = np.any(np.diff(xy, axis=0) != 0, axis=1)
            segs = [LineString([a, b]) for a, b, m in zip(xy[:-1], xy[1:], moved, strict=True)
                    if m]
            assert all(area.covers(sg) for sg in segs)


def test_recorded_settings_keep_the_maps_k_tau_gamma_flat():
    """The manifest / report record of an agent: k / tau / gamma where they stood before
    SimConfig embedded CognitiveMapConfig, other map fields only where they differ."""
    from dataclasses import replace

    from snap_behav.study.compare import config_dict

    cfg = SimConfig()
    rec = config_dict(cfg)
    assert [k for k in rec][:6] == ["study", "source", "n_maps", "k", "tau", "gamma"]
    assert (rec["k"], rec["tau"], rec["gamma"]) == (None, 16.0, 0.95) and "cogmap" not in rec
    assert rec["planner"]["vector_navigation"] is True  # nested configs as dicts
    other = replace(cfg, cogmap=replace(cfg.cogmap, k=12, tau=8.0, method="sr-options", lam=0.2))
    rec = config_dict(other)
    assert (rec["k"], rec["tau"]) == (12, 8.0)
    assert rec["cogmap"] == {"method": "sr-options", "lam": 0.2}
