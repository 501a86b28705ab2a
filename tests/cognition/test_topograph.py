"""Topological graph and planner (paper 3.5, fallback 3.3)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from snap_behav.catalog import load_venue
from snap_behav.cognition.arr import ARR, OptimalARR
from snap_behav.cognition.cogmap import CognitiveMapConfig, build_cognitive_map
from snap_behav.cognition.topograph import AUTO_FACTOR, TopologicalGraph, relative_neighbourhood
from snap_behav.spatial.paths import line_of_sight


@pytest.fixture(scope="module")
def deepmind():
    venue = load_venue("deepmind")
    return venue, venue.grid()


@pytest.fixture(scope="module")
def subgoal_states(deepmind):
    _, grid = deepmind
    return build_cognitive_map(grid, CognitiveMapConfig(k=16)).subgoals.states


@pytest.mark.parametrize("tau", [6.0, 12.0, 20.0])
def test_every_edge_respects_tau(deepmind, subgoal_states, tau):
    _, grid = deepmind
    arr = OptimalARR(grid)
    graph = TopologicalGraph(grid, subgoal_states, arr, tau=tau)
    d = arr.distance(subgoal_states, subgoal_states)
    edges = {(i, j) for i, j, _ in graph.edges}
    for i in range(len(subgoal_states)):
        for j in range(i + 1, len(subgoal_states)):
            assert ((i, j) in edges) == (d[i, j] <= tau)
    for i, j, w in graph.edges:
        assert w == pytest.approx(d[i, j])


def test_los_edges_have_line_of_sight_and_near_straight_routes(deepmind, subgoal_states):
    _, grid = deepmind
    graph = TopologicalGraph(grid, subgoal_states, OptimalARR(grid), tau="los")
    assert graph.edges
    for i, j, w in graph.edges:
        a, b = graph.xy[i], graph.xy[j]
        assert line_of_sight(grid, a, b)
        assert w <= AUTO_FACTOR * math.dist(a, b) + 1e-9


def test_auto_graph_is_the_relative_neighbourhood_graph_and_connects_every_task(
        deepmind, subgoal_states):
    venue, grid = deepmind
    arr = OptimalARR(grid)
    graph = TopologicalGraph(grid, subgoal_states, arr, tau="auto")
    d = arr.distance(subgoal_states, subgoal_states)
    edges = {(i, j) for i, j, _ in graph.edges}
    k = len(subgoal_states)
    for i in range(k):
        for j in range(i + 1, k):
            blocked = any(max(d[i, m], d[j, m]) < d[i, j] for m in range(k) if m not in (i, j))
            assert ((i, j) in edges) == (not blocked)
    assert relative_neighbourhood(np.array([[0, 1, 2], [1, 0, 1], [2, 1, 0.0]])) == [(0, 1), (1, 2)]
    for task in venue.tasks:
        route = graph.plan(task.start, task.goal)
        assert route.connected, task.id


def test_plan_walks_graph_edges_from_start_to_goal(deepmind):
    venue, grid = deepmind
    cmap = build_cognitive_map(grid, CognitiveMapConfig(k=16, tau=16.0))
    task = venue.task("T1")
    start, goal = task.start, task.goal
    route = cmap.plan(start, goal)
    assert route.connected
    assert route.nodes[0] == "start" and route.nodes[-1] == "goal"
    inner = route.nodes[1:-1]
    for a, b in zip(inner, inner[1:], strict=False):
        assert b in cmap.graph.neighbours(a)
    np.testing.assert_allclose(route.waypoints[-1], goal)
    assert math.isfinite(route.length) and route.length > 0


@pytest.mark.parametrize("tau", [16.0, "auto"])
def test_removing_an_edge_replans_around_it(deepmind, tau):
    venue, grid = deepmind
    cmap = build_cognitive_map(grid, CognitiveMapConfig(k=16, tau=tau))
    routes = [(t, cmap.plan(t.start, t.goal)) for t in venue.tasks]
    task, first = next((t, r) for t, r in routes if r.connected and len(r.nodes) >= 4)
    start, goal = task.start, task.goal
    inner = first.nodes[1:-1]
    a, b = inner[0], inner[1]
    spare = cmap.graph.copy()
    assert cmap.graph.remove_edge(a, b)
    assert b in spare.neighbours(a)  # a copy keeps its own edges
    assert not cmap.graph.remove_edge(a, b)
    again = cmap.plan(start, goal)
    pairs = set(zip(again.nodes[1:-1], again.nodes[2:-1], strict=False))
    assert (a, b) not in pairs and (b, a) not in pairs
    assert again.length >= first.length - 1e-9 or not again.connected


def test_no_path_falls_back_to_descending_arr_sums(deepmind, subgoal_states):
    venue, grid = deepmind
    arr = ARR(grid.n_free)  # nothing experienced: no edges at all
    arr.update(subgoal_states[:3])  # a little experience, so the ARR sums differ
    graph = TopologicalGraph(grid, subgoal_states, arr, tau=12.0)
    task = venue.task("T1")
    route = graph.plan(task.start, task.goal)
    assert not route.connected and route.length == math.inf
    order = list(route.nodes[1:-1])
    assert sorted(order) == list(range(len(subgoal_states)))
    sums = arr.sums(subgoal_states)[order]
    assert np.all(np.diff(sums) <= 1e-12)


def test_bad_tau_and_points_are_rejected(deepmind, subgoal_states):
    _, grid = deepmind
    with pytest.raises(ValueError, match="tau"):
        TopologicalGraph(grid, subgoal_states, OptimalARR(grid), tau=-1.0)
    graph = TopologicalGraph(grid, subgoal_states, OptimalARR(grid), tau=10.0)
    with pytest.raises(ValueError, match="free cell"):
        graph.plan((0.5, 0.5), (5.5, 5.5))  # (0.5, 0.5) is in the outer wall


def test_arr_value_is_the_eq8_potential(deepmind):
    venue, grid = deepmind
    cmap = build_cognitive_map(grid, CognitiveMapConfig(k=16))
    goal = venue.layout.point("goal")
    phi = cmap.arr_value(np.array([goal, (goal[0] - 3.0, goal[1])]), goal)
    assert phi[0] == pytest.approx(1.0)
    assert phi[1] == pytest.approx(math.exp(-0.1 * 3.0))
    assert cmap.arr_distance(goal, (goal[0] - 3.0, goal[1])) == pytest.approx(3.0)


def test_map_from_a_replay_buffer_uses_only_experience():
    venue = load_venue("fourroom")
    grid = venue.grid()
    rng = np.random.default_rng(0)
    # a random walk confined to the top-left room's cells
    room = [s for s in range(grid.n_free) if grid.xy_of_state(s)[0] < 6 and
            grid.xy_of_state(s)[1] > 7]
    cells = set(room)
    walk = [room[0]]
    adj = {s: [t for t in room if t != s and np.abs(grid.free_cells[t] - grid.free_cells[s]).max()
               == 1] for s in room}
    for _ in range(400):
        walk.append(adj[walk[-1]][rng.integers(len(adj[walk[-1]]))])
    arr = ARR(grid.n_free)
    arr.update(walk, grid.xy_of_state(np.array(walk)))
    pairs = np.c_[walk[:-1], walk[1:]]
    cmap = build_cognitive_map(grid, CognitiveMapConfig(k=4, tau="auto"), transitions=pairs,
                               arr=arr)
    assert set(cmap.subgoals.states.tolist()) <= cells
    assert (cmap.subgoals.labels[[s for s in range(grid.n_free) if s not in cells]] == -1).all()
    inside = grid.xy_of_state(room[-1])
    assert cmap.plan(grid.xy_of_state(room[0]), inside).connected
    assert not cmap.plan(grid.xy_of_state(room[0]), venue.layout.point("goal")).connected


def test_bridging_joins_the_pieces_the_tau_rule_leaves_by_their_shortest_arr_link():
    """A 30 m corridor, subgoals at x = 0.5, 2.5, 4.5 and 20.5, 22.5, 29.5, tau = 5 m: three
    pieces; bridging adds exactly the two shortest links between pieces (22.5-29.5: 7 m first,
    the smallest piece; then 4.5-20.5: 16 m) and nothing else."""
    from snap_behav.cognition.topograph import bridge_components
    from snap_behav.spatial.grid import GridMap

    grid = GridMap(np.ones((1, 30), bool), 1.0, (0.0, 0.0))
    states = [0, 2, 4, 20, 22, 29]
    graph = TopologicalGraph(grid, states, OptimalARR(grid), tau=5.0)
    before = sorted((i, j) for i, j, _ in graph.edges)
    assert len(set(graph.components().tolist())) == 3
    added = bridge_components(graph)
    assert [(i, j) for i, j, _ in added] == [(4, 5), (2, 3)]
    assert [w for _, _, w in added] == pytest.approx([7.0, 16.0])
    assert set(graph.components().tolist()) == {0}
    assert sorted((i, j) for i, j, _ in graph.edges) == sorted(before + [(2, 3), (4, 5)])
    assert bridge_components(graph) == []  # already whole: nothing added


def test_bridging_links_by_the_distances_given():
    """A 6 x 30 m hall, subgoals along its bottom row at x = 0.5, 2.5, 4.5, 20.5, 22.5, 29.5,
    tau = 5 m. Linked by an agent's revalued ARR in which the bottom row's cells 23-28 are
    blocked, the smallest piece (29.5) joins 22.5 by the way round them, up a row and back
    (5 + 2 sqrt 2 m), not by the 7 m along the bottom row."""
    from snap_behav.cognition.topograph import bridge_components
    from snap_behav.spatial.grid import GridMap

    grid = GridMap(np.ones((2, 30), bool), 1.0, (0.0, 0.0))
    arr = OptimalARR(grid)
    states = [int(grid.state_of_xy(np.array([[x, 0.5]]))[0]) for x in (0.5, 2.5, 4.5, 20.5,
                                                                          22.5, 29.5)]
    blocked = [int(grid.state_of_xy(np.array([[x + 0.5, 0.5]]))[0]) for x in range(23, 29)]
    rev = arr.revalued(blocked)
    d = np.asarray(rev.pair_distances(states, states), dtype=float)
    graph = TopologicalGraph(grid, states, arr, tau=5.0)
    plain = TopologicalGraph(grid, states, arr, tau=5.0)
    assert [(i, j) for i, j, _ in bridge_components(plain)] == [(4, 5), (2, 3)]
    added = bridge_components(graph, distances=d)
    assert [(i, j) for i, j, _ in added] == [(4, 5), (2, 3)]
    assert added[0][2] == pytest.approx(d[4, 5]) and d[4, 5] == pytest.approx(5 + 2 * 2 ** 0.5)
    assert set(graph.components().tolist()) == {0}


def test_bridging_never_joins_a_forbidden_pair():
    """Same corridor; the 22.5-29.5 link is forbidden (an agent removed it): the smallest
    piece joins by its next shortest link, 20.5-29.5 (9 m)."""
    from snap_behav.cognition.topograph import bridge_components
    from snap_behav.spatial.grid import GridMap

    grid = GridMap(np.ones((1, 30), bool), 1.0, (0.0, 0.0))
    graph = TopologicalGraph(grid, [0, 2, 4, 20, 22, 29], OptimalARR(grid), tau=5.0)
    forbid = np.zeros((6, 6), bool)
    forbid[4, 5] = forbid[5, 4] = True
    added = bridge_components(graph, forbid)
    assert [(i, j) for i, j, _ in added] == [(3, 5), (2, 3)]
    assert [w for _, _, w in added] == pytest.approx([9.0, 16.0])
    graph.remove_edge(3, 5)
    assert graph.removed == frozenset({(3, 5)})
