"""Controller weights: pickle-free save/load, batched forward = SB3 policy, own-RNG sampling."""

import pickle

import numpy as np
import pytest
import torch

from snap_behav.agent.policy import DEFAULT_CONTROLLER, Controller
from snap_behav.errors import InputError


def test_shipped_controller_loads_and_matches_the_environment(controller):
    from snap_behav.agent.world import NavWorld
    from snap_behav.catalog import load_layout

    assert DEFAULT_CONTROLLER.suffix == ".safetensors"
    assert DEFAULT_CONTROLLER.stat().st_size < 1_000_000
    world = NavWorld(load_layout("fourroom"))
    assert controller.obs_dim == world.obs_dim
    assert "snap-behav train" in controller.meta["command"]


def test_save_load_roundtrip_and_refuses_pickles(controller, tmp_path):
    path = controller.save(tmp_path / "c.safetensors")
    back = Controller.load(path)
    obs = np.random.default_rng(0).uniform(-1, 1, (5, controller.obs_dim))
    np.testing.assert_allclose(back.mean(obs), controller.mean(obs), atol=1e-6)
    bad = tmp_path / "evil.safetensors"
    bad.write_bytes(pickle.dumps({"layer0.weight": np.zeros(2)}))
    with pytest.raises(InputError, match="safetensors"):
        Controller.load(bad)
    with pytest.raises(InputError, match="not found"):
        Controller.load(tmp_path / "missing.safetensors")


def test_batched_forward_equals_the_sb3_policy():
    from stable_baselines3 import PPO

    from snap_behav.agent.env import SnapNavEnv

    env = SnapNavEnv("fourroom")
    model = PPO("MlpPolicy", env, n_steps=64, batch_size=64, seed=1, device="cpu",
                policy_kwargs=dict(net_arch=dict(pi=[16, 16], vf=[16]),
                                   activation_fn=torch.nn.Tanh))
    ctrl = Controller.from_policy(model.policy)
    obs = np.stack([env.reset(seed=s)[0] for s in range(6)])
    with torch.no_grad():
        dist = model.policy.get_distribution(torch.as_tensor(obs))
        mu = dist.distribution.mean.numpy()
        std = dist.distribution.stddev.numpy()
    np.testing.assert_allclose(ctrl.mean(obs), mu, atol=1e-5)
    np.testing.assert_allclose(np.broadcast_to(ctrl.std, std.shape), std, atol=1e-6)


def test_sampling_uses_each_agents_own_generator(controller):
    obs = np.random.default_rng(0).uniform(-1, 1, (3, controller.obs_dim))

    def draw(seeds):
        return controller.sample(obs, [np.random.default_rng(s) for s in seeds])

    torch.manual_seed(0)
    a = draw([1, 2, 3])
    torch.manual_seed(123)  # torch's global RNG plays no part
    np.random.seed(7)  # noqa: NPY002 - the legacy global state must not matter either
    b = draw([1, 2, 3])
    assert np.array_equal(a, b)
    c = draw([1, 2, 4])
    assert np.array_equal(a[:2], c[:2]) and not np.array_equal(a[2], c[2])


def test_load_actor_puts_a_controller_back_into_a_ppo_policy(controller):
    from snap_behav.agent.env import SnapNavEnv
    from snap_behav.agent.training import TrainConfig, load_actor, make_ppo

    hidden = tuple(w.shape[0] for w, _ in controller.layers[:-1])
    model = make_ppo(SnapNavEnv("fourroom"), TrainConfig(n_steps=64, batch_size=64,
                                                         net_arch=hidden))
    load_actor(model.policy, controller)
    back = Controller.from_policy(model.policy)
    obs = np.random.default_rng(0).uniform(-1, 1, (4, controller.obs_dim))
    np.testing.assert_allclose(back.mean(obs), controller.mean(obs), atol=1e-5)
    small = make_ppo(SnapNavEnv("fourroom"), TrainConfig(n_steps=64, batch_size=64,
                                                         net_arch=(8,)))
    with pytest.raises(InputError, match="net_arch|match"):
        load_actor(small.policy, controller)


def test_shipped_controller_reaches_hidden_local_targets():
    """Regression floor for the shipped controller on targets behind a corner (deepmind)."""
    from snap_behav.agent.evaluate import local_target_success
    from snap_behav.agent.policy import default_controller
    from snap_behav.agent.targets import TargetConfig
    from snap_behav.agent.world import NavWorld
    from snap_behav.catalog import load_layout

    ctrl = default_controller()
    world = NavWorld(load_layout("deepmind"), ctrl.env_config())
    tc = TargetConfig(tau=16.0)
    by = local_target_success(world, ctrl, 120, seed=5, targets=tc).groupby("los")["reached"]
    by = by.mean()
    straight = local_target_success(world, None, 120, seed=5, targets=tc,
                                    policy="straight").groupby("los")["reached"].mean()
    # the portable controller never saw deepmind; hidden targets are its weak side (no
    # location, no memory: docs/architecture.md); 0.65 measured at this seed
    assert by[True] >= 0.95
    assert by[False] >= 0.55
    assert by[False] >= straight[False] + 0.1
