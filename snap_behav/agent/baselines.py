"""Stand-ins for the PPO controller, for the evaluation's comparison (they are *not* SNAP).

Each one plugs into the rollouts where the trained controller does (:func:`~.navigator.run_agents`
calls ``heading(obs, rngs, deterministic)``) and so runs under the same planner, motion model and
observation as the agent:

- :class:`StraightController`: heads straight at the planner's target every step, along the
  goal vector read out from the grid cells (the portable observation's first two entries, with
  its rate noise). A controller that has learnt nothing beyond "go towards the target".
- :class:`RandomController`: a uniform random heading every step, from the agent's generator.
"""

from __future__ import annotations

import math

import numpy as np

from snap_behav.agent.world import EnvConfig

__all__ = ["StraightController", "RandomController", "STAND_INS"]


class _StandIn:
    """What the rollouts need of a controller: its observation kind and ``heading``."""

    observation = "portable"
    meta: dict = {}

    def env_config(self, base: EnvConfig | None = None) -> EnvConfig:
        """``base`` (default: a fresh ``EnvConfig``) with this stand-in's observation kind."""
        from dataclasses import replace

        return replace(base or EnvConfig(), observation=self.observation)


class StraightController(_StandIn):
    """Heading = the decoded direction to the target (portable observation, entries 0-1)."""

    name = "straight"

    def heading(self, obs: np.ndarray, rngs, deterministic: bool = False) -> np.ndarray:
        """Headings ``(n,)`` (rad) straight along each agent's decoded goal vector.

        Parameters
        ----------
        obs
            ``(n, obs_dim)`` portable observations (entries 0-1: the unit goal direction).
        rngs
            Unused (the heading draws no noise; the argument is the controllers' interface).
        deterministic
            Unused (always deterministic).

        Returns
        -------
        numpy.ndarray
            ``atan2(obs[:, 1], obs[:, 0])``.

        Examples
        --------
        >>> import numpy as np
        >>> from snap_behav.agent.baselines import StraightController
        >>> StraightController().heading(np.array([[0.0, 1.0, 0.5]]), None).round(4)
        array([1.5708])
        """
        obs = np.asarray(obs, float)
        return np.arctan2(obs[:, 1], obs[:, 0])


class RandomController(_StandIn):
    """Heading uniform in [-pi, pi), drawn from each agent's own generator."""

    name = "random"

    def heading(self, obs: np.ndarray, rngs, deterministic: bool = False) -> np.ndarray:
        """Headings ``(n,)`` uniform in ``[-pi, pi)``, agent ``i``'s from ``rngs[i]``.

        Parameters
        ----------
        obs
            ``(n, obs_dim)`` observations (only their number is used: one per generator).
        rngs
            One ``numpy.random.Generator`` per agent.
        deterministic
            Unused (the stand-in is random by definition).

        Returns
        -------
        numpy.ndarray
            ``(n,)`` headings (rad).
        """
        return np.array([g.uniform(-math.pi, math.pi) for g in rngs])


#: The stand-ins by name.
STAND_INS = {"straight": StraightController, "random": RandomController}
