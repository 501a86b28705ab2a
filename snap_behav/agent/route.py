"""Where the controller aims on a leg of topological navigation: the remembered route, in sight.

On a leg towards a subgoal (paper 3.5) the agent remembers the way there from the training
layout: descending its ARR distance to the subgoal over the training grid's 8-connected cells is
the route it experienced. The controller is conditioned on the farthest point of that route it
can see from where it stands *in the training map* (the route string-pulled: every route cell up
to it lies in straight line of sight, with a small clearance), not on the subgoal itself when the
subgoal lies behind a corner. Nothing of the test-time layout enters; what the BVCs sense now is
still the controller's, through its observation.

Why (docs/architecture.md): conditioned on a subgoal round a corner, the controller takes the
shortest way to it that it senses, so an opened door beside the corridor became a "shortcut"
even with vector navigation switched off; the paper's shortcuts come from vector navigation.
"""

from __future__ import annotations

import weakref

import numpy as np

from snap_behav.cognition.arr import OptimalARR
from snap_behav.spatial.grid import GridMap
from snap_behav.spatial.paths import lines_of_sight

__all__ = ["RouteAim", "route_aim_for"]


class RouteAim:
    """Route points in sight, for one cognitive map (its training grid and ARR).

    Parameters
    ----------
    grid
        The training grid (the agent's map).
    arr
        The agent's ARR (its ``distance`` is in metres); routes descend it.
    clearance
        The two segments offset by this much (m) either side of the line of sight must be free
        too: the aim never grazes a wall corner.
    cache
        Keep every computed aim (valid while the ARR does not change: the optimal ARR, or one
        episode of incremental learning).
    """

    def __init__(self, grid: GridMap, arr, clearance: float = 0.25, cache: bool = True) -> None:
        self.grid = grid
        self.arr = arr
        self.clearance = float(clearance)
        self._cache = cache
        self._next: dict[int, np.ndarray] = {}
        self._aims: dict[tuple[int, int], int] = {}
        self._all = np.arange(grid.n_free)
        self._centres = grid.xy_of_state(self._all)

    def next_hops(self, target_state: int) -> np.ndarray:
        """Per state, the neighbouring state one step along the route to ``target_state``
        (-1 at the target, or where the ARR distance does not decrease: the route ends)."""
        hops = self._next.get(target_state)
        if hops is not None:
            return hops
        adj = self.grid.adjacency
        row = np.asarray(self.arr.distance([target_state], self._all), dtype=float).ravel()
        owner = np.repeat(np.arange(adj.shape[0]), np.diff(adj.indptr))
        via = adj.data + row[adj.indices]
        order = np.lexsort((adj.indices, via, owner))  # per state, its best neighbour first
        hops = np.full(adj.shape[0], -1, dtype=np.int64)
        has = np.diff(adj.indptr) > 0
        first = order[adj.indptr[:-1][has]]
        best = adj.indices[first]
        descends = row[best] < row[has]
        hops[np.flatnonzero(has)[descends]] = best[descends]
        hops[target_state] = -1
        if self._cache:
            self._next[target_state] = hops
        return hops

    def aim_state(self, state: int, target_state: int) -> int:
        """The farthest state of the route ``state`` -> ``target_state`` such that it and every
        route state before it lie in straight line of sight from ``state``'s cell centre (the
        next route state at least; ``target_state`` itself where no route is known from here)."""
        key = (state, target_state)
        if key in self._aims:
            return self._aims[key]
        hops = self.next_hops(target_state)
        path = []
        s = state
        while s != target_state and len(path) < 4 * self.grid.n_free:
            s = int(hops[s])
            if s < 0:
                break
            path.append(s)
        if not path:
            out = target_state  # no remembered route from here (a learning ARR): aim at it
        else:
            seen = lines_of_sight(self.grid, self._centres[state],
                                  self._centres[np.asarray(path)], clearance=self.clearance)
            k = int(np.argmin(seen)) if not seen.all() else len(path)
            out = path[k - 1] if k > 0 else path[0]  # the next route cell is always aimed at
        if self._cache:
            self._aims[key] = out
        return out

    def aim(self, xy: np.ndarray, state: int, target_state: int, target_xy: np.ndarray
            ) -> np.ndarray:
        """The point the controller is conditioned on: ``target_xy`` where the route's aim is
        the target itself, otherwise the aimed route cell's centre."""
        a = self.aim_state(state, target_state)
        if a == target_state:
            return np.asarray(target_xy, dtype=float).copy()
        return self._centres[a].copy()


#: per optimal (immutable) ARR, the :class:`RouteAim` its maps share
_SHARED: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def route_aim_for(cmap) -> RouteAim:
    """The :class:`RouteAim` of a cognitive map: shared by every agent of a map whose ARR is the
    optimal one (it never changes), a fresh one otherwise (an ARR that learns)."""
    if isinstance(cmap.arr, OptimalARR):
        ra = _SHARED.get(cmap.arr)
        if ra is None or ra.grid is not cmap.grid:
            ra = _SHARED[cmap.arr] = RouteAim(cmap.grid, cmap.arr)
        return ra
    return RouteAim(cmap.grid, cmap.arr)
