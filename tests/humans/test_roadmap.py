"""The plan's roadmap (street / corridor centre lines and junctions) and the synthetic model's
topological wrong turns (issue 19 item 3). Plans: a shipped MAGELLAN town at 10 m per block
(real town geometry) and hand-built grids; every walk here is SYNTHETIC."""

from __future__ import annotations

import numpy as np
import pytest

from snap_behav.humans.roadmap import build_roadmap, geometric_count, junction_near
from snap_behav.humans.synthetic import (
    SynthConfig,
    _raster,
    cohort_metadata,
    simulate_trial,
)
from snap_behav.spatial.grid import GridMap


@pytest.fixture(scope="module")
def town():
    from snap_behav.humans.magellan import town_venue

    return town_venue("magellan:A", 10.0)


def _blocks(xy):
    """World metres -> MAGELLAN block coordinates (10 m per block, streets on integers)."""
    from snap_behav.humans.magellan import MagellanConfig

    return np.asarray(xy) / 10.0 - MagellanConfig().street_half_width


def test_a_town_roadmap_is_its_street_lattice(town):
    rm = build_roadmap(_raster(town.layout))
    # 7 x 7 street intersections (streets on the block lines 0..6)
    assert len(rm.junction_xy) == 49
    blocks = _blocks(rm.junction_xy)
    near = np.abs(blocks - np.round(blocks)) * 10.0
    assert np.all(near <= 1.5)  # every junction within 1.5 m of an intersection
    lattice = {tuple(v) for v in np.round(blocks).astype(int)}
    assert lattice == {(i, j) for i in range(7) for j in range(7)}
    degree = np.array([len(rm.branches_at[j]) for j in range(49)])
    inner = np.all((np.round(blocks) > 0) & (np.round(blocks) < 6), axis=1)
    assert np.all(degree[inner] == 4)  # a crossing: four branches
    # a branch from an inner crossing leads to a neighbouring crossing one block away
    j = int(np.flatnonzero(inner)[0])
    for b in rm.branches_at[j]:
        path, nxt = rm.follow(j, b)
        assert nxt >= 0 and np.hypot(*(rm.junction_xy[nxt] - rm.junction_xy[j])) == \
            pytest.approx(10.0, abs=2.5)
        assert np.all(rm.grid.is_free_xy(path))
        assert junction_near(rm, rm.junction_xy[nxt]) == nxt


def test_a_corridor_t_has_one_junction_and_a_room_corner_no_spur():
    free = np.zeros((30, 41), dtype=bool)
    free[12:17, 1:40] = True        # an east-west corridor, 5 cells wide
    free[17:29, 18:23] = True       # a corridor branching north from its middle
    rm = build_roadmap(GridMap(free))
    degree = sorted(len(b) for b in rm.branches_at.values())
    # the T, and the three dead ends (one branch each; their corner spurs are dropped)
    assert degree == [1, 1, 1, 3]
    t = rm.junction_xy[[len(b) == 3 for b in rm.branches_at.values()]][0]
    assert t == pytest.approx((20.5, 14.5), abs=1.5)
    room = np.zeros((22, 32), dtype=bool)
    room[1:21, 1:31] = True
    rm = build_roadmap(GridMap(room))
    # the room's axis is its long centre line; its corners get no branches
    assert not any(len(b) >= 3 for b in rm.branches_at.values())
    assert rm.axis[10:12, 12:20].any() and not rm.axis[2, 2] and not rm.axis[19, 29]


def test_geometric_count_has_the_stated_mean():
    rng = np.random.default_rng(0)
    assert geometric_count(1.0, rng) == 1
    draws = [geometric_count(2.5, rng) for _ in range(20_000)]
    assert min(draws) == 1 and np.mean(draws) == pytest.approx(2.5, rel=0.03)


def _town_task(town):
    from dataclasses import replace

    task = town.task("D05")
    far = max(town.tasks, key=lambda t: np.hypot(*np.subtract(t.goal, task.goal)))
    return replace(task, start=far.goal)


def test_topological_wrong_turns_follow_whole_branches(town):
    task = _town_task(town)
    rm = build_roadmap(_raster(town.layout))
    none = SynthConfig(wrong_turn_unit="junctions", p_wrong_turn=0.0, cost_noise_sd=0.25)
    often = SynthConfig(wrong_turn_unit="junctions", p_wrong_turn=0.5, cost_noise_sd=0.25)

    base = [simulate_trial(town, task, 1.3, none, np.random.default_rng(s)) for s in range(6)]
    bad = [simulate_trial(town, task, 1.3, often, np.random.default_rng(s)) for s in range(6)]
    assert all(tr.reached and tr.wrong_turns == 0 for tr in base)
    assert all(tr.reached and tr.wrong_turns >= 1 for tr in bad)
    assert np.mean([tr.wrong_turns for tr in bad]) >= 2
    # the wrong walks end on junctions: every recovery pause starts at one
    tr = bad[0]
    still = np.flatnonzero(np.all(np.diff(tr.xy, axis=0) == 0, axis=1))
    ends = [tr.xy[i] for i in still if i > 2]
    assert ends and min(float(np.min(np.hypot(*(rm.junction_xy - p).T))) for p in ends) < 1.0
    # the route itself keeps to the streets: no point deep inside a block's diagonal
    xy = _blocks(np.vstack([b.xy for b in base]))
    off = np.minimum(*np.abs(xy - np.round(xy)).T) * 10.0
    assert np.quantile(off, 0.9) < 2.5


def test_a_wrong_turn_walks_junction_to_junction(town):
    """At an inner crossing passed straight through, a wrong turn goes left or right (never on,
    never back) and ends at the next crossing, a block away; with a mean of 3 branches it
    walks whole blocks, about three on average."""
    from snap_behav.humans.synthetic import _wrong_branch

    real = _raster(town.layout)
    rm = build_roadmap(real)
    blocks = np.round(_blocks(rm.junction_xy))
    j = int(np.flatnonzero(np.all(blocks == (3, 3), axis=1))[0])
    here = rm.junction_xy[j]
    route = np.array([here - (10.0, 0.0), here, here + (10.0, 0.0)])

    def walks(edges, n=40):
        cfg = SynthConfig(wrong_turn_unit="junctions", p_wrong_turn=1.0, wrong_turn_edges=edges)
        out = []
        for s in range(n):
            ts, xs = [0.0], [here.copy()]
            pos, _ = _wrong_branch(real, rm, j, route, 1, here.copy(), 0.0, 1.3, cfg,
                                   np.random.default_rng(s), ts, xs)
            out.append((pos, float(np.hypot(*np.diff(np.array(xs), axis=0).T).sum())))
        return out

    one = walks(1.0)
    for pos, walked in one:
        end = _blocks(pos)
        assert np.round(end).tolist() in ([3, 2], [3, 4])  # one block south or north
        assert walked == pytest.approx(10.0, abs=2.0)
        assert int(np.argmin(np.hypot(*(rm.junction_xy - pos).T))) != j
    assert {tuple(np.round(_blocks(p))) for p, _ in one} == {(3.0, 2.0), (3.0, 4.0)}
    three = [w for _, w in walks(3.0, 200)]
    assert min(three) == pytest.approx(10.0, abs=2.0)
    assert 2.4 < np.mean(three) / 10.0 < 3.6  # whole blocks, ~3 on average


def test_longer_wrong_turns_with_more_branches(town):
    task = _town_task(town)

    def walked(edges):
        cfg = SynthConfig(wrong_turn_unit="junctions", p_wrong_turn=0.3, wrong_turn_edges=edges)
        return sum(float(np.hypot(*np.diff(simulate_trial(
            town, task, 1.3, cfg, np.random.default_rng(s)).xy, axis=0).T).sum())
            for s in range(8))

    assert walked(4.0) > 1.15 * walked(1.0)


def test_the_topological_fields_are_checked_and_recorded_only_when_set(town):
    with pytest.raises(ValueError, match="wrong_turn_unit"):
        SynthConfig(wrong_turn_unit="blocks")
    with pytest.raises(ValueError, match="wrong_turn_edges"):
        SynthConfig(wrong_turn_edges=0.5)
    plain = cohort_metadata(town, 1, 0, None, SynthConfig())["config"]
    assert "wrong_turn_unit" not in plain and "wrong_turn_edges" not in plain
    topo = cohort_metadata(town, 1, 0, None, SynthConfig(wrong_turn_unit="junctions",
                                                         wrong_turn_edges=2.0))["config"]
    assert topo["wrong_turn_unit"] == "junctions" and topo["wrong_turn_edges"] == 2.0
