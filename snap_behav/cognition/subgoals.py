"""SR-entropy subgoal discovery (paper 3.4) and SR-options (Ramesh et al. 2019).

The SR rows of the visited states are clustered with K-means++ into ``k`` clusters (seeded). A
cluster's subgoal is

- ``"sr-entropy"`` (the paper's method): its state whose SR row, taken as a distribution
  ``p = M[s] / sum M[s]``, has the highest entropy ``H(s) = -sum_j p_j ln p_j`` (nats);
- ``"sr-options"`` (Ramesh et al. 2019): its state nearest the cluster centroid.

Small state spaces cluster the SR rows themselves. Large ones (more than ``full_rows_limit``
states) cluster the spectral coordinates of ``M`` (:func:`snap_behav.cognition.sr.sr_embedding`)
and compute the row entropies block by block from one sparse factorisation, never holding
``n x n`` numbers.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from sklearn.cluster import KMeans

from snap_behav.cognition.sr import (
    SRSolver,
    adjacency_from_buffer,
    sr_embedding,
    transition_matrix,
)
from snap_behav.spatial.grid import GridMap

__all__ = ["METHODS", "Subgoals", "discover_subgoals", "sr_entropy", "sr_entropy_all"]

METHODS = ("sr-entropy", "sr-options")
#: Above this many states, cluster spectral coordinates instead of the full SR rows.
FULL_ROWS_LIMIT = 4000
#: Default number of leading eigenvectors of M clustered on large layouts.
EMBEDDING_DIM = 32
#: Entropies closer than this count as tied; ties go to the lowest state id (reproducibility).
ENTROPY_TIE = 1e-9


def sr_entropy(M_rows: np.ndarray) -> np.ndarray:
    """Entropy (nats) of each SR row taken as a distribution (paper 3.4).

    Parameters
    ----------
    M_rows
        ``(m, n)`` nonnegative SR rows (or one ``(n,)`` row).

    Returns
    -------
    ndarray
        ``(m,)`` entropies ``H = -sum_j p_j ln p_j`` with ``p = row / row.sum()``, computed as
        ``ln S - (1/S) sum_j m_j ln m_j`` (``S`` the row sum; ``0 ln 0 = 0``).
    """
    m = np.array(M_rows, dtype=np.result_type(np.asarray(M_rows).dtype, np.float32), ndmin=2)
    return _entropy_inplace(m)


def _entropy_inplace(m: np.ndarray, axis: int = 1) -> np.ndarray:
    """:func:`sr_entropy` along ``axis`` that overwrites ``m`` (a scratch block) to save passes."""
    tiny = np.finfo(m.dtype).tiny  # round-off can leave zeros or tiny negatives: tiny ln tiny ~ 0
    np.maximum(m, tiny, out=m)
    total = m.sum(axis=axis, dtype=np.float64)
    spec = "ij,ij->i" if axis == 1 else "ij,ij->j"
    mlogm = np.einsum(spec, m, np.log(m), dtype=np.float64)  # float64 sum: ~1e-7 from float32
    return np.log(total) - mlogm / total


def sr_entropy_all(T: sp.spmatrix, gamma: float = 0.95, block: int = 256,
                   dtype: type = np.float64, solver: SRSolver | None = None) -> np.ndarray:
    """SR entropy of every state, block by block (``block x n`` numbers at a time).

    Parameters
    ----------
    T, gamma
        Transition matrix and discount.
    block
        Rows solved per block.
    dtype
        Precision of the banded solve (see :class:`~snap_behav.cognition.sr.SRSolver`);
        float32 entropies are within ~1e-6 nats of float64 ones (default float64: exact picks).
    solver
        A ready solver (its ``dtype`` wins).
    """
    solver = solver or SRSolver(T, gamma, dtype=dtype)
    out = np.empty(solver.n)
    order = solver.order
    for i in range(0, solver.n, block):
        states = order[i:i + block]
        out[states] = _entropy_inplace(solver.columns(states), axis=0)
    return out


@dataclass(frozen=True)
class Subgoals:
    """Discovered subgoals (paper 3.4).

    Attributes
    ----------
    states
        ``(k,)`` state ids of the subgoals, ordered by cluster.
    xy
        ``(k, 2)`` world centres of the subgoal cells (m).
    cells
        ``(k, 2)`` (row, col) of the subgoal cells.
    labels
        ``(n_states,)`` cluster of every state, -1 for states not clustered (unvisited).
    entropy
        ``(n_states,)`` SR entropy (nats) of every state.
    method
        ``"sr-entropy"`` or ``"sr-options"``.
    """

    states: np.ndarray
    xy: np.ndarray
    cells: np.ndarray
    labels: np.ndarray
    entropy: np.ndarray
    method: str

    def __len__(self) -> int:
        return len(self.states)

    @property
    def clusters(self) -> np.ndarray:
        """Cluster id of each subgoal."""
        return self.labels[self.states]


def _pick_max(v: np.ndarray, candidates: np.ndarray) -> int:
    """The candidate with the largest ``v`` (aligned with ``candidates``); near-ties: lowest id."""
    top = np.flatnonzero(v >= v.max() - ENTROPY_TIE)
    return int(candidates[top].min())


def discover_subgoals(grid: GridMap, k: int, method: str = "sr-entropy", gamma: float = 0.95,
                      seed: int = 0, visited: np.ndarray | None = None, *,
                      T: sp.spmatrix | None = None, transitions: np.ndarray | None = None,
                      embedding_dim: int | None = None, full_rows_limit: int = FULL_ROWS_LIMIT,
                      n_init: int = 10, block: int = 512) -> Subgoals:
    """Discover ``k`` subgoals from the SR (paper 3.4, Algorithm 1 lines 20-23).

    Parameters
    ----------
    grid
        Occupancy grid; its free cells are the states.
    k
        Number of clusters / subgoals (paper: 10 Four Room, 10 Ant Maze, 16 DeepMind).
    method
        ``"sr-entropy"`` (max-entropy state per cluster) or ``"sr-options"`` (state nearest the
        centroid).
    gamma
        SR discount (Eq. 4); the paper does not state it, 0.95 is our default.
    seed
        Seed of K-means++ (``random_state``).
    visited
        State ids (or a bool mask) to cluster; default all states (full knowledge).
    T
        Transition matrix; default the random walk on the whole free grid, or on
        ``transitions`` (replay-buffer pairs) when given.
    transitions
        ``(m, 2)`` replay-buffer transitions to build ``T`` from (Algorithm 1, lines 14-19).
    embedding_dim
        Cluster this many leading eigenvectors of ``M`` instead of the full rows. Default: full
        rows up to ``full_rows_limit`` states, ``EMBEDDING_DIM`` beyond.
    n_init
        K-means++ restarts (best inertia kept).
    block
        SR rows solved per block on the large route.

    Raises
    ------
    ValueError
        Unknown method, ``k`` < 1 or more than the visited states.
    """
    if method not in METHODS:
        raise ValueError(f"method: expected one of {METHODS}, got {method!r}")
    n = grid.n_free
    if T is None:
        T = transition_matrix(adjacency_from_buffer(n, transitions)) if transitions is not None \
            else transition_matrix(grid)
    if visited is None:
        members = np.arange(n)
    else:
        v = np.asarray(visited)
        members = np.flatnonzero(v) if v.dtype == bool else np.unique(v.astype(np.int64))
    if not 1 <= k <= len(members):
        raise ValueError(f"k: expected 1 <= k <= {len(members)} (states to cluster), got {k}")
    use_rows = embedding_dim is None and n <= full_rows_limit
    if use_rows:
        M = SRSolver(T, gamma).rows(np.arange(n))
        entropy = sr_entropy(M)
        features = M[members]
        return _cluster(grid, features, members, entropy, k, method, seed, n_init)
    coords, _ = sr_embedding(T, gamma, embedding_dim or EMBEDDING_DIM)
    entropy = sr_entropy_all(T, gamma, block=block)
    return _cluster(grid, coords[members], members, entropy, k, method, seed, n_init)


def _cluster(grid: GridMap, features: np.ndarray, members: np.ndarray, entropy: np.ndarray,
             k: int, method: str, seed: int, n_init: int) -> Subgoals:
    km = KMeans(n_clusters=k, init="k-means++", n_init=n_init, random_state=seed)
    lab = km.fit_predict(features)
    labels = np.full(grid.n_free, -1, dtype=np.int64)
    labels[members] = lab
    chosen = []
    for c in range(k):
        idx = np.flatnonzero(lab == c)
        if len(idx) == 0:  # pragma: no cover - sklearn keeps clusters non-empty
            continue
        if method == "sr-entropy":
            chosen.append(_pick_max(entropy[members[idx]], members[idx]))
        else:
            d = ((features[idx] - km.cluster_centers_[c]) ** 2).sum(axis=1)
            chosen.append(_pick_max(-d, members[idx]))
    states = np.asarray(chosen, dtype=np.int64)
    return Subgoals(states=states, xy=grid.xy_of_state(states), cells=grid.free_cells[states],
                    labels=labels, entropy=entropy, method=method)
