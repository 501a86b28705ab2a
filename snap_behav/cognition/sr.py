"""Successor representation (paper 3.1.2, Eq. 3-5) of a random walk on grid states.

The transition matrix ``T`` is the row-normalised adjacency of the transitions seen (Algorithm 1,
lines 14-19), or of the whole free grid for the "optimal" agent (section 5). The SR is

    M = sum_t gamma^t T^t = (I - gamma T)^-1            (Eq. 4-5)

and every row of ``M`` sums to ``1 / (1 - gamma)`` when ``T`` is stochastic. States without any
transition (unvisited, or an isolated cell) get a self-loop so that ``T`` stays stochastic; their SR
row is ``e_s / (1 - gamma)`` (entropy 0), i.e. they carry no structure.

For a random walk on an undirected graph, ``T = Deg^-1 A`` with ``A`` symmetric, so
``M = (Deg - gamma A)^-1 Deg`` and ``K = Deg - gamma A`` is symmetric positive definite. Large state
spaces never materialise ``M``: :class:`SRSolver` factorises the sparse ``I - gamma T`` once and
returns SR rows block by block; :func:`sr_embedding` gives the leading eigenvectors of ``M``
(the spectral coordinates used to cluster large layouts, :mod:`snap_behav.cognition.subgoals`).
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator, Sequence

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from snap_behav.spatial.grid import GridMap, grid_adjacency

__all__ = [
    "DENSE_LIMIT",
    "SRSolver",
    "adjacency_from_buffer",
    "adjacency_from_grid",
    "is_reversible",
    "sr_embedding",
    "successor_representation",
    "transition_matrix",
    "transition_matrix_from_buffer",
]

#: Largest state count for which :func:`successor_representation` builds the dense ``M``.
DENSE_LIMIT = 6000


def adjacency_from_grid(grid: GridMap, diagonal: bool = True) -> sp.csr_matrix:
    """Binary symmetric adjacency of the free cells (8-connected, no corner cutting).

    Parameters
    ----------
    grid
        Occupancy grid; state ``i`` is its ``i``-th free cell.
    diagonal
        Include diagonal moves (the agent walks in any heading, paper 3.1).
    """
    adj = grid_adjacency(grid, diagonal=diagonal)
    out = sp.csr_matrix((np.ones(adj.nnz), adj.indices.copy(), adj.indptr.copy()), shape=adj.shape)
    out.sum_duplicates()
    return out


def adjacency_from_buffer(n_states: int, transitions: Iterable[Sequence[int]] | np.ndarray, *,
                          symmetric: bool = True) -> sp.csr_matrix:
    """Binary adjacency ``A[s, s'] = 1`` for every transition ``(s, s')`` seen (Alg. 1, l. 14-17).

    Parameters
    ----------
    n_states
        Number of states (free cells) of the grid.
    transitions
        ``(m, 2)`` pairs ``(s, s')`` of consecutive states from the replay buffer. Self-transitions
        (``s == s'``, a step that stayed in its cell) carry no structure and are dropped.
    symmetric
        Also set ``A[s', s]`` (moves on a grid are reversible). Keeps ``T`` reversible, which the
        large-layout route (:func:`sr_embedding`) needs.

    Raises
    ------
    ValueError
        On a state outside ``[0, n_states)`` or a malformed array.
    """
    if not isinstance(transitions, np.ndarray):
        transitions = list(transitions)
    pairs = np.asarray(transitions, dtype=np.int64)
    if pairs.size == 0:
        return sp.csr_matrix((n_states, n_states))
    if pairs.ndim != 2 or pairs.shape[1] != 2:
        raise ValueError(f"transitions: expected an (m, 2) array of state pairs, got {pairs.shape}")
    if pairs.min() < 0 or pairs.max() >= n_states:
        raise ValueError(f"transitions: states must lie in [0, {n_states}), got "
                         f"[{pairs.min()}, {pairs.max()}]")
    pairs = pairs[pairs[:, 0] != pairs[:, 1]]
    src, dst = pairs[:, 0], pairs[:, 1]
    if symmetric:
        src, dst = np.concatenate([src, dst]), np.concatenate([dst, src])
    a = sp.csr_matrix((np.ones(len(src)), (src, dst)), shape=(n_states, n_states))
    a.sum_duplicates()
    a.data[:] = 1.0
    return a


def transition_matrix(source: GridMap | sp.spmatrix | np.ndarray, *, diagonal: bool = True
                      ) -> sp.csr_matrix:
    """Row-normalised transition matrix ``T = Deg^-1 A`` (Algorithm 1, line 19).

    Parameters
    ----------
    source
        A :class:`GridMap` (the whole free grid: the "optimal" agent's full knowledge) or an
        ``(n, n)`` adjacency (any nonzero counts as an edge; weights are ignored).
    diagonal
        With a grid: include diagonal moves.

    Returns
    -------
    scipy.sparse.csr_matrix
        Stochastic ``(n, n)``; rows without transitions get a self-loop.
    """
    if isinstance(source, GridMap):
        a = adjacency_from_grid(source, diagonal=diagonal)
    else:
        a = sp.csr_matrix(source, dtype=float, copy=True)
        a.eliminate_zeros()
        a.data[:] = 1.0
    deg = np.asarray(a.sum(axis=1)).ravel()
    lonely = np.flatnonzero(deg == 0)
    if len(lonely):
        a = (a + sp.csr_matrix((np.ones(len(lonely)), (lonely, lonely)), shape=a.shape)).tocsr()
        deg[lonely] = 1.0
    return sp.csr_matrix(sp.diags(1.0 / deg) @ a)


def transition_matrix_from_buffer(n_states: int, transitions: Iterable[Sequence[int]] | np.ndarray,
                                  *, symmetric: bool = True) -> sp.csr_matrix:
    """``T`` from a replay buffer of ``(s, s')`` pairs (Algorithm 1, lines 14-19).

    See :func:`adjacency_from_buffer` and :func:`transition_matrix`.
    """
    return transition_matrix(adjacency_from_buffer(n_states, transitions, symmetric=symmetric))


def _check_gamma(gamma: float) -> float:
    gamma = float(gamma)
    if not 0.0 <= gamma < 1.0:
        raise ValueError(f"gamma: expected a discount in [0, 1), got {gamma}")
    return gamma


def successor_representation(T: sp.spmatrix | np.ndarray, gamma: float = 0.95) -> np.ndarray:
    """Dense SR ``M = (I - gamma T)^-1`` (Eq. 5).

    Solved from the sparse LU of ``I - gamma T`` (cheaper than a dense inverse); only for
    ``n <= DENSE_LIMIT`` states. Larger state spaces: :class:`SRSolver` (rows in blocks).

    Parameters
    ----------
    T
        ``(n, n)`` transition matrix.
    gamma
        Discount factor in ``[0, 1)``.
    """
    gamma = _check_gamma(gamma)
    n = T.shape[0]
    if n > DENSE_LIMIT:
        raise ValueError(f"successor_representation: {n} states exceed the dense limit "
                         f"{DENSE_LIMIT}; use SRSolver(T, gamma).blocks() instead")
    return SRSolver(T, gamma).rows(np.arange(n))


class SRSolver:
    """Rows of the SR ``M = (I - gamma T)^-1`` on demand, from one sparse factorisation.

    Two routes, same rows:

    - ``"lu"``: row ``s`` solves ``(I - gamma T)^T m = e_s`` with the sparse LU of
      ``I - gamma T`` (any ``T``);
    - ``"banded"``: for a reversible walk ``T = Deg^-1 A``, ``M = K^-1 Deg`` with
      ``K = Deg - gamma A`` symmetric positive definite, so row ``s`` is ``(K^-1 e_s) * deg``,
      solved by block-banded Cholesky with dense BLAS-3 products
      (:class:`~snap_behav.cognition.banded.BandedCholesky`); much faster for many rows of a
      grid.

    Many rows are solved at once as a block of right-hand sides, so only ``block x n`` numbers
    are held at a time.

    Parameters
    ----------
    T
        ``(n, n)`` transition matrix (sparse or dense).
    gamma
        Discount factor (Eq. 4), ``0 <= gamma < 1``.
    method
        ``"auto"`` (banded for reversible ``T`` with more than 1,500 states, else LU), ``"lu"``
        or ``"banded"``.
    dtype
        Precision of the banded route's products. ``float32`` halves time and memory; ``K`` is
        well conditioned (eigenvalues of ``Deg^-1 K`` lie in ``[1 - gamma, 1 + gamma]``), so rows
        keep about 6 significant digits. The LU route is always float64.
    """

    def __init__(self, T: sp.spmatrix | np.ndarray, gamma: float = 0.95,
                 method: str = "auto", dtype: type = np.float64) -> None:
        from snap_behav.cognition.banded import BandedCholesky

        self.gamma = _check_gamma(gamma)
        self.T = sp.csr_matrix(T, dtype=float)
        n = self.T.shape[0]
        if self.T.shape != (n, n):
            raise ValueError(f"T: expected a square matrix, got {self.T.shape}")
        if method not in ("auto", "lu", "banded"):
            raise ValueError(f"method: expected 'auto', 'lu' or 'banded', got {method!r}")
        self.n = n
        if method == "auto":
            method = "banded" if n > 1500 and is_reversible(self.T) else "lu"
        if method == "banded":
            a = (self.T != 0).astype(float).tocsr()
            if not is_reversible(self.T):
                raise ValueError("SRSolver(method='banded') needs a reversible T "
                                 "(a random walk on an undirected graph)")
            self._deg = np.asarray(a.sum(axis=1)).ravel()
            self._chol = BandedCholesky(sp.diags(self._deg) - self.gamma * a, dtype=dtype)
            self.order = self._chol.perm
        else:
            system_t = (sp.identity(n, format="csr") - self.gamma * self.T).T.tocsc()
            self._lu = spla.splu(system_t, permc_spec="MMD_AT_PLUS_A")
            self.order = np.arange(n)
        self.method = method

    def columns(self, states: Sequence[int] | np.ndarray, dtype: type | None = None
                ) -> np.ndarray:
        """``(n, len(states))`` array ``M[states, :].T`` (C-contiguous; the solver's layout).

        ``dtype=np.float64`` forces full precision on a float32 banded solver.
        """
        states = np.asarray(states, dtype=np.int64).ravel()
        if self.method == "banded":
            x = self._chol.solve_units(states, dtype=dtype)
            x *= self._deg[:, None].astype(x.dtype)
            return x
        rhs = np.zeros((self.n, len(states)))
        rhs[states, np.arange(len(states))] = 1.0
        return self._lu.solve(rhs)

    def rows(self, states: Sequence[int] | np.ndarray) -> np.ndarray:
        """``(len(states), n)`` dense rows ``M[states, :]``."""
        return np.ascontiguousarray(self.columns(states).T)

    def blocks(self, states: Sequence[int] | np.ndarray | None = None, block: int = 512
               ) -> Iterator[tuple[np.ndarray, np.ndarray]]:
        """Yield ``(states_block, M[states_block, :])`` for all (or the given) states.

        With ``states=None`` the blocks follow the solver's band order (:attr:`order`), which
        keeps each block's right-hand sides together (cheapest).
        """
        states = self.order if states is None else np.asarray(states, dtype=np.int64)
        for i in range(0, len(states), block):
            chunk = states[i:i + block]
            yield chunk, self.rows(chunk)


def is_reversible(T: sp.spmatrix) -> bool:
    """Whether ``T = Deg^-1 A`` for a symmetric binary ``A`` (random walk, undirected graph)."""
    T = sp.csr_matrix(T)
    a = (T != 0).astype(float)
    if (a != a.T).nnz:
        return False
    deg = np.asarray(a.sum(axis=1)).ravel()
    expect = sp.csr_matrix(sp.diags(1.0 / np.maximum(deg, 1.0)) @ a)
    return abs(T - expect).max() <= 1e-12 if T.nnz else True


def sr_embedding(T: sp.spmatrix, gamma: float = 0.95, dim: int = 32, *,
                 tol: float = 1e-9, dense_limit: int = 2000) -> tuple[np.ndarray, np.ndarray]:
    """Spectral coordinates of the SR rows: the ``dim`` leading eigenvectors of ``M``.

    For a reversible walk ``T = Deg^-1 A``, ``M = V Theta V^T Deg`` with ``V`` the generalised
    eigenvectors of ``(K, Deg)``, ``K = Deg - gamma A`` (``V^T Deg V = I``) and
    ``Theta = 1 / eig``. Row ``s`` of ``M`` in the ``Deg^-1``-weighted norm is exactly the point
    ``V[s] * Theta`` (all eigenvectors), so k-means on these coordinates truncated to the leading
    ``dim`` approximates k-means on the SR rows themselves (paper 3.4) at ``n x dim`` cost.

    The cut is widened to keep a degenerate eigenspace whole (a symmetric room has repeated
    eigenvalues), so the coordinates are unique up to a rotation that preserves distances.

    Parameters
    ----------
    T
        Reversible ``(n, n)`` transition matrix (:func:`is_reversible`).
    gamma
        Discount factor.
    dim
        Number of leading eigenvectors (at least; see above).
    tol
        Eigensolver tolerance (sparse route).
    dense_limit
        Up to this many states, a dense generalised eigensolver; beyond, sparse shift-invert
        Lanczos (``eigsh``) on the factorised ``K``.

    Returns
    -------
    coords, theta
        ``(n, dim')`` coordinates ``V * Theta`` and the ``dim'`` eigenvalues ``Theta`` of ``M``
        (descending).
    """
    gamma = _check_gamma(gamma)
    T = sp.csr_matrix(T)
    if not is_reversible(T):
        raise ValueError("sr_embedding: T must be a random walk on an undirected graph "
                         "(build it with symmetric=True)")
    n = T.shape[0]
    a = (T != 0).astype(float).tocsr()
    deg = np.asarray(a.sum(axis=1)).ravel()
    want = min(dim + 6, n if n <= dense_limit else n - 1)
    if n <= dense_limit:
        import scipy.linalg as sla

        k = (sp.diags(deg) - gamma * a).toarray()
        lam, vec = sla.eigh(k, np.diag(deg), subset_by_index=[0, want - 1])
    else:
        k = (sp.diags(deg) - gamma * a).tocsc()
        # shift just below the smallest eigenvalue (>= 1 - gamma for a stochastic T): the
        # leading eigenvalues of M are close together, the shift spreads them apart
        lam, vec = spla.eigsh(k, k=want, M=sp.diags(deg).tocsc(), sigma=0.9 * (1.0 - gamma),
                              which="LM", tol=tol, v0=np.ones(n))
    order = np.argsort(lam)
    lam, vec = lam[order], vec[:, order]
    keep = min(dim, len(lam))
    while keep < len(lam) and abs(lam[keep] - lam[keep - 1]) <= 1e-8 * abs(lam[keep - 1]):
        keep += 1
    theta = 1.0 / lam[:keep]
    vec = vec[:, :keep]
    # fix each vector's sign (largest-magnitude entry positive) for reproducible coordinates
    pivot = np.argmax(np.abs(vec), axis=0)
    vec = vec * np.sign(vec[pivot, np.arange(keep)])
    return vec * theta, theta
