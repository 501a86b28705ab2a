"""Per-plan SNAP agent (issue 14, item 1): Algorithm 1 from scratch with the paper's observation,
saved with its learnt map, refusing any other plan. Tiny budgets (the real run is a benchmark)."""

import json
import zipfile

import numpy as np
import pytest

from snap_behav.agent.perplan import (
    PlanAgent,
    PlanMismatchError,
    check_controller_plan,
    is_plan_agent,
    plan_agent_config,
    train_plan_agent,
)
from snap_behav.agent.policy import default_controller
from snap_behav.agent.simulate import _geometry_key
from snap_behav.catalog import load_layout
from snap_behav.errors import InputError

TINY = plan_agent_config(episodes=3, max_steps=200, ppo_steps=256, n_train_agents=4, k=8,
                         seed=0)


def _weights(c):
    return np.concatenate([np.ravel(a) for w, b in c.layers for a in (w, b)] + [c.log_std])


@pytest.fixture(scope="module")
def tiny():
    return train_plan_agent("fourroom", TINY)


def test_learns_from_scratch_with_the_paper_observation(tiny):
    agent, log = tiny
    c = agent.controller
    assert c.observation == "paper" and agent.env.observation == "paper"
    assert c.meta["incremental_config"]["controller_init"] == "scratch"
    assert c.meta["plan_geometry_key"] == _geometry_key(load_layout("fourroom"))
    assert c.obs_dim != default_controller().obs_dim  # not the shipped (portable) actor
    k = agent.knowledge
    assert k.episodes == 3 and k.explore_steps == int(log["length"].sum())
    assert len(k.visited) == log["n_visited"].iloc[-1]
    # its ARR is its own experience: pairs never walked stay unknown (0), unlike the true map's
    assert (k.D == 0).mean() > 0.5


def test_save_load_roundtrip_without_pickle(tiny, tmp_path):
    agent, _ = tiny
    folder = agent.save(tmp_path / "a")
    assert is_plan_agent(folder) and not is_plan_agent(tmp_path)
    with zipfile.ZipFile(folder / "knowledge.npz") as zf:
        assert sorted(zf.namelist()) == ["D.npy", "start.npy", "transitions.npy", "visited.npy"]
    back = PlanAgent.load(folder)
    assert np.array_equal(back.knowledge.D, agent.knowledge.D)
    assert np.array_equal(back.knowledge.transitions, agent.knowledge.transitions)
    assert np.array_equal(_weights(back.controller), _weights(agent.controller))
    assert back.config == agent.config and back.env == agent.env
    info = json.loads((folder / "agent.json").read_text())
    assert info["layout"] == "fourroom" and info["explore_steps"] == agent.knowledge.explore_steps
    # same agent, same bytes (the npz members carry a fixed timestamp)
    again = agent.save(tmp_path / "b")
    for name in ("knowledge.npz", "controller.safetensors", "agent.json"):
        assert (folder / name).read_bytes() == (again / name).read_bytes()


def test_an_agent_json_of_the_flat_format_still_loads(tiny, tmp_path):
    """Files written before the map's settings moved into ``cogmap`` (issue 17) held k,
    method, gamma and tau at the top of ``incremental_config``."""
    agent, _ = tiny
    folder = agent.save(tmp_path / "old")
    info = json.loads((folder / "agent.json").read_text())
    ic = info["incremental_config"]
    cm = ic.pop("cogmap")
    ic.update({k: cm[k] for k in ("k", "method", "gamma", "tau")})
    (folder / "agent.json").write_text(json.dumps(info))
    back = PlanAgent.load(folder)
    assert back.config == agent.config and back.config.cogmap.k == 8
    ic["tau"] = "auto"  # Algorithm 1 needs a distance: refused, naming the file
    (folder / "agent.json").write_text(json.dumps(info))
    with pytest.raises(InputError, match="agent.json"):
        PlanAgent.load(folder)


def test_refuses_another_plan(tiny, tmp_path):
    agent, _ = tiny
    back = PlanAgent.load(agent.save(tmp_path / "a"))
    back.check_plan(load_layout("fourroom"))  # its own plan passes
    with pytest.raises(PlanMismatchError, match="refuses plan 'deepmind'") as exc:
        back.run(load_layout("deepmind"), np.array([[3.5, 3.5]]))
    msg = str(exc.value)
    assert str(tmp_path / "a") in msg and agent.knowledge.geometry_key in msg
    # the controller alone refuses too; shipped (portable) controllers have no plan
    with pytest.raises(PlanMismatchError):
        check_controller_plan(back.controller, load_layout("deepmind"))
    check_controller_plan(back.controller, load_layout("fourroom"))
    check_controller_plan(default_controller(), load_layout("deepmind"))


def test_runs_on_its_own_plan_and_same_seed_same_result(tiny):
    agent, _ = tiny
    layout = load_layout("fourroom")
    goals = np.array([[2.5, 3.5], [10.5, 10.5]])
    a = agent.run(layout, goals, max_steps=120, seed=3)
    b = agent.run(layout, goals, max_steps=120, seed=3)
    assert a[0].shape == (2,) and a[0].dtype == bool
    assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1])
    assert ((a[1] >= 1) & (a[1] <= 120)).all()


def test_same_seed_same_agent():
    cfg = plan_agent_config(episodes=2, max_steps=80, ppo_steps=128, n_train_agents=2, k=6,
                            seed=4)
    a, la = train_plan_agent("fourroom", cfg)
    b, lb = train_plan_agent("fourroom", cfg)
    assert la.equals(lb)
    assert np.array_equal(_weights(a.controller), _weights(b.controller))
    assert np.array_equal(a.knowledge.D, b.knowledge.D)


def test_bad_folders_are_clear_errors(tiny, tmp_path):
    agent, _ = tiny
    with pytest.raises(InputError, match="no agent.json"):
        PlanAgent.load(tmp_path)
    folder = agent.save(tmp_path / "a")
    info = json.loads((folder / "agent.json").read_text())
    (folder / "agent.json").write_text(json.dumps({**info, "kind": "something else"}))
    with pytest.raises(InputError, match="'kind'"):
        PlanAgent.load(folder)
    (folder / "agent.json").write_text(json.dumps(info))
    # an object array would need pickle: refused, not unpickled
    np.savez(folder / "knowledge.npz", D=np.array([object()], dtype=object),
             transitions=np.zeros((0, 2), np.int64), visited=np.zeros(0, np.int64),
             start=np.zeros(2))
    with pytest.raises(InputError, match="knowledge.npz"):
        PlanAgent.load(folder)


def test_train_refuses_a_warm_start():
    with pytest.raises(InputError, match="scratch"):
        train_plan_agent("fourroom", plan_agent_config(controller_init="shipped"))


@pytest.mark.slow
def test_the_in_loop_controller_learns_local_targets_from_scratch():
    """From a random initialisation, local-target success rises inside the loop (measured on
    fixed local targets within 4 m, drawn with the true map for the test only)."""
    from snap_behav.agent.evaluate import local_target_success
    from snap_behav.agent.targets import TargetConfig
    from snap_behav.agent.world import EnvConfig, NavWorld

    world = NavWorld(load_layout("fourroom"), EnvConfig(observation="paper"))
    rates = []

    def measure(ep, controller, knowledge):
        df = local_target_success(world, controller, n=100, seed=5, deterministic=True,
                                  max_steps=40, targets=TargetConfig(tau=4.0))
        rates.append(float(df["reached"].mean()))

    cfg = plan_agent_config(episodes=5, max_steps=300, ppo_steps=1024, n_train_agents=4, k=8,
                            seed=0)
    train_plan_agent("fourroom", cfg, on_knowledge=measure)
    assert len(rates) == 5
    assert np.mean(rates[-2:]) >= rates[0] + 0.05, rates
