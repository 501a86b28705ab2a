"""spanner_edges: edges added until no pair of subgoals is more than ``stretch`` times farther
apart through the graph than by the ARR (planner extension ``spanner``)."""

import numpy as np
import pytest

from snap_behav.cognition.arr import OptimalARR
from snap_behav.cognition.topograph import TopologicalGraph, spanner_edges
from snap_behav.spatial.grid import GridMap

# a 1-cell-wide ring round a 23 x 5 m block (1 m cells): A and B lie 20 m apart along the
# bottom street, beyond tau = 12 m; the tau rule links them only the long way round (40 m)
FREE = np.zeros((7, 25), dtype=bool)
FREE[0] = FREE[6] = True
FREE[:, 0] = FREE[:, 24] = True
GRID = GridMap(FREE, 1.0)
ARR = OptimalARR(GRID)
NODES = np.array([[2.5, 0.5], [22.5, 0.5], [0.5, 5.5], [8.5, 6.5], [16.5, 6.5], [24.5, 5.5]])


def _ring() -> TopologicalGraph:
    return TopologicalGraph(GRID, GRID.state_of_xy(NODES), ARR, tau=12.0)


def _graph_distance(g: TopologicalGraph, a: int, b: int) -> float:
    from snap_behav.cognition.topograph import dijkstra_path

    _, d = dijkstra_path(g.neighbours, a, b)
    return d


def test_the_long_way_round_gets_the_street_edge():
    g = _ring()
    assert (0, 1) not in {(i, j) for i, j, _ in g.edges}
    assert _graph_distance(g, 0, 1) == pytest.approx(40.0)
    assert spanner_edges(g, 1.5) == [(0, 1, 20.0)]
    assert g.neighbours(0)[1] == 20.0
    # every pair is now within the stretch; a second pass adds nothing
    d = g.distances
    for i in range(g.k):
        for j in range(i + 1, g.k):
            assert _graph_distance(g, i, j) <= 1.5 * d[i, j] + 1e-9
    assert spanner_edges(g, 1.5) == []


def test_a_looser_stretch_keeps_the_tau_graph():
    g = _ring()
    before = g.edges
    assert spanner_edges(g, 2.5) == []  # 40 m <= 2.5 x 20 m
    assert g.edges == before


def test_distances_given_replace_the_graphs_own():
    g = _ring()
    d = g.distances.copy()
    d[0, 1] = d[1, 0] = np.inf  # e.g. a revalued ARR: the bottom street is closed
    assert spanner_edges(g, 1.5, d) == []


def test_bad_arguments_are_refused():
    g = _ring()
    with pytest.raises(ValueError, match="stretch: expected a number above 1, got 1.0"):
        spanner_edges(g, 1.0)
    with pytest.raises(ValueError, match=r"distances: expected \(6, 6\), got \(2, 2\)"):
        spanner_edges(g, 1.5, np.zeros((2, 2)))
