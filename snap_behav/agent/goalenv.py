"""Goal-conditioned dict environment for the section-4 baselines (HER, MAP-UGR; paper 4.1).

The same agent as :class:`~.env.SnapNavEnv` (one :class:`~.world.NavWorld`: constant 0.5 m steps
at any heading, wall sliding, the paper's observation), wrapped the way goal-relabelling learners
need it (Andrychowicz et al. 2017; Huang, Liu & Su 2019): a ``Dict`` observation of
``observation`` / ``achieved_goal`` / ``desired_goal`` and a vectorised ``compute_reward``.

What changes against :class:`~.env.SnapNavEnv`, and why:

- The goal moves out of the observation. The paper's observation (``EnvConfig(observation=
  "paper")``, 3.3) is ``[GC(agent) - GC(target) (Eq. 7), location, BVC]``; its first part depends
  on the target, so a relabelled goal would leave a stale code in stored observations. The
  ``observation`` key keeps the goal-free parts (location ``xy / 25 m - 1`` and the 84 BVC
  rates); the goal is the UVFA's second input, the target location with the plan's bounding
  box mapped to [-1, 1] (the 25 m location scale of the observation leaves Four Room's goals
  within 0.44 input units, too little for the UVFA to tell a metre apart early in training).
- The reward is HER's sparse one, ``-1`` per step while the agent is farther than
  ``EnvConfig.target_radius`` (0.75 m, the reach test of :class:`~.env.SnapNavEnv`) from the goal
  and ``0`` once within it. SNAP's Eq. 8 shaping needs the ARR of the plan (for these baselines
  that would be the *true* map's geodesic distance, knowledge neither baseline had in the paper)
  and the previous state, which a relabelled goal cannot recompute from ``(achieved_goal,
  desired_goal, info)``. With this reward ``V(s, g) = -(1 - gamma^(d-1)) / (1 - gamma)`` for a
  goal ``d`` steps away, the distance estimate MAP-UGR plans on (:func:`steps_from_value`).
- Episodes start at the plan's bottom-left free cell and go to a uniformly drawn free point
  (4.2: "random goal locations from a fixed start location situated at the bottom left corner"),
  and end after 400 steps: the paper's 200 one-cell steps for HER and MAP-UGR scaled to our
  0.5 m step (:data:`HER_MAX_STEPS`).
"""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from snap_behav.agent.world import EnvConfig, NavWorld
from snap_behav.layouts.model import Layout

__all__ = ["GoalNavEnv", "HER_MAX_STEPS", "bottom_left_start", "steps_from_value",
           "heading_of_action", "goal_observation"]

#: Episode limit of HER and MAP-UGR: the paper's 200 one-cell (1 m) steps at our 0.5 m step.
HER_MAX_STEPS = 400


def bottom_left_start(world: NavWorld) -> np.ndarray:
    """The centre of the plan's bottom-left usable cell (lowest row, then leftmost; 3.3, 4.2).

    Parameters
    ----------
    world
        The plan's world (its grid and body area).

    Returns
    -------
    numpy.ndarray
        ``(2,)`` the start (m).

    Examples
    --------
    >>> from snap_behav.agent.goalenv import bottom_left_start
    >>> from snap_behav.agent.world import NavWorld
    >>> from snap_behav.catalog import load_layout
    >>> bottom_left_start(NavWorld(load_layout("fourroom"))).tolist()
    [1.5, 1.5]
    """
    centres = world.grid.xy_of_state(np.arange(world.grid.n_free))
    usable = np.flatnonzero(world.inside(centres))
    return centres[usable[np.lexsort((centres[usable, 0], centres[usable, 1]))[0]]].copy()


def goal_observation(world: NavWorld, xy: np.ndarray) -> np.ndarray:
    """``(n, 2 + n_bvc)`` goal-free part of the paper's observation at ``xy``: location, BVCs.

    The world's own ``"paper"`` observation with its Eq. 7 goal code (the first
    ``gc.n_cells`` numbers) left out.

    Parameters
    ----------
    world
        A world with ``EnvConfig(observation="paper")``.
    xy
        ``(n, 2)`` (or ``(2,)``) positions (m).

    Returns
    -------
    numpy.ndarray
        ``(n, 2 + n_bvc)`` observations.

    Raises
    ------
    ValueError
        The world does not have the paper's observation.
    """
    xy = np.atleast_2d(np.asarray(xy, float))
    if world.config.observation != "paper":
        raise ValueError("goal_observation needs a NavWorld with EnvConfig(observation='paper')")
    return world.observe(xy, xy)[:, world.gc.n_cells:]


def heading_of_action(action: Any, n_headings: int | None) -> np.ndarray:
    """Headings (rad) of a batch of actions.

    Parameters
    ----------
    action
        Indices into ``n_headings`` evenly spaced directions from east (discrete), or
        direction vectors ``(n, 2)`` (continuous, ``atan2(a[1], a[0])``).
    n_headings
        Number of discrete headings, or None for direction vectors.

    Returns
    -------
    numpy.ndarray
        ``(n,)`` headings (rad), one per action.

    Examples
    --------
    >>> from snap_behav.agent.goalenv import heading_of_action
    >>> heading_of_action([0, 4], 16).round(4).tolist()
    [0.0, 1.5708]
    >>> heading_of_action([[0.0, -1.0]], None).round(4).tolist()
    [-1.5708]
    """
    if n_headings is None:
        a = np.asarray(action, dtype=float).reshape(-1, 2)
        return np.arctan2(a[:, 1], a[:, 0])
    idx = np.asarray(action).reshape(-1).astype(np.int64)
    return idx * (2 * math.pi / n_headings)


def steps_from_value(value: np.ndarray, gamma: float) -> np.ndarray:
    """Steps to the goal implied by a value under the sparse reward (-1 per step, 0 at the goal).

    ``V = -(1 - gamma^(d-1)) / (1 - gamma)``, so ``d = 1 + log(1 + (1 - gamma) V) / log(gamma)``.
    Values at or below the floor ``-1 / (1 - gamma)`` map to ``inf``.

    Parameters
    ----------
    value
        Values ``V`` (any shape).
    gamma
        The discount of the learner that estimated them.

    Returns
    -------
    numpy.ndarray
        Steps ``d`` (same shape; >= 0, ``inf`` at the floor).

    Examples
    --------
    >>> from snap_behav.agent.goalenv import steps_from_value
    >>> steps_from_value([0.0, -1.0, -100.0], 0.99).round(2).tolist()
    [1.0, 2.0, inf]
    """
    v = np.asarray(value, dtype=float)
    x = 1.0 + (1.0 - gamma) * np.minimum(v, 0.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        d = 1.0 + np.log(np.where(x > 0, x, np.nan)) / math.log(gamma)
    return np.where(np.isfinite(d), np.maximum(d, 0.0), np.inf)


class GoalNavEnv(gym.Env):
    """Reach a goal point from the bottom-left start of a plan (HER / MAP-UGR task, paper 4.1-4.2).

    ## Action Space
    ``Discrete(n_headings)`` (default 16: headings every 22.5 degrees from east) for DQN, or
    ``Box(-1, 1, (2,))`` (``n_headings=None``: a direction vector, as :class:`~.env.SnapNavEnv`)
    for SAC. Either way the agent walks ``step_length`` (0.5 m) along the heading.

    ## Observation Space
    ``Dict``: ``observation`` ``Box((2 + 84,))`` (location ``xy / 25 - 1``, BVC rates; the
    paper observation without its goal code), ``achieved_goal`` and ``desired_goal``
    ``Box(-1, 1, (2,))`` (agent and goal location, the plan's bounding box mapped to [-1, 1]
    along its longer side).

    ## Rewards
    ``compute_reward``: ``-1`` while the achieved goal is farther than ``target_radius`` (0.75 m)
    from the desired goal, else ``0`` (sparse, Andrychowicz et al. 2017).

    ## Starting State
    The bottom-left usable cell's centre (or ``options["start"]``); the goal is a random point of
    a uniformly drawn usable cell (or ``options["goal"]``).

    ## Episode End
    Terminated on reaching the goal; truncated after ``max_steps`` (default 400, see
    :data:`HER_MAX_STEPS`).

    Parameters
    ----------
    layout
        A shipped layout name or a :class:`Layout`.
    n_headings
        Number of discrete headings, or None for a continuous direction action.
    max_steps
        Episode limit (steps).
    world
        A prebuilt :class:`~.world.NavWorld` with ``EnvConfig(observation="paper")`` (shared
        between the training env and the evaluator to save memory).
    """

    metadata = {"render_modes": []}

    def __init__(self, layout: str | Layout = "fourroom", n_headings: int | None = 16,
                 max_steps: int = HER_MAX_STEPS, world: NavWorld | None = None) -> None:
        if world is None:
            if not isinstance(layout, Layout):
                from snap_behav.catalog import load_layout

                layout = load_layout(layout)
            world = NavWorld(layout, EnvConfig(observation="paper", max_steps=max_steps))
        if world.config.observation != "paper":
            raise ValueError("GoalNavEnv needs a NavWorld with EnvConfig(observation='paper')")
        if n_headings is not None and n_headings < 4:
            raise ValueError(f"GoalNavEnv: n_headings must be >= 4 or None, got {n_headings}")
        self.world = world
        self.n_headings = n_headings
        self.max_steps = int(max_steps)
        self.radius = world.config.target_radius
        lo, hi = world.observation_bounds()
        k = world.gc.n_cells
        # goal space: the plan's bounding box mapped to [-1, 1] (its longer side), so that a
        # metre is the same share of the input range whatever the plan's size
        x0, y0, x1, y1 = world.layout.free_area.bounds
        self._centre = np.array([(x0 + x1) / 2, (y0 + y1) / 2])
        self._half = max(x1 - x0, y1 - y0) / 2
        goal = spaces.Box(-1.0, 1.0, (2,), dtype=np.float32)
        self.observation_space = spaces.Dict({
            "observation": spaces.Box(lo[k:], hi[k:], dtype=np.float32),
            "achieved_goal": goal,
            "desired_goal": goal,
        })
        self.action_space = (spaces.Box(-1.0, 1.0, (2,), dtype=np.float32) if n_headings is None
                             else spaces.Discrete(n_headings))
        self.start = bottom_left_start(world)
        centres = world.grid.xy_of_state(np.arange(world.grid.n_free))
        self.usable = np.flatnonzero(world.inside(centres))
        self._xy = self.start.copy()
        self._goal = self.start.copy()
        self._steps = 0

    # --- helpers -----------------------------------------------------------------------------
    def encode_goal(self, xy: np.ndarray) -> np.ndarray:
        """Goal-space coordinates (float32) of points in metres: ``(xy - centre) / half``."""
        g = (np.asarray(xy, dtype=float) - self._centre) / self._half
        return np.clip(g, -1.0, 1.0).astype(np.float32)

    def decode_goal(self, g: np.ndarray) -> np.ndarray:
        """Metres of goal-space coordinates."""
        return np.asarray(g, dtype=float) * self._half + self._centre

    def sample_goal(self, rng: np.random.Generator) -> np.ndarray:
        """A random point of a uniformly drawn usable cell (m)."""
        s = self.usable[rng.integers(len(self.usable))]
        return self.world.random_free_points(rng, np.array([s]))[0]

    def _obs(self) -> dict[str, np.ndarray]:
        return {"observation": goal_observation(self.world, self._xy)[0],
                "achieved_goal": self.encode_goal(self._xy),
                "desired_goal": self.encode_goal(self._goal)}

    @property
    def position(self) -> np.ndarray:
        """The agent's position ``(2,)`` (m), a copy."""
        return self._xy.copy()

    @property
    def goal(self) -> np.ndarray:
        """The episode's goal ``(2,)`` (m), a copy."""
        return self._goal.copy()

    # --- goal-env API ------------------------------------------------------------------------
    def compute_reward(self, achieved_goal, desired_goal, info) -> np.ndarray | float:
        """``-1`` where the two goals are farther apart than ``target_radius`` (m), else ``0``;
        vectorised over leading dimensions (HER relabelling)."""
        diff = (np.asarray(achieved_goal, float) - np.asarray(desired_goal, float)) * self._half
        d = np.linalg.norm(diff, axis=-1)
        r = -(d > self.radius).astype(np.float32)
        return r if r.ndim else float(r)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        """Start an episode (gymnasium API).

        Parameters
        ----------
        seed
            Reseeds the env's generator (goal draws).
        options
            ``"start"`` and / or ``"goal"`` (m) instead of the bottom-left start and a random goal.

        Returns
        -------
        tuple
            ``(observation dict, {})``.
        """
        super().reset(seed=seed)
        options = options or {}
        self._xy = np.asarray(options.get("start", self.start), dtype=float).copy()
        goal = options.get("goal")
        self._goal = (self.sample_goal(self.np_random) if goal is None
                      else np.asarray(goal, dtype=float).copy())
        self._steps = 0
        return self._obs(), {}

    def step(self, action):
        """One step of ``step_length`` along the action's heading (gymnasium API).

        Parameters
        ----------
        action
            A heading index (discrete) or a direction vector (continuous).

        Returns
        -------
        tuple
            ``(observation, reward, terminated, truncated, info)``: the sparse reward of
            :meth:`compute_reward`, terminated on reaching the goal, truncated after
            ``max_steps``; ``info`` holds ``blocked`` and ``is_success``.
        """
        heading = heading_of_action(action, self.n_headings)
        new_xy, blocked = self.world.move(self._xy[None], heading[:1])
        self._xy = new_xy[0]
        self._steps += 1
        obs = self._obs()
        info = {"blocked": bool(blocked[0])}
        reward = self.compute_reward(obs["achieved_goal"], obs["desired_goal"], info)
        reached = reward == 0.0
        info["is_success"] = bool(reached)
        truncated = (not reached) and self._steps >= self.max_steps
        return obs, float(reward), bool(reached), bool(truncated), info
