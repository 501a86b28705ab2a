"""The planner's array paths of issue 18 (session 14) give what the loops they replaced gave:
the nearest known state off the training map, the ray sample counts, the openings found along
opened rays and the subgoal pairs they re-weight. Each is checked against the replaced code,
kept here as the reference."""

import copy
import math

import numpy as np
import pytest

from snap_behav.agent import planner as planner_mod
from snap_behav.agent.navigator import opened_boundaries
from snap_behav.agent.planner import (
    AdaptivePlanner,
    PlannerConfig,
    _centres,
    _nearest_state,
    _sample_counts,
)
from snap_behav.agent.simulate import SimConfig, agent_maps
from snap_behav.agent.world import NavWorld


def _nearest_reference(grid, xy):
    return int(np.argmin(np.hypot(*(_centres(grid) - xy).T)))


def _points(grid, rng, m):
    """Points on and off the plan, a fifth of them on cell edges and corners (ties)."""
    (x0, y0), (rows, cols), cs = grid.origin, grid.shape, grid.cell_size
    xy = np.column_stack([x0 + rng.uniform(-4, cols * cs + 4, m),
                          y0 + rng.uniform(-4, rows * cs + 4, m)])
    edge = rng.random(m) < 0.2
    xy[edge] = np.round(xy[edge] / (cs / 2)) * (cs / 2)
    return xy


@pytest.fixture(scope="module")
def cmap(deepmind):
    return agent_maps(deepmind, SimConfig(), 0)[0]


def test_the_nearest_state_is_the_whole_plans_argmin(cmap):
    grid = cmap.grid
    rng = np.random.default_rng(3)
    for xy in _points(grid, rng, 3000):
        r = math.floor((xy[1] - grid.origin[1]) / grid.cell_size)
        c = math.floor((xy[0] - grid.origin[0]) / grid.cell_size)
        assert _nearest_state(grid, grid.state_index, xy, r, c) == _nearest_reference(grid, xy)


@pytest.mark.parametrize("together", [planner_mod._NEAREST_TOGETHER, 0])
def test_states_of_many_points_are_each_points_state(cmap, deepmind, monkeypatch, together):
    # all off-map points searched at once (small plans), or one window search each
    monkeypatch.setattr(planner_mod, "_NEAREST_TOGETHER", together)
    pl = AdaptivePlanner(cmap, deepmind.task("T1").goal, PlannerConfig())
    xy = _points(cmap.grid, np.random.default_rng(4), 400)
    assert pl._states(xy).tolist() == [pl._state(p) for p in xy]
    assert pl._states(xy[:1]).tolist() == [pl._state(xy[0])]


def test_sample_counts_are_the_rule_at_every_length():
    rng = np.random.default_rng(5)
    seg = rng.uniform(-20, 20, (5000, 2, 2))
    seg[:400, 1] = seg[:400, 0] + np.column_stack([0.25 * np.arange(400), np.zeros(400)])
    seg[400:450, 1] = seg[400:450, 0]  # zero length: one step
    d = np.array([0.6, 0.8]) * 1.25  # a 3-4-5 diagonal of exactly 1.25 m
    seg[450:500, 1] = seg[450:500, 0] + d
    ref = [max(int(math.ceil(math.hypot(*(q1 - q0)) / 0.25)), 1) for q0, q1 in seg]
    assert _sample_counts(seg).tolist() == ref


def _links_reference(pl, seg, samples):
    """``_links_along`` as it was before session 14 (one segment at a time)."""
    out, known = [], {(a, b) for a, b, _ in pl.opened}
    ns, first, _, states = samples
    centres = _centres(pl.grid)
    for m, q0 in enumerate(seg[:, 0]):
        st = states[first[m]:first[m] + ns[m] + 1]
        a = int(st[0]) if st[0] >= 0 else pl._state(q0)
        for b in dict.fromkeys(int(x) for x in st[1:] if x >= 0 and x != a):
            key = (min(a, b), max(a, b))
            if key in known:
                break
            if key in pl._open_seen:
                continue
            pl._open_seen.add(key)
            w = float(math.hypot(*(centres[b] - centres[a])))
            if float(pl._train_arr.distance([a], [b])[0, 0]) > w + pl.config.opening_gain:
                out.append((key[0], key[1], w))
                known.add(key)
                break
    return out


def test_links_along_opened_rays_are_the_per_segment_loops(deepmind, cmap):
    task = deepmind.task("T5")  # the shortcut door at x 19-20, y 10-11, closed in training
    train, test = NavWorld(deepmind.layout), NavWorld(task.test_layout(deepmind.layout))
    rng = np.random.default_rng(6)
    found = 0
    for _ in range(4):
        new = AdaptivePlanner(cmap, task.goal, PlannerConfig())
        old = AdaptivePlanner(cmap, task.goal, PlannerConfig())
        for xy in np.column_stack([rng.uniform(15, 24, 12), rng.uniform(8.5, 12.5, 12)]):
            segs = opened_boundaries(test, train, xy[None], 0.5)[0]
            if not len(segs):
                continue
            samples = new._ray_samples(segs)
            got = new._links_along(segs, samples)
            assert got == _links_reference(old, segs, old._ray_samples(segs))
            assert new._open_seen == old._open_seen
            for pl in (new, old):  # what the agent learns feeds the next call
                if got:
                    pl.opened.update(got)
            found += len(got)
    assert found > 0


def _open_pairs_reference(pl, near, via):
    g = pl.graph
    removed = g.removed
    for x, i in enumerate(near.tolist()):
        nb = g.neighbours(i)
        for y, j in enumerate(near.tolist()):
            if j <= i:
                continue
            d = float(via[x, y])
            w = nb.get(j)
            if w is not None:
                if d < w - 1e-9:
                    g.add_edge(i, j, d)
            elif ((i, j) not in removed and g.tau != "auto"
                  and g.edge_rule(g.xy[i], g.xy[j], d)):
                g.add_edge(i, j, d)


def test_subgoal_pairs_through_new_links_are_the_pair_loops(cmap, deepmind):
    rng = np.random.default_rng(7)
    k = cmap.graph.k
    for trial in range(20):
        pl = AdaptivePlanner(cmap, deepmind.task("T5").goal, PlannerConfig())
        pl.graph = copy.deepcopy(pl.graph)
        for i, j, _ in pl.graph.edges[: trial % 4]:  # some removed pairs
            pl.graph.remove_edge(i, j)
        ref = copy.deepcopy(pl)
        near = np.sort(rng.choice(k, size=min(k, 3 + trial), replace=False))
        dist = pl.graph.distances[np.ix_(near, near)]
        via = np.where(rng.random(dist.shape) < 0.5, dist * rng.uniform(0.5, 1.1, dist.shape),
                       rng.uniform(5, 30, dist.shape))
        via[rng.random(dist.shape) < 0.1] = np.inf
        pl._open_pairs(near, via)
        _open_pairs_reference(ref, near, via)
        # the same edges, weights and insertion order (later searches iterate them in order)
        assert [list(nb.items()) for nb in pl.graph._adj.values()] == \
            [list(nb.items()) for nb in ref.graph._adj.values()]


def _adj(g):
    return [list(nb.items()) for nb in g._adj.values()]


def test_graph_links_from_the_disk_cache_are_the_ones_computed(deepmind, monkeypatch, tmp_path):
    # issue 18: the edges bridge and spanner add are stored and replayed in their order; the
    # graph is the one computing them gives (a small plan here: the size rule set to 0)
    monkeypatch.setenv("SNAP_BEHAV_CACHE", str(tmp_path))
    monkeypatch.setattr(planner_mod, "LINKS_CACHE_STATES", 0)
    graph = agent_maps(deepmind, SimConfig(), 0)[1].graph.copy()
    for node in (0, 1):  # two subgoals cut off: pieces for the bridge to join
        for j in list(graph.neighbours(node)):
            graph.remove_edge(node, j)
    ref = planner_mod.copy_graph(graph, None, True, 1.5, cache=False)
    first = planner_mod.copy_graph(graph, None, True, 1.5)
    files = list((tmp_path / planner_mod.LINKS_KIND).glob("*.npz"))
    assert len(files) == 1
    calls = []
    monkeypatch.setattr(planner_mod, "bridge_components", lambda *a: calls.append(a) or [])
    again = planner_mod.copy_graph(graph, None, True, 1.5)
    assert not calls  # read, not computed
    assert _adj(first) == _adj(ref) == _adj(again)
    assert len(ref.edges) > len(graph.edges)  # the bridge or spanner added edges
    # another setting is another entry; a damaged entry is rebuilt, not trusted
    planner_mod.copy_graph(graph, None, True, None)
    assert len(list((tmp_path / planner_mod.LINKS_KIND).glob("*.npz"))) == 2
    files[0].write_bytes(b"not a zip")
    monkeypatch.undo()
    monkeypatch.setenv("SNAP_BEHAV_CACHE", str(tmp_path))
    monkeypatch.setattr(planner_mod, "LINKS_CACHE_STATES", 0)
    assert _adj(planner_mod.copy_graph(graph, None, True, 1.5)) == _adj(ref)
