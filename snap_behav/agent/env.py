"""Gymnasium environment: goal-conditioned navigation in a layout (paper 3.1, 3.3)."""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from snap_behav.agent.targets import LocalTargets, TargetConfig
from snap_behav.agent.world import EnvConfig, NavWorld, step_reward
from snap_behav.cognition.arr import OptimalARR
from snap_behav.layouts.model import Layout

__all__ = ["SnapNavEnv", "register_envs", "ENV_IDS"]


class SnapNavEnv(gym.Env):
    """Reach a target in a layout by choosing a heading each step (the SNAP controller's task).

    ## Description
    The agent stands at a continuous position in a layout (metres) and walks at a constant speed
    (``EnvConfig.step_length`` = 0.5 m per step of ``dt`` = 0.5 s: 1 m/s) in the heading it
    chooses (paper 3.1). Walls are never crossed: a move is tested against the layout's free area
    shrunk by the agent radius (a 5 cm raster of the geometry) and slides along a wall it would
    cross. Each episode draws a start and a nearby target (:class:`~.targets.LocalTargets`:
    geodesic distance <= tau, mostly in line of sight); ``reset(options={"start": xy,
    "target": xy})`` sets them instead.

    ## Action Space
    ``Box(-1, 1, (2,), float32)``: a direction vector; the heading is its angle
    ``atan2(a[1], a[0])`` (counter-clockwise from east) and its length is ignored.

    ## Observation Space
    By ``EnvConfig.observation`` (:mod:`.world`):

    - ``"portable"`` (default): ``Box(float32, (3 + 84,))``: ``[0:2]`` the unit direction of
      the goal vector read out from the grid cells' rates (Eq. 7 decoded, rate noise from the
      env's seeded generator), ``[2]`` its length / 16 m (clipped at 1), ``[3:87]`` BVC
      activity (7 preferred distances x 12 directions). Nothing tied to absolute position.
    - ``"paper"``: ``Box(float32, (36 + 2 + 84,))``: ``[0:36]`` the grid-cell direction code
      ``(GC(agent) - GC(target)) / 8`` (Eq. 6-7; 4 modules of 9 phases), ``[36:38]`` the
      location ``xy / 25 m - 1``, ``[38:122]`` BVC activity. No goal vector, no distance.

    ## Rewards
    Per step (3.1, 3.3): ``-1 / max_steps``; plus the ARR shaping term of Eq. 8,
    ``phi(s') - phi(s)`` with ``phi(s) = D[s, target] = exp(-0.1 d(s, target))`` (the optimal
    ARR of the layout, ``d`` the geodesic distance in metres); ``-0.01`` when the nearest wall
    seen by the BVC rays is closer than 0.5 m; ``+1`` on reaching the target.

    ## Starting State
    A random point of the free area (or ``options["start"]``).

    ## Episode End
    Terminated when the agent is within ``target_radius`` (0.75 m) of the target; truncated after
    ``max_steps`` (epsilon = 3000) steps.

    ## Registered ids
    ``SnapBehav/Nav-v0`` (deepmind) and ``SnapBehav/Nav-<layout>-v0`` for each shipped layout
    (``deepmind``, ``fourroom``, ``antmaze``, ``fep`` where present), e.g.
    ``gymnasium.make("SnapBehav/Nav-fourroom-v0")``.

    Parameters
    ----------
    layout
        A shipped layout name, a layout file / folder, or a :class:`Layout`.
    config
        :class:`~.world.EnvConfig`.
    targets
        :class:`~.targets.TargetConfig` of the target draw.
    world
        A prebuilt :class:`~.world.NavWorld` (shared between envs to save memory).
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 2}

    def __init__(self, layout: str | Layout = "deepmind", config: EnvConfig | None = None,
                 targets: TargetConfig | None = None, world: NavWorld | None = None,
                 render_mode: str | None = None) -> None:
        if world is None:
            if not isinstance(layout, Layout):
                from snap_behav.catalog import load_layout

                layout = load_layout(layout)
            world = NavWorld(layout, config)
        self.world = world
        self.config = world.config
        self.arr = OptimalARR(world.grid, lam=self.config.arr_lambda, cache=512)
        self.targets = LocalTargets(world, targets, arr=self.arr)
        lo, hi = world.observation_bounds()
        self.observation_space = spaces.Box(lo, hi, dtype=np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, (2,), dtype=np.float32)
        self.render_mode = render_mode
        self._xy = np.zeros(2)
        self._target = np.zeros(2)
        self._target_state = 0
        self._steps = 0
        self._phi = 0.0

    # --- helpers -----------------------------------------------------------------------------
    def _potential(self, xy: np.ndarray) -> float:
        s = int(self.world.grid.state_of_xy(xy[None])[0])
        if s < 0:
            return 0.0
        return float(self.arr.value([self._target_state], [s])[0, 0])

    def _obs(self) -> np.ndarray:
        return self.world.observe(self._xy[None], self._target[None], self.np_random)[0]

    @property
    def position(self) -> np.ndarray:
        """The agent's position ``(2,)`` (m), a copy."""
        return self._xy.copy()

    @property
    def target(self) -> np.ndarray:
        """The episode's target ``(2,)`` (m), a copy."""
        return self._target.copy()

    # --- gymnasium API -----------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        """Start an episode (gymnasium API): a start and a local target from the target draw.

        Parameters
        ----------
        seed
            Reseeds the env's generator (pairs and grid-cell rate noise).
        options
            ``"start"`` and / or ``"target"`` (m) instead of the drawn ones.

        Returns
        -------
        tuple
            ``(observation, {"target": target})``.

        Examples
        --------
        >>> from snap_behav.agent.env import SnapNavEnv
        >>> env = SnapNavEnv("fourroom")
        >>> obs, info = env.reset(seed=0)
        >>> obs.shape == env.observation_space.shape
        True
        """
        super().reset(seed=seed)
        options = options or {}
        start, target, _ = self.targets.sample(self.np_random)
        self._xy = np.asarray(options.get("start", start), dtype=float)
        self._target = np.asarray(options.get("target", target), dtype=float)
        self._target_state = int(self.world.grid.state_of_xy(self._target[None])[0])
        self._steps = 0
        self._phi = self._potential(self._xy)
        return self._obs(), {"target": self._target.copy()}

    def step(self, action):
        """One step of ``step_length`` along the action's direction (gymnasium API).

        Parameters
        ----------
        action
            A direction vector ``(2,)``; its length is ignored.

        Returns
        -------
        tuple
            ``(observation, reward, terminated, truncated, info)``: the reward of
            :func:`~.world.step_reward` (Eq. 8 shaping with the optimal ARR), terminated within
            ``target_radius`` of the target, truncated after ``max_steps``; ``info`` holds
            ``blocked``, ``near_obstacle`` and ``is_success``.

        Examples
        --------
        >>> import numpy as np
        >>> from snap_behav.agent.env import SnapNavEnv
        >>> env = SnapNavEnv("fourroom")
        >>> _ = env.reset(seed=0)
        >>> obs, reward, done, truncated, info = env.step(np.array([1.0, 0.0]))
        >>> sorted(info)
        ['blocked', 'is_success', 'near_obstacle']
        """
        a = np.asarray(action, dtype=float).reshape(2)
        heading = math.atan2(a[1], a[0])
        new_xy, blocked = self.world.move(self._xy[None], np.array([heading]))
        self._xy = new_xy[0]
        self._steps += 1
        c = self.config
        phi = self._potential(self._xy)
        near = bool(self.world.near_obstacle(self._xy[None])[0])
        reached = bool(np.hypot(*(self._xy - self._target)) <= c.target_radius)
        reward = step_reward(self._phi, phi, near, reached, c)
        self._phi = phi
        truncated = (not reached) and self._steps >= c.max_steps
        info = {"blocked": bool(blocked[0]), "near_obstacle": near, "is_success": reached}
        return self._obs(), float(reward), reached, truncated, info

    def render(self):
        """An RGB image ``(h, w, 3)`` of the plan, the agent and the target (``render_mode =
        "rgb_array"``), else None.
        """
        if self.render_mode != "rgb_array":
            return None
        import matplotlib.pyplot as plt

        from snap_behav.plots.base import draw_layout

        fig, ax = plt.subplots(figsize=(4, 4))
        draw_layout(self.world.layout, ax, labels=False)
        ax.plot(*self._xy, "o", color="#1f77b4")
        ax.plot(*self._target, "*", color="#9467bd", ms=12)
        fig.canvas.draw()
        img = np.asarray(fig.canvas.buffer_rgba())[..., :3].copy()
        plt.close(fig)
        return img


ENV_IDS: list[str] = []


def register_envs() -> list[str]:
    """Register ``SnapBehav/Nav-v0`` and ``SnapBehav/Nav-<layout>-v0`` (idempotent).

    Returns
    -------
    list of str
        The registered ids (also in :data:`ENV_IDS`).

    Examples
    --------
    >>> from snap_behav.agent.env import register_envs
    >>> "SnapBehav/Nav-fourroom-v0" in register_envs()
    True
    """
    from snap_behav.catalog import shipped_names

    names = shipped_names()
    ids = {"SnapBehav/Nav-v0": "deepmind"}
    ids.update({f"SnapBehav/Nav-{n}-v0": n for n in names})
    for env_id, name in ids.items():
        if env_id not in gym.registry:
            gym.register(id=env_id, entry_point="snap_behav.agent.env:SnapNavEnv",
                         kwargs={"layout": name}, max_episode_steps=None)
        if env_id not in ENV_IDS:
            ENV_IDS.append(env_id)
    return list(ENV_IDS)


register_envs()
