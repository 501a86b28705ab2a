"""The training-only teacher and the batched local-target draw."""

import numpy as np
import pytest

from snap_behav.agent.targets import LocalTargets, TargetConfig
from snap_behav.agent.teacher import teacher_headings
from snap_behav.agent.world import NavWorld
from snap_behav.catalog import load_layout
from snap_behav.cognition.arr import OptimalARR
from snap_behav.spatial.paths import line_of_sight


@pytest.fixture(scope="module")
def fourroom():
    world = NavWorld(load_layout("fourroom"))
    arr = OptimalARR(world.grid, cache=4096)
    return world, arr, LocalTargets(world, TargetConfig(tau=16.0), arr=arr)


def test_batched_draw_respects_tau_and_reports_line_of_sight(fourroom):
    world, arr, samp = fourroom
    s, t, vis = samp.sample_batch(np.random.default_rng(3), 300)
    assert len(s) == len(t) == len(vis) > 250
    assert world.inside(s).all() and world.inside(t).all()
    g = world.grid
    d = arr.distance(g.state_of_xy(s), g.state_of_xy(t)).diagonal()
    assert (d <= 16.0 + 1e-9).all() and (d >= 1.5 - 1e-9).all()
    assert all(line_of_sight(g, a, b) == v for a, b, v in zip(s[:80], t[:80], vis[:80],
                                                              strict=True))
    assert 0.5 < vis.mean() < 0.9  # p_los = 0.7, some starts see no hidden target
    s2, t2, v2 = samp.sample_batch(np.random.default_rng(3), 300)
    assert np.array_equal(s, s2) and np.array_equal(t, t2) and np.array_equal(vis, v2)


def test_teacher_heads_straight_at_a_visible_target(fourroom):
    world, arr, samp = fourroom
    s, t, vis = samp.sample_batch(np.random.default_rng(0), 200)
    clear = world.segment_free(s, t)
    h = teacher_headings(world, s[clear], t[clear], arr)
    d = t[clear] - s[clear]
    np.testing.assert_allclose(h, np.arctan2(d[:, 1], d[:, 0]))


def test_following_the_teacher_reaches_hidden_targets(fourroom):
    world, arr, samp = fourroom
    s, t, vis = samp.sample_batch(np.random.default_rng(1), 200)
    xy, tg = s[~vis].copy(), t[~vis]
    assert len(xy) > 20
    done = np.zeros(len(xy), dtype=bool)
    for _ in range(80):
        idx = np.flatnonzero(~done)
        xy[idx], _ = world.move(xy[idx], teacher_headings(world, xy[idx], tg[idx], arr))
        done[idx] = np.hypot(*(xy[idx] - tg[idx]).T) <= world.config.target_radius
    assert done.all()
    # a straight line at the target does not: the test could fail
    xy = s[~vis].copy()
    for _ in range(80):
        d = tg - xy
        xy, _ = world.move(xy, np.arctan2(d[:, 1], d[:, 0]))
    assert (np.hypot(*(xy - tg).T) <= world.config.target_radius).mean() < 0.8
