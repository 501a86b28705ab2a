"""Block-banded Cholesky solves of a sparse SPD system with many unit right-hand sides.

Grid graphs ordered row by row have a narrow band: a free cell's neighbours are at most
``cols + 1`` states away. ``K = P^T L L^T P`` is factorised as a banded Cholesky
(:func:`scipy.linalg.cholesky_banded`), and ``L`` is cut into dense ``w x w`` blocks (``w`` the
half bandwidth): a block-bidiagonal matrix. Solving ``K X = E`` for a block of unit vectors is then
a sequence of dense matrix products (BLAS-3), ``~5 w^2`` flops per right-hand side and block row,
instead of sparse triangular solves. This is what makes all ``n`` SR rows of a 40,000-cell grid
affordable (:class:`snap_behav.cognition.sr.SRSolver`).
"""

from __future__ import annotations

import math

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
from scipy.sparse.csgraph import reverse_cuthill_mckee

__all__ = ["BandedCholesky", "bandwidth"]


def bandwidth(K: sp.spmatrix) -> int:
    """Half bandwidth ``max |i - j|`` over the nonzeros of ``K``."""
    coo = sp.coo_matrix(K)
    return int(np.abs(coo.row - coo.col).max()) if coo.nnz else 0


class BandedCholesky:
    """``K^-1 E`` for unit vectors ``E`` of a sparse SPD ``K``, via a block-banded Cholesky.

    Parameters
    ----------
    K
        Sparse symmetric positive definite ``(n, n)`` matrix.

    Notes
    -----
    The ordering is the given one or reverse Cuthill-McKee, whichever has the smaller band.
    """

    def __init__(self, K: sp.spmatrix, dtype: type = np.float64) -> None:
        K = sp.csr_matrix(K, dtype=float)
        n = K.shape[0]
        self.n = n
        natural = np.arange(n)
        rcm = np.asarray(reverse_cuthill_mckee(K, symmetric_mode=True), dtype=np.int64)
        w_nat = bandwidth(K)
        w_rcm = bandwidth(K[rcm][:, rcm])
        self.perm = natural if w_nat <= w_rcm else rcm
        kp = K[self.perm][:, self.perm].tocoo()
        w = max(1, min(w_nat, w_rcm))
        self.w = w
        # lower banded storage ab[i - j, j] = K[i, j], i >= j
        lower = kp.row >= kp.col
        ab = np.zeros((w + 1, n))
        ab[kp.row[lower] - kp.col[lower], kp.col[lower]] = kp.data[lower]
        band = sla.cholesky_banded(ab, lower=True, check_finite=False)
        nb = math.ceil(n / w)
        self.nb = nb
        size = nb * w
        diag = np.zeros((nb, w, w))
        sub = np.zeros((nb, w, w))
        for o in range(w + 1):
            j = np.arange(n - o)
            i = j + o
            bi, bj = i // w, j // w
            same = bi == bj
            diag[bi[same], i[same] % w, j[same] % w] = band[o, j[same]]
            sub[bi[~same], i[~same] % w, j[~same] % w] = band[o, j[~same]]
        for pad in range(n, size):  # identity on the padding
            diag[pad // w, pad % w, pad % w] = 1.0
        eye = np.eye(w)
        self._dinv = np.stack([sla.solve_triangular(d, eye, lower=True, check_finite=False)
                               for d in diag])
        # forward recurrence Y_k = Dinv_k (E_k - S_k Y_{k-1}) = Dinv_k E_k - G_k Y_{k-1}
        self._g = np.einsum("kab,kbc->kac", self._dinv, sub)
        self.dtype = np.dtype(dtype)
        f64 = (self._dinv, self._g, np.ascontiguousarray(self._dinv.transpose(0, 2, 1)),
               np.ascontiguousarray(sub.transpose(0, 2, 1)))
        self._factors = {np.dtype(np.float64): f64}
        if self.dtype != np.float64:
            low = tuple(f.astype(self.dtype) for f in f64)
            for f in low:  # no subnormal factors either
                np.copyto(f, 0.0, where=np.abs(f) < 1e-18)
            self._factors[self.dtype] = low
        del self._dinv, self._g
        self._size = size
        self._inv_perm = np.empty(n, dtype=np.int64)
        self._inv_perm[self.perm] = np.arange(n)
        self._natural = bool((self.perm == natural).all())

    def solve_units(self, states: np.ndarray, dtype: type | None = None) -> np.ndarray:
        """``(n, m)`` columns ``K^-1 e_s`` for the ``m`` given states (original indexing).

        ``dtype`` (default the solver's) selects the precision of the products; float64 is
        always available.
        """
        dt = np.dtype(dtype) if dtype is not None else self.dtype
        if dt not in self._factors:
            raise ValueError(f"solve_units: dtype {dt} not prepared (have {list(self._factors)})")
        dinv, g, dinv_t, sub_t = self._factors[dt]
        states = np.asarray(states, dtype=np.int64)
        m = len(states)
        w, nb = self.w, self.nb
        pos = self._inv_perm[states]
        first = int(pos.min() // w) if m else nb
        y = np.zeros((nb, w, m), dtype=dt)
        # float32: flush values whose products would be subnormal (slow arithmetic); they are
        # < 1e-18 of the unit right-hand side and do not change an SR row's entropy
        cut = 1e-18 if dt == np.float32 else 0.0
        cols = np.arange(m)
        blk = pos // w
        # forward: Y_k = Dinv_k E_k - G_k Y_{k-1}; E_k has a one at (pos % w, col) in block pos//w
        for k in range(first, nb):
            if k > first:
                np.matmul(g[k], y[k - 1], out=y[k])
                np.negative(y[k], out=y[k])
            here = blk == k
            if here.any():
                y[k][:, cols[here]] += dinv[k][:, pos[here] % w]
            if cut:
                np.copyto(y[k], 0.0, where=np.abs(y[k]) < cut)
        # backward: X_k = Dinv_k^T (Y_k - S_{k+1}^T X_{k+1}), in place over Y
        x = y
        tmp = np.empty((w, m), dtype=dt)
        np.matmul(dinv_t[nb - 1], y[nb - 1], out=tmp)
        x[nb - 1] = tmp
        for k in range(nb - 2, -1, -1):
            np.matmul(sub_t[k + 1], x[k + 1], out=tmp)
            np.subtract(y[k], tmp, out=tmp)
            np.matmul(dinv_t[k], tmp, out=x[k])
            if cut:
                np.copyto(x[k], 0.0, where=np.abs(x[k]) < cut)
        flat = x.reshape(self._size, m)[: self.n]
        return flat if self._natural else flat[self._inv_perm]
