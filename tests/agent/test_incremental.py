"""Algorithm 1 (incremental learning), the controller trained inside the loop; small settings."""

import math

import numpy as np
import pytest
import torch

from snap_behav.agent.incremental import (
    ExperienceTargets,
    IncrementalConfig,
    incremental_learning,
    incremental_log,
)
from snap_behav.agent.vecenv import BatchedNavVecEnv
from snap_behav.agent.world import NavWorld
from snap_behav.catalog import load_layout
from snap_behav.cognition.arr import ARR
from snap_behav.cognition.cogmap import CognitiveMapConfig
from snap_behav.errors import InputError

#: Algorithm 1's map with 8 subgoals (tau 16 m).
K8 = CognitiveMapConfig(k=8, tau=16.0)
SMALL = IncrementalConfig(episodes=3, max_steps=300, cogmap=K8, ppo_steps=256, n_train_agents=4,
                          seed=0)


def _weights(c):
    return np.concatenate([np.ravel(a) for w, b in c.layers for a in (w, b)] + [c.log_std])


def _run(cfg, controller):
    seen = []
    res = incremental_learning("fourroom", cfg, controller=controller,
                               on_episode=lambda ep, c: seen.append(_weights(c)))
    return res, seen


@pytest.fixture(scope="module")
def trained(controller):
    np_state = np.random.get_state()[1].copy()  # noqa: NPY002 - checked, not drawn from
    threads = torch.get_num_threads()
    torch_state = torch.get_rng_state()
    res, seen = _run(SMALL, controller)
    # the run leaves the global RNGs and torch's thread count as it found them
    assert np.array_equal(np.random.get_state()[1], np_state)  # noqa: NPY002
    assert torch.equal(torch.get_rng_state(), torch_state)
    assert torch.get_num_threads() == threads
    return res, seen


def test_training_changes_the_controller_every_episode(trained, controller):
    res, seen = trained
    log = res.log
    assert list(log["episode"]) == [0, 1, 2]
    assert {"success", "cumulative_reward", "length", "arr_mse", "ppo_steps_total",
            "controller_success"} <= set(log.columns)
    start = _weights(controller)
    assert not np.allclose(seen[0], start)
    for a, b in zip(seen[:-1], seen[1:], strict=True):
        assert not np.allclose(a, b)  # each update moves the weights the next episode uses
    assert np.array_equal(_weights(res.controller), seen[-1])
    steps = log["ppo_steps_total"].to_numpy()
    assert steps[0] >= SMALL.ppo_steps and (np.diff(steps) >= SMALL.ppo_steps).all()
    ok = log["controller_success"].dropna()
    assert len(ok) and ((ok >= 0) & (ok <= 1)).all()
    assert log["arr_mse"].iloc[-1] < log["arr_mse"].iloc[0]
    assert log["n_visited"].is_monotonic_increasing


def test_no_training_keeps_the_controller(controller):
    cfg = IncrementalConfig(episodes=2, max_steps=150, cogmap=K8, train_controller=False, seed=0)
    res, seen = _run(cfg, controller)
    for w in seen:
        assert np.array_equal(w, _weights(controller))
    assert (res.log["ppo_steps_total"] == 0).all()
    assert res.log["controller_success"].isna().all()
    assert res.controller is controller


def test_same_seed_same_log_and_controller_bytes(trained, controller, tmp_path):
    res, _ = trained
    again, _ = _run(SMALL, controller)
    assert res.log.equals(again.log)
    a = res.controller.save(tmp_path / "a.safetensors").read_bytes()
    b = again.controller.save(tmp_path / "b.safetensors").read_bytes()
    assert a == b


def test_scratch_starts_from_a_fresh_policy(controller):
    cfg = IncrementalConfig(episodes=1, max_steps=100, cogmap=K8, ppo_steps=128, n_train_agents=2,
                            controller_init="scratch", seed=1)
    res = incremental_learning("fourroom", cfg, controller=controller)
    w = _weights(res.controller)
    assert w.shape == _weights(controller).shape
    assert not np.allclose(w, _weights(controller))
    assert res.controller.meta["incremental_config"]["controller_init"] == "scratch"


def test_bad_config_raises():
    with pytest.raises(InputError, match="controller_init"):
        IncrementalConfig(controller_init="pretrained")
    with pytest.raises(InputError, match="train_controller"):
        IncrementalConfig(controller_init="scratch", train_controller=False)
    with pytest.raises(InputError, match="ppo_steps"):
        IncrementalConfig(ppo_steps=0)
    # the map's settings are the map config's own (one owner), checked there
    with pytest.raises(InputError, match="field 'gamma'"):
        IncrementalConfig(cogmap=CognitiveMapConfig(gamma=1.5, tau=16.0))
    # Algorithm 1 reads tau as a distance (it bounds the PPO local targets)
    with pytest.raises(InputError, match="field 'cogmap'"):
        IncrementalConfig(cogmap=CognitiveMapConfig(tau="auto"))
    with pytest.raises(InputError, match="cogmap.seed"):
        IncrementalConfig(seed=1, cogmap=CognitiveMapConfig(seed=2, tau=16.0))


def test_updated_routes_map_fields_into_the_map_config():
    cfg = IncrementalConfig(seed=3).updated(k=8, method="sr-options", episodes=2)
    assert (cfg.cogmap.k, cfg.cogmap.method, cfg.episodes) == (8, "sr-options", 2)
    assert cfg.cogmap.tau == 16.0  # the rest of the map config is kept
    assert (cfg.seed, cfg.cogmap.seed) == (3, 0)  # the run's seed stays the run's
    assert cfg.updated(seed=5).seed == 5
    m = cfg.map_config(5)  # fewer states visited than subgoals asked for
    assert (m.k, m.seed, m.method) == (5, 3, "sr-options")


@pytest.fixture(scope="module")
def experience():
    """fourroom's world and an ARR / visited set from a short random walk."""
    world = NavWorld(load_layout("fourroom"))
    rng = np.random.default_rng(3)
    xy = world.grid.xy_of_state(np.array([0]))
    path = [xy[0]]
    for _ in range(400):
        xy, _ = world.move(xy, rng.uniform(-math.pi, math.pi, 1))
        path.append(xy[0])
    pts = np.asarray(path)
    states = world.grid.state_of_xy(pts)
    arr = ARR(world.grid.n_free, world.config.arr_lambda)
    arr.update(states, pts)
    return world, arr, np.unique(states)


def test_experience_targets_lie_in_visited_states(experience):
    world, arr, visited = experience
    samp = ExperienceTargets(world, arr)
    samp.set_visited(visited)
    assert len(samp.states) >= 2 and np.isin(samp.states, visited).all()
    assert len(visited) < world.grid.n_free / 2  # a real restriction of the state space
    rng = np.random.default_rng(0)
    for _ in range(30):
        s, t, _ = samp.sample(rng)
        ss, ts = world.grid.state_of_xy(np.stack([s, t]))
        assert ss in visited and ts in visited
        d = arr.distance([ss], [ts])[0, 0]
        assert samp.config.min_distance <= d <= samp.config.tau  # within tau in ITS OWN ARR
    with pytest.raises(InputError):
        ExperienceTargets(world, arr).sample(rng)  # nothing visited yet


def test_vecenv_potential_is_the_agents_arr(experience):
    world, arr, visited = experience
    samp = ExperienceTargets(world, arr)
    samp.set_visited(visited)
    venv = BatchedNavVecEnv([world], 4, seed=0, max_steps=50, samplers=[samp], potentials=[arr])
    assert venv.arrs == [None]  # no optimal ARR is built: the agent's knowledge only
    venv.reset()

    def phi_of_arr():
        s = world.grid.state_of_xy(venv.xy)
        return np.array([arr.value([t], [si])[0, 0] if si >= 0 else 0.0
                         for t, si in zip(venv.target_state, s, strict=True)])

    assert np.isin(venv.target_state, visited).all()
    assert np.array_equal(venv.phi, phi_of_arr())
    assert (venv.phi > 0).all()  # start and target were experienced together
    rng = np.random.default_rng(1)
    for _ in range(5):
        before = venv.phi.copy()
        _, reward, done, _ = venv.step(rng.uniform(-1, 1, (4, 2)))
        live = ~done
        assert np.allclose(venv.phi[live], phi_of_arr()[live])
        near = world.near_obstacle(venv.xy)
        expect = (-1.0 / world.config.max_steps + venv.phi - before
                  - world.config.obstacle_penalty * near)
        assert np.allclose(reward[live], expect[live], atol=1e-6)


def test_incremental_log_is_the_results_log(controller):
    cfg = IncrementalConfig(episodes=1, max_steps=60, cogmap=K8, train_controller=False, seed=2)
    a = incremental_log("fourroom", cfg, controller=controller)
    b = incremental_learning("fourroom", cfg, controller=controller).log
    assert a.equals(b)
