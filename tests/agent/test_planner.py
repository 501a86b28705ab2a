"""Adaptive planner (paper 3.5): a blocked door cuts every route through it; open-line retry."""

import math
from dataclasses import replace

import numpy as np
import pytest

from snap_behav.agent.planner import AdaptivePlanner, PlannerConfig
from snap_behav.agent.simulate import SimConfig, agent_maps, simulate_agents


def _planner_at_west_door(deepmind):
    cmap = agent_maps(deepmind, SimConfig(), 0)[0]
    task = deepmind.task("T4")
    # route_memory (off by default since session 13) is what these tests are about
    pl = AdaptivePlanner(cmap, task.goal, SimConfig().planner.with_extensions("route_memory"))
    xy = np.array([9.4, 7.0])  # in front of the (closed) west door, facing it
    pl._plan(xy, 0, replan=False)
    pl._heading_to_target = 0.0
    pl._boundary_xy = np.array([10.0, 7.0])  # where the BVC ray meets the door
    return cmap, pl, xy


def test_a_new_boundary_removes_every_edge_whose_training_route_runs_through_it(deepmind):
    cmap, pl, xy = _planner_at_west_door(deepmind)
    g = pl.graph
    before = len(g.edges)
    pl._remove_current_edge(1)
    # the door cell is free in the TRAINING map: its ARR row is the remembered boundary
    b = int(cmap.grid.state_of_xy(np.array([[10.25, 7.0]]))[0])
    assert b >= 0
    row = np.asarray(cmap.arr.distance([b], np.arange(cmap.grid.n_free))).ravel()
    st = g.states
    slack = pl.config.route_slack
    assert len(g.edges) < before
    for i, j, w in g.edges:
        assert row[st[i]] + row[st[j]] > w + slack
    for i, w in pl._goal_edges.items():
        assert row[pl.goal_state] + row[st[i]] > w + slack
    # the replanned route's legs never use the door
    pl._plan(xy, 2, replan=True)
    nodes = [n for n in pl.route if n >= 0]
    for a, c in zip(nodes[:-1], nodes[1:], strict=True):
        assert row[st[a]] + row[st[c]] > g.neighbours(a)[c] + slack


def test_a_known_wall_removes_only_the_edge_towards_the_target(deepmind):
    cmap = agent_maps(deepmind, SimConfig(), 0)[0]
    pl = AdaptivePlanner(cmap, deepmind.task("T1").goal, PlannerConfig())
    pl._plan(np.array([8.5, 22.5]), 0, replan=False)
    pl._heading_to_target = math.pi  # towards the outer west wall: a wall of the training map
    pl._boundary_xy = np.array([1.0, 22.5])
    pl._remove_current_edge(1)
    assert pl._boundary_rows == []


def test_open_line_retry_needs_the_ray_to_see_past_earlier_failures(deepmind):
    cmap = agent_maps(deepmind, SimConfig(), 0)[0]
    goal = np.array([15.5, 11.5])
    pl = AdaptivePlanner(cmap, goal, PlannerConfig().with_extensions("retry_margin"))
    xy = goal + np.array([0.0, 12.0])
    assert pl._sees_past_failures(xy, 12.0, 9.0)
    pl.vector_fail_points.append(goal + np.array([0.3, 4.5]))  # 7.5 m ahead, on the line
    assert not pl._sees_past_failures(xy, 12.0, 8.0)  # the ray does not reach 1 m past it
    pl.vector_fail_points[-1] = goal + np.array([0.3, 11.0])  # 1 m ahead: seen past
    assert pl._sees_past_failures(xy, 12.0, 9.0)


def test_a_state_unknown_to_the_agents_arr_is_no_evidence_of_a_blocked_edge(deepmind):
    """Incremental learning: the agent's own ARR may not link where it stands to the target;
    that alone must not read as a reward-prediction error (it removed an edge every step)."""
    cmap = agent_maps(deepmind, SimConfig(), 0)[0]
    pl = AdaptivePlanner(cmap, deepmind.task("T1").goal, PlannerConfig())
    xy = np.array([8.5, 22.5])
    pl.step(xy, 1.0, 0.0, 0)  # a boundary towards the goal: topological, a route is planned
    assert pl.mode == "topological" and pl.target_node >= 0
    row = pl._target_row.copy()
    row[pl._state(xy)] = np.inf
    pl._target_row = row
    for t in range(1, 4):  # a few steps without progress, a boundary towards the target
        pl.step(xy, 1.0, 1.0, t, True, 5.0, 0.0)
    assert pl.edges_removed == 0
    assert math.isfinite(pl.rpe) and pl.rpe <= pl.config.rpe_threshold


def test_vector_rpe_ends_a_vector_attempt_that_makes_no_progress(deepmind):
    """vector_rpe: pressed against a wall with a low BVC signal, the attempt ends after the
    steps the RPE allows (rpe_efficiency * step_length per step against rpe_threshold)."""
    cmap = agent_maps(deepmind, SimConfig(), 0)[0]
    goal = np.array([15.5, 11.5])
    xy = goal + np.array([0.0, 6.0])
    modes = {}
    for name, config in (("off", PlannerConfig().without("vector_rpe")),
                         ("on", PlannerConfig())):
        pl = AdaptivePlanner(cmap, goal, config)
        seen = []
        for t in range(40):  # the agent never moves; the BVCs see nothing in the way
            pl.step(xy, 0.1, 0.1, t, True, math.inf, 9.0)
            seen.append(pl.mode)
        modes[name] = seen
    assert set(modes["off"]) == {"vector"}
    c = PlannerConfig()
    allowed = int(c.rpe_threshold / (c.rpe_efficiency * 0.5))
    assert modes["on"][:allowed + 1] == ["vector"] * (allowed + 1)
    assert modes["on"][allowed + 1] == "topological"


def test_open_line_memory_stops_retrying_a_failed_open_line_from_farther_away(deepmind):
    """open_line_memory: an attempt begun through an open line that meets a boundary r m from
    the goal ends the open-line retries until the agent is closer than r (without it the
    same open line is retried at once)."""
    cmap = agent_maps(deepmind, SimConfig(), 0)[0]
    goal = np.array([15.5, 11.5])
    far = goal + np.array([0.0, 12.0])
    results = {}
    for memory in (False, True):
        cfg = replace(PlannerConfig().with_extensions("open_line"), open_line_memory=memory)
        pl = AdaptivePlanner(cmap, goal, cfg)
        pl.step(far, 0.0, 0.0, 0)  # quiet: vector navigation (the base rule)
        pl.step(far + [0.0, -2.0], 1.0, 0.0, 1, True, 9.0, 1.0)  # a boundary: topological
        assert pl.mode == "topological" and pl.vector_fail_distance == pytest.approx(10.0)
        pl.step(far, 0.0, 0.0, 2, True, 9.0, 9.0)  # 12 m out, the ray clear: an open line
        assert pl.mode == "vector" and pl._via_open_line
        pl.step(far + [0.0, -1.0], 1.0, 0.0, 3, True, 9.0, 1.0)  # it fails 11 m out
        assert pl.mode == "topological"
        pl.step(far, 0.0, 0.0, 4, True, 9.0, 9.0)  # the same open line again
        results[memory] = pl.mode
        if memory:
            assert pl.open_fail_distance == pytest.approx(11.0)
            pl.step(goal + [0.0, 9.0], 0.0, 0.0, 5, True, 9.0, 8.5)  # closer than 11 m
            assert pl.mode == "vector"
    assert results == {False: "vector", True: "topological"}


def test_open_line_memory_batched_rollouts_give_the_per_agent_bytes(controller, monkeypatch):
    from snap_behav.agent import batch
    from snap_behav.catalog import load_venue

    monkeypatch.setattr(batch, "MIRROR_SHA256", batch.mirror_source_sha256())
    venue = load_venue("gen:corridors:2000")
    tasks = [t for t in venue.tasks if t.id == "S1"]
    cfg = SimConfig(n_maps=2, planner=replace(PlannerConfig().with_extensions("open_line"),
                                              open_line_memory=True))
    out = []
    for batched in (False, True):
        s, t = simulate_agents(venue, tasks, n=4, seed=1, config=cfg, controller=controller,
                               batched=batched)
        out.append(tuple(_parquet_bytes(df) for df in (s, t)))
    assert out[0] == out[1]


def _parquet_bytes(df) -> bytes:
    import io

    buf = io.BytesIO()
    df.to_parquet(buf)
    return buf.getvalue()
