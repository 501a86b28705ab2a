"""Benchmark: the behavioural study's 1,000 agent trajectories (2 layouts x 5 tasks x 100).

Ours: :func:`snap_behav.agent.simulate.simulate_agents` (one batched numpy forward of the actor
for all agents per step, numpy state). Baseline, in the same run: the same rollouts with one
stable-baselines3 ``model.predict`` call per agent per step (the policy loaded into an SB3 PPO
model), on a subset (``--naive-n`` agents of every task), extrapolated per agent-step to the full
study.

Usage::

    python benchmarks/bench_simulate.py [--n 100] [--naive-n 10]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from snap_behav.agent import simulate as sim
from snap_behav.agent.controller import Controller, default_controller
from snap_behav.catalog import load_venue


class SB3PredictController(Controller):
    """The shipped actor inside an SB3 PPO model; ``heading`` calls ``model.predict`` per agent."""

    def __init__(self, ctrl: Controller) -> None:
        import torch
        from stable_baselines3 import PPO

        from snap_behav.agent.env import SnapNavEnv

        super().__init__(ctrl.layers, ctrl.log_std, ctrl.meta)
        env = SnapNavEnv("fourroom")
        arch = [int(w.shape[0]) for w, _ in ctrl.layers[:-1]]
        self.model = PPO("MlpPolicy", env, policy_kwargs=dict(
            net_arch=dict(pi=arch, vf=arch), activation_fn=torch.nn.Tanh), device="cpu")
        pol = self.model.policy
        lin = [m for m in pol.mlp_extractor.policy_net if isinstance(m, torch.nn.Linear)]
        lin.append(pol.action_net)
        with torch.no_grad():
            for m, (w, b) in zip(lin, ctrl.layers, strict=True):
                m.weight.copy_(torch.as_tensor(w))
                m.bias.copy_(torch.as_tensor(b))
            pol.log_std.copy_(torch.as_tensor(ctrl.log_std))
        self.calls = 0

    def sample(self, obs, rngs, deterministic=False):
        out = np.empty((len(obs), 2))
        for i, o in enumerate(obs):
            a, _ = self.model.predict(o.astype(np.float32), deterministic=deterministic)
            out[i] = a
            self.calls += 1
        return out


def main() -> None:
    import torch

    torch.set_num_threads(1)
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=100)
    ap.add_argument("--naive-n", type=int, default=10)
    ap.add_argument("--layouts", default="deepmind,fep")
    args = ap.parse_args()
    ctrl = default_controller()
    venues = [load_venue(n) for n in args.layouts.split(",")]
    # warm the layout loading only (cognitive maps and worlds are part of the timed run)
    t0 = time.perf_counter()
    steps = 0
    trials = 0
    for v in venues:
        _, tr = sim.simulate_agents(v, n=args.n, seed=0, controller=ctrl)
        steps += int(tr["steps"].sum())
        trials += len(tr)
    ours = time.perf_counter() - t0
    print(f"problem: {len(venues)} layouts x 5 tasks x {args.n} agents = {trials} trajectories, "
          f"{steps} agent-steps")
    print(f"ours (batched forward, incl. cognitive maps + worlds): {ours:.2f} s, "
          f"{steps / ours:,.0f} agent-steps/s")
    t0 = time.perf_counter()
    for v in venues:  # the same study again, maps and worlds cached: rollouts only
        sim.simulate_agents(v, n=args.n, seed=0, controller=ctrl)
    ours_warm = time.perf_counter() - t0
    print(f"ours, rollouts only (caches warm): {ours_warm:.2f} s, "
          f"{steps / ours_warm:,.0f} agent-steps/s")
    naive = SB3PredictController(ctrl)
    t0 = time.perf_counter()
    nsteps = 0
    for v in venues:  # maps and worlds are cached now: this times the rollouts only
        _, tr = sim.simulate_agents(v, n=args.naive_n, seed=0, controller=naive)
        nsteps += int(tr["steps"].sum())
    naive_t = time.perf_counter() - t0
    rate = nsteps / naive_t
    t0 = time.perf_counter()
    osteps = 0
    for v in venues:  # ours on the same subset, caches warm, for a like-for-like ratio
        _, tr = sim.simulate_agents(v, n=args.naive_n, seed=0, controller=ctrl)
        osteps += int(tr["steps"].sum())
    ours_sub = time.perf_counter() - t0
    print(f"naive (SB3 model.predict per agent per step) on {args.naive_n} agents/task: "
          f"{naive_t:.2f} s for {nsteps} agent-steps = {rate:,.0f} agent-steps/s; "
          f"extrapolated to the study: {steps / rate:.1f} s")
    print(f"ours on the same subset (warm caches): {ours_sub:.2f} s "
          f"({osteps / ours_sub:,.0f} agent-steps/s)")
    print(f"ratio, rollouts only (naive extrapolated / ours warm): {steps / rate / ours_warm:.1f}x;"
          f" naive extrapolated / ours full cold run: {steps / rate / ours:.1f}x")


if __name__ == "__main__":
    main()
