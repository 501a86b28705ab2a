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
from snap_behav.cognition.arr import ARR, OptimalARR
from snap_behav.errors import InputError
from snap_behav.spatial.paths import line_of_sight, segments_line_of_sight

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
        Distances of the world's grid: the optimal ARR (geodesic; built when None), or an
        agent's own ARR (:class:`~snap_behav.cognition.arr.ARR`, Algorithm 1).
    """

    def __init__(self, world: NavWorld, config: TargetConfig | None = None,
                 arr: OptimalARR | ARR | None = None) -> None:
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
        want_los = bool(rng.random() < self.config.p_los) if los is None else los
        pair = self._draw(rng, want_los, self.usable, starts=50, targets=40)
        if pair is None:
            raise InputError("no start with a target within [min_distance, tau]",
                             source=self.world.layout.name, field="tau")
        return pair

    def _draw(self, rng: np.random.Generator, want_los: bool, pool: np.ndarray, *,
              starts: int, targets: int) -> tuple[np.ndarray, np.ndarray, bool] | None:
        """Up to ``starts`` starts drawn from ``pool``, for each up to ``targets`` targets of
        ``pool`` within ``[min_distance, tau]`` in ``self.arr``'s distance: the first pair whose
        line of sight is ``want_los``, else the last pair tried (None if none was)."""
        c = self.config
        last = None
        for _ in range(starts):
            s = int(rng.choice(pool))
            d = self.arr.distance([s], pool)[0]
            cand = pool[(d <= c.tau) & (d >= c.min_distance)]
            if len(cand) == 0:
                continue
            start = self.world.random_free_points(rng, np.array([s]))[0]
            for t in rng.permutation(cand)[:targets]:
                target = self.world.random_free_points(rng, np.array([t]))[0]
                vis = line_of_sight(self.world.grid, start, target)
                if vis == want_los:
                    return start, target, vis
                last = (start, target, vis)
        return last

    def sample_batch(self, rng: np.random.Generator, n: int, *, candidates: int = 8,
                     chunk: int = 512) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Up to ``n`` pairs at once: ``(starts, targets, in_line_of_sight)`` (a start with no
        target within ``[min_distance, tau]`` is dropped).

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
            los = segments_line_of_sight(g, np.repeat(sxy, candidates, axis=0),
                                         txy.reshape(-1, 2)).reshape(m, candidates)
            valid = np.take_along_axis(ok, pick, axis=1)
            match = valid & (los == want[:, None])
            j = np.where(match.any(axis=1), match.argmax(axis=1), 0)
            rows = np.flatnonzero(has)
            starts.append(sxy[rows])
            targets.append(txy[rows, j[rows]])
            vis.append(los[rows, j[rows]])
        return np.vstack(starts), np.vstack(targets), np.concatenate(vis)
