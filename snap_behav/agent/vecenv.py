"""A batched stable-baselines3 vector environment: many :class:`SnapNavEnv` agents in numpy.

Same dynamics, observation and reward as :class:`~snap_behav.agent.env.SnapNavEnv` (both call
:class:`~snap_behav.agent.world.NavWorld`), but all agents of a world step in one vectorised call,
so PPO collects experience without one Python ``step`` per agent. Agents can live in several
layouts at once (training across layouts).

By default the starts and local targets come from :class:`~snap_behav.agent.targets.LocalTargets`
and the Eq. 8 shaping potential is the optimal ARR, ``phi(s) = exp(-lambda d_geo(s, target))``
(full knowledge of the layout: the shipped controller's training). Two optional hooks replace them
with an agent's own knowledge (Algorithm 1 trains the controller inside the incremental loop,
:mod:`snap_behav.agent.incremental`): ``samplers`` draw the (start, target) pairs, e.g. among the
states visited so far, and ``potentials`` give ``phi(s) = D[target, s]`` from an ARR object
(:class:`~snap_behav.cognition.arr.ARR`), read at every step so that an ARR updated in place
between PPO updates is seen at once.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Protocol

import numpy as np
from gymnasium import spaces
from stable_baselines3.common.vec_env.base_vec_env import VecEnv

from snap_behav.agent.targets import LocalTargets, TargetConfig
from snap_behav.agent.world import NavWorld, step_reward
from snap_behav.cognition.arr import OptimalARR

__all__ = ["BatchedNavVecEnv", "PairSampler", "PotentialTable"]


class PairSampler(Protocol):
    """Draws one ``(start_xy, target_xy, in_line_of_sight)`` pair (e.g. :class:`LocalTargets`)."""

    def sample(self, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, bool]:
        """One ``(start_xy, target_xy, in_line_of_sight)`` pair drawn with ``rng``."""
        ...


class PotentialTable(Protocol):
    """ARR-like values ``D[a, b]`` as an ``(len(a), len(b))`` array (e.g. :class:`ARR`)."""

    def value(self, a, b) -> np.ndarray:
        """``D[a, b]`` for state ids ``a`` and ``b``, an ``(len(a), len(b))`` array."""
        ...


class BatchedNavVecEnv(VecEnv):
    """``n_per_world`` agents in each world, auto-reset, SB3 ``VecEnv`` API.

    Parameters
    ----------
    worlds
        The worlds (layouts) to train in.
    n_per_world
        Agents per world.
    targets
        Local-target draw.
    seed
        Seed of the starts/targets (numpy Generator).
    max_steps
        Truncation (epsilon); default the worlds' ``EnvConfig.max_steps``.
    samplers
        Optional, one per world: the (start, target) draw (``targets`` is then unused).
        Default: :class:`LocalTargets` on the optimal ARR.
    potentials
        Optional, one per world: the shaping potential's table, ``phi(s) = D[target, s]``
        (Eq. 8 with the agent's ARR; 0 outside the grid). Default: the optimal ARR.
    """

    def __init__(self, worlds: Sequence[NavWorld], n_per_world: int = 4,
                 targets: TargetConfig | None = None, seed: int = 0,
                 max_steps: int | None = None, *,
                 samplers: Sequence[PairSampler] | None = None,
                 potentials: Sequence[PotentialTable] | None = None) -> None:
        self.worlds = list(worlds)
        for name, hook in (("samplers", samplers), ("potentials", potentials)):
            if hook is not None and len(hook) != len(self.worlds):
                raise ValueError(f"BatchedNavVecEnv: {name} needs one entry per world "
                                 f"({len(self.worlds)}), got {len(hook)}")
        self.potentials = list(potentials) if potentials is not None else None
        self.samplers = []
        self.arrs = []
        for k, w in enumerate(self.worlds):
            arr = None
            if samplers is None or potentials is None:
                arr = OptimalARR(w.grid, lam=w.config.arr_lambda, cache=4096)
            self.arrs.append(arr)
            self.samplers.append(LocalTargets(w, targets, arr=arr) if samplers is None
                                 else samplers[k])
        n = len(self.worlds) * n_per_world
        self.world_of = np.repeat(np.arange(len(self.worlds)), n_per_world)
        lo, hi = self.worlds[0].observation_bounds()
        obs_space = spaces.Box(lo, hi, dtype=np.float32)
        act_space = spaces.Box(-1.0, 1.0, (2,), dtype=np.float32)
        super().__init__(n, obs_space, act_space)
        self.rng = np.random.default_rng(seed)
        self.max_steps = int(max_steps or self.worlds[0].config.max_steps)
        self.xy = np.zeros((n, 2))
        self.target = np.zeros((n, 2))
        self.target_state = np.full(n, -1, dtype=np.int64)
        self.rows: list[np.ndarray] = [np.zeros(0)] * n  # geodesic row to each agent's target
        self.steps = np.zeros(n, dtype=np.int64)
        self.phi = np.zeros(n)
        self.ep_return = np.zeros(n)
        self.los = np.zeros(n, dtype=bool)
        self._actions = np.zeros((n, 2))

    # --- internals ---------------------------------------------------------------------------
    def _reset_agent(self, i: int) -> None:
        w = self.world_of[i]
        start, target, vis = self.samplers[w].sample(self.rng)
        self.xy[i], self.target[i], self.los[i] = start, target, vis
        ts = int(self.worlds[w].grid.state_of_xy(target[None])[0])
        self.target_state[i] = ts
        if self.potentials is None:
            self.rows[i] = self.arrs[w].distance([ts])[0]
        self.steps[i] = 0
        self.ep_return[i] = 0.0
        self.phi[i] = self._potential(np.array([i]))[0]

    def _potential(self, idx: np.ndarray) -> np.ndarray:
        """Eq. 8's ``phi`` of each agent in ``idx``: ARR value between its state and target."""
        out = np.zeros(len(idx))
        for k, i in enumerate(idx):
            w = self.worlds[self.world_of[i]]
            s = int(w.grid.state_of_xy(self.xy[i][None])[0])
            if s < 0:
                continue
            if self.potentials is not None:
                ts = int(self.target_state[i])
                if ts >= 0:
                    out[k] = float(self.potentials[self.world_of[i]].value([ts], [s])[0, 0])
            else:
                out[k] = math.exp(-w.config.arr_lambda * self.rows[i][s])
        return out

    def _observe(self) -> np.ndarray:
        obs = np.zeros((self.num_envs, self.observation_space.shape[0]), dtype=np.float32)
        for w, world in enumerate(self.worlds):
            m = self.world_of == w
            obs[m] = world.observe(self.xy[m], self.target[m], self.rng)
        return obs

    # --- VecEnv API --------------------------------------------------------------------------
    def reset(self):
        """A fresh pair for every agent; the ``(num_envs, obs_dim)`` observations (SB3
        ``VecEnv``)."""
        for i in range(self.num_envs):
            self._reset_agent(i)
        return self._observe()

    def step_async(self, actions: np.ndarray) -> None:
        """Store the actions ``(num_envs, 2)`` that :meth:`step_wait` takes (SB3 ``VecEnv``)."""
        self._actions = np.asarray(actions, dtype=float)

    def step_wait(self):
        """Move every agent one step; finished agents are reset (SB3 ``VecEnv``).

        Returns
        -------
        obs, reward, done, infos
            ``(num_envs, obs_dim)`` observations (of the new episode where one ended), float32
            rewards of :func:`~.world.step_reward`, ``done`` (reached or truncated) and per-agent
            infos (``is_success``; at an episode's end ``terminal_observation``,
            ``TimeLimit.truncated`` and ``episode``).
        """
        a = self._actions
        heading = np.arctan2(a[:, 1], a[:, 0])
        near = np.zeros(self.num_envs, dtype=bool)
        for w, world in enumerate(self.worlds):
            m = self.world_of == w
            self.xy[m], _ = world.move(self.xy[m], heading[m])
            near[m] = world.near_obstacle(self.xy[m])
        c = self.worlds[0].config
        self.steps += 1
        phi = self._potential(np.arange(self.num_envs))
        reached = np.hypot(*(self.xy - self.target).T) <= c.target_radius
        reward = step_reward(self.phi, phi, near, reached, c)
        self.phi = phi
        truncated = ~reached & (self.steps >= self.max_steps)
        done = reached | truncated
        self.ep_return += reward
        obs = self._observe()
        infos = [{"is_success": bool(reached[i])} for i in range(self.num_envs)]
        for i in np.flatnonzero(done):
            infos[i]["terminal_observation"] = obs[i].copy()
            infos[i]["TimeLimit.truncated"] = bool(truncated[i])
            infos[i]["episode"] = {"r": float(self.ep_return[i]), "l": int(self.steps[i]),
                                   "t": 0.0}
            self._reset_agent(i)
        if done.any():
            obs = self._observe()
        return obs, reward.astype(np.float32), done, infos

    def close(self) -> None:
        """Nothing to release (SB3 ``VecEnv``)."""
        return None

    def get_attr(self, attr_name, indices=None):
        """The attribute ``attr_name`` of the one batched env, once per index (SB3 ``VecEnv``)."""
        return [getattr(self, attr_name, None) for _ in self._get_indices(indices)]

    def set_attr(self, attr_name, value, indices=None) -> None:
        """Set ``attr_name`` on the batched env (all agents share it; SB3 ``VecEnv``)."""
        setattr(self, attr_name, value)

    def env_method(self, method_name, *method_args, indices=None, **method_kwargs):
        """No per-agent env methods: None per index (SB3 ``VecEnv``)."""
        return [None for _ in self._get_indices(indices)]

    def env_is_wrapped(self, wrapper_class, indices=None):
        """No agent is wrapped: False per index (SB3 ``VecEnv``)."""
        return [False for _ in self._get_indices(indices)]

    def seed(self, seed: int | None = None):
        """Reseed the pairs' and noise's generator (SB3 ``VecEnv``); ``[seed] * num_envs``."""
        self.rng = np.random.default_rng(seed)
        return [seed] * self.num_envs
