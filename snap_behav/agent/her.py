"""Hindsight Experience Replay baseline (paper 4.1, "Baseline 1"; Andrychowicz et al. 2017).

A universal value function approximator ``Q(s, a, g)`` learned off-policy on
:class:`~.goalenv.GoalNavEnv` with stable-baselines3's ``HerReplayBuffer`` (``future`` strategy,
4 relabelled goals per transition) and the sparse reward ``-1`` / ``0``.

Learner: **DQN over 16 discretised headings** by default (``HERConfig.learner="dqn"``), SAC on the
continuous direction as the alternative (``"sac"``). Why DQN:

- the agent moves at a fixed speed, so the action is one angle; 16 headings are within 11.25
  degrees of any direction, and the world's wall sliding absorbs the rest;
- ``max_a Q(s, a, g)`` is the value MAP-UGR needs for its distance estimates, in one forward pass
  and without an actor in the loop (SAC's value would be ``Q(s, pi(s, g), g)``, whose quality
  hangs on the actor too);
- one network update per step against SAC's three (two critics, actor, plus the entropy
  coefficient): several times the environment steps per CPU second, and the comparison of
  section 4 is at equal environment steps, so the cheaper learner reaches further in a budget.

Seeds: stable-baselines3 draws from Python's, numpy's and torch's *global* generators
(initial weights, epsilon-greedy, replay sampling). :func:`seeded` sets all three inside a scope
and restores them afterwards, so a seed fixes a run's curve without leaking into the caller.

Checkpoints (issue 14): :func:`learn_resumable` learns in chunks of ``every`` steps and saves
after each (:mod:`~.incremental_checkpoint`: safetensors, ``.npz`` and JSON, no pickle; SB3's
cloudpickle ``save`` / ``load`` are not used): the networks and optimiser, the replay buffer's
filled rows and episode bookkeeping, the last observation, SB3's counters and exploration rate,
the env's position, goal, step count and generator, the Monitor's episode so far, the action
space's generator and the global RNGs, and the curve so far. A chunk ends on a rollout boundary
(``every`` a multiple of ``train_freq``) and the exploration schedule keeps the run's total, so
chunked learning is the one-call learning and ``N`` steps, a resume and ``N`` more give the same
curve and the same weights as ``2 N`` in one sitting.

Evaluation (4.2): ten test episodes from the bottom-left start to fixed random goals, run
together as one batch (:func:`run_episodes`) every ``eval_every`` = 2,000 training steps.
"""

from __future__ import annotations

import contextlib
import random
import time
from collections.abc import Callable, Iterator
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np
import pandas as pd

from snap_behav.agent.goalenv import HER_MAX_STEPS, GoalNavEnv, goal_observation, steps_from_value
from snap_behav.agent.incremental_checkpoint import CheckpointConfig
from snap_behav.errors import InputError

__all__ = ["HERConfig", "LEARNERS", "seeded", "make_learner", "value_of", "greedy_action",
           "test_goals", "run_episodes", "CurveCallback", "train_her", "value_distance",
           "learner_state", "restore_learner", "learn_resumable"]

#: Off-policy learners HER can wrap here.
LEARNERS = ("dqn", "sac")


@dataclass(frozen=True)
class HERConfig:
    """Learner and relabelling parameters (paper 4.1; values the paper leaves open chosen here).

    Attributes
    ----------
    learner
        ``"dqn"`` (discrete headings) or ``"sac"`` (continuous direction).
    n_headings
        Discrete headings for DQN.
    max_steps
        Episode limit (400: the paper's 200 one-cell steps at 0.5 m).
    gamma
        Discount (0.98 as in Andrychowicz et al. 2017).
    n_sampled_goal, goal_selection_strategy
        HER relabelling (``"future"``, 4 goals: the paper's best setting).
    """

    learner: str = "dqn"
    n_headings: int = 16
    max_steps: int = HER_MAX_STEPS
    gamma: float = 0.98
    learning_rate: float = 1e-3
    buffer_size: int = 200_000
    batch_size: int = 256
    learning_starts: int = 1000
    train_freq: int = 4
    gradient_steps: int = 1
    n_sampled_goal: int = 4
    goal_selection_strategy: str = "future"
    net_arch: tuple[int, ...] = (256, 256)
    exploration_fraction: float = 0.2
    exploration_final_eps: float = 0.05
    target_update_interval: int = 500

    def __post_init__(self) -> None:
        if self.learner not in LEARNERS:
            raise ValueError(f"HERConfig.learner: expected one of {LEARNERS}, got {self.learner!r}")
        if not 0 < self.gamma < 1:
            raise ValueError(f"HERConfig.gamma: expected 0 < gamma < 1, got {self.gamma!r}")

    @property
    def headings(self) -> int | None:
        """The env's ``n_headings`` (None: continuous)."""
        return self.n_headings if self.learner == "dqn" else None


@contextlib.contextmanager
def seeded(seed: int, threads: int = 1) -> Iterator[None]:
    """Seed Python's, numpy's and torch's global generators (what stable-baselines3 draws from)
    and torch's thread count inside the scope; restore all of them on exit.

    Parameters
    ----------
    seed
        The seed of all three generators.
    threads
        torch's thread count inside the scope.

    Examples
    --------
    >>> import numpy as np
    >>> from snap_behav.agent.her import seeded
    >>> with seeded(0):
    ...     a = np.random.random()  # noqa: NPY002
    >>> with seeded(0):
    ...     b = np.random.random()  # noqa: NPY002
    >>> a == b
    True
    """
    import torch
    from stable_baselines3.common.utils import set_random_seed

    # SB3 draws from the legacy global generator: save and restore it
    py, npy, th = random.getstate(), np.random.get_state(), torch.get_rng_state()  # noqa: NPY002
    n_threads = torch.get_num_threads()
    torch.set_num_threads(threads)
    set_random_seed(int(seed))
    try:
        yield
    finally:
        random.setstate(py)
        np.random.set_state(npy)  # noqa: NPY002
        torch.set_rng_state(th)
        torch.set_num_threads(n_threads)


def make_learner(env: GoalNavEnv, config: HERConfig, seed: int, cls: type | None = None) -> Any:
    """A DQN or SAC with a ``HerReplayBuffer`` on ``env`` (call inside :func:`seeded`).

    Parameters
    ----------
    env
        The goal environment (:class:`~.goalenv.GoalNavEnv`).
    config
        :class:`HERConfig` (learner, relabelling, network, exploration).
    seed
        The learner's seed.
    cls
        Replaces the stable-baselines3 class (MAP-UGR's planning subclass).

    Returns
    -------
    stable_baselines3.DQN or stable_baselines3.SAC
        The learner (CPU, not yet trained).
    """
    from stable_baselines3 import DQN, SAC, HerReplayBuffer

    c = config
    common = dict(replay_buffer_class=HerReplayBuffer,
                  replay_buffer_kwargs=dict(n_sampled_goal=c.n_sampled_goal,
                                            goal_selection_strategy=c.goal_selection_strategy),
                  learning_rate=c.learning_rate, buffer_size=c.buffer_size,
                  batch_size=c.batch_size, learning_starts=c.learning_starts, gamma=c.gamma,
                  train_freq=c.train_freq, gradient_steps=c.gradient_steps,
                  policy_kwargs=dict(net_arch=list(c.net_arch)), seed=int(seed), verbose=0,
                  device="cpu")
    if c.learner == "dqn":
        klass = cls or DQN
        return klass("MultiInputPolicy", env, exploration_fraction=c.exploration_fraction,
                     exploration_final_eps=c.exploration_final_eps,
                     target_update_interval=c.target_update_interval, **common)
    klass = cls or SAC
    return klass("MultiInputPolicy", env, **common)


def _tensor(model: Any, obs: dict[str, np.ndarray]):
    return model.policy.obs_to_tensor(obs)[0]


def value_of(model: Any, obs: dict[str, np.ndarray]) -> np.ndarray:
    """``(n,)`` goal-conditioned values ``V(s, g)``: ``max_a Q`` (DQN) or ``min_i Q_i(s, pi(s))``
    with the deterministic actor (SAC).

    Parameters
    ----------
    model
        A learner made by :func:`make_learner`.
    obs
        A batch of dict observations (``observation``, ``achieved_goal``, ``desired_goal``).

    Returns
    -------
    numpy.ndarray
        ``(n,)`` values.
    """
    import torch

    with torch.no_grad():
        x = _tensor(model, obs)
        if hasattr(model, "q_net"):
            return model.q_net(x).max(dim=1).values.cpu().numpy().astype(float)
        a = model.actor(x, deterministic=True)
        q = torch.cat(model.critic(x, a), dim=1)
        return q.min(dim=1).values.cpu().numpy().astype(float)


def greedy_action(model: Any, obs: dict[str, np.ndarray]) -> np.ndarray:
    """Deterministic actions for a batch of observations (no exploration, no global RNG).

    Parameters
    ----------
    model
        A learner made by :func:`make_learner`.
    obs
        A batch of dict observations.

    Returns
    -------
    numpy.ndarray
        Heading indices (DQN) or direction vectors (SAC).
    """
    import torch

    with torch.no_grad():
        x = _tensor(model, obs)
        if hasattr(model, "q_net"):
            return model.q_net(x).argmax(dim=1).cpu().numpy()
        return model.actor(x, deterministic=True).cpu().numpy()


def test_goals(env: GoalNavEnv, n: int, seed: int) -> np.ndarray:
    """``(n, 2)`` fixed test goals (m): random points of uniformly drawn usable cells.

    Parameters
    ----------
    env
        The goal environment.
    n
        Goals.
    seed
        Seeds the draw (the same goals for every method of a comparison).

    Returns
    -------
    numpy.ndarray
        ``(n, 2)`` goals.

    Examples
    --------
    >>> from snap_behav.agent.goalenv import GoalNavEnv
    >>> from snap_behav.agent.her import test_goals
    >>> test_goals(GoalNavEnv("fourroom"), 3, seed=10).shape
    (3, 2)
    """
    rng = np.random.default_rng(seed)
    return np.stack([env.sample_goal(rng) for _ in range(n)])


def run_episodes(env: GoalNavEnv, goals: np.ndarray,
                 act: Callable[[dict[str, np.ndarray], np.ndarray], np.ndarray],
                 start: np.ndarray | None = None, max_steps: int | None = None
                 ) -> tuple[np.ndarray, np.ndarray]:
    """Run one test episode per goal, all at once, from ``start`` (default: the bottom-left).

    An agent stops when within ``target_radius`` of its goal or after ``max_steps``.

    Parameters
    ----------
    env
        The goal environment (its world moves the agents).
    goals
        ``(n, 2)`` goals (m).
    act
        ``act(obs, goals_xy)`` maps the batch's dict observation (and the goals in metres) to
        actions.
    start
        ``(2,)`` start of every episode (default the env's bottom-left start).
    max_steps
        Step limit (default the env's).

    Returns
    -------
    success, steps
        ``(n,)`` bool and ``(n,)`` int.

    Examples
    --------
    >>> import numpy as np
    >>> from snap_behav.agent.goalenv import GoalNavEnv
    >>> from snap_behav.agent.her import run_episodes, test_goals
    >>> env = GoalNavEnv("fourroom", n_headings=None)
    >>> goals = test_goals(env, 2, seed=0)
    >>> toward = lambda obs, g: g - env.decode_goal(obs["achieved_goal"])  # straight at the goal
    >>> ok, steps = run_episodes(env, goals, toward, max_steps=50)
    >>> ok.dtype, steps.shape
    (dtype('bool'), (2,))
    """
    world = env.world
    goals = np.atleast_2d(np.asarray(goals, float))
    n = len(goals)
    T = env.max_steps if max_steps is None else int(max_steps)
    xy = np.tile(env.start if start is None else np.asarray(start, float), (n, 1))
    done = np.zeros(n, dtype=bool)
    steps = np.full(n, T, dtype=np.int64)
    from snap_behav.agent.goalenv import heading_of_action

    for t in range(T):
        live = np.flatnonzero(~done)
        if len(live) == 0:
            break
        obs = {"observation": goal_observation(world, xy[live]),
               "achieved_goal": env.encode_goal(xy[live]),
               "desired_goal": env.encode_goal(goals[live])}
        a = act(obs, goals[live])
        new, _ = world.move(xy[live], heading_of_action(a, env.n_headings))
        xy[live] = new
        hit = np.hypot(*(new - goals[live]).T) <= env.radius
        done[live[hit]] = True
        steps[live[hit]] = t + 1
    return done, steps


@dataclass
class CurveCallback:
    """Evaluates a learner every ``every`` environment steps on fixed test goals (4.2).

    ``evaluate(model) -> success rate`` is called at steps ``every, 2 every, ...``; rows of
    ``(steps, success, wall_s)`` collect in :attr:`rows`. Built as an SB3 callback by
    :meth:`sb3`.
    """

    every: int
    evaluate: Callable[[Any], float]
    rows: list[dict[str, float]] = field(default_factory=list)
    t0: float = field(default_factory=time.perf_counter)
    eval_s: float = 0.0

    def sb3(self):
        """The stable-baselines3 callback that calls :attr:`evaluate` every :attr:`every` steps."""
        from stable_baselines3.common.callbacks import BaseCallback

        outer = self

        class _CB(BaseCallback):
            def _on_step(self) -> bool:
                if self.num_timesteps % outer.every == 0:
                    t = time.perf_counter()
                    rate = float(outer.evaluate(self.model))
                    outer.eval_s += time.perf_counter() - t
                    outer.rows.append({"steps": int(self.num_timesteps), "success": rate,
                                       "wall_s": round(time.perf_counter() - outer.t0, 2)})
                return True

        return _CB()


def train_her(layout: str | Any = "fourroom", total_steps: int = 20_000, seed: int = 0,
              config: HERConfig | None = None, eval_every: int = 2000, n_test: int = 10,
              env: GoalNavEnv | None = None, checkpoint: CheckpointConfig | None = None,
              stop_at: int | None = None) -> tuple[pd.DataFrame, Any]:
    """Train HER for ``total_steps`` environment steps; the success-rate curve (Figure 7).

    ``checkpoint`` saves every ``checkpoint.every`` steps (and resumes with ``resume``);
    ``stop_at`` ends this sitting after that many steps (a checkpoint is written there), the
    curve then covering the steps so far (see :func:`learn_resumable`).

    Parameters
    ----------
    layout
        A shipped layout name or a :class:`~snap_behav.layouts.model.Layout`.
    total_steps
        Environment steps.
    seed
        Seeds the learner, the env and (with ``+ 10000``) the test goals.
    config
        :class:`HERConfig`.
    eval_every
        Steps between evaluations on the test goals.
    n_test
        Test goals.
    env
        A prebuilt :class:`~.goalenv.GoalNavEnv` (default one on ``layout``).
    checkpoint
        Save / resume settings (:class:`~.incremental_checkpoint.CheckpointConfig`).
    stop_at
        End this sitting after that many steps.

    Returns
    -------
    curve, model
        ``curve``: one row per checkpoint, ``method="her"``, ``layout``, ``seed``, ``steps``,
        ``success`` (share of the ``n_test`` test goals reached within ``max_steps``) and
        ``wall_s`` (seconds since the start, evaluation included); ``model`` the learner.

    Examples
    --------
    >>> from snap_behav.agent.her import train_her
    >>> curve, model = train_her("fourroom", total_steps=4000, eval_every=2000)  # doctest: +SKIP
    >>> curve[["steps", "success"]].shape  # doctest: +SKIP
    (2, 2)
    """
    config = config or HERConfig()
    env = env or GoalNavEnv(layout, n_headings=config.headings, max_steps=config.max_steps)
    goals = test_goals(env, n_test, seed + 10_000)

    def evaluate(model: Any) -> float:
        ok, _ = run_episodes(env, goals, lambda o, g: greedy_action(model, o))
        return float(ok.mean())

    cb = CurveCallback(eval_every, evaluate)
    with seeded(seed):
        env.reset(seed=seed)
        env.action_space.seed(seed)
        model = make_learner(env, config, seed)
        run = _run_fingerprint("her", env, total_steps, seed, config, eval_every, n_test)
        learn_resumable(model, env, int(total_steps), cb, checkpoint, "her", run, stop_at)
    curve = pd.DataFrame(cb.rows, columns=["steps", "success", "wall_s"])
    curve.insert(0, "seed", seed)
    curve.insert(0, "layout", env.world.layout.name)
    curve.insert(0, "method", "her")
    curve.attrs["config"] = asdict(config)
    curve.attrs["eval_s"] = cb.eval_s
    curve.attrs["elapsed_s"] = time.perf_counter() - cb.t0  # every sitting's, with checkpoints
    return curve, model


def value_distance(model: Any, env: GoalNavEnv, gamma: float) -> Callable[[np.ndarray, np.ndarray],
                                                                             np.ndarray]:
    """The value's distance estimate (m) between point sets.

    ``f(a (n, 2), b (m, 2)) -> (n, m)`` = steps implied by ``V(s=a_i, g=b_j)``
    (:func:`~.goalenv.steps_from_value`) x step length.

    Parameters
    ----------
    model
        A trained learner.
    env
        Its goal environment (observation and goal encoding).
    gamma
        The learner's discount.

    Returns
    -------
    callable
        ``f(a, b)``.
    """
    step = env.world.config.step_length
    cache: dict[bytes, np.ndarray] = {}  # observations of repeated point sets (the landmarks)

    def observe(a: np.ndarray) -> np.ndarray:
        if len(a) < 8:
            return goal_observation(env.world, a)
        key = np.ascontiguousarray(a, dtype=float).tobytes()
        if key not in cache:
            if len(cache) > 8:
                cache.clear()
            cache[key] = goal_observation(env.world, a)
        return cache[key]

    def f(a: np.ndarray, b: np.ndarray) -> np.ndarray:
        a, b = np.atleast_2d(a), np.atleast_2d(b)
        n, m = len(a), len(b)
        if n == 0 or m == 0:
            return np.zeros((n, m))
        oa = observe(a)
        obs = {"observation": np.repeat(oa, m, axis=0),
               "achieved_goal": np.repeat(env.encode_goal(a), m, axis=0),
               "desired_goal": np.tile(env.encode_goal(b), (n, 1))}
        v = value_of(model, obs).reshape(n, m)
        return steps_from_value(v, gamma) * step

    return f


# --------------------------------------------------------------------------- checkpoints
def _run_fingerprint(kind: str, env: GoalNavEnv, total_steps: int, seed: int, config: HERConfig,
                     eval_every: int, n_test: int, **extra: Any) -> dict[str, Any]:
    """What a resumed HER / MAP-UGR run must share with the first sitting (the total counts:
    the exploration schedule spans it)."""
    from snap_behav.agent.simulate import _geometry_key

    return {"method": kind, "layout": str(env.world.layout.name),
            "plan_geometry_key": _geometry_key(env.world.layout),
            "total_steps": int(total_steps), "seed": int(seed), "config": asdict(config),
            "env": {"max_steps": int(env.max_steps), "n_headings": env.n_headings},
            "eval_every": int(eval_every), "n_test": int(n_test), **extra}


def _attr(obj: Any, dotted: str) -> Any:
    for part in dotted.split("."):
        obj = getattr(obj, part)
    return obj


def _monitor(model: Any):
    from stable_baselines3.common.monitor import Monitor

    inner = model.get_env().envs[0]
    return inner if isinstance(inner, Monitor) else None


def learner_state(model: Any, env: GoalNavEnv) -> tuple[dict[str, Any], dict[str, Any],
                                                        dict[str, np.ndarray]]:
    """An SB3 off-policy learner's whole training state as ``(json, tensors, arrays)``: what
    :func:`restore_learner` needs to continue it exactly (module docstring).

    Parameters
    ----------
    model
        The learner.
    env
        Its goal environment (generator and episode state).

    Returns
    -------
    json, tensors, arrays
        JSON-able counters and generator states, the networks' and optimisers' tensors, the
        replay buffer's arrays.
    """
    import torch

    from snap_behav.agent.incremental_checkpoint import (
        generator_state,
        module_tensors,
        optimizer_state,
    )

    names, variables = model._get_torch_save_params()
    tensors: dict[str, Any] = {}
    optim: dict[str, Any] = {}
    for name in names:
        obj = _attr(model, name)
        if isinstance(obj, torch.optim.Optimizer):
            js, t = optimizer_state(f"opt.{name}", obj)
            optim[name] = js
            tensors.update(t)
        else:
            tensors.update(module_tensors(f"net.{name}", obj))
    for name in variables:
        tensors[f"var.{name}"] = _attr(model, name).detach().clone().contiguous()
    rb = model.replay_buffer
    n = rb.buffer_size if rb.full else rb.pos
    arrays: dict[str, np.ndarray] = {"env.xy": env._xy, "env.goal": env._goal,
                                     "rb.current_ep_start": rb._current_ep_start}
    for key in rb.observations:
        arrays[f"rb.obs.{key}"] = rb.observations[key][:n]
        arrays[f"rb.next_obs.{key}"] = rb.next_observations[key][:n]
    for key in ("actions", "rewards", "dones", "timeouts", "ep_start", "ep_length"):
        arrays[f"rb.{key}"] = getattr(rb, key)[:n]
    last = model._last_obs
    for key in last:
        arrays[f"last_obs.{key}"] = last[key]
    mon = _monitor(model)
    js = {"counters": {"num_timesteps": int(model.num_timesteps),
                       "n_updates": int(model._n_updates),
                       "episode_num": int(model._episode_num),
                       "n_calls": int(getattr(model, "_n_calls", 0)),
                       "exploration_rate": float(getattr(model, "exploration_rate", 0.0)),
                       "progress_remaining": float(model._current_progress_remaining)},
          "optimizers": optim,
          "last_episode_starts": [bool(v) for v in model._last_episode_starts],
          "ep_info_buffer": list(model.ep_info_buffer or []),
          "ep_success_buffer": [bool(v) for v in (model.ep_success_buffer or [])],
          "replay": {"pos": int(rb.pos), "full": bool(rb.full), "rows": int(n)},
          "env": {"steps": int(env._steps), "rng": generator_state(env.np_random)},
          "action_space_rng": generator_state(model.action_space.np_random),
          "monitor": None if mon is None else {
              "rewards": [float(r) for r in mon.rewards], "needs_reset": bool(mon.needs_reset),
              "total_steps": int(mon.total_steps),
              "episode_returns": [float(r) for r in mon.episode_returns],
              "episode_lengths": [int(v) for v in mon.episode_lengths]}}
    return js, tensors, arrays


def restore_learner(model: Any, env: GoalNavEnv, ck) -> None:
    """Load :func:`learner_state` from a read checkpoint into a learner just made by
    :func:`make_learner` with the same settings.

    Parameters
    ----------
    model
        The fresh learner.
    env
        Its goal environment.
    ck
        The read checkpoint (:class:`~.incremental_checkpoint.Checkpoint`).

    Raises
    ------
    CheckpointError
        A shape or field that does not fit, naming the file and field.
    """
    from collections import deque

    import torch

    from snap_behav.agent.incremental_checkpoint import (
        CheckpointError,
        load_module,
        load_optimizer,
        set_generator_state,
    )

    names, variables = model._get_torch_save_params()
    for name in names:
        obj = _attr(model, name)
        if isinstance(obj, torch.optim.Optimizer):
            load_optimizer(obj, f"opt.{name}", ck.get(("optimizers", name), dict), ck)
        else:
            load_module(obj, f"net.{name}", ck)
    with torch.no_grad():
        for name in variables:
            t, var = ck.tensor(f"var.{name}"), _attr(model, name)
            if tuple(t.shape) != tuple(var.shape):
                raise CheckpointError(f"expected shape {tuple(var.shape)}, got "
                                      f"{tuple(t.shape)}", source=ck.tensors_path,
                                      field=f"var.{name}")
            var.copy_(t)
    rb = model.replay_buffer
    n = ck.get("replay.rows", int)
    if not 0 <= n <= rb.buffer_size:
        raise CheckpointError(f"expected 0..{rb.buffer_size} rows (the buffer's size)",
                              source=ck.state_path, field="replay.rows")

    def fill(target: np.ndarray, name: str) -> None:
        a = ck.array(name, shape=(n,) + target.shape[1:])
        target[:n] = a

    for key in rb.observations:
        fill(rb.observations[key], f"rb.obs.{key}")
        fill(rb.next_observations[key], f"rb.next_obs.{key}")
    for key in ("actions", "rewards", "dones", "timeouts", "ep_start", "ep_length"):
        fill(getattr(rb, key), f"rb.{key}")
    rb._current_ep_start[:] = ck.array("rb.current_ep_start", shape=rb._current_ep_start.shape)
    rb.pos = ck.get("replay.pos", int)
    rb.full = ck.get("replay.full", bool)
    if not 0 <= rb.pos < rb.buffer_size or (not rb.full and rb.pos != n):
        raise CheckpointError(f"pos {rb.pos} does not fit {n} rows of {rb.buffer_size}",
                              source=ck.state_path, field="replay.pos")
    space = model.observation_space.spaces
    model._last_obs = {key: ck.array(f"last_obs.{key}", shape=(1,) + space[key].shape)
                       .astype(space[key].dtype) for key in space}
    model._last_episode_starts = np.array(ck.get("last_episode_starts", list), dtype=bool)
    c = ck.get("counters", dict)
    model.num_timesteps = ck.get("counters.num_timesteps", int)
    model._n_updates = ck.get("counters.n_updates", int)
    model._episode_num = ck.get("counters.episode_num", int)
    if hasattr(model, "_n_calls"):
        model._n_calls = ck.get("counters.n_calls", int)
    if hasattr(model, "exploration_rate"):
        model.exploration_rate = float(c.get("exploration_rate", 0.0))
    model._current_progress_remaining = float(ck.get("counters.progress_remaining",
                                                     (int, float)))
    win = model._stats_window_size
    model.ep_info_buffer = deque(ck.get("ep_info_buffer", list), maxlen=win)
    model.ep_success_buffer = deque(ck.get("ep_success_buffer", list), maxlen=win)
    env._xy = ck.array("env.xy", shape=(2,)).astype(float)
    env._goal = ck.array("env.goal", shape=(2,)).astype(float)
    env._steps = ck.get("env.steps", int)
    set_generator_state(env.np_random, ck.get("env.rng", dict), ck.state_path, "env.rng")
    set_generator_state(model.action_space.np_random, ck.get("action_space_rng", dict),
                        ck.state_path, "action_space_rng")
    mon, m = _monitor(model), ck.get("monitor", (dict, type(None)))
    if mon is not None and m is not None:
        try:
            mon.rewards = [float(r) for r in m["rewards"]]
            mon.needs_reset = bool(m["needs_reset"])
            mon.total_steps = int(m["total_steps"])
            mon.episode_returns = [float(r) for r in m["episode_returns"]]
            mon.episode_lengths = [int(v) for v in m["episode_lengths"]]
            mon.episode_times = [0.0] * len(mon.episode_lengths)  # wall times: not kept
        except (KeyError, TypeError, ValueError) as exc:
            raise CheckpointError(f"not a Monitor state ({exc})", source=ck.state_path,
                                  field="monitor") from None
    vec = model.get_env()
    if hasattr(vec, "_reset_seeds"):
        vec._reset_seeds()  # the seed was used by the first sitting's first reset


def learn_resumable(model: Any, env: GoalNavEnv, total_steps: int, curve: CurveCallback,
                    checkpoint: CheckpointConfig | None, kind: str, run: dict[str, Any],
                    stop_at: int | None = None, callbacks: list | None = None,
                    extra_state: Callable[[], tuple[dict[str, Any], dict[str, np.ndarray]]]
                    | None = None,
                    restore_extra: Callable[[Any], None] | None = None) -> None:
    """``model.learn(total_steps)``, in chunks that save a checkpoint after each.

    Without ``checkpoint`` and ``stop_at`` this is one ``learn`` call. Otherwise the run learns
    in chunks ending at multiples of ``checkpoint.every`` (and at ``stop_at`` and
    ``total_steps``), each followed by a save; the exploration schedule is kept on the run's
    total (a callback resets SB3's per-call total), so the chunks give the one-call run exactly.
    With ``checkpoint.resume`` the learner, env, curve and RNGs are first restored from the
    folder. Call inside :func:`seeded` after :func:`make_learner`.

    Parameters
    ----------
    model, env
        The learner and its goal environment.
    total_steps
        The run's environment steps (all sittings).
    curve
        The evaluation callback (:class:`CurveCallback`); its rows travel with the checkpoints.
    checkpoint
        Save / resume settings, or None.
    kind, run
        The checkpoint's kind and the run's fingerprint (a resume must match it).
    stop_at
        End this sitting after that many steps (a checkpoint is written there).
    callbacks
        More SB3 callbacks.
    extra_state, restore_extra
        ``extra_state() -> (json, arrays)`` and ``restore_extra(checkpoint)`` save and load a
        caller's own state (MAP-UGR's map).
    """
    from stable_baselines3.common.callbacks import BaseCallback, CallbackList

    cbs = [curve.sb3(), *(callbacks or [])]
    if checkpoint is None and stop_at is None:
        model.learn(total_timesteps=int(total_steps), callback=CallbackList(cbs))
        return
    from snap_behav.agent.incremental_checkpoint import (
        global_rng_state,
        read_checkpoint,
        set_global_rng_state,
        write_checkpoint,
    )

    freq = int(model.train_freq.frequency)
    every = int(checkpoint.every) if checkpoint is not None else int(total_steps)
    for name, v in (("every", every), ("stop_at", stop_at)):
        if v is not None and v % freq:
            raise InputError(f"checkpoint {name} must be a multiple of train_freq ({freq}): a "
                             f"chunk ends where the learner trains, got {v}", field=name)

    class _Total(BaseCallback):  # the exploration schedule spans the whole run, not a chunk
        def _on_training_start(self) -> None:
            self.model._total_timesteps = int(total_steps)

        def _on_step(self) -> bool:
            return True

    if checkpoint is not None and checkpoint.resume:
        ck = read_checkpoint(checkpoint.folder, kind, run)
        restore_learner(model, env, ck)
        try:
            curve.rows = [{"steps": int(r["steps"]), "success": float(r["success"]),
                           "wall_s": float(r["wall_s"])} for r in ck.get("curve.rows", list)]
        except (KeyError, TypeError, ValueError) as exc:
            from snap_behav.agent.incremental_checkpoint import CheckpointError

            raise CheckpointError(f"expected rows of steps, success, wall_s ({exc})",
                                  source=ck.state_path, field="curve.rows") from None
        curve.eval_s = float(ck.get("curve.eval_s", (int, float)))
        curve.t0 = time.perf_counter() - float(ck.get("curve.elapsed_s", (int, float)))
        if restore_extra is not None:
            restore_extra(ck)
        set_global_rng_state(ck.get("rng", dict), ck.tensors, ck.arrays, ck)
    end = int(total_steps) if stop_at is None else min(int(stop_at), int(total_steps))
    saved = model.num_timesteps
    while model.num_timesteps < end:
        n = min(every - model.num_timesteps % every, end - model.num_timesteps)
        model.learn(total_timesteps=n, callback=CallbackList([_Total(), *cbs]),
                    reset_num_timesteps=model.num_timesteps == 0)
        if checkpoint is not None and model.num_timesteps > saved:
            js, tensors, arrays = learner_state(model, env)
            g_js, g_t, g_a = global_rng_state()
            js["rng"] = g_js
            js["curve"] = {"rows": curve.rows, "eval_s": curve.eval_s,
                           "elapsed_s": time.perf_counter() - curve.t0}
            if extra_state is not None:
                e_js, e_a = extra_state()
                js["extra"] = e_js
                arrays.update(e_a)
            write_checkpoint(checkpoint.folder, f"step-{model.num_timesteps:09d}", kind, run,
                             js, {**tensors, **g_t}, {**arrays, **g_a})
            saved = model.num_timesteps
