"""Batched rollouts: n SNAP agents on one task, one policy forward for all of them per step.

Each step: BVC activity of every agent (table look-up), each agent's planner picks its target
(:class:`~.planner.AdaptivePlanner`), the observation of all agents is built at once, the
controller's actor runs once on the whole batch, each agent draws its action noise from its own
``numpy.random.Generator``, and all agents move together (:meth:`NavWorld.move`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from snap_behav.agent.planner import AdaptivePlanner
from snap_behav.agent.policy import Controller
from snap_behav.agent.world import NavWorld
from snap_behav.cognition.bvc import grid_ray_distances

__all__ = ["Rollout", "Steps", "percepts", "run_agents", "sensed_steps", "changed_boundaries",
           "opened_boundaries"]


@dataclass
class Rollout:
    """What n agents did on one task.

    Attributes
    ----------
    xy
        ``(steps + 1, n, 2)`` positions (rows after an agent finished repeat its last position).
    heading
        ``(steps, n)`` headings taken (NaN after finishing).
    mode
        ``(steps, n)`` 0 vector, 1 topological, -1 finished.
    n_steps
        ``(n,)`` steps each agent took.
    reached
        ``(n,)`` reached the goal within the step limit.
    policy_steps
        ``(n,)`` steps whose heading came from the PPO policy.
    planners
        The agents' planners (statistics: replans, edges removed, ...).
    """

    xy: np.ndarray
    heading: np.ndarray
    mode: np.ndarray
    n_steps: np.ndarray
    reached: np.ndarray
    policy_steps: np.ndarray
    planners: list[AdaptivePlanner]


class Steps:
    """The arrays a rollout of ``n`` agents fills step by step (:func:`run_agents` and the
    batched loop, :func:`~snap_behav.agent.batch.run_agents_batched`)."""

    def __init__(self, starts, goal_xy, goal_radius: float, max_steps: int, n: int) -> None:
        self.goal = np.asarray(goal_xy, dtype=float)
        self.goal_radius = float(goal_radius)
        self.xy = np.asarray(starts, dtype=float).copy()
        self.traj = np.empty((max_steps + 1, n, 2))
        self.traj[0] = self.xy
        self.heading = np.full((max_steps, n), np.nan)
        self.mode = np.full((max_steps, n), -1, dtype=np.int8)
        self.done = np.hypot(*(self.xy - self.goal).T) <= goal_radius
        self.n_steps = np.zeros(n, dtype=np.int64)
        self.policy_steps = np.zeros(n, dtype=np.int64)
        self.prev_target = np.broadcast_to(self.goal, (n, 2)).copy()
        self.last = 0

    def active(self, t: int) -> np.ndarray:
        """Agents still walking at step ``t`` (and mark the step as taken when any is)."""
        idx = np.flatnonzero(~self.done)
        if len(idx):
            self.last = t + 1
        return idx

    def move(self, world: NavWorld, t: int, idx: np.ndarray, p: np.ndarray,
             h: np.ndarray) -> None:
        """Agents ``idx`` at ``p`` take headings ``h`` (one policy step each)."""
        self.policy_steps[idx] += 1
        self.heading[t, idx] = h
        new, _ = world.move(p, h)
        self.xy[idx] = new
        self.n_steps[idx] += 1
        self.done[idx] = np.hypot(*(new - self.goal).T) <= self.goal_radius
        self.traj[t + 1] = self.xy

    def rollout(self, planners) -> Rollout:
        """The filled arrays, cut to the steps taken, as a :class:`Rollout`.

        Parameters
        ----------
        planners
            The agents' planners (kept in the rollout, one per agent).

        Returns
        -------
        Rollout
            Trajectories up to the last step any agent took, its headings and modes, steps per
            agent, which agents ended within the goal radius, and their policy steps.
        """
        last = self.last
        reached = np.hypot(*(self.xy - self.goal).T) <= self.goal_radius
        return Rollout(self.traj[: last + 1], self.heading[:last], self.mode[:last],
                       self.n_steps, reached, self.policy_steps, list(planners))


def percepts(world: NavWorld, p: np.ndarray, goal: np.ndarray, prev_target: np.ndarray,
             within: float, cone: float = 0.0) -> tuple[np.ndarray, ...]:
    """What the planner senses this step at positions ``p`` ``(m, 2)`` (3.5): the BVC rates,
    the boundary signal and ray distance in the goal's heading (signal within ``within`` m and
    1 m short of the goal), the same in the previous target's heading (0.5 m short of it), and
    whether that ray reaches the target (within 0.25 m).

    With ``cone`` > 0 (rad, the planner's ``goal_cone``) the goal's boundary signal is the
    weakest over the headings within ``cone`` of the goal's, in steps of at most 15 deg (half
    the BVCs' direction spacing): a boundary lies *towards the goal* only when no heading near
    it is open, so a door jamb beside the straight line does not count as a barrier.

    Returns
    -------
    tuple
        ``(rates, sig_g, ray_g, sig_t, ray_t, clear_t)``.
    """
    bvc = world.bvc
    rates = world.bvc_rates(p)
    dg = goal - p
    dist_g = np.hypot(*dg.T)
    h_g = np.arctan2(dg[:, 1], dg[:, 0])
    w_g = np.minimum(within, dist_g - 1.0)
    sig_g = bvc.boundary_signal(rates, h_g, w_g)
    if cone > 0:
        m = int(math.ceil(cone / math.radians(15.0) - 1e-9))
        for k in range(1, m + 1):
            off = cone * k / m
            sig_g = np.minimum(sig_g, bvc.boundary_signal(rates, h_g + off, w_g))
            sig_g = np.minimum(sig_g, bvc.boundary_signal(rates, h_g - off, w_g))
    ray_g = world.bvc_field.ray_toward(p, h_g)
    dt_ = prev_target - p
    h_t = np.arctan2(dt_[:, 1], dt_[:, 0])
    dist_t = np.hypot(*dt_.T)
    sig_t = bvc.boundary_signal(rates, h_t, np.minimum(within, dist_t - 0.5))
    ray_t = world.bvc_field.ray_toward(p, h_t)
    clear_t = ray_t >= dist_t - 0.25
    return rates, sig_g, ray_g, sig_t, ray_t, clear_t


def _ray_changes(world: NavWorld, training: NavWorld, p: np.ndarray):
    """The rays at ``p`` now and in ``training``, whether each field reads its own lattice
    row there (``(2, m)``: now, training), and the rays' unit vectors."""
    now = world.bvc_field.rays_at(p)
    then = training.bvc_field.rays_at(p)
    own = np.stack([world.bvc_field.reads_own_row(p), training.bvc_field.reads_own_row(p)])
    n_rays = now.shape[1]
    ang = 2 * math.pi * np.arange(n_rays) / n_rays
    return now, then, own, np.stack([np.cos(ang), np.sin(ang)], axis=1)


def changed_boundaries(world: NavWorld, training: NavWorld, p: np.ndarray,
                       margin: float) -> list[np.ndarray]:
    """Where the BVC rays at positions ``p`` ``(m, 2)`` meet a boundary that the training
    layout did not have: every ray that now stops more than ``margin`` m short of where the
    same ray stopped at the same lattice point in ``training``, as the point 0.1 m behind the
    boundary it met (the planner's ``revaluation``). Per agent an ``(h, 2)`` array (``h``
    may be 0). Only where both fields read the rays of that lattice point itself: in a
    doorway that is open now and was closed in training, the training field holds the row of
    the nearest point beside the door, not a memory of this place.
    """
    now, then, own, u = _ray_changes(world, training, p)
    return _closer(p, now, then, own, u, margin)


def _closer(p, now, then, own, u, margin) -> list[np.ndarray]:
    changed = (now < then - margin) & (own[0] & own[1])[:, None]
    none = np.zeros((0, 2))
    out = [none] * len(p)
    for k in np.flatnonzero(changed.any(axis=1)):
        hit = np.flatnonzero(changed[k])
        out[k] = p[k] + (now[k, hit, None] + 0.1) * u[hit]
    return out


def opened_boundaries(world: NavWorld, training: NavWorld, p: np.ndarray,
                      margin: float, sight: float | None = None) -> list[np.ndarray]:
    """Where the BVC rays at positions ``p`` ``(m, 2)`` may now pass a boundary the training
    layout had (the planner's ``openings``): every ray that now reaches more than ``margin``
    m farther than the same ray did at the same lattice point in ``training``. Per agent an
    ``(h, 2, 2)`` array of segments along those rays: from 0.1 m before the training
    boundary to where the ray now stops (``h`` may be 0).

    Only where the test-time field reads the rays of that lattice point itself (the
    segments start at the agent). The training field may read a neighbouring point's row
    (in front of a door closed in training, the lattice point in the doorway is not free
    there): a ray that differs only because it starts a little elsewhere passes through
    space the training map knew, which the planner does not count as an opening
    (:meth:`~snap_behav.agent.planner.AdaptivePlanner.sense`: the training route across it
    must be longer than the straight way).

    ``sight`` (m; the planner's ``opening_sight``, None: off): an opened ray that reaches
    the BVCs' range is followed on through the test-time layout, up to ``sight`` m from
    the agent, to the boundary it meets there (the far end of a new passage longer than
    the range)."""
    now, then, own, u = _ray_changes(world, training, p)
    return _farther(world, p, now, then, own, u, margin, sight)


def _farther(world, p, now, then, own, u, margin, sight=None) -> list[np.ndarray]:
    opened = (now > then + margin) & own[0][:, None]
    none = np.zeros((0, 2, 2))
    out = [none] * len(p)
    reach = world.bvc.config.max_range - 1e-9
    for k in np.flatnonzero(opened.any(axis=1)):
        hit = np.flatnonzero(opened[k])
        t0 = np.maximum(then[k, hit] - 0.1, 0.0)
        t1 = now[k, hit]
        far = t1 >= reach
        if sight is not None and far.any():  # opening_sight: on past the BVCs' range
            ang = np.arctan2(u[hit[far], 1], u[hit[far], 0])
            seen = grid_ray_distances(world.bvc_field.grid, p[k][None], ang, sight)[0]
            t1 = t1.copy()
            t1[far] = np.maximum(t1[far], seen)
        out[k] = np.stack([p[k] + t0[:, None] * u[hit], p[k] + t1[:, None] * u[hit]], axis=1)
    return out


def revaluing(world: NavWorld, training: NavWorld | None,
              planners: list[AdaptivePlanner]) -> bool:
    """Whether the rollouts tell the planners what changed since training: their
    ``revaluation`` or ``openings`` is on and ``training`` is another world than the
    test-time one."""
    return (training is not None and training is not world and bool(planners)
            and (planners[0].config.revaluation or planners[0].config.openings))


def sensed_changes(world: NavWorld, training: NavWorld, planners: list[AdaptivePlanner],
                   p: np.ndarray):
    """The agents (positions ``p`` ``(m, 2)``, in the order of the active ones) whose BVCs
    sense a changed boundary this step: ``(k, closer, opened)`` per such agent, ``k`` its row
    in ``p``, ``closer`` the :func:`changed_boundaries` points (with ``revaluation``) and
    ``opened`` the :func:`opened_boundaries` segments (with ``openings``), with the planners'
    ``revalue_margin``."""
    c = planners[0].config
    now, then, own, u = _ray_changes(world, training, p)
    m = len(p)
    closer = (_closer(p, now, then, own, u, c.revalue_margin) if c.revaluation
              else [np.zeros((0, 2))] * m)
    farther = (_farther(world, p, now, then, own, u, c.revalue_margin, c.opening_sight)
               if c.openings
               else [np.zeros((0, 2, 2))] * m)
    for k in range(m):
        if len(closer[k]) or len(farther[k]):
            yield k, closer[k], farther[k]


def sensed_steps(world: NavWorld, run: Steps, planners: list[AdaptivePlanner],
                 max_steps: int):
    """The step loop both rollouts share: per step ``t`` while any agent is active, its active
    agents ``idx``, their positions ``p`` and their :func:`percepts` (with the planners'
    ``bvc_within`` and ``goal_cone``), read after the previous step's moves and targets.

    Yields
    ------
    tuple
        ``(t, idx, p, (rates, sig_g, ray_g, sig_t, ray_t, clear_t))``.
    """
    within = planners[0].config.bvc_within if planners else 4.5
    cone = planners[0].config.goal_cone if planners else 0.0
    for t in range(max_steps):
        idx = run.active(t)
        if len(idx) == 0:
            return
        p = run.xy[idx]
        yield t, idx, p, percepts(world, p, run.goal, run.prev_target[idx], within, cone)


def run_agents(world: NavWorld, planners: list[AdaptivePlanner], starts: np.ndarray,
               goal_xy, goal_radius: float, max_steps: int, controller: Controller,
               rngs: list[np.random.Generator], deterministic: bool = False,
               training: NavWorld | None = None) -> Rollout:
    """Roll out ``len(planners)`` agents in ``world`` (the task's test-time layout).

    Parameters
    ----------
    world
        The test-time world (collision and BVCs); planners hold the training-layout knowledge.
    planners
        One per agent.
    starts
        ``(n, 2)`` start positions.
    goal_xy, goal_radius
        The task's goal; an agent finishes within ``goal_radius`` of it.
    max_steps
        Step limit (the task's time limit / dt).
    controller
        The PPO actor.
    rngs
        One generator per agent (grid-cell rate noise, then action noise, every step).
    training
        The training layout's world: with the planners' ``revaluation`` on, what the BVCs
        sense differently from it (:func:`changed_boundaries`) reaches each planner before
        its step (:meth:`AdaptivePlanner.sense`). None, or the test-time world itself:
        nothing changed.
    """
    run = Steps(starts, goal_xy, goal_radius, max_steps, len(planners))
    mode, prev_target = run.mode, run.prev_target
    revalue = revaluing(world, training, planners)
    for t, idx, p, sensed in sensed_steps(world, run, planners, max_steps):
        rates, sig_g, ray_g, sig_t, ray_t, clear_t = sensed
        targets = np.empty((len(idx), 2))
        for k, h, o in (sensed_changes(world, training, planners, p) if revalue else ()):
            planners[idx[k]].sense(p[k], h, t, o)
        for k, i in enumerate(idx):
            targets[k] = planners[i].step(p[k], float(sig_g[k]), float(sig_t[k]), t,
                                          bool(clear_t[k]), float(ray_t[k]),
                                          float(ray_g[k]))
            mode[t, i] = 0 if planners[i].mode == "vector" else 1
        prev_target[idx] = targets
        obs = world.observe(p, targets, [rngs[i] for i in idx])
        h = controller.heading(obs, [rngs[i] for i in idx], deterministic)
        run.move(world, t, idx, p, h)
    return run.rollout(planners)


def max_steps_for(time_limit: float, dt: float) -> int:
    """Steps allowed by a task's time limit."""
    return int(math.floor(time_limit / dt + 1e-9))
