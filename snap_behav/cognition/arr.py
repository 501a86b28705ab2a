"""Approximate Reward Representation (paper 3.1.1, Eq. 1-2).

``D[s, s'] = exp(-lambda * d(s, s'))`` with ``d`` the shortest distance (m) seen between ``s`` and
``s'`` in experience; ``D`` starts as the identity and only grows (Eq. 2). The "optimal" ARR uses
the true geodesic distance (8-connected grid, metres). Distances come back as
``d = -ln(D) / lambda`` (:func:`arr_distance`; reading recorded in docs/architecture.md: section
3.5 writes ``d = D`` but ``D`` is a similarity).

Two implementations share one query interface (``value``, ``distance``, ``sums``, ``n_states``):

- :class:`ARR`, the incremental ARR learnt from replay buffers: a dense ``n x n`` array for small
  grids, a sparse matrix of the pairs seen for large ones (pairs never seen are 0 = infinitely far);
- :class:`OptimalARR`, computed lazily from Dijkstra distance fields (one per queried state,
  cached), so that large grids never need ``n x n``. :func:`optimal_arr` gives the dense matrix.
"""

from __future__ import annotations

import math
from collections import OrderedDict
from collections.abc import Sequence

import numpy as np
import scipy.sparse as sp
from scipy.sparse import csgraph

from snap_behav.spatial.grid import GridMap, grid_adjacency

__all__ = [
    "ARR",
    "ARR_LAMBDA",
    "OptimalARR",
    "arr_distance",
    "arr_mse",
    "optimal_arr",
]

#: lambda of Eq. 1 (paper 3.1.1: "lambda is a constant (lambda = 0.1)"), per metre.
ARR_LAMBDA = 0.1
#: Largest state count kept as a dense ``n x n`` array by :class:`ARR` (about 290 MB of float64).
ARR_DENSE_LIMIT = 6000


def arr_distance(D: np.ndarray | float, lam: float = ARR_LAMBDA) -> np.ndarray:
    """Distance (m) encoded by ARR values: ``d = -ln(D) / lambda`` (inverse of Eq. 1).

    ``D = 0`` (never experienced) gives ``inf``; ``D = 1`` gives 0.
    """
    D = np.asarray(D, dtype=float)
    with np.errstate(divide="ignore"):
        return -np.log(D) / lam


def arr_mse(D: np.ndarray, D_opt: np.ndarray) -> float:
    """Mean squared difference between an ARR and the optimal ARR over all state pairs (Fig. 5)."""
    D = np.asarray(D.toarray() if sp.issparse(D) else D, dtype=float)
    D_opt = np.asarray(D_opt, dtype=float)
    if D.shape != D_opt.shape:
        raise ValueError(f"arr_mse: shapes differ, {D.shape} vs {D_opt.shape}")
    return float(np.mean((D - D_opt) ** 2))


def _as_states(s: int | Sequence[int] | np.ndarray) -> np.ndarray:
    return np.atleast_1d(np.asarray(s, dtype=np.int64))


class ARR:
    """Incremental ARR learnt from replay buffers (Eq. 1-2; Algorithm 1, line 21).

    Parameters
    ----------
    n_states
        Number of states (free cells).
    lam
        lambda of Eq. 1 (0.1, paper 3.1.1).
    dense
        Keep a dense ``n x n`` array (default: when ``n_states <= ARR_DENSE_LIMIT``); otherwise a
        sparse matrix of the pairs seen.
    """

    def __init__(self, n_states: int, lam: float = ARR_LAMBDA, dense: bool | None = None) -> None:
        self.n_states = int(n_states)
        self.lam = float(lam)
        self.dense = self.n_states <= ARR_DENSE_LIMIT if dense is None else bool(dense)
        if self.dense:
            self._D = np.eye(self.n_states)
        else:
            self._D = sp.identity(self.n_states, format="csr")

    @property
    def D(self) -> np.ndarray | sp.csr_matrix:
        """The ARR matrix (dense array or sparse CSR). Do not modify."""
        return self._D

    def update(self, states: Sequence[int] | np.ndarray, positions: np.ndarray | None = None, *,
               step_length: float = 1.0) -> None:
        """Eq. 2 for every pair of states in one replay buffer (one episode).

        The distance seen between the buffer's ``i``-th and ``j``-th entries is the arc length of
        the buffer between them: from ``positions`` (``(L, 2)`` metres, e.g. the agent's
        positions or the states' cell centres) when given, else ``|i - j| * step_length`` (steps
        of a fixed length, paper 3.1.1: "time-steps/distance"). Each pair keeps the shortest
        distance seen so far, in both directions (moves are reversible); ``D`` never decreases.

        Parameters
        ----------
        states
            ``(L,)`` state ids in visiting order.
        positions
            Optional ``(L, 2)`` world positions matching ``states``.
        step_length
            Metres per buffer step when ``positions`` is not given.
        """
        s = _as_states(states)
        if len(s) == 0:
            return
        if s.min() < 0 or s.max() >= self.n_states:
            raise ValueError(f"ARR.update: states must lie in [0, {self.n_states})")
        if positions is not None:
            pos = np.asarray(positions, dtype=float)
            if pos.shape != (len(s), 2):
                raise ValueError(f"ARR.update: positions must be ({len(s)}, 2), got {pos.shape}")
            arc = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(pos, axis=0).T))])
        else:
            arc = np.arange(len(s), dtype=float) * float(step_length)
        # shortest distance per unique pair: min over occurrences, by sorted groups (reduceat)
        uniq, inv = np.unique(s, return_inverse=True)
        order = np.argsort(inv, kind="stable")
        starts = np.flatnonzero(np.r_[True, np.diff(inv[order]) != 0])
        arc_sorted = arc[order]
        best = np.empty((len(uniq), len(uniq)))
        block = max(1, 2_000_000 // len(s))
        for g0 in range(0, len(starts), block):
            g1 = min(g0 + block, len(starts))
            lo = starts[g0]
            hi = starts[g1] if g1 < len(starts) else len(s)
            d = np.abs(arc_sorted[lo:hi, None] - arc_sorted[None, :])
            per_col = np.minimum.reduceat(d, starts, axis=1)
            best[g0:g1] = np.minimum.reduceat(per_col, starts[g0:g1] - lo, axis=0)
        best = np.minimum(best, best.T)
        value = np.exp(-self.lam * best)
        if self.dense:
            sub = self._D[np.ix_(uniq, uniq)]
            self._D[np.ix_(uniq, uniq)] = np.maximum(sub, value)
        else:
            r, c = np.nonzero(value > 0)
            new = sp.csr_matrix((value[r, c], (uniq[r], uniq[c])), shape=self._D.shape)
            self._D = self._D.maximum(new).tocsr()

    def value(self, a: int | Sequence[int], b: int | Sequence[int]) -> np.ndarray:
        """``D[a, b]``: ``(len(a), len(b))`` ARR values."""
        a, b = _as_states(a), _as_states(b)
        if self.dense:
            return self._D[np.ix_(a, b)].copy()
        return self._D[a][:, b].toarray()

    def distance(self, a: int | Sequence[int], b: int | Sequence[int]) -> np.ndarray:
        """ARR distance (m) ``-ln(D[a, b]) / lambda``; ``inf`` for pairs never experienced."""
        return arr_distance(self.value(a, b), self.lam)

    def sums(self, states: int | Sequence[int]) -> np.ndarray:
        """ARR sums ``sum_j D[s, j]`` (paper 3.3: the fallback subgoal ordering)."""
        s = _as_states(states)
        return np.asarray(self._D[s].sum(axis=1)).ravel()

    def toarray(self) -> np.ndarray:
        """The dense ``n x n`` ARR."""
        return self._D.copy() if self.dense else self._D.toarray()


#: Revalued ARRs (:meth:`OptimalARR.revalued`) kept per ARR, by blocked set.
REVALUED_KEPT = 32


class OptimalARR:
    """The optimal ARR ``exp(-lambda * geodesic)`` of a grid, computed lazily (paper 5).

    Geodesic distances are 8-connected Dijkstra distances in metres between cell centres
    (:func:`snap_behav.spatial.grid.grid_adjacency`). One distance field per queried state is
    computed on demand and kept in a cache of ``cache`` fields, so queries between a few states
    (subgoals, start, goal) and from any state to one target (the Eq. 8 shaping term) never build
    the ``n x n`` matrix.

    Parameters
    ----------
    grid
        The grid (training layout for the behavioural study).
    lam
        lambda of Eq. 1.
    cache
        Number of distance fields to keep.
    """

    def __init__(self, grid: GridMap, lam: float = ARR_LAMBDA, cache: int = 256) -> None:
        self.grid = grid
        self.lam = float(lam)
        self.n_states = grid.n_free
        self._adj = grid_adjacency(grid)
        self._cache: OrderedDict[int, np.ndarray] = OrderedDict()
        self._cache_size = int(cache)
        # bounded fields (distance_within): (state, limit) -> (sorted reached states, distances)
        self._near: OrderedDict[tuple[int, float], tuple[np.ndarray, np.ndarray]] = OrderedDict()
        # revalued copies by blocked (and opened) set (:meth:`revalued`)
        self._revalued: OrderedDict[frozenset | tuple, OptimalARR] = OrderedDict()
        #: the transitions :meth:`revalued` added, ``(a, b, length)`` with ``a < b`` (none here)
        self.opened: frozenset[tuple[int, int, float]] = frozenset()

    @property
    def adjacency(self) -> sp.csr_matrix:
        """The transition graph the distances are searched on: the grid's 8-connected cells
        (:func:`~snap_behav.spatial.grid.grid_adjacency`), less the transitions into blocked
        states and plus the opened ones of :meth:`revalued`. Read-only."""
        return self._adj

    def _dijkstra(self, indices, limit: float = np.inf) -> np.ndarray:
        """Dijkstra distance fields ``(len(indices), n)`` from ``indices``.

        The adjacency is symmetric (:func:`~snap_behav.spatial.paths.grid_adjacency`), so it is
        searched as a directed graph: the same distances, bit for bit (each is the minimum
        over the same neighbour sums ``d(u) + w(u, v)``, whatever order the search visits
        them), without the transposed copy scipy builds for an undirected search on every call
        (~4 ms at 160,000 cells; most of a bounded search's cost, issue 18).
        """
        return np.atleast_2d(csgraph.dijkstra(self._adj, directed=True, indices=indices,
                                              limit=limit))

    def _fields(self, states: np.ndarray) -> np.ndarray:
        missing = [int(s) for s in dict.fromkeys(states.tolist()) if s not in self._cache]
        if missing:
            d = self._dijkstra(missing)
            for s, row in zip(missing, d, strict=True):
                self._cache[s] = row
        out = np.stack([self._cache[int(s)] for s in states])
        for s in states.tolist():
            self._cache.move_to_end(int(s))
        while len(self._cache) > max(self._cache_size, len(states)):
            self._cache.popitem(last=False)
        return out

    def distance(self, a: int | Sequence[int], b: int | Sequence[int] | None = None) -> np.ndarray:
        """Geodesic distance (m) ``(len(a), len(b))``; ``b=None`` means all states."""
        a = _as_states(a)
        if len(a) == 1:  # one source (the planners' queries): its field without a stack
            s = int(a[0])
            row = self._cache.get(s)
            if row is None:
                row = self._fields(a)[0]
            else:
                self._cache.move_to_end(s)
            return row[None, :].copy() if b is None else row[_as_states(b)][None, :]
        if len(a) == 0:
            return np.zeros((0, self.n_states if b is None else len(_as_states(b))))
        rows = self._fields(a)
        return rows if b is None else rows[:, _as_states(b)]

    def distance_within(self, a: int, b: int | Sequence[int] | np.ndarray, limit: float,
                        cache: int = 64) -> np.ndarray:
        """Geodesic distances (m) ``(len(b),)`` from state ``a`` that are at most ``limit``;
        ``inf`` for the longer ones.

        The values at most ``limit`` are those of :meth:`distance`, bit for bit; Dijkstra stops
        at ``limit`` (a few hundred cells for a tau of 16 m instead of the whole plan: the
        planner's edges from a free position, issue 18). A field :meth:`distance` already holds
        is read instead; the bounded fields are kept apart (the last ``cache`` of them, as
        the reached states and their distances), never in :meth:`distance`'s cache.
        ``cache=0``: a one-off limit (the bridge's shrinking best link), not kept, so it does
        not push out the planner's fields at a fixed tau.
        """
        s = int(a)
        lim = float(limit)
        b = _as_states(b)
        row = self._cache.get(s)
        if row is not None:
            d = row[b]
            return np.where(d <= lim, d, np.inf)
        key = (s, lim)
        hit = self._near.get(key)
        if hit is None:
            full = self._dijkstra([s], lim)[0]
            idx = np.flatnonzero(np.isfinite(full))
            hit = (idx, full[idx])
            if cache > 0:
                self._near[key] = hit
                while len(self._near) > cache:
                    self._near.popitem(last=False)
        else:
            self._near.move_to_end(key)
        idx, vals = hit
        pos = np.minimum(np.searchsorted(idx, b), len(idx) - 1)
        return np.where(idx[pos] == b, vals[pos], np.inf)

    def revalued(self, blocked: Sequence[int] | np.ndarray,
                 opened: Sequence[tuple[int, int, float]] = ()) -> OptimalARR:
        """This ARR with the transitions *into* the ``blocked`` states removed (transition
        revaluation: the agent sensed a boundary there that its training map did not have),
        and the ``opened`` transitions added (the agent sensed that a boundary of its
        training map is gone: a door opened between two states that were not neighbours).

        A route never enters a blocked state, but one that starts in it may leave it: an
        agent standing in a 1 m cell that a closed door cuts through still has its way
        back. Distances are directed: ``distance([a])[b]`` is the length from ``a`` to
        ``b``; they equal this ARR's wherever the shortest route meets no blocked state.

        Parameters
        ----------
        blocked
            Training-grid states the agent now knows to be (partly) blocked.
        opened
            ``(a, b, length)`` transitions the agent now knows, both ways (``length`` m,
            positive); none into a blocked state. Their states need not be grid neighbours:
            the routes that descend this ARR follow its :attr:`adjacency`.

        Returns
        -------
        OptimalARR
            An ARR over the same grid and lambda. The same blocked and opened sets give the
            same object (the last :data:`REVALUED_KEPT` sets are kept), so agents of one map
            that sensed the same change share its distance fields; its values never depend
            on that.

        Examples
        --------
        >>> from snap_behav.spatial.grid import GridMap
        >>> import numpy as np
        >>> g = GridMap(np.ones((1, 3), bool), 1.0)
        >>> arr = OptimalARR(g).revalued([1])
        >>> arr.distance([0], [1, 2]).tolist(), arr.distance([1], [0, 2]).tolist()
        ([[inf, inf]], [[1.0, 1.0]])
        >>> OptimalARR(g).revalued([], opened=[(0, 2, 1.5)]).distance([0]).tolist()
        [[0.0, 1.0, 1.5]]
        """
        shut = frozenset(int(s) for s in np.asarray(blocked, dtype=np.int64).ravel())
        links = frozenset((min(int(a), int(b)), max(int(a), int(b)), float(w))
                          for a, b, w in opened)
        for a, b, w in links:
            if not (0 <= a < self.n_states and 0 <= b < self.n_states and a != b
                    and math.isfinite(w) and w > 0):
                raise ValueError(f"revalued: an opened transition joins two states of the "
                                 f"grid (0..{self.n_states - 1}) by a positive length; got "
                                 f"({a}, {b}, {w})")
        key = (shut, links) if links else shut
        kept = self._revalued
        hit = kept.get(key)
        if hit is not None:
            kept.move_to_end(key)
            return hit
        out = OptimalARR.__new__(OptimalARR)
        out.grid, out.lam, out.n_states = self.grid, self.lam, self.n_states
        keep = np.ones(self.n_states)
        keep[np.fromiter(sorted(shut), dtype=np.int64, count=len(shut))] = 0.0
        adj = self._adj.multiply(keep[None, :]).tocsr()
        adj.eliminate_zeros()
        if links:
            ab = sorted(links)
            a_ = np.array([x[0] for x in ab] + [x[1] for x in ab], dtype=np.int64)
            b_ = np.array([x[1] for x in ab] + [x[0] for x in ab], dtype=np.int64)
            w_ = np.array([x[2] for x in ab] * 2)
            had = np.asarray(adj[a_, b_]).ravel()  # a grid edge there already (0: none)
            # the shorter of the two; never into a blocked state
            add = np.where(had > 0, np.minimum(w_, had) - had, w_) * keep[b_]
            adj = (adj + sp.csr_matrix((add, (a_, b_)), shape=adj.shape)).tocsr()
            adj.eliminate_zeros()
        out._adj = adj
        out.opened = links
        out._cache, out._cache_size = OrderedDict(), self._cache_size
        out._near = OrderedDict()
        out._revalued = OrderedDict()
        kept[key] = out
        while len(kept) > REVALUED_KEPT:
            kept.popitem(last=False)
        return out

    def value(self, a: int | Sequence[int], b: int | Sequence[int] | None = None) -> np.ndarray:
        """``D[a, b] = exp(-lambda * d)``."""
        return np.exp(-self.lam * self.distance(a, b))

    def pair_distances(self, a: Sequence[int] | np.ndarray, b: Sequence[int] | np.ndarray, *,
                       limit: float = np.inf, chunk: int = 64) -> np.ndarray:
        """Geodesic distances ``(len(a), len(b))`` without keeping distance fields.

        Sources go ``chunk`` at a time (``chunk x n`` numbers held), so the distances between
        thousands of subgoals of a large plan never stack thousands of fields (issue 18).
        With a finite ``limit`` (m), Dijkstra stops there and longer distances are ``inf``
        (the ones below are exact).
        """
        a, b = _as_states(a), _as_states(b)
        out = np.empty((len(a), len(b)))
        for i in range(0, len(a), chunk):
            out[i:i + chunk] = self._dijkstra(a[i:i + chunk], limit)[:, b]
        return out

    def sums(self, states: int | Sequence[int]) -> np.ndarray:
        """ARR sums ``sum_j D[s, j]`` (paper 3.3); more states than the cache holds go through
        in chunks (the same sums, without holding every field)."""
        s = _as_states(states)
        if len(s) <= self._cache_size:
            return self.value(s).sum(axis=1)
        out = np.empty(len(s))
        for i in range(0, len(s), 64):
            d = self._dijkstra(s[i:i + 64])
            out[i:i + 64] = np.exp(-self.lam * d).sum(axis=1)
        return out

    def toarray(self) -> np.ndarray:
        """The dense ``n x n`` optimal ARR (only for small grids)."""
        return optimal_arr(self.grid, self.lam)


def optimal_arr(grid: GridMap, lam: float = ARR_LAMBDA) -> np.ndarray:
    """Dense optimal ARR ``D = exp(-lambda * geodesic)`` over all free cells (``n x n``).

    Unreachable pairs get 0. For large grids use :class:`OptimalARR`.
    """
    d = csgraph.dijkstra(grid_adjacency(grid), directed=False)
    return np.exp(-lam * d)
