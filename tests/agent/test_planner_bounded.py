"""The planner's search from a free position with a numeric tau stops at tau (issue 18): the
same routes as with the whole distance field, including where the bridge needs the nearest
subgoal beyond tau."""

import copy

import numpy as np
import pytest

from snap_behav.agent.planner import AdaptivePlanner
from snap_behav.agent.simulate import SimConfig, agent_maps
from snap_behav.cognition.arr import OptimalARR


class _WholeFields:
    """The map's ARR without ``distance_within``: the planner searches whole fields."""

    def __init__(self, arr: OptimalARR) -> None:
        self._arr = arr

    def distance(self, a, b=None):
        return self._arr.distance(a, b)

    def sums(self, s):
        return self._arr.sums(s)


@pytest.mark.parametrize("tau", [16.0, 6.0, 1.5])
def test_bounded_search_gives_the_whole_fields_routes(deepmind, tau, monkeypatch):
    cmap = agent_maps(deepmind, SimConfig(), 0)[0]
    calls = {"bounded": 0, "whole": 0}
    real_within, real_distance = OptimalARR.distance_within, OptimalARR.distance

    def within(self, *a, **k):
        calls["bounded"] += 1
        return real_within(self, *a, **k)

    def distance(self, a, b=None):
        if b is not None and len(np.atleast_1d(b)) == len(cmap.graph.states):
            calls["whole"] += 1  # a start's field towards the subgoals (the bridge's fallback)
        return real_distance(self, a, b)

    monkeypatch.setattr(OptimalARR, "distance_within", within)
    monkeypatch.setattr(OptimalARR, "distance", distance)
    goal = deepmind.task("T4").goal
    rng = np.random.default_rng(1)
    states = rng.choice(cmap.grid.n_free, 60, replace=False)
    xys = cmap.grid.xy_of_state(states) + rng.uniform(-0.2, 0.2, (60, 2))
    bounded, whole = AdaptivePlanner(cmap, goal), AdaptivePlanner(cmap, goal)
    for pl in (bounded, whole):
        pl.graph = copy.deepcopy(pl.graph)
        pl.graph.tau = tau  # a smaller tau: starts with no subgoal within it (the bridge)
        pl._goal_edges = pl._initial_goal_edges()
    whole.arr = _WholeFields(cmap.arr)
    # a removed edge, a remembered boundary and leg bans: every input of the start's edges
    for pl in (bounded, whole):
        i, j, _ = pl.graph.edges[0]
        pl.graph.remove_edge(i, j)
        pl.edges_removed = 1
        b = cmap.grid.xy_of_state(np.array([states[0]]))[0]
        pl.boundaries.append(b)
        pl._boundary_rows.append(np.asarray(cmap.arr.distance([states[0]])).ravel())
        pl.leg_bans = {1}
    routes = []
    for pl in (bounded, whole):
        routes.append([pl._search(xy) for xy in xys])
    assert routes[0] == routes[1]
    assert any(r is not None for r in routes[0])
    assert calls["bounded"] > 0
    if tau == 1.5:  # few starts reach a subgoal within 1.5 m: whole fields for the others
        assert calls["whole"] > 0
