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


@pytest.fixture(scope="module")
def deepmind_variant():
    from snap_behav.agent.augment import wall_variants
    from snap_behav.agent.teacher import SensedChangeTeacher

    plan = load_layout("deepmind")
    var = wall_variants(plan, 1, seed=0, gaps=12, closures=3)[0]
    pw, vw = NavWorld(plan), NavWorld(var)
    parr, varr = OptimalARR(pw.grid, cache=4096), OptimalARR(vw.grid, cache=4096)
    teach = SensedChangeTeacher(vw, varr, pw, parr, var.metadata["opened"],
                                var.metadata["closed"])
    return teach, vw, varr, LocalTargets(vw, TargetConfig(tau=16.0), arr=varr)


def test_variant_labels_use_the_true_plan_only_where_a_change_is_sensed(deepmind_variant):
    """Out of sight of every change the label is the plan's (memory); in sight of one it is the
    variant's own; so out-of-sight changes never make one observation point two ways."""
    teach, vw, varr, samp = deepmind_variant
    s, t, _ = samp.sample_batch(np.random.default_rng(2), 1500)
    sensed = teach.sensed(s)
    assert 0.05 < sensed.mean() < 0.9
    # sensing: within the radius and in line of sight of a changed cell
    d = np.hypot(*(s[:, None, :] - teach.changes[None]).transpose(2, 0, 1))
    assert (d[sensed].min(axis=1) <= teach.sense_radius + 1e-9).all()
    h = teach.headings(s, t)
    plan_target = teach.memory.to_plan[vw.grid.state_of_xy(t)] >= 0
    far = ~sensed & plan_target
    # (same batches as inside: the collision test's sampling depends on the batch's longest move)
    own = teacher_headings(vw, s[~far], t[~far], varr)
    mem = teacher_headings(vw, s[far], t[far], teach.memory)

    def gap(a, b):
        return np.abs(np.angle(np.exp(1j * (a - b))))

    assert gap(h[far], mem).max() < 1e-6
    assert gap(h[~far], own).max() < 1e-6
    # the two fields disagree somewhere out of sight: the test could fail
    true_far = teacher_headings(vw, s[far], t[far], varr)
    assert (gap(true_far, mem) > 0.1).mean() > 0.02


def test_variant_teacher_takes_an_opening_it_can_see(deepmind_variant):
    """Standing at an opened gap with the target behind it, the label goes through the gap."""
    teach, vw, varr, _ = deepmind_variant
    g = vw.grid
    hits = 0
    for c in teach.changes[~teach.is_closed]:
        # the two free neighbours across the gap (N-S or E-W)
        for dx, dy in ((1.0, 0.0), (0.0, 1.0)):
            a, b = c - (dx, dy), c + (dx, dy)
            if (g.state_of_xy(np.array([a, b])) >= 0).all():
                before = np.array([a + (a - c) * 0.5])
                h = teach.headings(before, np.array([b + (b - c) * 2.0]))[0]
                want = np.arctan2(*(c - before[0])[::-1])
                hits += abs(np.angle(np.exp(1j * (h - want)))) < np.radians(35)
    assert hits >= 6


def test_unknown_variant_labels_are_refused():
    from dataclasses import replace

    from snap_behav.agent.training import TrainConfig, _teachers
    from snap_behav.errors import InputError

    with pytest.raises(InputError, match="variant_labels"):
        _teachers([], replace(TrainConfig(), variant_labels="own"))
