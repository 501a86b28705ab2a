"""Training of the low-level goal-conditioned controller (paper 3.3): behaviour cloning, DAgger and
PPO.

Training (:func:`train_controller`) runs stable-baselines3 PPO on the batched vector environment
(:class:`~.vecenv.BatchedNavVecEnv`) over several layouts at once, with local targets within tau
(in line of sight or behind a corner). Before PPO, the actor is warm-started by imitation of a
teacher (:mod:`.teacher`: straight at a visible target, the first leg of the any-angle shortest
path to a hidden one): behaviour cloning on sampled (location, target) pairs, then DAgger rounds
(Ross, Gordon & Bagnell 2011) in which the current actor walks to fresh local targets and every
state it visits is labelled by the teacher, so it learns to recover from its own mistakes (wall
corners, doorways). The teacher is used in training only; the policy sees only its observation
(grid code, location, BVCs). Without the warm start, PPO needs far more than a CPU-sized budget
to learn to read a direction out of the grid code (docs/architecture.md).

Saving never pickles: the actor's weights go to a ``safetensors`` file with a JSON header
(:meth:`~.policy.Controller.save`), checkpoints are ``torch.save`` of plain tensor dicts read back
with ``weights_only=True``. Running a trained actor is :mod:`.policy`'s.
"""

from __future__ import annotations

import json
import logging
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from snap_behav.agent.policy import Controller
from snap_behav.agent.targets import TargetConfig
from snap_behav.agent.world import LOCATION_SCALE, EnvConfig, NavWorld, symmetry
from snap_behav.errors import ConfigError, InputError
from snap_behav.io.jsonable import jsonable

__all__ = ["TrainConfig", "train_controller", "make_ppo", "load_actor", "training_layouts"]

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class TrainConfig:
    """PPO training of the controller. The paper defers its hyper-parameters to a supplement we do
    not have; these are SB3's PPO defaults except where stated.

    Attributes
    ----------
    observation
        The controller's observation (:attr:`~.world.EnvConfig.observation`): ``"portable"``
        (grid-cell goal vector + BVCs, the shipped controller) or ``"paper"`` (Eq. 7 code +
        location + BVCs).
    suite
        Generated plans trained on (a suite of ``snap_behav/layouts/suites.yaml``, normally
        ``"train"``; None: none), beside ``layouts``.
    layouts
        Named layouts (shipped names, files) trained on as well.
    symmetry_augment
        Portable observation only: every imitation sample is also added as seen in the plan
        turned by a random multiple of 90 degrees and possibly mirrored (:func:`~.world.symmetry`).
    timesteps
        PPO environment steps (all agents together).
    n_per_world
        Parallel agents per layout in the vector environment.
    seed
        Seeds numpy (targets), torch (PPO init) and the warm start.
    bc_samples, bc_epochs
        Behaviour-cloning warm start: (location, target) pairs and passes over them (0: off,
        DAgger too).
    dagger_rounds, dagger_episodes, dagger_steps, dagger_epochs
        DAgger after the warm start: rounds; local-target episodes per layout and round, run
        with the current actor for at most ``dagger_steps`` steps, every visited state labelled
        by the teacher; passes over the aggregated data after each round.
    wall_variants, variant_gaps, variant_closures
        Per training layout, variants with random wall cells opened and one-cell passages
        closed (:mod:`.augment`), trained on beside the layout itself, so the policy trusts its
        BVCs over a memorised plan (0: none).
    variant_labels
        How a variant's states are labelled: ``"sensed"`` (the plan's fields unless a change is
        in sight, :class:`~.teacher.SensedChangeTeacher`) or ``"true"`` (the variant's own
        fields everywhere).
    sense_radius
        Metres within which a variant's change in line of sight is sensed (``"sensed"``).
    location_noise
        ``"paper"`` observation only: SD (m) of Gaussian noise added to the location input in
        the imitation fits (BC and DAgger; not in PPO, not at test time), so that the policy
        cannot read a one-cell opening or wall from its location and must take it from its
        BVCs (0: off).
    train_max_steps
        Truncation of a training episode (steps). Local targets lie within tau = 16 m (<= ~40
        steps); 200 steps stops a stuck agent from filling the buffer.
    n_steps, batch_size, n_epochs, learning_rate, gamma, gae_lambda, ent_coef, clip_range
        PPO settings.
    net_arch
        Hidden layers of actor and critic (tanh).
    log_std_init
        Initial log standard deviation of the Gaussian over the 2-D direction action.
    targets
        Local-target draw (tau, line-of-sight share).
    """

    observation: str = "portable"
    suite: str | None = "train"
    layouts: tuple[str, ...] = ()
    symmetry_augment: bool = True
    timesteps: int = 100_000
    n_per_world: int = 4
    seed: int = 0
    bc_samples: int = 60_000
    bc_epochs: int = 15
    dagger_rounds: int = 6
    dagger_episodes: int = 32
    dagger_steps: int = 60
    dagger_epochs: int = 3
    wall_variants: int = 0
    variant_gaps: int = 12
    variant_closures: int = 3
    variant_labels: str = "sensed"
    sense_radius: float = 9.0
    location_noise: float = 1.0
    train_max_steps: int = 200
    n_steps: int = 64
    batch_size: int = 1024
    n_epochs: int = 5
    learning_rate: float = 3e-4
    gamma: float = 0.98
    gae_lambda: float = 0.95
    ent_coef: float = 0.0
    clip_range: float = 0.2
    net_arch: tuple[int, ...] = (256, 256)
    log_std_init: float = -1.0
    targets: TargetConfig = field(default_factory=lambda: TargetConfig(tau=16.0, p_los=0.5))

    def __post_init__(self) -> None:
        from snap_behav.agent.world import OBSERVATIONS
        from snap_behav.layouts.suites import SUITE_NAMES

        if self.observation not in OBSERVATIONS:
            raise ConfigError(f"expected one of {OBSERVATIONS}, got {self.observation!r}",
                              field="observation")
        if self.suite is not None and self.suite not in SUITE_NAMES:
            raise ConfigError(f"expected one of {SUITE_NAMES} or None, got {self.suite!r}",
                              field="suite")
        for name in ("timesteps", "bc_samples", "bc_epochs", "dagger_rounds", "dagger_episodes",
                     "dagger_steps", "dagger_epochs", "wall_variants", "variant_gaps",
                     "variant_closures"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 0:
                raise ConfigError(f"expected a whole number >= 0, got {v!r}", field=name)
        for name in ("n_per_world", "train_max_steps", "n_steps", "batch_size", "n_epochs"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ConfigError(f"expected a whole number >= 1, got {v!r}", field=name)
        if self.variant_labels not in ("sensed", "true"):
            raise ConfigError(f"expected 'sensed' or 'true', got {self.variant_labels!r}",
                              field="variant_labels")


def _labelled(teach, samp, xy: np.ndarray, tg: np.ndarray, rng
             ) -> tuple[np.ndarray, np.ndarray]:
    """Observations at ``xy`` for targets ``tg`` (grid-cell rate noise from ``rng``) and the
    teacher's directions (cos, sin)."""
    h = teach(xy, tg)
    return samp.world.observe(xy, tg, rng), np.stack([np.cos(h), np.sin(h)], axis=1)


def _teachers(samplers: list, cfg: TrainConfig) -> list:
    """Per training world, its teacher: :func:`~.teacher.teacher_headings` on its own fields for
    a plan; for a wall variant (with ``cfg.variant_labels == "sensed"``), a
    :class:`~.teacher.SensedChangeTeacher` that labels from the plan's fields unless a change is
    in sight."""
    from snap_behav.agent.teacher import SensedChangeTeacher, teacher_headings

    by_name = {s.world.layout.name: s for s in samplers}
    out = []
    for s in samplers:
        meta = s.world.layout.metadata
        plan = by_name.get(meta.get("variant_of", ""))
        if plan is not None and cfg.variant_labels == "sensed":
            t = SensedChangeTeacher(s.world, s.arr, plan.world, plan.arr, meta["opened"],
                                    meta["closed"], sense_radius=cfg.sense_radius)
            out.append(t.headings)
        else:
            out.append(lambda xy, tg, s=s: teacher_headings(s.world, xy, tg, s.arr))
    return out


def _teacher_pairs(samplers: list, teachers: list, cfg: TrainConfig,
                   rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """The behaviour-cloning warm start's data: sampled (location, target) pairs labelled by the
    teacher (:func:`~.teacher.teacher_headings`)."""
    per = max(1, cfg.bc_samples // len(samplers))
    data = [_labelled(t, samp, *samp.sample_batch(rng, per)[:2], rng)
            for samp, t in zip(samplers, teachers, strict=True)]
    return np.vstack([o for o, _ in data]), np.vstack([y for _, y in data]).astype(np.float32)


def _dagger_pairs(samplers: list, teachers: list, ctrl: Controller, cfg: TrainConfig,
                  rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, float]:
    """One DAgger round (Ross et al. 2011): run the current actor on fresh local targets and
    label every state it visits with the teacher's direction. Returns observations, labels and
    the round's success rate (reached within ``dagger_steps``, mean over worlds).

    All worlds' episodes step together: one observation call
    (:func:`~.world.observe_batch`) and one forward of the actor per step, the action noise
    drawn for the whole batch from ``rng``."""
    from snap_behav.agent.world import observe_batch

    worlds = [s.world for s in samplers]
    pairs = [s.sample_batch(rng, cfg.dagger_episodes)[:2] for s in samplers]
    which = np.concatenate([np.full(len(p[0]), k) for k, p in enumerate(pairs)])
    xy = np.vstack([p[0] for p in pairs])
    tg = np.vstack([p[1] for p in pairs])
    radius = worlds[0].config.target_radius
    active = np.ones(len(xy), dtype=bool)
    seen_i, seen_xy = [], []
    for _ in range(cfg.dagger_steps):
        idx = np.flatnonzero(active)
        if len(idx) == 0:
            break
        seen_i.append(idx)
        seen_xy.append(xy[idx].copy())
        o = observe_batch(worlds, which[idx], xy[idx], tg[idx], rng)
        mu = ctrl.mean(o)
        a = np.clip(mu + ctrl.std * rng.standard_normal(mu.shape), -1.0, 1.0)
        h = np.arctan2(a[:, 1], a[:, 0])
        wi = which[idx]
        for k in np.unique(wi):
            sel = wi == k
            xy[idx[sel]], _ = worlds[int(k)].move(xy[idx[sel]], h[sel])
        active[idx[np.hypot(*(xy[idx] - tg[idx]).T) <= radius]] = False
    vi, vxy = np.concatenate(seen_i), np.vstack(seen_xy)
    obs, lab, succ = [], [], []
    for k, (samp, teach) in enumerate(zip(samplers, teachers, strict=True)):
        mine = which[vi] == k
        o, y = _labelled(teach, samp, vxy[mine], tg[vi[mine]], rng)
        obs.append(o)
        lab.append(y)
        succ.append(1.0 - active[which == k].mean())
    return np.vstack(obs), np.vstack(lab).astype(np.float32), float(np.mean(succ))


def _fit_actor(model, obs: np.ndarray, lab: np.ndarray, epochs: int, seed: int,
               noise: np.ndarray | None = None) -> float:
    """Supervised fit of the actor's mean direction to teacher directions (MSE, Adam).

    ``noise``: per observation column, the SD of Gaussian noise added to every mini-batch
    (the location input's, :attr:`TrainConfig.location_noise`), drawn from the seeded generator.
    """
    import torch

    pol = model.policy
    params = list(pol.mlp_extractor.policy_net.parameters()) + list(pol.action_net.parameters())
    opt = torch.optim.Adam(params, lr=1e-3)
    x = torch.as_tensor(obs)
    y = torch.as_tensor(lab)
    g = torch.Generator().manual_seed(seed)
    sd = None if noise is None or not np.any(noise) else torch.as_tensor(noise, dtype=x.dtype)
    loss = torch.tensor(0.0)
    for _ in range(epochs):
        perm = torch.randperm(len(x), generator=g)
        for i in range(0, len(x), 256):
            b = perm[i:i + 256]
            xb = x[b]
            if sd is not None:
                xb = xb + torch.randn(xb.shape, generator=g) * sd
            mu = pol.action_net(pol.mlp_extractor.forward_actor(pol.extract_features(xb)))
            loss = ((mu - y[b]) ** 2).mean()
            opt.zero_grad()
            loss.backward()
            opt.step()
    return float(loss.detach())


def _augmented(obs: np.ndarray, lab: np.ndarray, cfg: TrainConfig,
               rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """``obs, lab`` and, for the portable observation with ``symmetry_augment``, each sample
    again as seen in the plan turned by a random quarter turn and possibly mirrored."""
    if cfg.observation != "portable" or not cfg.symmetry_augment:
        return obs, lab
    q = rng.integers(0, 4, len(obs))
    mir = rng.random(len(obs)) < 0.5
    o2, y2 = np.empty_like(obs), np.empty_like(lab)
    for qq in range(4):
        for mm in (False, True):
            sel = (q == qq) & (mir == mm)
            if sel.any():
                o2[sel], y2[sel] = symmetry(obs[sel], lab[sel], qq, mm)
    return np.vstack([obs, o2]), np.vstack([lab, y2]).astype(np.float32)


def _imitation(model, worlds: list[NavWorld], cfg: TrainConfig, log_rows: list) -> None:
    """Warm start: behaviour cloning on sampled pairs, then ``dagger_rounds`` DAgger rounds
    (aggregated data, refit after each)."""
    from snap_behav.agent.targets import LocalTargets
    from snap_behav.cognition.arr import OptimalARR

    t0 = time.perf_counter()
    rng = np.random.default_rng(cfg.seed)
    samplers = [LocalTargets(w, cfg.targets, arr=OptimalARR(w.grid, lam=w.config.arr_lambda,
                                                            cache=8192)) for w in worlds]
    teachers = _teachers(samplers, cfg)
    obs, lab = _augmented(*_teacher_pairs(samplers, teachers, cfg, rng), cfg, rng)
    w0 = worlds[0]
    noise = np.zeros(w0.obs_dim, np.float32)
    if cfg.observation == "paper":
        noise[w0.gc.n_cells:w0.gc.n_cells + 2] = cfg.location_noise / LOCATION_SCALE
    loss = _fit_actor(model, obs, lab, cfg.bc_epochs, cfg.seed, noise)
    log_rows.append({"phase": "warm_start", "pairs": len(obs), "mse": loss,
                     "wall_s": round(time.perf_counter() - t0, 1)})
    for r in range(cfg.dagger_rounds):
        ctrl = Controller.from_policy(model.policy)
        o, y, succ = _dagger_pairs(samplers, teachers, ctrl, cfg, rng)
        o, y = _augmented(o, y, cfg, rng)
        obs, lab = np.vstack([obs, o]), np.vstack([lab, y])
        loss = _fit_actor(model, obs, lab, cfg.dagger_epochs, cfg.seed + r + 1, noise)
        log_rows.append({"phase": "dagger", "round": r, "success_before": succ,
                         "pairs": len(obs), "mse": loss,
                         "wall_s": round(time.perf_counter() - t0, 1)})
        log.info("DAgger round %d: success %.3f, %d pairs, mse %.4f", r, succ, len(obs), loss)


def _checkpoint(model, folder: Path) -> Path:
    import torch

    from snap_behav.io.safe import atomic_path

    path = folder / "checkpoint.pt"
    state = {f"policy.{k}": v for k, v in model.policy.state_dict().items()}
    opt = model.policy.optimizer.state_dict()
    with atomic_path(path) as tmp:
        torch.save({"policy": model.policy.state_dict(), "optimizer": opt,
                    "num_timesteps": torch.tensor(model.num_timesteps)}, tmp)
    del state
    return path


def training_layouts(cfg: TrainConfig) -> list:
    """The layouts the controller trains on.

    The plans of ``cfg.suite`` (generated, training layouts as generated), each of
    ``cfg.layouts``, and each one's ``cfg.wall_variants`` wall variants
    (:func:`~.augment.wall_variants`; a variant that changes nothing is dropped).

    Parameters
    ----------
    cfg
        :class:`TrainConfig`.

    Returns
    -------
    list of Layout
        The plans, each followed by its variants.

    Raises
    ------
    InputError
        Neither a suite nor layouts.

    Examples
    --------
    >>> from snap_behav.agent.training import TrainConfig, training_layouts
    >>> [lay.name for lay in training_layouts(TrainConfig(suite=None, layouts=("fourroom",)))]
    ['fourroom']
    """
    from snap_behav.agent.augment import wall_variants
    from snap_behav.catalog import load_layout

    plans = []
    if cfg.suite:
        from snap_behav.layouts.suites import suite_venues

        plans += [venue.layout for venue in suite_venues(cfg.suite)]
    plans += [load_layout(name) for name in cfg.layouts]
    if not plans:
        raise InputError("no training plans: give a suite or layouts", field="layouts")
    out = []
    for i, layout in enumerate(plans):
        out.append(layout)
        if cfg.wall_variants > 0:
            for v in wall_variants(layout, cfg.wall_variants, cfg.seed * 1000 + i,
                                   gaps=cfg.variant_gaps, closures=cfg.variant_closures):
                if v.metadata["opened"] or v.metadata["closed"]:
                    out.append(v)
    return out


def make_ppo(venv, cfg: TrainConfig):
    """The controller's SB3 PPO model on a vector environment (tanh MLP actor-critic, CPU).

    Parameters
    ----------
    venv
        An SB3 ``VecEnv`` whose observations are the agent's (:meth:`NavWorld.observe`), e.g.
        :class:`~.vecenv.BatchedNavVecEnv`.
    cfg
        :class:`TrainConfig` (PPO settings, ``net_arch``, ``log_std_init``, ``seed``).

    Examples
    --------
    >>> from snap_behav.agent.env import SnapNavEnv
    >>> from snap_behav.agent.training import TrainConfig, make_ppo
    >>> model = make_ppo(SnapNavEnv("fourroom"), TrainConfig(n_steps=64, batch_size=64))
    >>> type(model).__name__
    'PPO'
    """
    import torch
    from stable_baselines3 import PPO

    return PPO("MlpPolicy", venv, n_steps=cfg.n_steps, batch_size=cfg.batch_size,
               n_epochs=cfg.n_epochs, learning_rate=cfg.learning_rate, gamma=cfg.gamma,
               gae_lambda=cfg.gae_lambda, ent_coef=cfg.ent_coef, clip_range=cfg.clip_range,
               policy_kwargs=dict(net_arch=dict(pi=list(cfg.net_arch), vf=list(cfg.net_arch)),
                                  activation_fn=torch.nn.Tanh, log_std_init=cfg.log_std_init),
               seed=cfg.seed, device="cpu", verbose=0)


def load_actor(policy, controller: Controller) -> None:
    """Copy a :class:`~.policy.Controller`'s actor weights into an SB3 policy (the inverse of
    :meth:`~.policy.Controller.from_policy`), e.g. to fine-tune the shipped controller with PPO.

    Parameters
    ----------
    policy
        An SB3 ``ActorCriticPolicy`` made by :func:`make_ppo`.
    controller
        The weights to copy.

    Raises
    ------
    InputError
        If the layer shapes differ (another ``net_arch`` or observation size).
    """
    import torch

    lin = [m for m in policy.mlp_extractor.policy_net if isinstance(m, torch.nn.Linear)]
    lin.append(policy.action_net)
    if len(lin) != len(controller.layers) or any(
            tuple(m.weight.shape) != w.shape for m, (w, _) in zip(lin, controller.layers,
                                                                    strict=True)):
        raise InputError("controller layers do not match the policy's network",
                         field="net_arch")
    with torch.no_grad():
        for m, (w, b) in zip(lin, controller.layers, strict=True):
            m.weight.copy_(torch.as_tensor(w, dtype=m.weight.dtype))
            m.bias.copy_(torch.as_tensor(b, dtype=m.bias.dtype))
        policy.log_std.copy_(torch.as_tensor(controller.log_std, dtype=policy.log_std.dtype))


def train_controller(cfg: TrainConfig, out: str | Path, *, resume: bool = False,
                     progress: bool = True, checkpoint_every: int = 50_000,
                     command: str = "") -> Controller:
    """Train the controller with PPO and write ``controller.safetensors`` in ``out``.

    Parameters
    ----------
    cfg
        :class:`TrainConfig`.
    out
        Output folder: ``controller.safetensors``, ``checkpoint.pt`` (every
        ``checkpoint_every`` steps; ``resume=True`` continues from it), ``train_log.json``.
    command
        The command line recorded in the weights' metadata.

    Examples
    --------
    >>> from snap_behav.agent.training import TrainConfig, train_controller
    >>> cfg = TrainConfig(suite=None, layouts=("fourroom",), timesteps=512, bc_samples=200,
    ...                   dagger_rounds=1)
    >>> ctrl = train_controller(cfg, "runs/ctrl", progress=False)  # doctest: +SKIP
    >>> ctrl.meta["training_layouts"]  # doctest: +SKIP
    ['fourroom']
    """
    import torch
    from stable_baselines3.common.callbacks import BaseCallback

    from snap_behav.agent.vecenv import BatchedNavVecEnv

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    t_start = time.perf_counter()
    torch.manual_seed(cfg.seed)
    torch.set_num_threads(1)  # small MLP: one thread is ~15x faster than two on a busy box
    env_cfg = EnvConfig(observation=cfg.observation)
    worlds = [NavWorld(layout, env_cfg) for layout in training_layouts(cfg)]
    venv = BatchedNavVecEnv(worlds, cfg.n_per_world, cfg.targets, seed=cfg.seed,
                            max_steps=cfg.train_max_steps)
    model = make_ppo(venv, cfg)
    ckpt = out / "checkpoint.pt"
    log_rows: list[dict[str, Any]] = []
    if resume and ckpt.exists():
        state = torch.load(ckpt, weights_only=True)
        model.policy.load_state_dict(state["policy"])
        model.policy.optimizer.load_state_dict(state["optimizer"])
        model.num_timesteps = int(state["num_timesteps"])
        log.info("resumed from %s at %d steps", ckpt, model.num_timesteps)
    elif cfg.bc_samples > 0:
        _imitation(model, worlds, cfg, log_rows)

    class _Log(BaseCallback):
        def __init__(self) -> None:
            super().__init__()
            self.last_ckpt = model.num_timesteps
            self.succ: list[float] = []

        def _on_step(self) -> bool:
            for info in self.locals.get("infos", []):
                if "episode" in info:
                    self.succ.append(float(info.get("is_success", False)))
            if self.num_timesteps - self.last_ckpt >= checkpoint_every:
                _checkpoint(model, out)
                self.last_ckpt = self.num_timesteps
            return True

        def _on_rollout_end(self) -> None:
            if self.succ:
                log_rows.append({"phase": "ppo", "timesteps": int(self.num_timesteps),
                                 "success": float(np.mean(self.succ[-500:])),
                                 "wall_s": round(time.perf_counter() - t_start, 1)})

    remaining = max(0, cfg.timesteps - model.num_timesteps)
    if remaining:
        model.learn(remaining, callback=_Log(), progress_bar=progress,
                    reset_num_timesteps=not resume)
    _checkpoint(model, out)
    meta = {"train_config": jsonable(asdict(cfg), finite=True), "env_config": asdict(env_cfg),
            "obs_dim": worlds[0].obs_dim, "timesteps": int(model.num_timesteps),
            "command": command, "activation": "tanh", "action": "direction vector (2,)",
            "training_layouts": [w.layout.name for w in worlds]}
    ctrl = Controller.from_policy(model.policy, meta)
    ctrl.save(out / "controller.safetensors")
    (out / "train_log.json").write_text(json.dumps(log_rows, indent=1))
    return ctrl
