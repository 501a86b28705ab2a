"""The portable observation (issue 13): nothing tied to absolute position.

With the grid-cell rate noise off, moving plan, agent and target by (+1000, -500) m leaves the
observation unchanged, and turning them by 90 degrees turns it by the same angle (allocentric:
the goal direction rotates, each BVC distance band's directions roll by a quarter). With the
noise on, the decoded goal vector's error is distributed the same at both places.
"""

from dataclasses import replace

import numpy as np
import pytest

from snap_behav.agent.world import EnvConfig, NavWorld, symmetry
from snap_behav.catalog import load_venue
from snap_behav.layouts.transform import moved


@pytest.fixture(scope="module")
def pairs():
    venue = load_venue("deepmind")
    world = NavWorld(venue.layout, EnvConfig(rate_noise=0.0))
    rng = np.random.default_rng(3)
    xy = world.random_free_points(rng, rng.choice(world.grid.n_free, 400))
    tg = world.random_free_points(rng, rng.choice(world.grid.n_free, 400))
    return venue.layout, world, xy, tg


def _turn(xy, deg, offset):
    th = np.radians(deg)
    r = np.array([[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]])
    r = np.round(r) if deg % 90 == 0 else r
    return xy @ r.T + np.asarray(offset)


def _observed_turned(pairs):
    """Observations on the plan, on the plan moved by (+1000, -500) m and turned 90 deg (same
    agents and targets, moved with it), and the first turned exactly (:func:`symmetry`)."""
    layout, world, xy, tg = pairs
    lay2, _ = moved(layout, offset=(1000.0, -500.0), rotation_deg=90.0)
    w2 = NavWorld(lay2, world.config)
    o1 = world.observe(xy, tg)
    o2 = w2.observe(_turn(xy, 90, (1000, -500)), _turn(tg, 90, (1000, -500)))
    return o1, o2, symmetry(o1, None, 1, False)[0]


def test_observation_unchanged_when_the_plan_is_moved(pairs):
    layout, world, xy, tg = pairs
    lay2, _ = moved(layout, offset=(1000.0, -500.0))
    w2 = NavWorld(lay2, world.config)
    o1 = world.observe(xy, tg)
    o2 = w2.observe(_turn(xy, 0, (1000, -500)), _turn(tg, 0, (1000, -500)))
    assert np.abs(o2 - o1).max() <= 1e-6


def test_observation_turns_with_the_plan(pairs):
    o1, o2, turned = _observed_turned(pairs)
    assert np.abs(o2 - turned).max() <= 1e-6
    assert np.abs(o2 - o1).max() > 0.1  # allocentric: it did turn


def test_decoded_goal_vector_error_is_the_same_at_both_places(pairs):
    layout, world, xy, tg = pairs
    noisy = replace(world.config, rate_noise=0.1)
    w1 = NavWorld(layout, noisy)
    lay2, _ = moved(layout, offset=(1000.0, -500.0))
    w2 = NavWorld(lay2, noisy)
    idx = np.arange(1000) % len(xy)
    e = []
    for w, off, seed in ((w1, (0, 0), 1), (w2, (1000, -500), 2)):
        a, b = _turn(xy[idx], 0, off), _turn(tg[idx], 0, off)
        v = w.goal_vector(a, b, np.random.default_rng(seed))
        e.append(np.hypot(*(v - (b - a)).T))
    se = np.sqrt(e[0].var() / 1000 + e[1].var() / 1000)
    assert abs(e[0].mean() - e[1].mean()) < 4 * se
    assert abs(e[0].std() - e[1].std()) < 0.15 * e[0].std()


def test_symmetry_is_a_group_action():
    rng = np.random.default_rng(0)
    obs = rng.random((5, 3 + 84)).astype(np.float32)
    act = rng.normal(size=(5, 2))
    o4, a4 = obs, act
    for _ in range(4):
        o4, a4 = symmetry(o4, a4, 1, False)
    np.testing.assert_allclose(o4, obs, atol=1e-6)
    np.testing.assert_allclose(a4, act, atol=1e-12)
    om, am = symmetry(*symmetry(obs, act, 0, True), 0, True)
    np.testing.assert_allclose(om, obs, atol=1e-6)
    np.testing.assert_allclose(am, act, atol=1e-12)


def test_observation_kind_is_checked():
    with pytest.raises(ValueError, match="observation"):
        EnvConfig(observation="absolute")
    with pytest.raises(ValueError, match="rate_noise"):
        EnvConfig(rate_noise=float("nan"))


def test_a_far_target_is_read_out_in_its_true_direction():
    """The grid read-out aliases beyond its range (45 m west decoded as east): the observation
    takes the point goal_scale m along the line instead, so any target farther than goal_scale
    gives the same observation as one at goal_scale (issue 13, dev corridors D2)."""
    world = NavWorld(load_venue("deepmind").layout, EnvConfig(observation="portable"))
    p = np.array([[5.5, 5.5]])
    near = world.observe(p, p + [[-16.0, 0.0]])
    for far in (20.0, 45.0, 60.0, 200.0):
        obs = world.observe(p, p + [[-far, 0.0]])
        np.testing.assert_allclose(obs, near, atol=1e-6)
        assert obs[0, 0] == pytest.approx(-1.0, abs=1e-6)


def test_goal_quadrant_turns_by_one_with_a_quarter_turn():
    from snap_behav.agent.policy import goal_quadrant

    rng = np.random.default_rng(0)
    u = rng.normal(size=(2000, 2))
    u[:8] = [[1, 0], [1, 1], [0, 1], [-1, 1], [-1, 0], [-1, -1], [0, -1], [1, -1]]
    q = goal_quadrant(u)
    turned = np.column_stack([-u[:, 1], u[:, 0]])  # +90 degrees, exact
    assert np.array_equal(goal_quadrant(turned), (q + 1) % 4)
    # the boundaries are half-open: (1, 1) belongs to east, (-1, 1) to north, ...
    assert q[:8].tolist() == [0, 0, 1, 1, 2, 2, 3, 3]
    ang = np.degrees(np.arctan2(u[8:, 1], u[8:, 0]))
    assert np.array_equal(q[8:], np.floor((ang + 45) / 90).astype(int) % 4)


@pytest.mark.parametrize("frame", ["goal-quadrant", "quarter-turn-mean"])
def test_controller_in_an_equivariant_frame_turns_its_actions_with_the_plan(pairs, frame):
    """Turning the plan by 90 degrees turns every action (noise included) by 90 degrees, bit
    for bit; the allocentric actor on the same observations does not."""
    from snap_behav.agent.policy import default_controller

    o1, o2, o1_turned = _observed_turned(pairs)
    noise = np.random.default_rng(1).standard_normal((len(o1), 2))
    gq = default_controller().with_frame(frame)
    a1 = gq.act(o1, noise)
    expected = np.column_stack([-a1[:, 1], a1[:, 0]])
    assert np.array_equal(gq.act(o1_turned, noise), expected)  # exact on exactly turned input
    assert np.abs(gq.act(o2, noise) - expected).max() < 1e-4  # the turned plan's observation
    allo = default_controller().with_frame("allocentric")
    b1 = allo.act(o1, noise)
    assert np.abs(allo.act(o1_turned, noise) - np.column_stack([-b1[:, 1], b1[:, 0]])).max() > 0.05


def test_allocentric_frame_is_the_plain_actor():
    from snap_behav.agent.policy import (
        DEFAULT_CONTROLLER,
        DEFAULT_FRAME,
        Controller,
        default_controller,
    )

    assert default_controller().frame == DEFAULT_FRAME
    c = Controller.load(DEFAULT_CONTROLLER)  # the file names no frame: the actor as trained
    assert c.frame == "allocentric"
    obs = np.random.default_rng(2).uniform(-1, 1, size=(50, c.obs_dim))
    z = np.random.default_rng(3).standard_normal((50, 2))
    assert np.array_equal(c.act(obs, z), np.clip(c.mean(obs) + c.std * z, -1, 1))
    assert np.array_equal(c.act(obs, None), np.clip(c.mean(obs), -1, 1))


def test_frame_is_checked():
    from snap_behav.agent.policy import PAPER_CONTROLLER, Controller, default_controller
    from snap_behav.errors import InputError

    with pytest.raises(InputError, match="unknown controller frame"):
        default_controller().with_frame("egocentric")
    with pytest.raises(InputError, match="needs the portable observation"):
        Controller.load(PAPER_CONTROLLER).with_frame("goal-quadrant")
