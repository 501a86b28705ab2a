"""Controller success on local targets, by distance band and line of sight, beside two baselines.

Baselines (they are *not* SNAP: they see the true goal vector or nothing): ``straight`` heads
straight at the target every step; ``random`` draws a uniform heading every step.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from snap_behav.agent.controller import Controller
from snap_behav.agent.targets import LocalTargets, TargetConfig
from snap_behav.agent.world import NavWorld

__all__ = ["local_target_success", "POLICIES"]

POLICIES = ("controller", "straight", "random")


def local_target_success(world: NavWorld, controller: Controller | None, n: int = 200,
                         seed: int = 0, policy: str = "controller", max_steps: int = 200,
                         targets: TargetConfig | None = None,
                         deterministic: bool = False) -> pd.DataFrame:
    """Run ``n`` local (start, target) episodes at once; one row per episode.

    Columns: ``distance`` (straight, m), ``los`` (line of sight), ``reached``, ``steps``.
    Half the targets are drawn in line of sight, half hidden.
    """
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
            h = controller.heading(world.observe(xy[idx], tg[idx]), [rngs[i] for i in idx],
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
    """Success rate by distance band x line of sight."""
    band = pd.cut(df["distance"], list(bands))
    return df.groupby([band, "los"], observed=True)["reached"].agg(["mean", "size"]).reset_index()
