"""The ``origin_node`` planner extension: the trial's origin ``o`` stays a node of the agent's
graph (3.5 plans "between o and d"), so a replan from a free position can go back past it."""

from dataclasses import replace

import numpy as np
import pytest

from snap_behav.agent.planner import EXTENSIONS, KEPT, AdaptivePlanner, PlannerConfig
from snap_behav.agent.simulate import SimConfig, simulate_agents
from snap_behav.cognition.arr import OptimalARR
from snap_behav.cognition.cogmap import CognitiveMap, CognitiveMapConfig
from snap_behav.cognition.topograph import TopologicalGraph
from snap_behav.spatial.grid import GridMap

# a 30 m corridor (1 m cells), subgoals near both ends: 25 m apart, beyond tau = 12 m, so the
# tau rule leaves no edge between them (the bridge joins them by a 25 m link)
GRID = GridMap(np.ones((1, 30), dtype=bool), 1.0)
START = np.array([10.5, 0.5])
GOAL = np.array([0.5, 0.5])
HERE = np.array([20.5, 0.5])  # where the agent stands after walking 10 m past its start


def _corridor_map() -> CognitiveMap:
    arr = OptimalARR(GRID)
    states = GRID.state_of_xy(np.array([[2.5, 0.5], [27.5, 0.5]]))
    graph = TopologicalGraph(GRID, states, arr, tau=12.0)
    return CognitiveMap(GRID, CognitiveMapConfig(tau=12.0), None, arr, graph)


def _first_target(config: PlannerConfig, start_xy=START) -> tuple[np.ndarray, AdaptivePlanner]:
    pl = AdaptivePlanner(_corridor_map(), GOAL, config, start_xy=start_xy)
    pl.step(START, 0.0, 0.0, 0)  # no boundary towards the goal: vector navigation
    assert pl.mode == "vector"
    pl.step(HERE, 1.0, 1.0, 1)  # a boundary: topological navigation, planned from here
    assert pl.mode == "topological"
    return pl.target.copy(), pl


@pytest.mark.parametrize("start_xy", [START, None])
def test_the_replan_goes_back_through_the_origin_not_away_from_the_goal(start_xy):
    base = replace(PlannerConfig(), route_aim=False)
    # without o: the only subgoal within tau of HERE is the far one (7 m on, away from the goal)
    target, pl = _first_target(base)
    assert pl.origin_node is None and pl.graph.k == 2
    assert target[0] == pytest.approx(27.5)
    # with o (given, or taken where the first plan is made: START was a vector step, so HERE)
    target, pl = _first_target(base.with_extensions("origin_node"), start_xy)
    assert pl.graph.k == 3 and pl.origin_node == 2
    if start_xy is None:  # o is where the first plan was made: no way back past the start
        assert pl.graph.xy[2] == pytest.approx(HERE)
        assert target[0] == pytest.approx(27.5)
    else:
        assert pl.graph.xy[2] == pytest.approx(START)
        assert target[0] == pytest.approx(START[0])  # back to o (10 m), o -> goal 10 m
        assert pl.route == [2, -2]
    # the map's own graph is never changed
    assert pl.cmap.graph.k == 2


def test_origin_node_is_a_named_extension_off_by_default():
    assert not PlannerConfig().origin_node and "origin_node" not in KEPT
    assert "origin_node" not in PlannerConfig().extensions_on()
    on = PlannerConfig().with_extensions("origin_node")
    assert on.origin_node and on.extensions_on()[-2:] == ("origin_node", "route_aim")
    assert on.without("origin_node") == PlannerConfig()
    assert EXTENSIONS["origin_node"].rationale


def test_origin_node_batched_rollouts_give_the_per_agent_bytes(controller):
    from snap_behav.catalog import load_venue

    venue = load_venue("gen:streets:4001:random")
    tasks = [t for t in venue.tasks if t.id == "D1"]
    cfg = SimConfig(n_maps=2, planner=PlannerConfig().with_extensions("origin_node"))
    out = []
    for batched in (False, True):
        s, t = simulate_agents(venue, tasks, n=3, seed=0, config=cfg, controller=controller,
                               batched=batched)
        out.append((s.to_csv(index=False), t.to_csv(index=False)))
    assert out[0] == out[1]
