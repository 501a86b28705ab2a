"""Controller success on local targets, by distance band and line of sight, beside two baselines.

Baselines (they are *not* SNAP: they see the true goal vector or nothing): ``straight`` heads
straight at the target every step; ``random`` draws a uniform heading every step.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from snap_behav.agent.policy import Controller
from snap_behav.agent.targets import LocalTargets, TargetConfig
from snap_behav.agent.world import NavWorld

__all__ = ["local_target_success", "POLICIES"]

POLICIES = ("controller", "straight", "random")


def local_target_success(world: NavWorld, controller: Controller | None, n: int = 200,
                         seed: int = 0, policy: str = "controller", max_steps: int = 200,
                         targets: TargetConfig | None = None,
                         deterministic: bool = False) -> pd.DataFrame:
    """Run ``n`` local (start, target) episodes at once; one row per episode.

    Half the targets are drawn in line of sight, half hidden
    (:class:`~.targets.LocalTargets`); all episodes step together (one batched forward per
    step), each agent with its own generator ``default_rng([seed, i])``.

    Parameters
    ----------
    world
        The layout's world (motion, observation).
    controller
        The actor (``policy="controller"``); ignored by the other policies.
    n
        Episodes.
    seed
        Seeds the pairs and every agent's noise.
    policy
        ``"controller"``, ``"straight"`` (the true target vector) or ``"random"``
        (:data:`POLICIES`).
    max_steps
        Step limit per episode.
    targets
        The local-target draw (tau, line-of-sight share).
    deterministic
        The controller's mean action (no sampling).

    Returns
    -------
    pandas.DataFrame
        Columns ``distance`` (straight, m), ``los`` (line of sight), ``reached``, ``steps``.

    Raises
    ------
    ValueError
        An unknown ``policy``.

    Examples
    --------
    >>> from snap_behav.agent.evaluate import local_target_success
    >>> from snap_behav.agent.world import NavWorld
    >>> from snap_behav.catalog import load_layout
    >>> df = local_target_success(NavWorld(load_layout("fourroom")), None, n=4, policy="straight")
    >>> list(df.columns), len(df)
    (['distance', 'los', 'reached', 'steps'], 4)
    """
    from threadpoolctl import threadpool_limits

    with threadpool_limits(1):
        return _local(world, controller, n, seed, policy, max_steps, targets, deterministic)


def _local(world, controller, n, seed, policy, max_steps, targets, deterministic):
    rng = np.random.default_rng(seed)
    samp = LocalTargets(world, targets)
    pairs = [samp.sample(rng, los=bool(i % 2 == 0)) for i in range(n)]
    xy = np.array([p[0] for p in pairs])
    tg = np.array([p[1] for p in pairs])
    los = np.array([p[2] for p in pairs])
    dist = np.hypot(*(tg - xy).T)
    rngs = [np.random.default_rng([seed, i]) for i in range(n)]
    reached = np.zeros(n, dtype=bool)
    steps = np.full(n, max_steps)
    r = world.config.target_radius
    for t in range(max_steps):
        act = ~reached
        if not act.any():
            break
        idx = np.flatnonzero(act)
        if policy == "controller":
            h = controller.heading(world.observe(xy[idx], tg[idx], [rngs[i] for i in idx]),
                                   [rngs[i] for i in idx],
                                   deterministic)
        elif policy == "straight":
            d = tg[idx] - xy[idx]
            h = np.arctan2(d[:, 1], d[:, 0])
        elif policy == "random":
            h = np.array([rngs[i].uniform(-np.pi, np.pi) for i in idx])
        else:
            raise ValueError(f"policy: expected one of {POLICIES}, got {policy!r}")
        xy[idx], _ = world.move(xy[idx], h)
        hit = idx[np.hypot(*(xy[idx] - tg[idx]).T) <= r]
        reached[hit] = True
        steps[hit] = t + 1
    return pd.DataFrame({"distance": dist, "los": los, "reached": reached, "steps": steps})


def success_table(df: pd.DataFrame, bands=(0, 3, 6, 9, 12, 20)) -> pd.DataFrame:
    """Success rate by distance band x line of sight.

    Parameters
    ----------
    df
        :func:`local_target_success`'s episodes.
    bands
        Band edges (m) of the straight start-target distance.

    Returns
    -------
    pandas.DataFrame
        One row per (band, los): ``mean`` (share reached) and ``size`` (episodes).
    """
    band = pd.cut(df["distance"], list(bands))
    return df.groupby([band, "los"], observed=True)["reached"].agg(["mean", "size"]).reset_index()


def baseline_trajectories(venue, tasks, n: int = 100, seed: int = 0, policy: str = "straight",
                          env=None) -> pd.DataFrame:
    """Trajectories of a baseline walker on whole tasks (same motion model as the agent).

    ``straight`` heads at the goal every step (the true goal vector, no planner); ``random``
    draws a uniform heading every step. Agent ``i`` of a task draws from
    ``default_rng([seed, i, crc32(task id)])``; its samples end at its first arrival.

    Parameters
    ----------
    venue
        The layout and its tasks (:class:`~snap_behav.catalog.Venue`).
    tasks
        The tasks to walk.
    n
        Walkers per task.
    seed
        Seeds every walker.
    policy
        ``"straight"`` or ``"random"``.
    env
        Environment settings (default :class:`~.world.EnvConfig`).

    Returns
    -------
    pandas.DataFrame
        A trajectories table (``source = "baseline-<policy>"``, ``study = "baselines"``).

    Raises
    ------
    ValueError
        A ``policy`` other than ``straight`` and ``random``.

    Examples
    --------
    >>> from snap_behav.agent.evaluate import baseline_trajectories
    >>> from snap_behav.catalog import load_venue
    >>> venue = load_venue("deepmind")
    >>> df = baseline_trajectories(venue, venue.tasks[:1], n=2)
    >>> sorted(df["subject"].unique())
    ['straight000', 'straight001']
    """
    import zlib

    from snap_behav.agent.navigator import max_steps_for
    from snap_behav.agent.world import EnvConfig

    env = env or EnvConfig()
    frames = []
    for task in tasks:
        world = NavWorld(task.test_layout(venue.layout), env)
        goal = np.asarray(task.goal, float)
        steps = max_steps_for(task.time_limit, env.dt)
        rngs = [np.random.default_rng([seed, i, zlib.crc32(task.id.encode())]) for i in range(n)]
        xy = np.tile(np.asarray(task.start, float), (n, 1))
        traj = [xy.copy()]
        done = np.zeros(n, dtype=bool)
        for _ in range(steps):
            if done.all():
                break
            idx = np.flatnonzero(~done)
            if policy == "straight":
                d = goal - xy[idx]
                h = np.arctan2(d[:, 1], d[:, 0])
            elif policy == "random":
                h = np.array([rngs[i].uniform(-np.pi, np.pi) for i in idx])
            else:
                raise ValueError(f"policy: expected 'straight' or 'random', got {policy!r}")
            xy[idx], _ = world.move(xy[idx], h)
            done[idx] = np.hypot(*(xy[idx] - goal).T) <= task.goal_radius
            traj.append(xy.copy())
        arr = np.stack(traj)
        for i in range(n):
            # an agent's samples end at its first arrival
            hit = np.flatnonzero(np.hypot(*(arr[:, i] - goal).T) <= task.goal_radius)
            m = int(hit[0]) if len(hit) else len(arr) - 1
            frames.append(pd.DataFrame({
                "study": "baselines", "layout": venue.name, "task": task.id,
                "source": f"baseline-{policy}", "subject": f"{policy}{i:03d}", "trial": 0,
                "t": np.arange(m + 1) * env.dt, "x": arr[: m + 1, i, 0],
                "y": arr[: m + 1, i, 1], "synthetic": False}))
    return pd.concat(frames, ignore_index=True)
