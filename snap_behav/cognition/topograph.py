"""The topological graph of subgoals and the high-level planner (paper 3.5, fallback of 3.3).

Nodes are the subgoals. An undirected edge joins subgoals ``i`` and ``j`` with weight
``d(i, j) = -ln(D[i, j]) / lambda`` (the ARR distance, m) when the edge rule holds:

- numeric ``tau`` (the paper's rule): ``d(i, j) <= tau``;
- ``tau="auto"`` (ours, no tuning): the straight segment between the two cells is free (line of
  sight) and ``d(i, j) <= AUTO_FACTOR * |x_i - x_j|``, i.e. the experienced route between them is
  nearly straight. ``AUTO_FACTOR = 1.1`` covers the 8-connected grid metric, which overestimates a
  straight line by up to 8.2 %.

Planning joins the start and the goal as temporary nodes under the same rule and runs Dijkstra.
When no path exists, the route is the subgoals in descending ARR-sum order, then the goal (3.3).
Edges can be removed (a blocked edge, reward-prediction error past its threshold) and the route
replanned.
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from snap_behav.spatial.grid import GridMap
from snap_behav.spatial.paths import line_of_sight

__all__ = ["AUTO_FACTOR", "DEFAULT_TAU", "ARRLike", "Route", "TopologicalGraph"]

#: Default numeric tau (m). The paper does not state it; see docs/architecture.md for how it was
#: chosen (the connectivity sweep of benchmarks/ and the report).
DEFAULT_TAU = 12.0
#: Detour factor allowed by the ``auto`` rule.
AUTO_FACTOR = 1.1


class ARRLike(Protocol):
    """What the graph needs from an ARR (:class:`~snap_behav.cognition.arr.ARR` or
    :class:`~snap_behav.cognition.arr.OptimalARR`)."""

    def distance(self, a, b): ...  # noqa: D102

    def sums(self, states): ...  # noqa: D102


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
        Edge threshold in metres, or ``"auto"``.
    """

    def __init__(self, grid: GridMap, states: Sequence[int] | np.ndarray, arr: ARRLike,
                 tau: float | str = DEFAULT_TAU) -> None:
        if not (tau == "auto" or (isinstance(tau, (int, float)) and tau > 0)):
            raise ValueError(f"tau: expected a positive distance in metres or 'auto', got {tau!r}")
        self.grid = grid
        self.states = np.asarray(states, dtype=np.int64)
        self.xy = grid.xy_of_state(self.states) if len(self.states) else np.zeros((0, 2))
        self.arr = arr
        self.tau = tau
        k = len(self.states)
        self._dist = np.asarray(arr.distance(self.states, self.states), dtype=float) if k else \
            np.zeros((0, 0))
        self._adj: dict[int, dict[int, float]] = {i: {} for i in range(k)}
        for i in range(k):
            for j in range(i + 1, k):
                w = self._dist[i, j]
                if self.edge_rule(self.xy[i], self.xy[j], w):
                    self._adj[i][j] = self._adj[j][i] = float(w)
        self._sums = np.asarray(arr.sums(self.states), dtype=float) if k else np.zeros(0)

    # --- the edge rule -----------------------------------------------------------------------
    def edge_rule(self, a_xy: np.ndarray, b_xy: np.ndarray, d: float) -> bool:
        """Whether two points ``d`` metres apart in ARR distance are joined by an edge."""
        if not math.isfinite(d):
            return False
        if self.tau == "auto":
            straight = float(np.hypot(*(np.asarray(b_xy) - np.asarray(a_xy))))
            return d <= AUTO_FACTOR * straight + 1e-9 and line_of_sight(self.grid, a_xy, b_xy)
        return d <= float(self.tau)

    # --- structure ---------------------------------------------------------------------------
    @property
    def k(self) -> int:
        return len(self.states)

    @property
    def edges(self) -> list[tuple[int, int, float]]:
        """``(i, j, weight)`` with ``i < j``."""
        return [(i, j, w) for i, nb in self._adj.items() for j, w in nb.items() if i < j]

    def neighbours(self, i: int) -> dict[int, float]:
        return dict(self._adj[i])

    def remove_edge(self, a: int, b: int) -> bool:
        """Remove the edge between subgoals ``a`` and ``b`` (both directions). Returns whether
        it existed. Later plans never use it (paper 3.5)."""
        had = b in self._adj.get(a, {})
        self._adj.get(a, {}).pop(b, None)
        self._adj.get(b, {}).pop(a, None)
        return had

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
        start_edges = self._terminal_edges(start_xy, s_state)
        goal_edges = self._terminal_edges(goal_xy, g_state)
        direct = float(np.asarray(self.arr.distance([s_state], [g_state])).ravel()[0])
        S, G = -1, -2
        adj = {i: dict(nb) for i, nb in self._adj.items()}
        adj[S] = dict(start_edges)
        adj[G] = dict(goal_edges)
        for i, w in start_edges.items():
            adj[i][S] = w
        for i, w in goal_edges.items():
            adj[i][G] = w
        if self.edge_rule(start_xy, goal_xy, direct):
            adj[S][G] = adj[G][S] = direct
        dist = {S: 0.0}
        prev: dict[int, int] = {}
        heap = [(0.0, S)]
        done = set()
        while heap:
            d, u = heapq.heappop(heap)
            if u in done:
                continue
            done.add(u)
            if u == G:
                break
            for v, w in adj[u].items():
                nd = d + w
                if nd < dist.get(v, math.inf):
                    dist[v] = nd
                    prev[v] = u
                    heapq.heappush(heap, (nd, v))
        if G in dist:
            path = [G]
            while path[-1] != S:
                path.append(prev[path[-1]])
            path.reverse()
            inner = [int(p) for p in path[1:-1]]
            wp = np.vstack([self.xy[inner].reshape(-1, 2), goal_xy[None, :]])
            return Route(("start", *inner, "goal"), wp, float(dist[G]), True)
        order = [int(i) for i in np.argsort(-self._sums, kind="stable")]
        wp = np.vstack([self.xy[order].reshape(-1, 2), goal_xy[None, :]])
        return Route(("start", *order, "goal"), wp, math.inf, False)

    def connects(self, start_xy: Sequence[float], goal_xy: Sequence[float]) -> bool:
        """Whether a path exists from start to goal through the graph."""
        return self.plan(start_xy, goal_xy).connected
