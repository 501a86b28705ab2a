"""The quarter-turn-mean controller's views and turned-back actions (issue 18: built by one
column gather and without masks) give the straightforward version's numbers bit for bit."""

import numpy as np
import pytest

from snap_behav.agent.policy import (
    _quarter_views,
    _turned_actions,
    _turned_all,
    _turned_observations,
    default_controller,
    goal_quadrant,
)
from snap_behav.agent.world import symmetry


def _reference_act(ctrl, obs, noise):
    """Controller.act of the quarter-turn-mean frame as first written."""
    obs = np.asarray(obs, np.float64)
    q = goal_quadrant(obs[:, :2])
    canon = _turned_observations(obs, -q)
    n = len(obs)
    views = np.concatenate([canon] + [symmetry(canon, None, k, False)[0] for k in range(1, 4)])
    m = ctrl.mean(views)
    mu = m[:n]
    for k in range(1, 4):
        mu = mu + _turned_actions(m[k * n:(k + 1) * n], np.full(n, 4 - k))
    mu = mu / 4.0
    a = np.clip(mu if noise is None else mu + ctrl.std * noise, -1.0, 1.0)
    return _turned_actions(a, q)


def _observations(n, seed):
    rng = np.random.default_rng(seed)
    obs = np.empty((n, 87), dtype=np.float32)
    u = rng.normal(size=(n, 2))
    obs[:, :2] = u / np.hypot(u[:, 0], u[:, 1])[:, None]
    obs[:, 2] = rng.uniform(0, 1, n)
    obs[:, 3:] = rng.uniform(0, 5, (n, 84))
    # axis-aligned goals and signed zeros (the quadrant's boundaries, -0.0 through turns)
    k = max(1, n // 5)
    obs[:k, 0], obs[:k, 1] = 0.0, 1.0
    obs[k:2 * k, 0], obs[k:2 * k, 1] = -0.0, -1.0
    obs[2 * k:3 * k, :2] = -0.0
    return obs


@pytest.mark.parametrize("n", [1, 4, 37, 100])
@pytest.mark.parametrize("with_noise", [False, True])
def test_act_is_bit_identical_to_the_reference(n, with_noise):
    ctrl = default_controller()
    assert ctrl.frame == "quarter-turn-mean"
    obs = _observations(n, n)
    noise = np.random.default_rng(n + 1).standard_normal((n, 2)) if with_noise else None
    assert ctrl.act(obs, noise).tobytes() == _reference_act(ctrl, obs, noise).tobytes()


@pytest.mark.parametrize("n", [1, 9, 64])
def test_views_and_turns_equal_symmetry(n):
    canon = _observations(n, 3 * n).astype(np.float64)
    want = np.concatenate([canon] + [symmetry(canon, None, k, False)[0] for k in range(1, 4)])
    got = _quarter_views(canon)
    assert got.tobytes() == want.tobytes()
    a = np.random.default_rng(n).normal(size=(n, 2))
    a[: max(1, n // 3)] = [[-0.0, 0.0]]
    for k in range(1, 4):
        assert _turned_all(a, k).tobytes() == _turned_actions(a, np.full(n, k)).tobytes()


def test_views_of_a_width_the_bands_do_not_divide_fail_as_symmetry_does():
    # the plain construction is used, and refuses it as symmetry() does
    canon = np.random.default_rng(0).normal(size=(5, 3 + 10))
    with pytest.raises(ValueError):
        symmetry(canon, None, 1, False)
    with pytest.raises(ValueError):
        _quarter_views(canon)
