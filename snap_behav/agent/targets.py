"""Local start/target pairs for training and testing the controller (paper 3.3).

The controller learns to reach *nearby* targets (the planner's subgoals lie within tau). A pair is a
random start in the body area and a target whose geodesic distance from the start is at most
``tau``: with probability ``p_los`` one in line of sight, otherwise one behind a corner (no line of
sight), as subgoals on a planned route may be.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from snap_behav.agent.world import NavWorld
from snap_behav.cognition.arr import OptimalARR
from snap_behav.spatial.paths import line_of_sight

__all__ = ["LocalTargets", "TargetConfig"]


@dataclass(frozen=True)
class TargetConfig:
    """How local targets are drawn.

    Attributes
    ----------
    tau
        Largest geodesic start-target distance (m); the graph's tau (3.5).
    min_distance
        Smallest start-target distance (m).
    p_los
        Share of targets in line of sight.
    """

    tau: float = 12.0
    min_distance: float = 1.5
    p_los: float = 0.7


class LocalTargets:
    """Draws (start, target) pairs on one world.

    Parameters
    ----------
    world
        The world (its 1 m grid is the state space).
    config
        :class:`TargetConfig`.
    arr
        Optimal ARR of the world's grid (geodesic distances); built when None.
    """

    def __init__(self, world: NavWorld, config: TargetConfig | None = None,
                 arr: OptimalARR | None = None) -> None:
        self.world = world
        self.config = config or TargetConfig()
        self.arr = arr or OptimalARR(world.grid, cache=4096)
        # states whose cell centre is inside the body area (a start/target can stand there)
        centres = world.grid.xy_of_state(np.arange(world.grid.n_free))
        self.usable = np.flatnonzero(world.inside(centres))

    def sample(self, rng: np.random.Generator, los: bool | None = None
               ) -> tuple[np.ndarray, np.ndarray, bool]:
        """One pair: ``(start_xy, target_xy, in_line_of_sight)``.

        ``los`` forces a line-of-sight (True) or hidden (False) target; None draws it with
        ``p_los``.
        """
        c = self.config
        g = self.world.grid
        want_los = bool(rng.random() < c.p_los) if los is None else los
        for _ in range(50):
            s = int(rng.choice(self.usable))
            d = self.arr.distance([s], self.usable)[0]
            cand = self.usable[(d <= c.tau) & (d >= c.min_distance)]
            if len(cand) == 0:
                continue
            start = self.world.random_free_points(rng, np.array([s]))[0]
            order = rng.permutation(cand)
            for t in order[:40]:
                target = self.world.random_free_points(rng, np.array([t]))[0]
                vis = line_of_sight(g, start, target)
                if vis == want_los:
                    return start, target, vis
        return start, target, vis

    def sample_batch(self, rng: np.random.Generator, n: int, *, candidates: int = 8,
                     chunk: int = 512) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``n`` pairs at once: ``(starts (n, 2), targets (n, 2), in_line_of_sight (n,))``.

        The same distribution as :meth:`sample` up to its retry limits: each start draws
        ``candidates`` target cells within ``[min_distance, tau]`` (geodesic) and keeps the first
        whose line of sight matches the wanted one (drawn with ``p_los``), else the first.
        """
        c = self.config
        g = self.world.grid
        starts, targets, vis = [], [], []
        for lo in range(0, n, chunk):
            m = min(chunk, n - lo)
            s = rng.choice(self.usable, m)
            d = self.arr.distance(s, self.usable)
            ok = (d <= c.tau) & (d >= c.min_distance)
            has = ok.any(axis=1)
            # uniform choice among each row's valid cells: random keys, invalid ones pushed last
            keys = rng.random((m, len(self.usable))) + ~ok
            pick = np.argsort(keys, axis=1)[:, :candidates]
            want = rng.random(m) < c.p_los
            sxy = self.world.random_free_points(rng, s)
            cand = self.usable[pick]  # (m, candidates)
            txy = self.world.random_free_points(rng, cand.ravel()).reshape(m, candidates, 2)
            los = _segments_free(g, np.repeat(sxy, candidates, axis=0),
                                 txy.reshape(-1, 2)).reshape(m, candidates)
            valid = np.take_along_axis(ok, pick, axis=1)
            match = valid & (los == want[:, None])
            j = np.where(match.any(axis=1), match.argmax(axis=1), 0)
            keep = has
            rows = np.flatnonzero(keep)
            starts.append(sxy[rows])
            targets.append(txy[rows, j[rows]])
            vis.append(los[rows, j[rows]])
        return np.vstack(starts), np.vstack(targets), np.concatenate(vis)


def _segments_free(grid, a: np.ndarray, b: np.ndarray, step: float = 0.1) -> np.ndarray:
    """Vectorised :func:`~snap_behav.spatial.paths.line_of_sight` for many segments."""
    length = np.hypot(*(b - a).T)
    k = max(2, int(np.ceil(length.max(initial=0.0) / step)) + 1)
    t = np.linspace(0.0, 1.0, k)
    pts = a[:, None, :] + (b - a)[:, None, :] * t[None, :, None]
    return grid.is_free_xy(pts.reshape(-1, 2)).reshape(len(a), k).all(axis=1)
