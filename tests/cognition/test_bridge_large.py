"""bridge_components on large plans (distances known only up to tau) computes only the distance
fields the shortest link can lie in (issue 18) and joins exactly what computing every row
joined."""

import math

import numpy as np
import pytest

from snap_behav.cognition import arr as arr_mod
from snap_behav.cognition import topograph
from snap_behav.cognition.arr import OptimalARR
from snap_behav.cognition.topograph import TopologicalGraph, bridge_components
from snap_behav.spatial.grid import GridMap
from snap_behav.spatial.rooms import rooms_grid


def _rooms(side: int, room: int = 6, door: int = 2) -> GridMap:
    return rooms_grid(side, room, door)


def _every_row(graph, monkeypatch, forbid=None):
    """The rule as it was: every row of the smallest piece's distances computed (the bounded
    rows replaced by whole distance fields, the rest of bridge_components as it is)."""
    def every(g, inside, other, forbid_):
        d = g.arr.distance(g.states[inside], g.states)
        return np.asarray(d, dtype=float).reshape(len(inside), g.k)

    with monkeypatch.context() as m:
        m.setattr(topograph, "_link_rows", every)
        return bridge_components(graph, forbid)


def _large_graph(seed: int, tau: float):
    grid = _rooms(7)
    rng = np.random.default_rng(seed)
    states = np.sort(rng.choice(grid.n_free, size=40, replace=False))
    arr = OptimalARR(grid)
    full = arr.distance(states, states)
    known = np.where(full <= tau, full, np.inf)  # what a large plan knows: d <= tau only
    return grid, states, arr, known


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
@pytest.mark.parametrize("tau", [5.0, 8.0])
def test_bridging_a_large_plan_adds_the_same_edges(seed, tau, monkeypatch):
    grid, states, _, known = _large_graph(seed, tau)
    # fresh ARRs: no distance field held from computing ``known``
    ours = TopologicalGraph(grid, states, OptimalARR(grid), tau=tau, dist=known)
    ref = TopologicalGraph(grid, states, OptimalARR(grid), tau=tau, dist=known)
    assert int(ours.components().max()) >= 2  # several pieces to join
    fields = []
    bounded = []
    real = arr_mod.csgraph.dijkstra

    def counted(*a, **k):
        fields.append(len(np.atleast_1d(k.get("indices"))))
        bounded.append(math.isfinite(k.get("limit", math.inf)))
        return real(*a, **k)

    monkeypatch.setattr(arr_mod.csgraph, "dijkstra", counted)
    got = bridge_components(ours)
    n_ours = sum(fields)
    n_bounded = sum(bounded)
    fields.clear()
    want = _every_row(ref, monkeypatch)
    assert got == want
    assert ours.edges == ref.edges
    assert n_ours <= sum(fields)
    assert n_bounded > 0  # rows after a piece's first stop at the best link found so far


def test_bridging_with_forbidden_pairs_adds_the_same_edges(monkeypatch):
    grid, states, arr, known = _large_graph(5, 6.0)
    ours = TopologicalGraph(grid, states, arr, tau=6.0, dist=known)
    ref = TopologicalGraph(grid, states, OptimalARR(grid), tau=6.0, dist=known)
    k = len(states)
    forbid = np.random.default_rng(9).random((k, k)) < 0.3
    forbid |= forbid.T
    np.fill_diagonal(forbid, True)
    assert bridge_components(ours, forbid) == _every_row(ref, monkeypatch, forbid)
