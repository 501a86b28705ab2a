"""TopologicalGraph.with_node: one more node under the edge rule (planner ``origin_node``)."""

import numpy as np
import pytest

from snap_behav.cognition.arr import OptimalARR
from snap_behav.cognition.topograph import TopologicalGraph
from snap_behav.spatial.grid import GridMap

GRID = GridMap(np.ones((1, 30), dtype=bool), 1.0)
ARR = OptimalARR(GRID)


def _s(x: float) -> int:
    return int(GRID.state_of_xy(np.array([[x, 0.5]]))[0])


def test_the_new_node_gets_the_edges_of_the_rule_and_the_original_is_untouched():
    g = TopologicalGraph(GRID, [_s(2.5), _s(27.5)], ARR, tau=12.0)
    assert g.edges == []
    h = g.with_node(_s(10.5))
    assert h.k == 3 and h.xy[2].tolist() == [10.5, 0.5]
    assert h.neighbours(2) == {0: 8.0}  # 27.5 is 17 m away: beyond tau
    assert h.neighbours(0) == {2: 8.0}
    assert h.distances[2].tolist() == [8.0, 17.0, 0.0] and h.distances[1, 0] == 25.0
    assert g.k == 2 and g.neighbours(0) == {} and g.distances.shape == (2, 2)
    assert h.components().tolist() == [0, 1, 0]
    # edges removed from the copy stay removed, and removing more leaves g alone
    h.remove_edge(0, 2)
    assert h.neighbours(2) == {} and g.removed == frozenset()


def test_nearest_joins_a_node_no_subgoal_reaches_under_the_rule():
    g = TopologicalGraph(GRID, [_s(2.5), _s(27.5)], ARR, tau=5.0)
    assert g.with_node(_s(14.5)).neighbours(2) == {}
    assert g.with_node(_s(14.5), nearest=True).neighbours(2) == {0: 12.0}


def test_auto_rule_and_a_revalued_arr():
    g = TopologicalGraph(GRID, [_s(2.5), _s(27.5)], ARR, tau="auto")
    assert g.neighbours(0) == {1: 25.0}
    h = g.with_node(_s(10.5))
    assert h.neighbours(2) == {0: 8.0, 1: 17.0}  # the old 0-1 edge is kept as it was
    assert h.neighbours(0) == {1: 25.0, 2: 8.0}
    # read by a revalued ARR: the state at 5.5 is blocked, so 2.5 is out of reach
    r = g.with_node(_s(10.5), ARR.revalued([_s(5.5)]))
    assert r.neighbours(2) == {1: 17.0}


def test_a_state_outside_the_grid_is_refused():
    g = TopologicalGraph(GRID, [_s(2.5)], ARR, tau=12.0)
    with pytest.raises(ValueError, match="with_node: expected a state id in \\[0, 30\\)"):
        g.with_node(30)
