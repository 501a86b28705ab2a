"""Transition revaluation (``revaluation``) with a subgoal in the closed doorway itself: the
revalued ARR never enters a blocked state but leaves it, so an edge read from the doorway's
side looked walkable and the agents planned through the closed door again and again (dev
gen:maze:4004 D2, 2 of 5 agents timed out walking between the start corridor's end and the
door)."""

from dataclasses import replace

import numpy as np

from snap_behav.agent.planner import AdaptivePlanner, PlannerConfig
from snap_behav.cognition.arr import OptimalARR
from snap_behav.cognition.cogmap import CognitiveMap, CognitiveMapConfig
from snap_behav.cognition.topograph import TopologicalGraph
from snap_behav.spatial.grid import GridMap

# a 30 m corridor; subgoals at 2.5 m, at the door (10.5 m) and at 18.5 m, 8 m apart (tau 12)
GRID = GridMap(np.ones((1, 30), dtype=bool), 1.0)
DOOR = np.array([10.5, 0.5])


def _planner() -> AdaptivePlanner:
    arr = OptimalARR(GRID)
    st = GRID.state_of_xy(np.array([[2.5, 0.5], DOOR, [18.5, 0.5]]))
    graph = TopologicalGraph(GRID, st, arr, tau=12.0)
    cmap = CognitiveMap(GRID, CognitiveMapConfig(tau=12.0), None, arr, graph)
    return AdaptivePlanner(cmap, np.array([0.5, 0.5]), replace(PlannerConfig(), route_aim=False))


def test_a_subgoal_in_the_closed_doorway_loses_every_edge():
    pl = _planner()
    assert pl.graph.neighbours(1) == {0: 8.0, 2: 8.0}
    xy = np.array([16.5, 0.5])
    pl.step(xy, 1.0, 1.0, 0)  # topological navigation
    pl.sense(xy, DOOR[None], 1)  # the BVCs see the closed door where training had none
    assert pl.blocked == {int(GRID.state_of_xy(DOOR[None])[0])}
    # into the doorway from either side: the revalued ARR has no way in
    assert np.isinf(pl.arr.distance([int(pl.graph.states[2])], [int(pl.graph.states[1])]))
    assert pl.graph.neighbours(1) == {}
    assert 1 not in pl.graph.neighbours(0) and 1 not in pl.graph.neighbours(2)
    # beyond the door the corridor is cut: no route to the goal through it, only the ARR-sum
    # fallback of 3.3 (before, the plan went through the doorway's subgoal: 1, 0, the goal)
    assert pl.fallback
