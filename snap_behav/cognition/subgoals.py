"""SR-entropy subgoal discovery (paper 3.4) and SR-options (Ramesh et al. 2019).

The SR rows of the visited states are clustered with K-means++ into ``k`` clusters (seeded). A
cluster's subgoal is

- ``"sr-entropy"`` (the paper's method): its state whose SR row, taken as a distribution
  ``p = M[s] / sum M[s]``, has the highest entropy ``H(s) = -sum_j p_j ln p_j`` (nats);
- ``"sr-options"`` (Ramesh et al. 2019): its state nearest the cluster centroid.

Tied states (equal within :data:`ENTROPY_TIE`: common, e.g. the two cells across a 2-cell
corridor) are picked among at random with the seed, so a plan turned or mirrored gives the same
distribution of subgoals over seeds (issue 13).

Small state spaces cluster the SR rows themselves. Large ones (more than ``full_rows_limit``
states) cluster the spectral coordinates of ``M`` (:func:`snap_behav.cognition.sr.sr_embedding`)
and compute the row entropies block by block from one sparse factorisation, never holding
``n x n`` numbers.

Plans with more than :data:`LARGE_PLAN_STATES` states (real buildings: 10^5 cells and more) take
the large-plan rule of :class:`LargePlan`: entropies on truncated local windows, each with a
stated error bound (:func:`sr_entropy_windowed`), and mini-batch K-means with few restarts. The
exact path stays the default below the threshold (every shipped plan and every generated one)
and is the reference in the tests.

The work splits in two (issue 18): :func:`sr_features` (SR, entropies, embedding) depends on the
plan and ``gamma`` only and is computed once; :func:`cluster_subgoals` (K-means++ and the pick)
runs once per seed. :func:`discover_subgoals` is the two in one call.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from snap_behav.cognition.sr import (
    SRSolver,
    adjacency_from_buffer,
    sr_embedding,
    transition_matrix,
)
from snap_behav.spatial.grid import GridMap

__all__ = ["LARGE_PLAN_STATES", "METHODS", "LargePlan", "SRFeatures", "Subgoals",
           "cluster_subgoals", "discover_subgoals", "entropy_bound", "sr_entropy",
           "sr_entropy_all", "sr_entropy_windowed", "sr_features", "subgoal_count"]

METHODS = ("sr-entropy", "sr-options")
#: Above this many states, cluster spectral coordinates instead of the full SR rows.
FULL_ROWS_LIMIT = 4000
#: Default number of leading eigenvectors of M clustered on large layouts.
EMBEDDING_DIM = 32
#: Entropies closer than this count as tied. A tie is broken at random with the map's seed
#: (:func:`cluster_subgoals`), not by the lowest state id: state ids follow the plan's raster
#: order, so the lowest id is the bottom-left cell of a tie in one orientation and another cell
#: in the turned plan (issue 13: on DeepMind half of the 32 clusters' picks are exact ties
#: between the two cells across a 2-cell corridor, and every map of the turned plan took the
#: other cell).
ENTROPY_TIE = 1e-9
#: Second entropy word of the tie-breaking generator (``default_rng([seed, TIE_STREAM])``),
#: so its draws are not K-means++'s.
TIE_STREAM = 0x7469
#: Above this many states a plan takes the large-plan rule (:class:`LargePlan`). Every shipped
#: plan and every generated one (at most 6,000 m^2 at 1 m cells) stays on the exact path.
LARGE_PLAN_STATES = 6000


def subgoal_count(n_free: int) -> int:
    """Subgoals for a grid of ``n_free`` free cells (``k = "auto"`` of
    :class:`~snap_behav.cognition.cogmap.CognitiveMapConfig`): one per ~40 free cells, at least
    32 (DeepMind: 599 cells -> 32; FEP stand-in: 1964 -> 49).

    Large plans (more than :data:`LARGE_PLAN_STATES` = 6,000 cells, issue 18) grow k like the
    square root of the cells from where the linear rule stops, ``k = 150 sqrt(n / 6000)``
    (10k cells: 194, 40k: 387, 160k: 775, 500k: 1,369): on a building's floor the subgoals then
    sit about 2-4 m farther apart than in a small plan instead of K-means and the graph growing
    with ``k x n``.

    Examples
    --------
    >>> from snap_behav.cognition.subgoals import subgoal_count
    >>> subgoal_count(599), subgoal_count(1964), subgoal_count(10_000)
    (32, 49, 194)
    """
    if n_free > LARGE_PLAN_STATES:
        return int(round(LARGE_PLAN_STATES / 40 * (n_free / LARGE_PLAN_STATES) ** 0.5))
    return max(32, int(round(n_free / 40)))


@dataclass(frozen=True)
class LargePlan:
    """The large-plan rule of subgoal discovery (issue 18), for plans above ``states`` states.

    Attributes
    ----------
    states
        Threshold: more states than this take the rule (:data:`LARGE_PLAN_STATES`).
    window_radius
        Entropy windows reach this many cells beyond their tile (:func:`sr_entropy_windowed`).
        The discounted walk (gamma = 0.95) rarely gets that far: on rooms-and-doors plans the
        missing mass is below 3e-5 of a row at 24 cells and the entropy error below 3e-4 nats.
    window_tile
        States solved together: a ``tile x tile`` block of cells shares one window.
    n_init
        K-means++ restarts (the exact path: 10).
    batch_size
        Mini-batch size of :class:`sklearn.cluster.MiniBatchKMeans`.
    """

    states: int = LARGE_PLAN_STATES
    window_radius: int = 24
    window_tile: int = 32
    n_init: int = 3
    batch_size: int = 4096

    def applies(self, n_states: int) -> bool:
        """Whether a plan of ``n_states`` states takes the rule."""
        return n_states > self.states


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


def entropy_bound(missing: np.ndarray, entropy: np.ndarray, total: float, n_states: int
                  ) -> np.ndarray:
    """Bound on ``|H(M[s] / S) - H(a / A)|`` when a truncated row ``a`` misses mass ``B``.

    The true row is ``M[s] = a + b`` with ``b >= 0``, ``sum b = B = S - A`` and ``S = 1/(1-gamma)``
    (Eq. 4: every SR row sums to ``S``). With ``eps = B / S``, ``p = (1 - eps) q_a + eps q_b`` is a
    mixture of the two normalised parts, and concavity of the entropy with the mixture bound
    ``H(p) <= (1 - eps) H(q_a) + eps H(q_b) + h(eps)`` (``h`` the binary entropy,
    ``H(q_b) <= ln n``) give

        -eps H(q_a) <= H(p) - H(q_a) <= eps (ln n - H(q_a)) + h(eps).

    Parameters
    ----------
    missing
        ``B`` per row (clipped at 0: round-off).
    entropy
        ``H(q_a)`` per row (nats).
    total
        ``S``, the full row sum ``1 / (1 - gamma)``.
    n_states
        ``n``, the states a row can spread over.

    Returns
    -------
    ndarray
        The larger of the two sides, per row (nats); 0 where nothing is missing.
    """
    eps = np.clip(np.asarray(missing, dtype=float) / total, 0.0, 1.0)
    h = np.asarray(entropy, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        binary = -eps * np.log(eps) - (1 - eps) * np.log1p(-eps)
    binary = np.where((eps > 0) & (eps < 1), binary, 0.0)
    up = eps * (np.log(max(n_states, 1)) - h) + binary
    return np.maximum(eps * h, up)


def sr_entropy_windowed(grid: GridMap, T: sp.spmatrix, gamma: float = 0.95, *,
                        radius: int = 24, tile: int = 32) -> tuple[np.ndarray, np.ndarray]:
    """SR entropy of every state from truncated local windows, with an error bound per state.

    The grid is cut into ``tile x tile`` blocks of cells. For each block, the SR of the walk
    *killed on leaving* the window (the block grown by ``radius`` cells on every side) is
    ``M_W = K_W^-1 Deg_W`` with ``K_W = Deg_W - gamma A_W`` the window's rows and columns of
    ``K = Deg - gamma A`` (Eq. 4-5 with ``T`` restricted to the window, degrees of the whole
    plan). The killed walk's rows are elementwise below the true ones and differ only by what
    the walk does after leaving the window, so the missing mass of a row is exactly
    ``B = 1/(1-gamma) - sum_j M_W[s, j]`` (the issue's bound) and :func:`entropy_bound` turns it
    into a bound in nats. A walk needs ~``radius^2`` steps to leave, the discount keeps ~20: the
    missing mass falls like ``exp(-0.37 radius)``.

    Cost: one block-banded solve (:class:`~snap_behav.cognition.banded.BandedCholesky`) per
    block, ``O((tile + 2 radius)^3)`` per block, linear in the plan's size; memory one window.

    Parameters
    ----------
    grid
        The plan; its free cells are the states (their grid neighbourhood bounds a walk's reach).
    T
        Reversible transition matrix between neighbouring cells
        (:func:`~snap_behav.cognition.sr.is_reversible`).
    gamma
        Discount (Eq. 4).
    radius, tile
        Window margin and block side, in cells.

    Returns
    -------
    entropy, bound
        ``(n,)`` entropies (nats) of the truncated rows and their error bounds
        (``|H - H_exact| <= bound``).
    """
    from snap_behav.cognition.banded import BandedCholesky

    gamma = float(gamma)
    T = sp.csr_matrix(T)
    a = (T != 0).astype(float).tocsr()
    deg = np.asarray(a.sum(axis=1)).ravel()
    K = (sp.diags(deg) - gamma * a).tocsr()
    n = grid.n_free
    if K.shape != (n, n):
        raise ValueError(f"T: expected ({n}, {n}) for the grid's states, got {K.shape}")
    idx = grid.state_index
    rows, cols = grid.shape
    total = 1.0 / (1.0 - gamma)
    entropy = np.zeros(n)
    missing = np.zeros(n)
    for r0 in range(0, rows, tile):
        for c0 in range(0, cols, tile):
            here = idx[r0:r0 + tile, c0:c0 + tile]
            here = here[here >= 0]
            if len(here) == 0:
                continue
            win = idx[max(0, r0 - radius):r0 + tile + radius,
                      max(0, c0 - radius):c0 + tile + radius]
            win = np.sort(win[win >= 0])
            pos = np.searchsorted(win, here)
            x = BandedCholesky(K[win][:, win]).solve_units(pos)
            x *= deg[win][:, None]
            missing[here] = total - x.sum(axis=0)
            entropy[here] = _entropy_inplace(x, axis=0)
    return entropy, entropy_bound(missing, entropy, total, n)


@dataclass(frozen=True)
class SRFeatures:
    """The seed-independent half of subgoal discovery: entropies and clustering features.

    Attributes
    ----------
    members
        ``(m,)`` state ids clustered.
    features
        ``(m, d)`` what K-means clusters: the members' SR rows (small plans) or their spectral
        coordinates.
    entropy
        ``(n_states,)`` SR entropy (nats) of every state.
    entropy_bound
        ``(n_states,)`` bound on each entropy's error (0 on the exact routes).
    route
        ``"rows"``, ``"embedding"`` (exact entropies) or ``"window"`` (windowed entropies).
    large
        Whether the large-plan rule applies (mini-batch K-means, :class:`LargePlan`).
    """

    members: np.ndarray
    features: np.ndarray
    entropy: np.ndarray
    entropy_bound: np.ndarray
    route: str
    large: bool = False


def sr_features(grid: GridMap, gamma: float = 0.95, visited: np.ndarray | None = None, *,
                T: sp.spmatrix | None = None, transitions: np.ndarray | None = None,
                embedding_dim: int | None = None, full_rows_limit: int = FULL_ROWS_LIMIT,
                block: int = 512, entropy: str = "auto",
                large: LargePlan | None = None) -> SRFeatures:
    """SR, entropies and clustering features of a plan: everything but the seed (paper 3.4).

    Parameters
    ----------
    grid, gamma, visited, T, transitions, embedding_dim, full_rows_limit, block
        As in :func:`discover_subgoals`.
    entropy
        ``"auto"`` (windowed where the large-plan rule applies, else exact), ``"exact"`` or
        ``"window"``.
    large
        The large-plan rule (default :class:`LargePlan()`).
    """
    if entropy not in ("auto", "exact", "window"):
        raise ValueError(f"entropy: expected 'auto', 'exact' or 'window', got {entropy!r}")
    large = large or LargePlan()
    n = grid.n_free
    if T is None:
        T = transition_matrix(adjacency_from_buffer(n, transitions)) if transitions is not None \
            else transition_matrix(grid)
    if visited is None:
        members = np.arange(n)
    else:
        v = np.asarray(visited)
        members = np.flatnonzero(v) if v.dtype == bool else np.unique(v.astype(np.int64))
    is_large = large.applies(n)
    use_rows = embedding_dim is None and n <= full_rows_limit
    if use_rows and entropy != "window":
        M = SRSolver(T, gamma).rows(np.arange(n))
        ent = sr_entropy(M)
        return SRFeatures(members, M[members], ent, np.zeros(n), "rows", is_large)
    if use_rows:
        coords = SRSolver(T, gamma).rows(np.arange(n))
    else:
        coords, _ = sr_embedding(T, gamma, embedding_dim or EMBEDDING_DIM)
    windowed = entropy == "window" or (entropy == "auto" and is_large)
    if windowed:
        ent, bound = sr_entropy_windowed(grid, T, gamma, radius=large.window_radius,
                                         tile=large.window_tile)
        return SRFeatures(members, coords[members], ent, bound, "window", is_large)
    ent = sr_entropy_all(T, gamma, block=block)
    return SRFeatures(members, coords[members], ent, np.zeros(n), "embedding", is_large)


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
    entropy_bound
        ``(n_states,)`` bound on each entropy's error (nats; zeros on the exact path, see
        :func:`sr_entropy_windowed`); None when not known.
    """

    states: np.ndarray
    xy: np.ndarray
    cells: np.ndarray
    labels: np.ndarray
    entropy: np.ndarray
    method: str
    entropy_bound: np.ndarray | None = None

    def __len__(self) -> int:
        return len(self.states)

    @property
    def clusters(self) -> np.ndarray:
        """Cluster id of each subgoal."""
        return self.labels[self.states]


def _pick_max(v: np.ndarray, candidates: np.ndarray, u: float | None = None) -> int:
    """The candidate with the largest ``v`` (aligned with ``candidates``).

    Near-ties (within :data:`ENTROPY_TIE`): the tied candidate at position ``floor(u * m)`` of
    the ``m`` tied ones in state-id order, ``u`` uniform in [0, 1): each tied cell is picked
    with probability ``1 / m`` whatever the order of the plan's cells (a turned plan numbers
    them otherwise). ``u`` None: the lowest id.
    """
    top = np.flatnonzero(v >= v.max() - ENTROPY_TIE)
    if len(top) == 1:
        return int(candidates[top[0]])
    tied = np.sort(candidates[top])
    if u is None:
        return int(tied[0])
    return int(tied[min(int(u * len(tied)), len(tied) - 1)])


def discover_subgoals(grid: GridMap, k: int, method: str = "sr-entropy", gamma: float = 0.95,
                      seed: int = 0, visited: np.ndarray | None = None, *,
                      T: sp.spmatrix | None = None, transitions: np.ndarray | None = None,
                      embedding_dim: int | None = None, full_rows_limit: int = FULL_ROWS_LIMIT,
                      n_init: int = 10, block: int = 512, entropy: str = "auto",
                      kmeans: str = "auto", large: LargePlan | None = None) -> Subgoals:
    """Discover ``k`` subgoals from the SR (paper 3.4, Algorithm 1 lines 20-23).

    :func:`sr_features` followed by :func:`cluster_subgoals`; to try several seeds on one plan,
    call the two directly (the features do not depend on the seed).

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
        Seed of K-means++ (``random_state``) and of the pick among tied states
        (:data:`ENTROPY_TIE`: one of them at random, not the lowest id).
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
        K-means++ restarts (best inertia kept) on the exact path.
    block
        SR rows solved per block on the large route.
    entropy
        ``"auto"``, ``"exact"`` or ``"window"`` (:func:`sr_features`).
    kmeans
        ``"auto"`` (mini-batch where the large-plan rule applies), ``"full"`` or ``"minibatch"``
        (:func:`cluster_subgoals`).
    large
        The large-plan rule (default :class:`LargePlan()`).

    Raises
    ------
    ValueError
        Unknown method, ``k`` < 1 or more than the visited states.
    """
    if method not in METHODS:
        raise ValueError(f"method: expected one of {METHODS}, got {method!r}")
    n_members = grid.n_free if visited is None else len(
        np.flatnonzero(visited) if np.asarray(visited).dtype == bool else np.unique(visited))
    if not 1 <= k <= n_members:
        raise ValueError(f"k: expected 1 <= k <= {n_members} (states to cluster), got {k}")
    feats = sr_features(grid, gamma, visited, T=T, transitions=transitions,
                        embedding_dim=embedding_dim, full_rows_limit=full_rows_limit, block=block,
                        entropy=entropy, large=large)
    return cluster_subgoals(grid, feats, k, method=method, seed=seed, n_init=n_init,
                            kmeans=kmeans, large=large)


def cluster_subgoals(grid: GridMap, feats: SRFeatures, k: int, method: str = "sr-entropy",
                     seed: int = 0, n_init: int = 10, kmeans: str = "auto",
                     large: LargePlan | None = None) -> Subgoals:
    """The seeded half of subgoal discovery: K-means++ on the features, one pick per cluster.

    Parameters
    ----------
    grid
        The plan the features were computed on.
    feats
        :func:`sr_features` of the plan.
    k, method, seed, n_init
        As in :func:`discover_subgoals`.
    kmeans
        ``"full"`` (:class:`sklearn.cluster.KMeans`, ``n_init`` restarts), ``"minibatch"``
        (:class:`sklearn.cluster.MiniBatchKMeans`, ``large.n_init`` restarts, batches of
        ``large.batch_size``) or ``"auto"`` (mini-batch where the large-plan rule applies).
    large
        The large-plan rule (default :class:`LargePlan()`).
    """
    if method not in METHODS:
        raise ValueError(f"method: expected one of {METHODS}, got {method!r}")
    if kmeans not in ("auto", "full", "minibatch"):
        raise ValueError(f"kmeans: expected 'auto', 'full' or 'minibatch', got {kmeans!r}")
    members = feats.members
    if not 1 <= k <= len(members):
        raise ValueError(f"k: expected 1 <= k <= {len(members)} (states to cluster), got {k}")
    large = large or LargePlan()
    # scikit-learn is imported here, not with the module: a run whose maps come from the disk
    # cache never clusters, and the import costs a new process ~1.5 CPU-s (issue 18)
    if kmeans == "minibatch" or (kmeans == "auto" and feats.large):
        from sklearn.cluster import MiniBatchKMeans

        km = MiniBatchKMeans(n_clusters=k, init="k-means++", n_init=large.n_init,
                             random_state=seed, batch_size=large.batch_size)
    else:
        from sklearn.cluster import KMeans

        km = KMeans(n_clusters=k, init="k-means++", n_init=n_init, random_state=seed)
    features = feats.features
    lab = km.fit_predict(features)
    entropy = feats.entropy
    labels = np.full(grid.n_free, -1, dtype=np.int64)
    labels[members] = lab
    # members in cluster order (one stable sort, not k scans of the labels)
    order = np.argsort(lab, kind="stable")
    bounds = np.searchsorted(lab[order], np.arange(k + 1))
    chosen = []
    # one uniform per cluster, drawn whether or not its pick is a tie (ENTROPY_TIE)
    ties = np.random.default_rng([seed, TIE_STREAM]).random(k)
    for c in range(k):
        idx = order[bounds[c]:bounds[c + 1]]
        if len(idx) == 0:  # mini-batch K-means can leave a cluster empty
            continue
        if method == "sr-entropy":
            chosen.append(_pick_max(entropy[members[idx]], members[idx], ties[c]))
        else:
            d = ((features[idx] - km.cluster_centers_[c]) ** 2).sum(axis=1)
            chosen.append(_pick_max(-d, members[idx], ties[c]))
    states = np.asarray(chosen, dtype=np.int64)
    return Subgoals(states=states, xy=grid.xy_of_state(states), cells=grid.free_cells[states],
                    labels=labels, entropy=entropy, method=method,
                    entropy_bound=feats.entropy_bound)
