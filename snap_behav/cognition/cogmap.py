"""The agent's cognitive map in one object: SR-derived subgoals, the ARR and the subgoal graph.

:func:`build_cognitive_map` is the agent's one entry point (paper 3.1-3.5). With no experience
given it builds the "optimal" map of the behavioural study (paper 5): SR of the random walk on the
whole free grid and the optimal ARR from geodesic distances. With a replay buffer's transitions
and an incremental :class:`~snap_behav.cognition.arr.ARR`, it builds the map an exploring agent
has at the end of an episode (Algorithm 1, lines 14-24).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from snap_behav.cognition.arr import ARR, ARR_LAMBDA, OptimalARR
from snap_behav.cognition.subgoals import Subgoals, discover_subgoals
from snap_behav.cognition.topograph import Route, TopologicalGraph
from snap_behav.spatial.grid import GridMap

__all__ = ["CognitiveMap", "CognitiveMapConfig", "build_cognitive_map"]


@dataclass(frozen=True)
class CognitiveMapConfig:
    """Parameters of the cognitive map; defaults from the paper where it states them.

    Attributes
    ----------
    k
        Number of subgoals (3.4: 10 Four Room, 10 Ant Maze, 16 DeepMind). Default 16 (DeepMind,
        the behavioural-study layout).
    gamma
        SR discount (Eq. 4). The paper does not state it; 0.95 (horizon ~20 steps).
    lam
        ARR lambda of Eq. 1, per metre (3.1.1: lambda = 0.1).
    tau
        Graph edge rule (3.5): a threshold in metres (the paper's rule; it does not state the
        value, :data:`~snap_behav.cognition.topograph.DEFAULT_TAU` = 16 m suits DeepMind),
        ``"auto"`` (default: relative neighbourhood graph in ARR distance, no parameter) or
        ``"los"`` (line of sight and a near-straight ARR route).
    method
        ``"sr-entropy"`` (3.4, the paper's) or ``"sr-options"`` (Ramesh et al. 2019).
    seed
        K-means++ seed.
    embedding_dim
        Cluster this many leading eigenvectors of M instead of the full SR rows (None: full rows
        for small grids, 32 for large ones).
    """

    k: int = 16
    gamma: float = 0.95
    lam: float = ARR_LAMBDA
    tau: float | Literal["auto", "los"] = "auto"
    method: str = "sr-entropy"
    seed: int = 0
    embedding_dim: int | None = None


@dataclass(frozen=True, eq=False)
class CognitiveMap:
    """Subgoals, ARR and topological graph of one grid.

    Attributes
    ----------
    grid, config, subgoals, arr, graph
        As built by :func:`build_cognitive_map`.
    """

    grid: GridMap
    config: CognitiveMapConfig
    subgoals: Subgoals
    arr: ARR | OptimalARR
    graph: TopologicalGraph

    def plan(self, start_xy, goal_xy) -> Route:
        """Route from ``start_xy`` to ``goal_xy`` through the subgoal graph (3.5)."""
        return self.graph.plan(start_xy, goal_xy)

    def arr_value(self, xy: np.ndarray, target_xy) -> np.ndarray:
        """ARR ``D[s, target]`` for world points ``xy`` (``(m, 2)``) and one target point.

        ``phi(s) = D[s, target]`` is the potential of the Eq. 8 shaping term: the reward for a
        step is ``phi(s') - phi(s)`` (positive when getting closer). Points off the free grid get
        0.
        """
        xy = np.atleast_2d(np.asarray(xy, dtype=float))
        target = int(self.grid.state_of_xy(np.asarray(target_xy, dtype=float)[None, :])[0])
        if target < 0:
            raise ValueError(f"arr_value: target {list(target_xy)} is not on a free cell")
        s = self.grid.state_of_xy(xy)
        out = np.zeros(len(xy))
        ok = s >= 0
        if ok.any():
            out[ok] = np.asarray(self.arr.distance([target], s[ok])).ravel()
            out[ok] = np.exp(-self.arr.lam * out[ok])
        return out

    def arr_distance(self, a_xy, b_xy) -> float:
        """ARR distance (m) between two world points (``inf`` if never experienced)."""
        s = self.grid.state_of_xy(np.stack([np.asarray(a_xy, float), np.asarray(b_xy, float)]))
        if (s < 0).any():
            raise ValueError("arr_distance: both points must be on free cells")
        return float(np.asarray(self.arr.distance([s[0]], [s[1]])).ravel()[0])


def build_cognitive_map(grid: GridMap, config: CognitiveMapConfig | None = None, *,
                        transitions: np.ndarray | None = None, visited: np.ndarray | None = None,
                        arr: ARR | OptimalARR | None = None) -> CognitiveMap:
    """Build the cognitive map of ``grid`` (paper 3.1-3.5).

    Parameters
    ----------
    grid
        Occupancy grid (for the behavioural study: the *training* layout).
    config
        Parameters (defaults from the paper).
    transitions
        Replay-buffer transitions ``(m, 2)`` to build the SR from; None = full knowledge (the
        random walk on the whole free grid).
    visited
        States to cluster; default all states, or the states in ``transitions`` when given.
    arr
        The ARR to weigh edges with; None = the optimal ARR of ``grid``.
    """
    config = config or CognitiveMapConfig()
    if transitions is not None and visited is None:
        visited = np.unique(np.asarray(transitions, dtype=np.int64))
    subgoals = discover_subgoals(grid, config.k, method=config.method, gamma=config.gamma,
                                 seed=config.seed, visited=visited, transitions=transitions,
                                 embedding_dim=config.embedding_dim)
    arr = arr if arr is not None else OptimalARR(grid, lam=config.lam)
    graph = TopologicalGraph(grid, subgoals.states, arr, tau=config.tau)
    return CognitiveMap(grid=grid, config=config, subgoals=subgoals, arr=arr, graph=graph)
