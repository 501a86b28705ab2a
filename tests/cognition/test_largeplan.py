"""The large-plan rule (issue 18): windowed entropies with their bound, seeds sharing features,
bounded graph distances, the k rule."""

from __future__ import annotations

import math

import numpy as np
import pytest

from snap_behav.catalog import load_venue
from snap_behav.cognition.arr import OptimalARR
from snap_behav.cognition.sr import transition_matrix
from snap_behav.cognition.subgoals import (
    LargePlan,
    cluster_subgoals,
    discover_subgoals,
    entropy_bound,
    sr_entropy_all,
    sr_entropy_windowed,
    sr_features,
)
from snap_behav.cognition.topograph import TopologicalGraph
from snap_behav.spatial.grid import GridMap
from snap_behav.spatial.rooms import rooms_grid


def rooms(side: int, room: int = 12, door: int = 2) -> GridMap:
    """``side x side`` square rooms of ``room`` cells, walls of one cell, a door to each
    neighbour in the middle of the wall."""
    return rooms_grid(side, room, door)


@pytest.fixture(scope="module")
def nine_rooms():
    grid = rooms(3)
    return grid, transition_matrix(grid)


def test_entropy_bound_by_hand():
    # nothing missing: no error
    assert entropy_bound(np.array([0.0]), np.array([2.0]), 20.0, 100)[0] == 0.0
    # eps = 0.2 / 20 = 0.01, H = 1, n = 1000:
    # lower side eps H = 0.01; upper eps (ln 1000 - 1) + h(0.01)
    up = 0.01 * (math.log(1000) - 1) - 0.01 * math.log(0.01) - 0.99 * math.log(0.99)
    got = entropy_bound(np.array([0.2]), np.array([1.0]), 20.0, 1000)[0]
    assert got == pytest.approx(up, rel=1e-12)
    assert got == pytest.approx(0.11508, abs=1e-5)
    # round-off below zero counts as nothing missing
    assert entropy_bound(np.array([-1e-13]), np.array([3.0]), 20.0, 10)[0] == 0.0


def test_windowed_entropies_are_within_their_bounds(nine_rooms):
    grid, T = nine_rooms
    exact = sr_entropy_all(T, 0.95)
    h, bound = sr_entropy_windowed(grid, T, 0.95, radius=6, tile=8)
    err = np.abs(h - exact)
    assert (err <= bound + 1e-12).all()
    assert bound.max() > 1e-3  # a 6-cell window does miss mass: the test is not vacuous
    # the stated rule's window (24 cells beyond a 32-cell tile): within 1e-3 nats here
    h24, b24 = sr_entropy_windowed(grid, T, 0.95, radius=24, tile=32)
    assert (np.abs(h24 - exact) <= b24 + 1e-12).all()
    assert b24.max() < 1e-3


def test_a_window_over_the_whole_plan_is_exact(nine_rooms):
    grid, T = nine_rooms
    h, bound = sr_entropy_windowed(grid, T, 0.95, radius=max(grid.shape), tile=max(grid.shape))
    np.testing.assert_allclose(h, sr_entropy_all(T, 0.95), atol=1e-10)
    assert bound.max() < 1e-9


def test_windowed_picks_equal_the_exact_ones_up_to_their_bounds(nine_rooms):
    grid, T = nine_rooms
    for seed in (0, 1, 2):
        exact = discover_subgoals(grid, 12, seed=seed, T=T, embedding_dim=16, entropy="exact")
        win = discover_subgoals(grid, 12, seed=seed, T=T, embedding_dim=16, entropy="window",
                                large=LargePlan(window_radius=8, window_tile=8))
        np.testing.assert_array_equal(exact.labels, win.labels)  # same clustering
        for a, b in zip(exact.states, win.states, strict=True):
            if a != b:  # accepted only where the exact entropies differ by less than the bounds
                gap = exact.entropy[a] - exact.entropy[b]
                assert 0 <= gap <= win.entropy_bound[a] + win.entropy_bound[b]


def test_features_once_clusters_per_seed_equal_the_one_call():
    grid = load_venue("deepmind").grid()
    feats = sr_features(grid, 0.95)
    assert feats.route == "rows" and not feats.large
    for seed in (0, 1):
        once = discover_subgoals(grid, 16, seed=seed)
        split = cluster_subgoals(grid, feats, 16, seed=seed)
        np.testing.assert_array_equal(once.states, split.states)
        np.testing.assert_array_equal(once.labels, split.labels)
        np.testing.assert_array_equal(once.entropy, split.entropy)


def test_minibatch_clustering_is_deterministic_for_a_seed(nine_rooms):
    grid, T = nine_rooms
    feats = sr_features(grid, 0.95, T=T, embedding_dim=16)
    a = cluster_subgoals(grid, feats, 10, seed=3, kmeans="minibatch")
    b = cluster_subgoals(grid, feats, 10, seed=3, kmeans="minibatch")
    np.testing.assert_array_equal(a.states, b.states)
    assert 1 <= len(a) <= 10


def test_large_rule_applies_above_the_threshold():
    rule = LargePlan()
    assert not rule.applies(6000) and rule.applies(6001)


def test_bounded_graph_distances_give_the_same_edges():
    grid = rooms(7)  # 7,140 states: a large plan
    assert grid.n_free > LargePlan().states
    rng = np.random.default_rng(0)
    states = np.sort(rng.choice(grid.n_free, 40, replace=False))
    arr = OptimalARR(grid)
    bounded = TopologicalGraph(grid, states, arr, tau=16.0)
    full = TopologicalGraph(grid, states, arr, tau=16.0, dist=arr.distance(states, states))
    assert bounded.edges == full.edges and len(bounded.edges) > 0
    d = bounded.distances
    assert np.isinf(d[full.distances > 16.0]).all()
    # the fallback's ARR sums: the same in chunks as from the fields
    np.testing.assert_allclose(arr.sums(np.arange(300)), arr.value(np.arange(300)).sum(axis=1),
                               rtol=1e-12)


@pytest.mark.parametrize(("n", "k"), [(599, 32), (1964, 49), (6000, 150), (6001, 150),
                                      (10_000, 194), (40_000, 387), (160_000, 775),
                                      (500_000, 1369)])
def test_subgoal_count_rule(n, k):
    from snap_behav.agent.simulate import subgoal_count

    assert subgoal_count(n) == k
