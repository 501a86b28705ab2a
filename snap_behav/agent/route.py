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

import logging
import weakref
from collections import OrderedDict

import numpy as np

from snap_behav.cognition.arr import OptimalARR
from snap_behav.spatial.grid import GridMap
from snap_behav.spatial.paths import lines_of_sight

__all__ = ["RouteAim", "route_aim_for", "revalued_route_aim", "AIMS_KIND", "MAX_STORED_AIMS"]

log = logging.getLogger(__name__)

#: Disk-cache kind (:mod:`snap_behav.cache`) of the route aims of an optimal ARR's map.
AIMS_KIND = "route-aims"
#: Most aims kept in one stored entry (12 bytes each); beyond, new aims stay in memory only.
MAX_STORED_AIMS = 1 << 22
#: The code an aim depends on (its key holds their source): this module, the line of sight,
#: the geodesic distances and the grid's cells and adjacency.
_AIM_CODE = ("agent/route.py", "spatial/paths.py", "cognition/arr.py", "spatial/grid.py")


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
    stored
        Also read the aims stored on disk (:mod:`snap_behav.cache`, kind :data:`AIMS_KIND`)
        for this grid and clearance, and add the new ones with :meth:`store` (issue 18: a
        warm run of the study computes no aim). Only for an ARR whose distances are the
        grid's geodesics (:class:`~snap_behav.cognition.arr.OptimalARR`): the key is the
        grid's cells, the clearance and the source of the code an aim depends on.
    """

    def __init__(self, grid: GridMap, arr, clearance: float = 0.25, cache: bool = True, *,
                 stored: bool = False) -> None:
        self.grid = grid
        self.arr = arr
        self.clearance = float(clearance)
        self._cache = cache
        self._next: dict[int, np.ndarray] = {}
        self._aims: dict[tuple[int, int], int] = {}
        self._all = np.arange(grid.n_free)
        self._centres = grid.xy_of_state(self._all)
        self._key: str | None = None
        self._new = 0  # aims computed here since the disk entry was read
        if stored and cache:
            if not isinstance(arr, OptimalARR):
                raise ValueError("RouteAim(stored=True) needs an OptimalARR (its distances "
                                 f"are the grid's geodesics); got {type(arr).__name__}")
            self._key = self._store_key()
            self._aims.update(self._read())

    def _store_key(self) -> str | None:
        from snap_behav import cache
        from snap_behav.cognition.cogmap import grid_fingerprint

        if cache.cache_dir(AIMS_KIND) is None:
            return None
        return cache.content_key(AIMS_KIND, grid_fingerprint(self.grid), self.clearance,
                                 cache.source_key(*_AIM_CODE))

    def _read(self) -> dict[tuple[int, int], int]:
        """The aims stored under this grid's key ({} where none, or a bad entry)."""
        from snap_behav import cache

        got = None if self._key is None else cache.load(AIMS_KIND, self._key)
        if got is None:
            return {}
        arrays, _ = got
        try:
            s, t, a = (np.asarray(arrays[k]) for k in ("state", "target", "aim"))
            n = self.grid.n_free
            if not (s.shape == t.shape == a.shape and s.ndim == 1
                    and all(x.dtype.kind == "i" and (len(x) == 0 or (x.min() >= 0
                                                                    and x.max() < n))
                            for x in (s, t, a))):
                raise ValueError("arrays of unequal shape, or states off the grid")
        except (KeyError, ValueError) as exc:
            log.warning("route aims: ignoring the stored entry %s (%s)", self._key[:12], exc)
            return {}
        return dict(zip(zip(s.tolist(), t.tolist(), strict=True), a.tolist(), strict=True))

    def store(self) -> bool:
        """Write the aims computed since the disk entry was read, merged with what it holds
        now (another process may have added some); True when an entry was written. A no-op
        without ``stored=True``, with the cache off, or with nothing new."""
        from snap_behav import cache

        if self._key is None or self._new == 0:
            return False
        merged = self._read()
        merged.update(self._aims)
        if len(merged) > MAX_STORED_AIMS:
            return False
        keys = np.array(list(merged), dtype=np.int64).reshape(-1, 2)
        aims = np.fromiter(merged.values(), dtype=np.int64, count=len(merged))
        wrote = cache.save(AIMS_KIND, self._key, {"state": keys[:, 0].astype(np.int32),
                                                  "target": keys[:, 1].astype(np.int32),
                                                  "aim": aims.astype(np.int32)},
                           {"n_states": self.grid.n_free, "clearance": self.clearance},
                           compress=True) is not None
        if wrote:
            self._new = 0
        return wrote

    def next_hops(self, target_state: int) -> np.ndarray:
        """Per state, the neighbouring state one step along the route to ``target_state``
        (-1 at the target, or where the ARR distance does not decrease: the route ends).
        Neighbours are the grid's cells, and also the far side of a transition the ARR has
        opened (:meth:`~snap_behav.cognition.arr.OptimalARR.revalued`)."""
        hops = self._next.get(target_state)
        if hops is not None:
            return hops
        adj = self.arr.adjacency if getattr(self.arr, "opened", None) else self.grid.adjacency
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
            self._new += 1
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
    optimal one (it never changes; its aims also read from and stored in the disk cache,
    ``stored=True``), a fresh one otherwise (an ARR that learns)."""
    if isinstance(cmap.arr, OptimalARR):
        ra = _SHARED.get(cmap.arr)
        if ra is None or ra.grid is not cmap.grid:
            ra = _SHARED[cmap.arr] = RouteAim(cmap.grid, cmap.arr, stored=True)
        return ra
    return RouteAim(cmap.grid, cmap.arr)


#: Route aims of revalued ARRs kept (the last ones asked for; each holds its ARR).
REVALUED_AIMS_KEPT = 32
_REVALUED: OrderedDict[int, RouteAim] = OrderedDict()


def revalued_route_aim(grid: GridMap, arr: OptimalARR) -> RouteAim:
    """The :class:`RouteAim` of a revalued ARR (:meth:`~snap_behav.cognition.arr.OptimalARR.
    revalued`), shared by every planner holding that ARR (one blocked set) and never stored on
    disk: the stored aims are keyed by the grid alone, and these follow other routes. The
    last :data:`REVALUED_AIMS_KEPT` are kept (a weak table would keep them all: an aim holds
    its ARR); an entry holds its ARR, so its id is not reused while it is kept."""
    ra = _REVALUED.get(id(arr))
    if ra is None or ra.arr is not arr or ra.grid is not grid:
        ra = _REVALUED[id(arr)] = RouteAim(grid, arr)
        while len(_REVALUED) > REVALUED_AIMS_KEPT:
            _REVALUED.popitem(last=False)
    else:
        _REVALUED.move_to_end(id(arr))
    return ra
