"""The low-level goal-conditioned controller at run time (paper 3.3): load the exported actor and
act with it.

:class:`Controller` runs the actor in numpy for any number of agents in one batched forward and
samples each agent's action from its own ``numpy.random.Generator`` through the policy's Gaussian
(never torch's global RNG). Its weights live in a ``safetensors`` file with a JSON header
(:meth:`Controller.save`, :meth:`Controller.load`: never pickled); :func:`load_controller` applies
a portable controller in the frame its header names (:data:`FRAMES`), :func:`default_controller`
is the shipped one. Training (behaviour cloning, DAgger, PPO) is in :mod:`.training`.
"""

from __future__ import annotations

import json
import logging
import math
from pathlib import Path
from typing import Any

import numpy as np

from snap_behav.agent.world import EnvConfig, symmetry
from snap_behav.errors import InputError

__all__ = ["Controller", "FRAMES", "DEFAULT_FRAME", "goal_quadrant", "load_controller",
           "DEFAULT_CONTROLLER", "PAPER_CONTROLLER", "default_controller"]

log = logging.getLogger(__name__)

#: The shipped (portable) controller: trained on the generated train suite.
DEFAULT_CONTROLLER = Path(__file__).parent / "models" / "default_controller.safetensors"
#: A controller with the paper's observation (Eq. 7 code + location), trained on the same suite:
#: the evaluation's comparison (``snap-behav evaluate --paper-controller``).
PAPER_CONTROLLER = Path(__file__).parent / "models" / "paper_controller.safetensors"

#: Frames the actor can be applied in (:attr:`Controller.frame`): ``"allocentric"`` feeds it the
#: observation as it is; ``"goal-quadrant"`` first turns the observation by the quarter turns that
#: bring the goal vector into the quadrant around east, and turns the action back;
#: ``"quarter-turn-mean"`` averages the actor's mean action over the four quarter turns of the
#: observation (each turned back), the noise added in the goal-quadrant frame.
FRAMES = ("allocentric", "goal-quadrant", "quarter-turn-mean")
#: The frame of the shipped controller and of any portable controller file that names none
#: (:func:`load_controller`): decided on the dev suite (docs/architecture.md, "Session 8: the
#: controller's frame").
DEFAULT_FRAME = "quarter-turn-mean"


def goal_quadrant(u: np.ndarray) -> np.ndarray:
    """Quarter turns ``q`` (0-3) such that ``u`` turned by ``-q`` x 90 degrees lies in the
    quadrant around east, ``{(x, y): -x < y <= x}`` (the zero vector: 0).

    Decided from exact sign swaps of the components (no trigonometry), so ``u`` turned by a
    quarter turn gets ``q + 1`` (mod 4) bit for bit: the frame is exactly equivariant.

    Parameters
    ----------
    u
        ``(n, 2)`` vectors (the portable observation's goal direction).

    Examples
    --------
    >>> import numpy as np
    >>> from snap_behav.agent.policy import goal_quadrant
    >>> goal_quadrant(np.array([[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [0.0, -1.0]])).tolist()
    [0, 1, 2, 3]
    """
    x, y = np.asarray(u, float)[:, 0], np.asarray(u, float)[:, 1]
    q = np.zeros(len(x), dtype=int)
    # u turned back by k quarter turns: k=1 -> (y, -x), k=2 -> (-x, -y), k=3 -> (-y, x)
    for k, (a, b) in ((1, (y, -x)), (2, (-x, -y)), (3, (-y, x))):
        q[(-a < b) & (b <= a)] = k
    return q


def _turned_observations(obs: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Portable observations turned by ``q`` (per row) x 90 degrees
    (:func:`~snap_behav.agent.world.symmetry`)."""
    q = np.asarray(q) % 4
    out = np.array(obs, copy=True)
    for k in range(1, 4):
        if (q == k).any():
            out[q == k] = symmetry(obs[q == k], None, k, False)[0]
    return out


def _turned_actions(a: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Actions ``(n, 2)`` turned counter-clockwise by ``q`` x 90 degrees (exact swaps)."""
    x, y = a[:, 0], a[:, 1]
    out = np.array(a, copy=True)
    q = np.asarray(q) % 4
    for k, (c, s) in ((1, (0, 1)), (2, (-1, 0)), (3, (0, -1))):
        m = q == k
        out[m, 0] = c * x[m] - s * y[m]
        out[m, 1] = s * x[m] + c * y[m]
    return out


def _turned_all(a: np.ndarray, k: int) -> np.ndarray:
    """:func:`_turned_actions` of every row by the same ``k`` quarter turns (``k`` % 4 != 0):
    the same operations on all rows at once, without the masks."""
    c, s = ((1, 0), (0, 1), (-1, 0), (0, -1))[k % 4]
    x, y = a[:, 0], a[:, 1]
    return np.stack([c * x - s * y, s * x + c * y], axis=1)


def _quarter_views(canon: np.ndarray, n_directions: int = 12) -> np.ndarray:
    """``canon`` and its three quarter turns stacked, ``(4 n, d)``: what
    ``np.concatenate([canon] + [symmetry(canon, None, k, False)[0] for k in (1, 2, 3)])``
    gives, bit for bit (the BVC bands' directions rolled by one column gather, the goal
    direction turned with :func:`~snap_behav.agent.world.symmetry`'s own operations, the
    length copied)."""
    n, d = canon.shape
    if (d - 3) % n_directions or n_directions % 4:
        return np.concatenate([canon] + [symmetry(canon, None, k, False)[0]
                                         for k in range(1, 4)])
    out = np.empty((4 * n, d))
    out[:n] = canon
    bands = np.arange(d - 3).reshape(-1, n_directions)
    ux, uy = canon[:, 0], canon[:, 1]
    for k in range(1, 4):
        v = out[k * n:(k + 1) * n]
        perm = np.roll(bands, k * n_directions // 4, axis=1).ravel() + 3
        np.take(canon, perm, axis=1, out=v[:, 3:])
        ang = k * math.pi / 2
        c, s_ = round(math.cos(ang)), round(math.sin(ang))
        v[:, 0] = c * ux - s_ * uy
        v[:, 1] = s_ * ux + c * uy
        v[:, 2] = canon[:, 2]
    return out


class Controller:
    """The trained actor as numpy arrays: batched mean heading and per-agent sampling.

    Parameters
    ----------
    layers
        ``[(W, b), ...]`` of the actor MLP (tanh between layers), the last one the action head.
    log_std
        ``(2,)`` log standard deviation of the Gaussian.
    meta
        JSON-able facts (obs_dim, env config, training command).
    """

    def __init__(self, layers: list[tuple[np.ndarray, np.ndarray]], log_std: np.ndarray,
                 meta: dict[str, Any] | None = None) -> None:
        self.layers = [(np.asarray(w, np.float64), np.asarray(b, np.float64)) for w, b in layers]
        self.log_std = np.asarray(log_std, np.float64)
        self.std = np.exp(self.log_std)
        self.meta = dict(meta or {})

    @property
    def obs_dim(self) -> int:
        """The observation size the actor takes (its first layer's input width)."""
        return int(self.layers[0][0].shape[1])

    @property
    def observation(self) -> str:
        """The observation kind the actor was trained on (``"portable"`` or ``"paper"``;
        files written before the portable observation existed are ``"paper"``)."""
        kind = (self.meta.get("env_config") or {}).get("observation")
        return str(kind) if kind else "paper"

    def env_config(self, base: EnvConfig | None = None) -> EnvConfig:
        """``base`` (default :class:`EnvConfig`) with this controller's observation kind."""
        from dataclasses import replace

        return replace(base or EnvConfig(), observation=self.observation)

    @property
    def frame(self) -> str:
        """The frame the actor is applied in (:data:`FRAMES`; recorded in the file's header,
        ``"allocentric"`` where it says nothing)."""
        return str(self.meta.get("frame") or "allocentric")

    def with_frame(self, frame: str) -> Controller:
        """The same weights applied in ``frame`` (:data:`FRAMES`).

        ``"goal-quadrant"`` makes the policy exactly equivariant to quarter turns of the plan:
        the observation is turned (:func:`~snap_behav.agent.world.symmetry`) by the quarter
        turns that bring its goal vector into the quadrant around east
        (:func:`goal_quadrant`), the actor's action (noise included) is computed there and
        turned back. The plan turned by 90 degrees then gives the same actions turned by 90
        degrees bit for bit, however well the actor learnt the augmented turns.
        ``"quarter-turn-mean"`` is equivariant the same way and averages the actor over the
        four turned views of the observation (four forward passes per step). Both need the
        portable observation (the paper's has an absolute location, which does not turn).
        """
        if frame not in FRAMES:
            raise InputError(f"unknown controller frame {frame!r}; expected one of {FRAMES}",
                             field="frame")
        if frame != "allocentric" and self.observation != "portable":
            raise InputError(f"frame {frame!r} needs the portable observation; this controller "
                             f"has the {self.observation!r} one", field="frame")
        return Controller([(w, b) for w, b in self.layers], self.log_std,
                          {**self.meta, "frame": frame})

    # --- forward -----------------------------------------------------------------------------
    def mean(self, obs: np.ndarray) -> np.ndarray:
        """Mean action ``(n, 2)`` for observations ``(n, obs_dim)``: one batched forward."""
        h = np.asarray(obs, np.float64)
        for w, b in self.layers[:-1]:
            z = h @ w.T
            z += b  # tanh(h @ w.T + b), in place (the same numbers, no temporaries)
            h = np.tanh(z, out=z)
        w, b = self.layers[-1]
        return h @ w.T + b

    def act(self, obs: np.ndarray, noise: np.ndarray | None) -> np.ndarray:
        """Actions ``(n, 2)``: mean + std * ``noise`` (None: the mean), clipped to the action
        box like SB3 does, in :attr:`frame` (the noise is added in that frame too)."""
        if self.frame == "allocentric":
            mu = self.mean(obs)
            return np.clip(mu if noise is None else mu + self.std * noise, -1.0, 1.0)
        obs = np.asarray(obs, np.float64)
        q = goal_quadrant(obs[:, :2])
        canon = _turned_observations(obs, -q)
        if self.frame == "goal-quadrant":
            mu = self.mean(canon)
        else:  # quarter-turn-mean: the orbit's actions (one forward), each turned back,
            n = len(obs)  # summed from the canonical view on (the same order for every turn)
            m = self.mean(_quarter_views(canon))
            mu = m[:n]
            for k in range(1, 4):
                mu = mu + _turned_all(m[k * n:(k + 1) * n], 4 - k)
            mu = mu / 4.0
        a = np.clip(mu if noise is None else mu + self.std * noise, -1.0, 1.0)
        return _turned_actions(a, q)

    def sample(self, obs: np.ndarray, rngs: list[np.random.Generator] | None,
               deterministic: bool = False) -> np.ndarray:
        """Actions ``(n, 2)`` (:meth:`act`), the noise of agent ``i`` from ``rngs[i]``."""
        if deterministic or rngs is None:
            return self.act(obs, None)
        return self.act(obs, np.stack([g.standard_normal(2) for g in rngs]))

    def heading(self, obs: np.ndarray, rngs: list[np.random.Generator] | None,
                deterministic: bool = False) -> np.ndarray:
        """Headings ``(n,)`` (rad) of :meth:`sample`'s actions, ``atan2(a[1], a[0])``.

        Parameters
        ----------
        obs
            ``(n, obs_dim)`` observations.
        rngs
            One generator per agent (its action noise), or None for the mean action.
        deterministic
            The mean action (no noise).

        Returns
        -------
        numpy.ndarray
            ``(n,)`` headings.

        Examples
        --------
        >>> import numpy as np
        >>> from snap_behav.agent.policy import default_controller
        >>> ctrl = default_controller()
        >>> obs = np.zeros((3, ctrl.obs_dim))
        >>> ctrl.heading(obs, [np.random.default_rng(i) for i in range(3)]).shape
        (3,)
        """
        a = self.sample(obs, rngs, deterministic)
        return np.arctan2(a[:, 1], a[:, 0])

    # --- io ----------------------------------------------------------------------------------
    def tensors(self) -> dict[str, np.ndarray]:
        """The weights as float32 arrays by safetensors name (``layer<i>.weight``,
        ``layer<i>.bias``, ``log_std``), as :meth:`save` writes them.
        """
        out = {}
        for i, (w, b) in enumerate(self.layers):
            out[f"layer{i}.weight"] = w.astype(np.float32)
            out[f"layer{i}.bias"] = b.astype(np.float32)
        out["log_std"] = self.log_std.astype(np.float32)
        return out

    def save(self, path: str | Path) -> Path:
        """Write the weights as safetensors (no pickle) with ``meta`` in the JSON header."""
        from safetensors.numpy import save_file

        from snap_behav.io.safe import atomic_path

        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        with atomic_path(path) as tmp:
            save_file(self.tensors(), str(tmp), metadata={"snap_behav": json.dumps(
                self.meta, sort_keys=True, default=str)})
        return path

    @classmethod
    def load(cls, path: str | Path) -> Controller:
        """Read a controller saved by :meth:`save` (safetensors: never unpickles)."""
        from safetensors import safe_open

        path = Path(path)
        if not path.exists():
            raise InputError("controller file not found", source=path)
        try:
            with safe_open(str(path), framework="numpy") as f:
                meta = json.loads((f.metadata() or {}).get("snap_behav", "{}"))
                t = {k: f.get_tensor(k) for k in f.keys()}  # noqa: SIM118
        except Exception as exc:  # safetensors raises its own error types
            raise InputError(f"not a safetensors controller file: {exc}", source=path) from None
        n = sum(1 for k in t if k.endswith(".weight"))
        if n == 0 or "log_std" not in t:
            raise InputError("expected tensors layer<i>.weight/bias and log_std", source=path,
                             field="tensors")
        layers = [(t[f"layer{i}.weight"], t[f"layer{i}.bias"]) for i in range(n)]
        return cls(layers, t["log_std"], meta)

    @classmethod
    def from_policy(cls, policy, meta: dict[str, Any] | None = None) -> Controller:
        """Copy the actor of an SB3 ``ActorCriticPolicy`` (MLP extractor, tanh)."""
        import torch

        lin = [m for m in policy.mlp_extractor.policy_net if isinstance(m, torch.nn.Linear)]
        lin.append(policy.action_net)
        layers = [(m.weight.detach().cpu().numpy(), m.bias.detach().cpu().numpy()) for m in lin]
        return cls(layers, policy.log_std.detach().cpu().numpy(), meta)


def default_controller() -> Controller:
    """The shipped controller (``snap_behav/agent/models/``).

    Examples
    --------
    >>> from snap_behav.agent.policy import default_controller
    >>> ctrl = default_controller()
    >>> ctrl.observation, ctrl.frame, ctrl.obs_dim
    ('portable', 'quarter-turn-mean', 87)
    """
    if not DEFAULT_CONTROLLER.exists():
        raise InputError("the shipped controller is missing; train one with `snap-behav train`",
                         source=DEFAULT_CONTROLLER)
    return load_controller(DEFAULT_CONTROLLER)


def load_controller(path: str | Path) -> Controller:
    """A controller file (:meth:`Controller.load`) in the frame its header names, else, for a
    portable controller, in :data:`DEFAULT_FRAME` (a paper-observation controller stays
    allocentric: its location input does not turn).

    Parameters
    ----------
    path
        A ``controller.safetensors`` (``snap-behav train``'s output, or a shipped one).

    Returns
    -------
    Controller
        The controller, ready to act.

    Raises
    ------
    InputError
        A missing file or one that is not a controller.

    Examples
    --------
    >>> from snap_behav.agent.policy import PAPER_CONTROLLER, load_controller
    >>> ctrl = load_controller(PAPER_CONTROLLER)
    >>> ctrl.observation, ctrl.frame
    ('paper', 'allocentric')
    """
    ctrl = Controller.load(path)
    if ctrl.meta.get("frame") or ctrl.observation != "portable":
        return ctrl
    return ctrl.with_frame(DEFAULT_FRAME)
