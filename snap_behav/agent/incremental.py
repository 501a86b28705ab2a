"""Incremental learning (paper Algorithm 1, 3.3-3.4): exploration that grows SR, ARR, subgoals and
graph while PPO trains the controller.

Episode 0 walks with random headings for ``max_steps`` steps (Algorithm 1, line 13). After every
episode the replay buffer updates the agent's knowledge (lines 14-24): the transitions seen build
the SR (:func:`~snap_behav.cognition.cogmap.build_cognitive_map` with ``transitions``), the
buffer's arc lengths update the incremental ARR (Eq. 2), the SR of the visited states gives k
subgoals (SR-entropy or SR-options) and the graph. Later episodes navigate from the fixed start
(the bottom-left free cell, 3.3) to a random goal with the adaptive planner
(:class:`~.planner.AdaptivePlanner`: graph route, or the ARR-sum fallback while no path exists)
and the controller; ``planner=False`` conditions the controller on the goal directly (Figure 9's
"without planner"). The planner uses the paper's one-edge RPE rule (``planner_config``, no
boundary / route memory: those extensions are for test-time doors).

The controller trains inside the loop (3.3, "the controller operates during each training
episode"): after each episode's map update, stable-baselines3 PPO runs ``ppo_steps`` environment
steps on the layout (:class:`~.vecenv.BatchedNavVecEnv`) and the next episode navigates with the
updated actor. The PPO experience comes from the agent's own knowledge only: local targets are
drawn among the states visited so far, within tau of the start in the agent's ARR distance
(:class:`ExperienceTargets`), and the Eq. 8 shaping potential is the agent's incremental ARR,
``phi(s) = D[target, s]`` (never the optimal ARR). ``controller_init="shipped"`` fine-tunes the
shipped controller; ``"scratch"`` starts from a fresh PPO policy as the paper does (it cannot learn
the grid-code readout in a CI-sized budget: docs/architecture.md, "Controller").

Per episode the log holds: success, cumulative reward (the environment's reward terms with the
agent's current ARR as the Eq. 8 potential), episode length, the MSE between the incremental and
the optimal ARR (Figure 5), the cumulative PPO steps and the share of PPO training episodes that
reached their local target during the update after that episode (``controller_success``).
"""

from __future__ import annotations

import contextlib
import math
from collections.abc import Callable, Iterator
from dataclasses import asdict, dataclass, field, fields, replace
from typing import Any

import numpy as np
import pandas as pd

from snap_behav.agent.incremental_checkpoint import CheckpointConfig
from snap_behav.agent.navigator import percepts
from snap_behav.agent.planner import AdaptivePlanner, PlannerConfig
from snap_behav.agent.policy import Controller, default_controller
from snap_behav.agent.targets import LocalTargets, TargetConfig
from snap_behav.agent.world import EnvConfig, NavWorld, step_reward
from snap_behav.cognition.arr import ARR, arr_mse, optimal_arr
from snap_behav.cognition.cogmap import CognitiveMapConfig, build_cognitive_map
from snap_behav.errors import ConfigError, InputError
from snap_behav.io.jsonable import jsonable

__all__ = ["IncrementalConfig", "IncrementalResult", "Knowledge", "ExperienceTargets",
           "CHECKPOINT_KIND", "LOG_COLUMNS",
           "incremental_learning", "incremental_log", "CONTROLLER_INITS"]

#: Where the in-loop PPO starts from.
CONTROLLER_INITS = ("shipped", "scratch")


#: The fields of :class:`~snap_behav.cognition.cogmap.CognitiveMapConfig` that
#: :meth:`IncrementalConfig.updated` routes into ``cogmap`` (``seed`` is the run's own).
_MAP_FIELDS = tuple(f.name for f in fields(CognitiveMapConfig) if f.name != "seed")


@dataclass(frozen=True)
class IncrementalConfig:
    """Algorithm 1 settings.

    Attributes
    ----------
    episodes
        N, episodes.
    max_steps
        epsilon, steps per episode (3.3: 3000).
    cogmap
        The map rebuilt after every episode
        (:class:`~snap_behav.cognition.cogmap.CognitiveMapConfig`): ``k`` subgoals (3.4: 10
        Four Room, 16 DeepMind; fewer while fewer states were visited), ``method``
        ``sr-entropy`` or ``sr-options`` (Figures 5, 8), the SR discount ``gamma`` and the graph
        threshold ``tau`` (m, default 16), which also bounds the PPO local targets (3.3) and
        must therefore be a distance. Its ``seed`` is not read (``seed`` below seeds K-means++)
        and must be 0 or ``seed``.
    planner
        Use the subgoal planner (Figure 9: with / without).
    seed
        Seeds goals, action noise, K-means++, PPO (torch, minibatches) and its targets.
    train_controller
        Train the controller with PPO after each episode (Algorithm 1); False keeps it fixed.
    ppo_steps
        PPO environment steps per episode (all training agents together; rounded up to whole
        rollouts of ``ppo_n_steps x n_train_agents``).
    controller_init
        ``shipped``: fine-tune the given (default: shipped) controller; ``scratch``: a fresh PPO
        policy, as in the paper, which starts with no policy.
    n_train_agents
        Parallel PPO agents in the layout.
    ppo_n_steps
        PPO rollout length per agent (SB3 ``n_steps``).
    ppo_episode_steps
        Truncation of a PPO training episode (local targets lie within tau: ~40 steps).
    learning_rate
        PPO learning rate (SB3's default 3e-4).
    planner_config
        The adaptive planner's settings. Default: the paper's one-edge RPE rule
        (``boundary_radius=0``, no boundary / route memory): those extensions are for test-time
        doors (docs/architecture.md); while the ARR is still incomplete in a 3000-step episode
        they remembered a boundary at almost every removal and each plan scanned them all.

    Raises
    ------
    ConfigError
        An unknown ``controller_init``, ``scratch`` without controller training, a count below
        1, a ``cogmap.tau`` that is a rule instead of a distance, or a ``cogmap.seed`` other
        than 0 or ``seed``; the field is named.

    Examples
    --------
    >>> from snap_behav.agent.incremental import IncrementalConfig
    >>> cfg = IncrementalConfig(episodes=3, max_steps=300).updated(k=8, method="sr-options")
    >>> cfg.cogmap.k, cfg.cogmap.method, cfg.cogmap.tau
    (8, 'sr-options', 16.0)
    """

    episodes: int = 20
    max_steps: int = 3000
    cogmap: CognitiveMapConfig = CognitiveMapConfig(k=16, tau=16.0)
    planner: bool = True
    seed: int = 0
    train_controller: bool = True
    ppo_steps: int = 4096
    controller_init: str = "shipped"
    n_train_agents: int = 8
    ppo_n_steps: int = 64
    ppo_episode_steps: int = 200
    learning_rate: float = 3e-4
    planner_config: PlannerConfig = field(
        default_factory=lambda: PlannerConfig(vector_navigation=True, boundary_radius=0.0))

    def __post_init__(self) -> None:
        if self.controller_init not in CONTROLLER_INITS:
            raise ConfigError(f"controller_init must be one of {', '.join(CONTROLLER_INITS)}, "
                              f"got {self.controller_init!r}", field="controller_init")
        if self.controller_init == "scratch" and not self.train_controller:
            raise ConfigError("controller_init='scratch' needs train_controller (an untrained "
                              "policy would navigate)", field="controller_init")
        for name in ("episodes", "max_steps", "ppo_steps", "n_train_agents", "ppo_n_steps",
                     "ppo_episode_steps"):
            if int(getattr(self, name)) < 1:
                raise ConfigError(f"{name} must be at least 1, got {getattr(self, name)}",
                                  field=name)
        if isinstance(self.cogmap.tau, str) or self.cogmap.k == "auto":
            raise ConfigError("Algorithm 1 needs a number of subgoals and a distance tau (m; "
                              f"it bounds the PPO local targets), got k={self.cogmap.k!r}, "
                              f"tau={self.cogmap.tau!r}", field="cogmap")
        if self.cogmap.seed not in (0, self.seed):
            raise ConfigError(f"is not read (seed = {self.seed} seeds K-means++ too): leave it "
                              f"0, got {self.cogmap.seed!r}", field="cogmap.seed")

    def updated(self, **overrides: Any) -> IncrementalConfig:
        """A copy with ``overrides``; the names of
        :class:`~snap_behav.cognition.cogmap.CognitiveMapConfig`'s fields (``k``, ``method``,
        ``gamma``, ``tau``, ...; not ``seed``, which is the run's) set ``cogmap``'s (e.g. the
        ``method`` of :data:`snap_behav.study.incremental.RUNS`)."""
        cm = {k: overrides.pop(k) for k in list(overrides) if k in _MAP_FIELDS}
        if cm:
            overrides["cogmap"] = replace(overrides.get("cogmap", self.cogmap), **cm)
        return replace(self, **overrides)

    def map_config(self, n_visited: int) -> CognitiveMapConfig:
        """The configuration of the map built from ``n_visited`` visited states: ``cogmap``
        with at most ``n_visited`` subgoals and K-means++ seeded by ``seed``."""
        return replace(self.cogmap, k=min(int(self.cogmap.k), int(n_visited)), seed=self.seed)


@dataclass(frozen=True, eq=False)
class Knowledge:
    """What one Algorithm 1 run learnt of its plan besides the controller (Algorithm 1, lines
    14-24): everything :func:`~snap_behav.agent.perplan.PlanAgent.cognitive_map` needs to
    rebuild the agent's own map. Nothing here comes from the true map.

    Attributes
    ----------
    layout, geometry_key
        The plan's name and the fingerprint of its free area
        (:func:`~snap_behav.agent.simulate._geometry_key`).
    D
        The incremental ARR (Eqs. 1-2), dense ``(n_free, n_free)``.
    transitions
        ``(m, 2)`` state transitions of the replay buffers (the SR's input, Eq. 5).
    visited
        State ids visited.
    start
        The fixed start (bottom-left free cell centre, 3.3).
    explore_steps
        Environment steps walked in the episodes (PPO steps not counted).
    episodes
        Episodes run.
    """

    layout: str
    geometry_key: str
    D: np.ndarray
    transitions: np.ndarray
    visited: np.ndarray
    start: np.ndarray
    explore_steps: int
    episodes: int


@dataclass(frozen=True)
class IncrementalResult:
    """One Algorithm 1 run: the per-episode log, the final controller and what the run learnt
    of its plan (:class:`Knowledge`)."""

    log: pd.DataFrame
    controller: Controller
    knowledge: Knowledge | None = None


class ExperienceTargets(LocalTargets):
    """PPO local targets from the agent's own experience (Algorithm 1, 3.3).

    A pair is a start drawn among the visited states and a target among the visited states whose
    distance from it in the agent's ARR (:meth:`ARR.distance`: the shortest distance experienced)
    lies in ``[min_distance, tau]``; with probability ``p_los`` one in line of sight (as
    :class:`~snap_behav.agent.targets.LocalTargets`, which uses the optimal ARR instead; within a
    budget of 8 starts x 8 targets, else a pair of the other kind, else the nearest experienced
    pair). Only states whose cell centre lies in the body area are used.

    Parameters
    ----------
    world
        The layout's world.
    arr
        The agent's incremental ARR (read at every draw: updates are seen at once).
    config
        tau, min_distance, p_los.
    """

    def __init__(self, world: NavWorld, arr: ARR, config: TargetConfig | None = None) -> None:
        super().__init__(world, config, arr=arr)
        self.states = np.zeros(0, dtype=np.int64)

    def set_visited(self, states: np.ndarray) -> None:
        """The experience set: state ids visited so far (any order, repeats allowed)."""
        s = np.unique(np.asarray(states, dtype=np.int64))
        self.states = s[np.isin(s, self.usable)]

    def sample(self, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, bool]:
        """One ``(start_xy, target_xy, in_line_of_sight)`` pair, both in visited cells."""
        from snap_behav.spatial.paths import line_of_sight

        if len(self.states) < 2:
            raise InputError("ExperienceTargets: fewer than two visited states to draw from",
                             field="visited")
        want_los = bool(rng.random() < self.config.p_los)
        # a small budget: the other kind of pair when this one is rare
        best = self._draw(rng, want_los, self.states, starts=8, targets=8)
        if best is None:  # no visited pair within [min_distance, tau]: the nearest seen pair
            s = int(rng.choice(self.states))
            others = self.states[self.states != s]
            t = int(others[np.argmax(self.arr.value([s], others)[0])])
            start, target = self.world.random_free_points(rng, np.array([s, t]))
            best = (start, target, line_of_sight(self.world.grid, start, target))
        return best


@contextlib.contextmanager
def _torch_scope() -> Iterator[None]:
    """One torch thread; torch's, numpy's and Python's global RNG states restored on exit (SB3
    seeds and draws from them)."""
    import random

    import torch

    py_state, threads = random.getstate(), torch.get_num_threads()
    np_state = np.random.get_state()  # noqa: NPY002 - saved to be restored, not drawn from
    with torch.random.fork_rng(devices=[]):
        torch.set_num_threads(1)
        try:
            yield
        finally:
            torch.set_num_threads(threads)
            random.setstate(py_state)
            np.random.set_state(np_state)  # noqa: NPY002


class _InLoopPPO:
    """The controller's PPO inside Algorithm 1: one SB3 model for the whole run, trained on the
    agent's own targets (:class:`ExperienceTargets`) and ARR potential after every episode."""

    def __init__(self, world: NavWorld, arr: ARR, config: IncrementalConfig,
                 controller: Controller, meta: dict[str, Any]) -> None:
        from snap_behav.agent.training import TrainConfig, load_actor, make_ppo
        from snap_behav.agent.vecenv import BatchedNavVecEnv

        self.config = config
        self.meta = meta
        self.sampler = ExperienceTargets(world, arr, TargetConfig(tau=float(config.cogmap.tau)))
        self.venv = BatchedNavVecEnv([world], config.n_train_agents, seed=config.seed,
                                     max_steps=config.ppo_episode_steps,
                                     samplers=[self.sampler], potentials=[arr])
        shipped = config.controller_init == "shipped"
        net = (tuple(int(w.shape[0]) for w, _ in controller.layers[:-1]) if shipped
               else TrainConfig().net_arch)
        rollout = config.ppo_n_steps * config.n_train_agents
        self.train_config = replace(TrainConfig(), layouts=(world.layout.name,),
                                    n_per_world=config.n_train_agents, seed=config.seed,
                                    bc_samples=0, n_steps=config.ppo_n_steps,
                                    batch_size=min(TrainConfig().batch_size, rollout),
                                    learning_rate=config.learning_rate, net_arch=net,
                                    train_max_steps=config.ppo_episode_steps)
        import torch

        torch.manual_seed(config.seed)
        self.model = make_ppo(self.venv, self.train_config)
        if shipped:
            load_actor(self.model.policy, controller)

    def update(self, visited: np.ndarray, episode: int) -> float:
        """PPO for ``ppo_steps`` steps on targets among ``visited``; the share of the training
        episodes that ended there which reached their target (NaN when none ended)."""
        import torch
        from stable_baselines3.common.callbacks import BaseCallback

        self.sampler.set_visited(visited)
        if len(self.sampler.states) < 2:
            return math.nan
        ends: list[bool] = []

        class _Count(BaseCallback):
            def _on_step(self) -> bool:
                for info in self.locals.get("infos", []):
                    if "episode" in info:
                        ends.append(bool(info.get("is_success", False)))
                return True

        seed = int(np.random.SeedSequence([self.config.seed, episode]).generate_state(1)[0])
        torch.manual_seed(seed)
        np.random.seed(seed)  # noqa: NPY002 - SB3's minibatches draw from it (restored)
        self.model.set_env(self.venv, force_reset=True)  # fresh pairs from the new experience
        self.model.learn(self.config.ppo_steps, callback=_Count(), reset_num_timesteps=False,
                         progress_bar=False)
        return float(np.mean(ends)) if ends else math.nan

    @property
    def steps(self) -> int:
        """Environment steps PPO has trained for so far."""
        return int(self.model.num_timesteps)

    def state(self) -> tuple[dict[str, Any], dict[str, Any]]:
        """What the next updates depend on, as ``(json, tensors)``: the policy's parameters,
        the optimiser's state, SB3's counters and the target draw's generator. PPO's rollout
        buffer is emptied at the start of every update (on-policy), so at an episode's end it
        holds nothing the next update reads and is not saved."""
        from snap_behav.agent.incremental_checkpoint import (
            generator_state,
            module_tensors,
            optimizer_state,
        )

        m = self.model
        opt_js, opt_t = optimizer_state("optimizer", m.policy.optimizer)
        js = {"num_timesteps": int(m.num_timesteps), "n_updates": int(m._n_updates),
              "episode_num": int(m._episode_num), "optimizer": opt_js,
              "venv_rng": generator_state(self.venv.rng),
              "ep_info_buffer": None if m.ep_info_buffer is None else list(m.ep_info_buffer),
              "ep_success_buffer": (None if m.ep_success_buffer is None
                                    else list(m.ep_success_buffer))}
        return js, {**module_tensors("policy", m.policy), **opt_t}

    def restore(self, ck) -> None:
        """Load :meth:`state` from a read checkpoint (:class:`~.incremental_checkpoint.
        Checkpoint`)."""
        from collections import deque

        from snap_behav.agent.incremental_checkpoint import (
            load_module,
            load_optimizer,
            set_generator_state,
        )

        m = self.model
        load_module(m.policy, "policy", ck)
        load_optimizer(m.policy.optimizer, "optimizer", ck.get("ppo.optimizer", dict), ck)
        m.num_timesteps = ck.get("ppo.num_timesteps", int)
        m._n_updates = ck.get("ppo.n_updates", int)
        m._episode_num = ck.get("ppo.episode_num", int)
        set_generator_state(self.venv.rng, ck.get("ppo.venv_rng", dict), ck.state_path,
                            "ppo.venv_rng")
        for name in ("ep_info_buffer", "ep_success_buffer"):
            v = ck.get(f"ppo.{name}", (list, type(None)))
            setattr(m, name, None if v is None else deque(v, maxlen=m._stats_window_size))

    def controller(self, episode: int) -> Controller:
        """The current policy as a :class:`Controller`, its metadata stamped with ``episode``.

        Parameters
        ----------
        episode
            The experience episode this snapshot follows (recorded with the timesteps and the PPO
            config in the controller's metadata).
        """
        meta = {**self.meta, "episode": int(episode), "timesteps": self.steps,
                "ppo_config": jsonable(asdict(self.train_config), finite=True)}
        return Controller.from_policy(self.model.policy, meta)


def incremental_learning(layout, config: IncrementalConfig, controller: Controller | None = None,
                         env: EnvConfig | None = None, *,
                         on_episode: Callable[[int, Controller], None] | None = None,
                         on_knowledge: Callable[[int, Controller, Knowledge], None] | None = None,
                         checkpoint: CheckpointConfig | None = None,
                         checkpoint_extra: Callable[[], dict[str, Any]] | None = None,
                         on_resume: Callable[[dict[str, Any]], None] | None = None
                         ) -> IncrementalResult:
    """Run Algorithm 1 on one layout: the per-episode log and the final controller.

    Parameters
    ----------
    layout
        A shipped layout name or a :class:`~snap_behav.layouts.model.Layout`.
    config
        :class:`IncrementalConfig`.
    controller
        The controller to start from (``controller_init="shipped"``) or to navigate with when
        ``train_controller`` is False; default the shipped one.
    env
        Environment settings.
    on_episode
        Called after each episode's update with the episode number and the controller the next
        episode navigates with.
    on_knowledge
        As ``on_episode``, with the run's :class:`Knowledge` so far as a third argument (a
        learning curve's checkpoints evaluate the agent as it is then).
    checkpoint
        Save the run's state every ``checkpoint.every`` episodes and after the last one
        (:mod:`~snap_behav.agent.incremental_checkpoint`: no pickle); with ``resume``, continue
        from the folder's checkpoint: the log, ARR, replay transitions, goal and target
        generators, PPO policy and optimiser are restored and the map rebuilt from them, so
        ``N`` episodes, a resume and ``N`` more give the same log and the same weights, bytes for
        bytes, as ``2 N`` in one sitting. ``config.episodes`` may grow between sittings; every
        other setting, the plan and the starting controller must be the first sitting's (a
        :class:`~.incremental_checkpoint.CheckpointError` names the field otherwise).
    checkpoint_extra
        Called at each save; its JSON-able dict is stored with the checkpoint (a caller's own
        state, e.g. a learning curve).
    on_resume
        Called on resume with that dict (``{}`` if none was stored), before the first episode.

    Returns
    -------
    IncrementalResult
        ``log``: one row per episode, columns episode, goal_x, goal_y, success,
        cumulative_reward, length (steps), arr_mse, n_visited, n_subgoals, ppo_steps_total
        (cumulative PPO steps after that episode's update), explore_steps_total (cumulative
        steps walked in the episodes), controller_success (share of the PPO training episodes of
        that update that reached their local target; NaN when none ended or when the controller
        is not trained). ``controller``: the controller after the last update. ``knowledge``:
        :class:`Knowledge` (ARR, transitions, visited states) after the last episode.

    Examples
    --------
    >>> from snap_behav.agent.incremental import IncrementalConfig, incremental_learning
    >>> cfg = IncrementalConfig(episodes=2, max_steps=80, ppo_steps=64, n_train_agents=2,
    ...                         ppo_n_steps=32).updated(k=6)
    >>> res = incremental_learning("fourroom", cfg)
    >>> list(res.log["episode"]), res.knowledge.episodes
    ([0, 1], 2)
    """
    from threadpoolctl import threadpool_limits

    from snap_behav.agent.simulate import _geometry_key
    from snap_behav.catalog import load_layout

    if isinstance(layout, str):
        layout = load_layout(layout)
    env = env or EnvConfig()
    if controller is None and (config.controller_init == "shipped" or not config.train_controller):
        controller = default_controller()
    if controller is not None:
        env = controller.env_config(env)
    world = NavWorld(layout, env)
    grid = world.grid
    rng = np.random.default_rng(config.seed)
    d_opt = optimal_arr(grid, env.arr_lambda)
    arr = ARR(grid.n_free, env.arr_lambda)
    transitions: list[np.ndarray] = []
    centres = grid.xy_of_state(np.arange(grid.n_free))
    usable = np.flatnonzero(world.inside(centres))
    start = centres[usable[np.lexsort((centres[usable, 0], centres[usable, 1]))[0]]]
    cmap = None
    rows = []
    geometry_key = _geometry_key(layout)
    explore_steps = 0

    def knowledge(episodes: int) -> Knowledge:
        trans = np.vstack(transitions) if transitions else np.zeros((0, 2), dtype=np.int64)
        seen = np.unique(trans) if len(trans) else np.zeros(0, dtype=np.int64)
        return Knowledge(str(layout.name), geometry_key, arr.toarray(), trans, seen,
                         start.copy(), explore_steps, episodes)

    first_ep = 0
    ck = None
    if checkpoint is not None:
        from snap_behav.agent.incremental_checkpoint import read_checkpoint

        run_key = _run_fingerprint(layout, geometry_key, config, env, controller)
        if checkpoint.resume:
            ck = read_checkpoint(checkpoint.folder, CHECKPOINT_KIND, run_key)
            first_ep = ck.get("counters.episodes", int)
            if first_ep > config.episodes:
                raise InputError(f"{ck.state_path}: the checkpoint has {first_ep} episodes, "
                                 f"more than the {config.episodes} asked for",
                                 field="counters.episodes")
            D = ck.array("arr_D", shape=(grid.n_free, grid.n_free))
            if not np.isfinite(D).all():
                raise InputError(f"{ck.arrays_path}: field 'arr_D' is not finite", field="arr_D")
            arr._D = np.array(D, dtype=float) if arr.dense else _csr(D)
            trans = ck.array("transitions", shape=(None, 2)).astype(np.int64)
            if len(trans) and (trans.min() < 0 or trans.max() >= grid.n_free):
                raise InputError(f"{ck.arrays_path}: field 'transitions' holds state ids "
                                 f"outside [0, {grid.n_free})", field="transitions")
            transitions = [trans] if len(trans) else []
            explore_steps = ck.get("counters.explore_steps", int)
            rows = _log_rows(ck)
            if len(rows) != first_ep:
                raise InputError(f"{ck.state_path}: field 'log' has {len(rows)} rows for "
                                 f"{first_ep} episodes", field="log")
            from snap_behav.agent.incremental_checkpoint import set_generator_state

            set_generator_state(rng, ck.get("rng.goals", dict), ck.state_path, "rng.goals")
            if on_resume is not None:
                on_resume(dict(ck.get("extra", dict)))
    meta = {"source": "snap-behav train --incremental", "layout": str(layout.name),
            "plan_geometry_key": geometry_key,
            "incremental_config": asdict(config), "env_config": asdict(env),
            "obs_dim": world.obs_dim, "activation": "tanh", "action": "direction vector (2,)"}
    with _torch_scope():
        ppo = (_InLoopPPO(world, arr, config, controller, meta) if config.train_controller
               else None)
        if ppo is not None and config.controller_init == "scratch":
            controller = ppo.controller(-1)
        if ck is not None:
            from snap_behav.agent.incremental_checkpoint import set_global_rng_state

            set_global_rng_state(ck.get("rng.global", dict), ck.tensors, ck.arrays, ck)
            if ppo is not None:
                ppo.restore(ck)
                if first_ep > 0:
                    controller = ppo.controller(first_ep - 1)
            trans = np.vstack(transitions) if transitions else np.zeros((0, 2), dtype=np.int64)
            if len(trans):  # the map the next episode plans on, rebuilt as at the last save
                visited = np.unique(trans)
                if min(int(config.cogmap.k), len(visited)) >= 2:
                    with threadpool_limits(1):
                        cmap = build_cognitive_map(grid, config.map_config(len(visited)),
                                                   transitions=trans, visited=visited, arr=arr)
        for ep in range(first_ep, config.episodes):
            goal = centres[rng.choice(usable)]
            goal_state = int(grid.state_of_xy(goal[None])[0])
            path, reward, success = _episode(world, arr, controller, cmap, config, start, goal,
                                             goal_state, np.random.default_rng([config.seed, ep]),
                                             ep)
            pts = np.asarray(path)
            states = grid.state_of_xy(pts)
            keep = states >= 0
            states, pts = states[keep], pts[keep]
            # the replay buffer: states visited and their transitions (Algorithm 1, lines 14-19)
            change = np.r_[True, states[1:] != states[:-1]]
            seq = states[change]
            if len(seq) > 1:
                transitions.append(np.stack([seq[:-1], seq[1:]], axis=1))
            arr.update(states, pts)
            trans = np.vstack(transitions) if transitions else np.zeros((0, 2), dtype=np.int64)
            visited = np.unique(trans) if len(trans) else np.unique(states)
            if min(int(config.cogmap.k), len(visited)) >= 2 and len(trans):
                with threadpool_limits(1):
                    cmap = build_cognitive_map(grid, config.map_config(len(visited)),
                                               transitions=trans, visited=visited, arr=arr)
            c_success = math.nan
            if ppo is not None:  # the controller trains on the agent's own experience
                with threadpool_limits(1):
                    c_success = ppo.update(visited, ep)
                controller = ppo.controller(ep)
            explore_steps += len(path) - 1
            if on_episode is not None:
                on_episode(ep, controller)
            if on_knowledge is not None:
                on_knowledge(ep, controller, knowledge(ep + 1))
            rows.append({"episode": ep, "goal_x": float(goal[0]), "goal_y": float(goal[1]),
                         "success": success, "cumulative_reward": reward,
                         "length": len(path) - 1, "arr_mse": arr_mse(arr.D, d_opt),
                         "n_visited": int(len(visited)),
                         "n_subgoals": int(len(cmap.subgoals)) if cmap is not None else 0,
                         "ppo_steps_total": ppo.steps if ppo is not None else 0,
                         "explore_steps_total": explore_steps,
                         "controller_success": c_success})
            if checkpoint is not None and ((ep + 1) % checkpoint.every == 0
                                           or ep + 1 == config.episodes):
                _save_checkpoint(checkpoint.folder, ep + 1, run_key, rows, rng, arr,
                                 transitions, explore_steps, ppo,
                                 checkpoint_extra() if checkpoint_extra is not None else {})
    return IncrementalResult(pd.DataFrame(rows), controller, knowledge(config.episodes))


#: ``kind`` of an Algorithm 1 checkpoint.
CHECKPOINT_KIND = "algorithm1"
#: The per-episode log's columns (:func:`incremental_learning`).
LOG_COLUMNS = ("episode", "goal_x", "goal_y", "success", "cumulative_reward", "length",
               "arr_mse", "n_visited", "n_subgoals", "ppo_steps_total", "explore_steps_total",
               "controller_success")


def _log_rows(ck) -> list[dict[str, Any]]:
    """The log rows of a checkpoint, in :data:`LOG_COLUMNS` order (JSON sorts the keys)."""
    from snap_behav.agent.incremental_checkpoint import CheckpointError

    rows = ck.get("log", list)
    out = []
    for i, r in enumerate(rows):
        if not isinstance(r, dict) or set(r) != set(LOG_COLUMNS):
            raise CheckpointError(f"row {i}: expected the columns {', '.join(LOG_COLUMNS)}",
                                  source=ck.state_path, field="log")
        out.append({c: r[c] for c in LOG_COLUMNS})
    if [r["episode"] for r in out] != list(range(len(out))):
        raise CheckpointError("expected one row per episode 0, 1, ...", source=ck.state_path,
                              field="log")
    return out


def _csr(D: np.ndarray):
    import scipy.sparse as sp

    return sp.csr_matrix(D)


def _run_fingerprint(layout, geometry_key: str, config: IncrementalConfig, env: EnvConfig,
                     controller: Controller | None) -> dict[str, Any]:
    """What a resumed Algorithm 1 run must share with the first sitting: the plan, every
    setting but the number of episodes, and the starting controller's weights."""
    import hashlib

    cfg = asdict(config)
    cfg.pop("episodes")
    digest = None
    if controller is not None and config.controller_init == "shipped":
        h = hashlib.sha256()
        for w, b in controller.layers:
            h.update(np.ascontiguousarray(w, dtype=np.float64).tobytes())
            h.update(np.ascontiguousarray(b, dtype=np.float64).tobytes())
        digest = h.hexdigest()
    return {"layout": str(layout.name), "plan_geometry_key": geometry_key,
            "incremental_config": cfg, "env_config": asdict(env),
            "start_controller_sha256": digest}


def _save_checkpoint(folder, episodes: int, run_key: dict[str, Any], rows: list[dict],
                     rng: np.random.Generator, arr: ARR, transitions: list[np.ndarray],
                     explore_steps: int, ppo: _InLoopPPO | None, extra: dict[str, Any]) -> None:
    """One Algorithm 1 checkpoint after ``episodes`` episodes (see :func:`incremental_learning`).
    """
    from snap_behav.agent.incremental_checkpoint import (
        generator_state,
        global_rng_state,
        write_checkpoint,
    )

    g_js, g_t, g_a = global_rng_state()
    trans = np.vstack(transitions) if transitions else np.zeros((0, 2), dtype=np.int64)
    state: dict[str, Any] = {"counters": {"episodes": int(episodes),
                                          "explore_steps": int(explore_steps)},
                             "log": rows, "rng": {"goals": generator_state(rng), "global": g_js},
                             "extra": extra}
    tensors = dict(g_t)
    if ppo is not None:
        p_js, p_t = ppo.state()
        state["ppo"] = p_js
        tensors.update(p_t)
    write_checkpoint(folder, f"episode-{episodes:06d}", CHECKPOINT_KIND, run_key, state, tensors,
                     {**g_a, "arr_D": arr.toarray().astype(np.float64),
                      "transitions": trans.astype(np.int64)})


def incremental_log(layout, config: IncrementalConfig, controller: Controller | None = None,
                    env: EnvConfig | None = None) -> pd.DataFrame:
    """Run Algorithm 1 on one layout; one row per episode (see :func:`incremental_learning`).

    Parameters
    ----------
    layout, config, controller, env
        As in :func:`incremental_learning`.

    Returns
    -------
    pandas.DataFrame
        :attr:`IncrementalResult.log` (:data:`LOG_COLUMNS`).

    Examples
    --------
    >>> from snap_behav.agent.incremental import IncrementalConfig, incremental_log
    >>> cfg = IncrementalConfig(episodes=1, max_steps=40, train_controller=False).updated(k=4)
    >>> incremental_log("fourroom", cfg)[["episode", "length"]].shape
    (1, 2)
    """
    return incremental_learning(layout, config, controller, env).log


def _episode(world: NavWorld, arr: ARR, controller: Controller | None, cmap,
             config: IncrementalConfig, start: np.ndarray, goal: np.ndarray, goal_state: int,
             arng: np.random.Generator, ep: int) -> tuple[list[np.ndarray], float, bool]:
    """One episode of Algorithm 1 (lines 8-13): random headings in episode 0, then planner +
    controller. Returns the path, the cumulative reward and whether the goal was reached."""
    env = world.config
    grid = world.grid
    xy = start.copy()
    planner = None
    if ep > 0 and cmap is not None and config.planner:
        planner = AdaptivePlanner(cmap, goal, config.planner_config, env.step_length)
    path = [xy.copy()]
    reward = 0.0
    phi = float(arr.value([goal_state], [int(grid.state_of_xy(xy[None])[0])])[0, 0])
    success = False
    target = goal
    for t in range(config.max_steps):
        if ep == 0 or controller is None:
            heading = arng.uniform(-math.pi, math.pi)
        else:
            if planner is not None:  # the planner's BVC percepts, as in a rollout
                _, sig_g, ray_g, sig_t, ray_t, clear_t = percepts(
                    world, xy[None], goal, target[None], config.planner_config.bvc_within)
                target = planner.step(xy, float(sig_g[0]), float(sig_t[0]), t,
                                      bool(clear_t[0]), float(ray_t[0]), float(ray_g[0]))
            obs = world.observe(xy[None], target[None], arng)
            heading = float(controller.heading(obs, [arng])[0])
        new, _ = world.move(xy[None], np.array([heading]))
        xy = new[0]
        path.append(xy.copy())
        s_now = int(grid.state_of_xy(xy[None])[0])
        phi_new = float(arr.value([goal_state], [s_now])[0, 0]) if s_now >= 0 else 0.0
        near = bool(world.near_obstacle(xy[None])[0])
        success = bool(np.hypot(*(xy - goal)) <= env.target_radius)
        reward += float(step_reward(phi, phi_new, near, success, env))
        phi = phi_new
        if success:
            break
    return path, reward, success
