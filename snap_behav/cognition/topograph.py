"""The topological graph of subgoals and the high-level planner (paper 3.5, fallback of 3.3).

Nodes are the subgoals. An undirected edge joins subgoals ``i`` and ``j`` with weight
``d(i, j) = -ln(D[i, j]) / lambda`` (the ARR distance, m) when the edge rule holds:

- numeric ``tau`` (the paper's rule): ``d(i, j) <= tau``;
- ``tau="auto"`` (ours, no parameter): the *relative neighbourhood graph* in ARR distance: ``i``
  and ``j`` are joined unless some third node ``m`` is nearer to both,
  ``max(d(i, m), d(j, m)) < d(i, j)``. Edges stay local (a subgoal lying between two others,
  e.g. at the doorway on their route, replaces their long edge by two short ones) and the graph
  contains the minimum spanning tree, so it is connected wherever the ARR distances are finite.
- ``tau="los"`` (the rule suggested in the issue, kept for comparison): the straight segment
  between the two cells is free (line of sight) and ``d(i, j) <= AUTO_FACTOR * |x_i - x_j|``,
  i.e. the experienced route is nearly straight. ``AUTO_FACTOR = 1.1`` covers the 8-connected
  grid metric, which overestimates a straight line by up to 8.2 %.

Planning joins the start and the goal as temporary nodes under the same rule (for ``"auto"``
the neighbourhood graph is recomputed over subgoals, start and goal) and runs Dijkstra.
When no path exists, the route is the subgoals in descending ARR-sum order, then the goal (3.3).
Edges can be removed (a blocked edge, reward-prediction error past its threshold) and the route
replanned.
"""

from __future__ import annotations

import copy
import heapq
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from snap_behav.spatial.grid import GridMap
from snap_behav.spatial.paths import line_of_sight

__all__ = ["AUTO_FACTOR", "DEFAULT_TAU", "TAU_RULES", "ARRLike", "Route", "TopologicalGraph",
           "relative_neighbourhood", "bridge_components", "spanner_edges"]

#: The named edge rules besides a numeric tau.
TAU_RULES = ("auto", "los")

#: Numeric tau (m) to use where a number is wanted. The paper does not state tau; 16 m is the
#: smallest of 8/12/16/20/24 m that connects start and goal of all five DeepMind tasks with
#: k = 16 (docs/architecture.md). It does not carry over to FEP or Ant Maze: the default rule of
#: the graph is therefore ``"auto"``.
DEFAULT_TAU = 16.0
#: Detour factor allowed by the ``los`` rule.
AUTO_FACTOR = 1.1


class ARRLike(Protocol):
    """What the graph needs from an ARR (:class:`~snap_behav.cognition.arr.ARR` or
    :class:`~snap_behav.cognition.arr.OptimalARR`)."""

    def distance(self, a, b):
        """ARR distances (m) between states ``a`` and states ``b``, ``(len(a), len(b))``."""
        ...

    def sums(self, states):
        """ARR sums of ``states`` (3.3: the fallback's order)."""
        ...



def dijkstra_path(neighbours: Callable[[int], Mapping[int, float]], source: int,
                  target: int) -> tuple[list[int] | None, float]:
    """Dijkstra's shortest path over a graph given by its neighbour function (section 3.5).

    Parameters
    ----------
    neighbours
        ``u -> {v: edge weight}``.
    source, target
        Node ids.

    Returns
    -------
    (nodes, length)
        The nodes from ``source`` to ``target`` inclusive and the path length, or
        ``(None, inf)`` when ``target`` cannot be reached.
    """
    dist = {source: 0.0}
    prev: dict[int, int] = {}
    heap = [(0.0, source)]
    done: set[int] = set()
    while heap:
        d, u = heapq.heappop(heap)
        if u in done:
            continue
        done.add(u)
        if u == target:
            break
        for v, w in neighbours(u).items():
            nd = d + w
            if nd < dist.get(v, math.inf):
                dist[v] = nd
                prev[v] = u
                heapq.heappush(heap, (nd, v))
    if target not in dist:
        return None, math.inf
    path = [target]
    while path[-1] != source:
        path.append(prev[path[-1]])
    return path[::-1], dist[target]

@dataclass(frozen=True)
class Route:
    """A planned route.

    Attributes
    ----------
    nodes
        Node labels from the start to the goal: ``"start"``, subgoal indices (ints, into the
        graph's subgoals), ``"goal"``.
    waypoints
        ``(m, 2)`` world targets after the start, ending at the goal; ``waypoints[0]`` is the
        controller's current target.
    length
        Sum of edge weights (m); ``inf`` for a fallback route.
    connected
        True when Dijkstra found a path; False for the ARR-sum fallback ordering (3.3).
    """

    nodes: tuple
    waypoints: np.ndarray
    length: float
    connected: bool


class TopologicalGraph:
    """Subgoal graph with ARR-distance edges (paper 3.5).

    Parameters
    ----------
    grid
        Grid the subgoals live on (line of sight for ``tau="auto"``).
    states
        ``(k,)`` subgoal state ids.
    arr
        ARR to read distances from.
    tau
        Edge threshold in metres, ``"auto"`` (relative neighbourhood graph) or ``"los"``.
    dist
        The ``(k, k)`` ARR distances between the subgoals when already known (a cached map);
        default: read from ``arr``. On a large plan (more than
        :data:`~snap_behav.cognition.subgoals.LARGE_PLAN_STATES` states) with the optimal ARR
        and a numeric ``tau``, only distances up to ``tau`` are computed (bounded Dijkstra, one
        chunk of sources at a time, issue 18); longer ones, which no edge uses, are ``inf``.

    Notes
    -----
    The ARR sums of the fallback ordering (3.3) are computed on first use.
    """

    def __init__(self, grid: GridMap, states: Sequence[int] | np.ndarray, arr: ARRLike,
                 tau: float | str = "auto", *, dist: np.ndarray | None = None) -> None:
        if not (tau in TAU_RULES or (isinstance(tau, (int, float)) and not isinstance(tau, bool)
                                     and tau > 0)):
            raise ValueError(f"tau: expected a positive distance in metres, 'auto' or 'los', "
                             f"got {tau!r}")
        self.grid = grid
        self.states = np.asarray(states, dtype=np.int64)
        self.xy = grid.xy_of_state(self.states) if len(self.states) else np.zeros((0, 2))
        self.arr = arr
        self.tau = tau
        k = len(self.states)
        if dist is not None:
            self._dist = np.array(dist, dtype=float)
            if self._dist.shape != (k, k):
                raise ValueError(f"dist: expected ({k}, {k}), got {self._dist.shape}")
        elif not k:
            self._dist = np.zeros((0, 0))
        else:
            self._dist = _subgoal_distances(grid, self.states, arr, tau)
        self._removed: set[tuple[int, int]] = set()
        self._adj: dict[int, dict[int, float]] = {i: {} for i in range(k)}
        if tau == "auto":
            for i, j in relative_neighbourhood(self._dist):
                self._adj[i][j] = self._adj[j][i] = float(self._dist[i, j])
        elif tau == "los":
            for i in range(k):
                for j in range(i + 1, k):
                    w = self._dist[i, j]
                    if self.edge_rule(self.xy[i], self.xy[j], w):
                        self._adj[i][j] = self._adj[j][i] = float(w)
        else:  # d <= tau, finite: the pairwise rule, in the same (i, j) order as a double loop
            d = self._dist
            ii, jj = np.nonzero(np.triu(np.isfinite(d) & (d <= float(tau)), k=1))
            for i, j, w in zip(ii.tolist(), jj.tolist(), d[ii, jj].tolist(), strict=True):
                self._adj[i][j] = self._adj[j][i] = w
        self._sums_cache: np.ndarray | None = None if k else np.zeros(0)

    @property
    def _sums(self) -> np.ndarray:
        """ARR sums of the subgoals (paper 3.3), computed on first use."""
        if self._sums_cache is None:
            self._sums_cache = np.asarray(self.arr.sums(self.states), dtype=float)
        return self._sums_cache

    @property
    def distances(self) -> np.ndarray:
        """``(k, k)`` ARR distances between the subgoals (``inf`` beyond ``tau`` on large plans,
        see the class notes). Do not modify."""
        return self._dist

    # --- the edge rule -----------------------------------------------------------------------
    def edge_rule(self, a_xy: np.ndarray, b_xy: np.ndarray, d: float) -> bool:
        """Whether two points ``d`` metres apart in ARR distance are joined by an edge.

        For ``tau="auto"`` the rule depends on the other nodes (:func:`relative_neighbourhood`);
        this pairwise test then only checks that ``d`` is finite.
        """
        if not math.isfinite(d):
            return False
        if self.tau == "auto":
            return True
        if self.tau == "los":
            straight = float(np.hypot(*(np.asarray(b_xy) - np.asarray(a_xy))))
            return d <= AUTO_FACTOR * straight + 1e-9 and line_of_sight(self.grid, a_xy, b_xy)
        return d <= float(self.tau)

    # --- structure ---------------------------------------------------------------------------
    @property
    def k(self) -> int:
        """Number of subgoals (nodes)."""
        return len(self.states)

    @property
    def edges(self) -> list[tuple[int, int, float]]:
        """``(i, j, weight)`` with ``i < j``."""
        return [(i, j, w) for i, nb in self._adj.items() for j, w in nb.items() if i < j]

    def neighbours(self, i: int) -> dict[int, float]:
        """Subgoal ``i``'s neighbours and edge weights (ARR distance, m), as a new dict."""
        return dict(self._adj[i])

    def remove_edge(self, a: int, b: int) -> bool:
        """Remove the edge between subgoals ``a`` and ``b`` (both directions). Returns whether
        it existed. Later plans never use it (paper 3.5)."""
        had = b in self._adj.get(a, {})
        self._adj.get(a, {}).pop(b, None)
        self._adj.get(b, {}).pop(a, None)
        # rebind (not mutate): a shallow copy of the graph keeps its own removals
        self._removed = self._removed | {(min(a, b), max(a, b))}
        return had

    @property
    def removed(self) -> frozenset[tuple[int, int]]:
        """The ``(i, j)`` pairs (``i < j``) whose edge :meth:`remove_edge` removed."""
        return frozenset(self._removed)

    def add_edge(self, a: int, b: int, w: float) -> None:
        """Join subgoals ``a`` and ``b`` with an edge of weight ``w`` (m)."""
        if a == b or not math.isfinite(w):
            raise ValueError(f"add_edge: expected two subgoals and a finite weight, got "
                             f"{a}, {b}, {w}")
        self._adj[a][b] = self._adj[b][a] = float(w)

    def components(self) -> np.ndarray:
        """``(k,)`` connected-component label of each subgoal (0 for the first subgoal's)."""
        lab = np.full(self.k, -1, dtype=np.int64)
        c = 0
        for s in range(self.k):
            if lab[s] >= 0:
                continue
            lab[s] = c
            stack = [s]
            while stack:
                u = stack.pop()
                for v in self._adj[u]:
                    if lab[v] < 0:
                        lab[v] = c
                        stack.append(v)
            c += 1
        return lab

    def copy(self) -> TopologicalGraph:
        """A copy whose edges can be removed independently (shares grid, ARR and distances)."""
        g = copy.copy(self)
        g._adj = {i: dict(nb) for i, nb in self._adj.items()}
        g._removed = set(self._removed)
        return g

    # --- planning ----------------------------------------------------------------------------
    def _terminal_edges(self, xy: np.ndarray, state: int) -> dict[int, float]:
        if self.k == 0:
            return {}
        d = np.asarray(self.arr.distance([state], self.states), dtype=float).ravel()
        return {i: float(d[i]) for i in range(self.k) if self.edge_rule(xy, self.xy[i], d[i])}

    def plan(self, start_xy: Sequence[float], goal_xy: Sequence[float]) -> Route:
        """Shortest route from ``start_xy`` to ``goal_xy`` through the graph (Dijkstra).

        Start and goal join as temporary nodes under the same edge rule (a direct start-goal
        edge included). With no path, the fallback of section 3.3: subgoals in descending ARR
        sum, then the goal.

        Raises
        ------
        ValueError
            If the start or goal is not on a free cell.
        """
        start_xy = np.asarray(start_xy, dtype=float)
        goal_xy = np.asarray(goal_xy, dtype=float)
        s_state, g_state = (int(v) for v in self.grid.state_of_xy(np.stack([start_xy, goal_xy])))
        if s_state < 0 or g_state < 0:
            raise ValueError(f"plan: start {start_xy.tolist()} or goal {goal_xy.tolist()} "
                             "is not on a free cell")
        S, G = -1, -2
        if self.tau == "auto":
            adj = self._auto_adjacency(s_state, g_state)
        else:
            start_edges = self._terminal_edges(start_xy, s_state)
            goal_edges = self._terminal_edges(goal_xy, g_state)
            direct = float(np.asarray(self.arr.distance([s_state], [g_state])).ravel()[0])
            adj = {i: dict(nb) for i, nb in self._adj.items()}
            adj[S] = dict(start_edges)
            adj[G] = dict(goal_edges)
            for i, w in start_edges.items():
                adj[i][S] = w
            for i, w in goal_edges.items():
                adj[i][G] = w
            if self.edge_rule(start_xy, goal_xy, direct):
                adj[S][G] = adj[G][S] = direct
        path, length = dijkstra_path(adj.__getitem__, S, G)
        if path is not None:
            inner = [int(p) for p in path[1:-1]]
            wp = np.vstack([self.xy[inner].reshape(-1, 2), goal_xy[None, :]])
            return Route(("start", *inner, "goal"), wp, float(length), True)
        order = [int(i) for i in np.argsort(-self._sums, kind="stable")]
        wp = np.vstack([self.xy[order].reshape(-1, 2), goal_xy[None, :]])
        return Route(("start", *order, "goal"), wp, math.inf, False)

    def _auto_adjacency(self, s_state: int, g_state: int) -> dict[int, dict[int, float]]:
        """Relative neighbourhood graph over subgoals + start (-1) + goal (-2), minus removals."""
        k = self.k
        ids = np.r_[self.states, s_state, g_state]
        d = np.empty((k + 2, k + 2))
        d[:k, :k] = self._dist
        ends = np.asarray(self.arr.distance([s_state, g_state], ids), dtype=float)
        d[k:, :] = ends
        d[:, k:] = ends.T
        label = list(range(k)) + [-1, -2]
        adj: dict[int, dict[int, float]] = {n: {} for n in label}
        for i, j in relative_neighbourhood(d):
            a, b = label[i], label[j]
            if a >= 0 and b >= 0 and (min(a, b), max(a, b)) in self._removed:
                continue
            adj[a][b] = adj[b][a] = float(d[i, j])
        return adj

    def connects(self, start_xy: Sequence[float], goal_xy: Sequence[float]) -> bool:
        """Whether a path exists from start to goal through the graph."""
        return self.plan(start_xy, goal_xy).connected


def _subgoal_distances(grid: GridMap, states: np.ndarray, arr: ARRLike, tau) -> np.ndarray:
    """``(k, k)`` ARR distances between subgoals; bounded by ``tau`` on large optimal-ARR plans."""
    from snap_behav.cognition.arr import OptimalARR
    from snap_behav.cognition.subgoals import LARGE_PLAN_STATES

    if isinstance(arr, OptimalARR) and grid.n_free > LARGE_PLAN_STATES:
        limit = float(tau) if tau not in TAU_RULES else np.inf
        return arr.pair_distances(states, states, limit=limit)
    return np.asarray(arr.distance(states, states), dtype=float)


def relative_neighbourhood(d: np.ndarray) -> list[tuple[int, int]]:
    """Edges ``(i, j)``, ``i < j``, of the relative neighbourhood graph of distance matrix ``d``.

    ``i`` and ``j`` are joined when ``d[i, j]`` is finite and no third node ``m`` has
    ``max(d[i, m], d[j, m]) < d[i, j]`` (Toussaint 1980). Contains the minimum spanning tree.
    """
    d = np.asarray(d, dtype=float)
    n = len(d)
    out = []
    for i in range(n):
        for j in range(i + 1, n):
            dij = d[i, j]
            if not math.isfinite(dij):
                continue
            other = np.maximum(d[i], d[j])
            other[[i, j]] = np.inf
            if not (other < dij).any():
                out.append((i, j))
    return out


def _link_rows(graph: TopologicalGraph, inside: np.ndarray, other: np.ndarray,
               forbid: np.ndarray | None) -> np.ndarray:
    """ARR distances ``(len(inside), k)`` from the subgoals ``inside`` to all, as far as the
    shortest link to an ``other`` subgoal needs them: rows that cannot hold it are ``inf``.

    With the optimal ARR (geodesics on the grid, every step as long as the straight line
    between the two cell centres), a row's shortest link is at least the straight distance to
    the nearest ``other`` subgoal. Rows are computed (each a distance field) in increasing order
    of that bound until it exceeds the best link found (with a relative margin of 1e-9, far
    above the rounding of a path's length): the shortest link, and every link tied with it,
    lies in a computed row, so ``argmin`` picks what it picks over all rows. On a 160,000-cell
    plan (162 pieces) bridging computed 1,993 fields (149 CPU-s per map) for all rows. After
    the first row, a row's Dijkstra stops at the best link so far (entries beyond it are
    ``inf``: none of them can be the shortest link or tie with it).
    Other ARRs: every row."""
    from snap_behav.cognition.arr import OptimalARR

    st = graph.states
    k = graph.k
    if not isinstance(graph.arr, OptimalARR) or not other.any():
        return np.asarray(graph.arr.distance(st[inside], st), dtype=float).reshape(len(inside), k)
    out = np.full((len(inside), k), np.inf)
    diff = graph.xy[inside][:, None, :] - graph.xy[other][None, :, :]
    bound = np.sqrt((diff * diff).sum(axis=-1)).min(axis=1)
    best = math.inf
    for r in np.argsort(bound, kind="stable"):
        reach = best * (1.0 + 1e-9) + 1e-9
        if bound[r] > reach:
            break
        if math.isfinite(reach):  # only links up to the best so far can win: a bounded field
            # (exact up to ``reach``, inf beyond: the same best, the same argmin; issue 18)
            row = np.asarray(graph.arr.distance_within(int(st[inside[r]]), st, reach,
                                                       cache=0), dtype=float)
        else:
            row = np.asarray(graph.arr.distance([st[inside[r]]], st), dtype=float).reshape(k)
        out[r] = row
        link = np.where(other, row, np.inf)
        if forbid is not None:
            link[forbid[inside[r]]] = np.inf
        best = min(best, float(link.min()))
    return out


def bridge_components(graph: TopologicalGraph, forbid: np.ndarray | None = None,
                      distances: np.ndarray | None = None) -> list[tuple[int, int, float]]:
    """Join the graph's connected components by their shortest ARR links (in place).

    The tau rule of 3.5 leaves a graph in pieces wherever neighbouring subgoals lie more than
    tau apart along the ARR (mazes, street grids, long corridors: 2-6 components on most dev
    plans of issue 13), and an agent whose start and goal lie in different pieces can only
    fall back on the ARR-sum order (3.3). Kruskal's rule on the ARR distances: while there are
    several components, the smallest one (ties: lowest label) is joined to another by its
    shortest ARR link. The added edges form a minimum spanning forest between the components,
    so no link longer than needed is added.

    Parameters
    ----------
    graph
        The graph (edges are added in place).
    forbid
        ``(k, k)`` bool: pairs that may not be joined (e.g. edges an agent removed, links whose
        route runs through a boundary it met). None: any pair.
    distances
        ``(k, k)`` ARR distances between the subgoals to link by (e.g. an agent's revalued
        ARR, :meth:`~snap_behav.cognition.arr.OptimalARR.revalued`). None: the graph's own.

    Returns
    -------
    list of (i, j, weight)
        The edges added (``i < j``), in the order added.
    """
    added: list[tuple[int, int, float]] = []
    k = graph.k
    apart: set[int] = set()  # subgoals of components no ARR route leaves (separate areas)
    while k >= 2:
        lab = graph.components()
        n = int(lab.max()) + 1
        sizes = np.bincount(lab, minlength=n).astype(float)
        sizes[[int(lab[a]) for a in apart]] = np.inf
        if n == 1 or not np.isfinite(sizes).any():
            break
        small = int(np.argmin(sizes))
        inside = np.flatnonzero(lab == small)
        d = np.array((graph.distances if distances is None else distances)[inside], dtype=float)
        if distances is None and not np.isfinite(d[:, lab != small]).any():
            # large plans: only d <= tau is known
            d = _link_rows(graph, inside, lab != small, forbid)
        d[:, lab == small] = np.inf
        if forbid is not None:
            d[forbid[inside]] = np.inf
        r, j = divmod(int(np.argmin(d)), k)
        w = float(d[r, j])
        if not math.isfinite(w):
            apart.add(int(inside[0]))
            continue
        i = int(inside[r])
        graph.add_edge(i, j, w)
        added.append((min(i, j), max(i, j), w))
    return added


def spanner_edges(graph: TopologicalGraph, stretch: float,
                  distances: np.ndarray | None = None) -> list[tuple[int, int, float]]:
    """Add edges until no pair of subgoals is more than ``stretch`` times farther apart
    through the graph than by the ARR (in place; the greedy t-spanner of Althöfer et al. 1993).

    The tau rule of 3.5 links only subgoals at most tau apart, and :func:`bridge_components`
    joins what it leaves in pieces by their shortest links. Where a street block or maze
    corridor is longer than tau, the graph stays connected but only the long way round: two
    subgoals 20 m apart along a street can lie 80 m apart through the graph, and an agent whose
    way ahead is closed plans round the wrong block. Pairs are taken in increasing ARR distance
    ``d`` (ties: lower ``i``, then lower ``j``); a pair whose graph distance exceeds
    ``stretch * d`` gets an edge of weight ``d`` (the remembered route), and graph distances are
    brought up to date. Every pair then has a graph route at most ``stretch`` times its ARR
    distance, and no edge is added that a shorter one made unnecessary.

    Parameters
    ----------
    graph
        The graph (edges are added in place).
    stretch
        The largest allowed ratio of graph to ARR distance (> 1).
    distances
        ``(k, k)`` ARR distances to use (e.g. an agent's revalued ones); default the graph's
        own (``inf`` beyond tau on large plans: those pairs get no edge).

    Returns
    -------
    list of (i, j, weight)
        The added edges, in the order added.

    Raises
    ------
    ValueError
        ``stretch`` not above 1, or ``distances`` of the wrong shape.
    """
    if not (isinstance(stretch, (int, float)) and stretch > 1.0):
        raise ValueError(f"spanner_edges: stretch: expected a number above 1, got {stretch!r}")
    k = graph.k
    d = np.asarray(graph.distances if distances is None else distances, dtype=float)
    if d.shape != (k, k):
        raise ValueError(f"spanner_edges: distances: expected ({k}, {k}), got {d.shape}")
    if k < 2:
        return []
    # all-pairs graph distances (Floyd-Warshall, k is small: tens to a few hundred subgoals)
    G = np.full((k, k), np.inf)
    np.fill_diagonal(G, 0.0)
    for i, j, w in graph.edges:
        G[i, j] = G[j, i] = min(G[i, j], w)
    for m in range(k):
        G = np.minimum(G, G[:, m : m + 1] + G[m : m + 1, :])
    ii, jj = np.triu_indices(k, 1)
    w = d[ii, jj]
    fin = np.isfinite(w) & (w > 0)
    ii, jj, w = ii[fin], jj[fin], w[fin]
    order = np.lexsort((jj, ii, w))
    added = []
    for n in order.tolist():
        i, j, dij = int(ii[n]), int(jj[n]), float(w[n])
        if G[i, j] <= stretch * dij + 1e-9:
            continue
        graph.add_edge(i, j, dij)
        added.append((i, j, dij))
        G = np.minimum(G, np.minimum(G[:, i : i + 1] + dij + G[j : j + 1, :],
                                     G[:, j : j + 1] + dij + G[i : i + 1, :]))
    return added
