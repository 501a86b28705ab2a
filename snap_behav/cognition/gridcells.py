"""Nested grid cells (paper 3.2): the Solstad et al. (2006) hexagonal model and the direction code.

Eq. 6 gives one cell's firing at ``(x, y)``::

    GC(x, y) = max(0, -0.2 + prod_{d=0..2} (1 + cos(k_d . (p - o))))

with wave vectors ``k_d = (2 pi / S) (2 / sqrt 3) (cos(r + d pi/3), sin(r + d pi/3))``: scale ``S``
(distance between neighbouring peaks), orientation ``r`` and phase offset ``o``. The paper uses four
modules (S = 10, 15, 23, 34 m, ratio ~1.5), ``r = pi/2`` and a single offset ``o = (0, 0)``.

Reading recorded in docs/architecture.md: one offset gives *one* cell per module, i.e. four numbers,
too few to read a 2-D direction from. A *module* here is a population of cells sharing ``S`` and
``r`` whose offsets tile the rhombic unit cell of the lattice on an ``n x n`` grid (default 3 x 3 =
9 cells per module, 36 cells in all). The direction code of Eq. 7 is the population vector
``GC(agent) - GC(target)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = [
    "GridCellConfig",
    "GridCells",
    "GridVectorReadout",
    "direction_readout_error",
]


@dataclass(frozen=True)
class GridCellConfig:
    """Parameters of the nested grid-cell population.

    Attributes
    ----------
    scales
        Module scales S in metres (paper 3.2, Figure 3: 10, 15, 23, 34 m).
    orientation
        Lattice orientation r in radians (paper 3.2: pi/2).
    phases_per_axis
        Offsets per lattice axis; each module holds ``phases_per_axis**2`` cells (our reading: the
        paper's single offset (0, 0) is ``phases_per_axis = 1``).
    threshold
        The constant -0.2 of Eq. 6.
    """

    scales: tuple[float, ...] = (10.0, 15.0, 23.0, 34.0)
    orientation: float = math.pi / 2
    phases_per_axis: int = 3
    threshold: float = 0.2


class GridCells:
    """A population of grid cells in nested modules (Eq. 6), vectorised over points.

    Parameters
    ----------
    config
        :class:`GridCellConfig`.

    Examples
    --------
    >>> gc = GridCells()
    >>> gc.n_cells
    36
    >>> code = gc.direction_code([[1.0, 2.0]], [[4.0, 6.0]])   # Eq. 7
    >>> code.shape
    (1, 36)
    """

    #: Largest value of Eq. 6 (product 8 minus the threshold); used to scale the code to [-1, 1].
    PEAK = 8.0

    def __init__(self, config: GridCellConfig | None = None) -> None:
        self.config = config or GridCellConfig()
        c = self.config
        n = c.phases_per_axis
        waves, offsets, module = [], [], []
        for m, s in enumerate(c.scales):
            kmag = (2 * math.pi / s) * (2 / math.sqrt(3))
            ang = c.orientation + np.arange(3) * math.pi / 3
            k = kmag * np.stack([np.cos(ang), np.sin(ang)], axis=-1)  # (3, 2)
            a1, a2 = self.lattice_basis(s)
            for i in range(n):
                for j in range(n):
                    waves.append(k)
                    offsets.append((i / n) * a1 + (j / n) * a2)
                    module.append(m)
        self.waves = np.asarray(waves)  # (cells, 3, 2)
        self.offsets = np.asarray(offsets)  # (cells, 2)
        self.module = np.asarray(module)  # (cells,)
        # k_d . o, so that k_d . (p - o) = k_d . p - phase
        self._phase = np.einsum("cdk,ck->cd", self.waves, self.offsets)

    @property
    def n_cells(self) -> int:
        """Total number of grid cells (over all modules)."""
        return int(len(self.offsets))

    @property
    def n_modules(self) -> int:
        """Number of grid modules (one per scale)."""
        return len(self.config.scales)

    def lattice_basis(self, scale: float) -> tuple[np.ndarray, np.ndarray]:
        """Two lattice vectors (length ``scale``) of a module's hexagonal lattice of peaks.

        ``GC(p + a) = GC(p)`` for both, since ``k_d . a`` is a multiple of 2 pi for every d.
        """
        r = self.config.orientation
        a1 = scale * np.array([math.cos(r + math.pi / 6), math.sin(r + math.pi / 6)])
        a2 = scale * np.array([math.cos(r + math.pi / 2), math.sin(r + math.pi / 2)])
        return a1, a2

    def rates(self, xy: np.ndarray, modules: tuple[int, ...] | None = None) -> np.ndarray:
        """Firing of every cell at each point (Eq. 6).

        Parameters
        ----------
        xy
            ``(..., 2)`` points in metres.
        modules
            Restrict to these module indices (default all).

        Returns
        -------
        ndarray
            ``(..., n_cells)`` rates in ``[0, 7.8]``.
        """
        xy = np.asarray(xy, dtype=float)
        sel = slice(None) if modules is None else np.isin(self.module, modules)
        arg = np.einsum("...k,cdk->...cd", xy, self.waves[sel]) - self._phase[sel]
        prod = np.prod(1.0 + np.cos(arg), axis=-1)
        return np.maximum(0.0, prod - self.config.threshold)

    def direction_code(self, agent_xy: np.ndarray, target_xy: np.ndarray,
                       modules: tuple[int, ...] | None = None) -> np.ndarray:
        """Eq. 7: ``GC(agent) - GC(target)``, divided by :attr:`PEAK` (so it lies in [-1, 1])."""
        return (self.rates(agent_xy, modules) - self.rates(target_xy, modules)) / self.PEAK

    def firing_map(self, cell: int, extent: tuple[float, float, float, float],
                   resolution: float = 0.25) -> np.ndarray:
        """One cell's rate on a regular lattice over ``extent`` = (xmin, ymin, xmax, ymax).

        Returns a ``(rows, cols)`` array, row 0 at ``ymin`` (for ``imshow(origin="lower")``).
        """
        xmin, ymin, xmax, ymax = extent
        xs = np.arange(xmin, xmax, resolution) + resolution / 2
        ys = np.arange(ymin, ymax, resolution) + resolution / 2
        gx, gy = np.meshgrid(xs, ys)
        arg = np.einsum("rck,dk->rcd", np.stack([gx, gy], -1), self.waves[cell]) - self._phase[cell]
        return np.maximum(0.0, np.prod(1.0 + np.cos(arg), axis=-1) - self.config.threshold)


def direction_readout_error(
    gc: GridCells,
    extent: tuple[float, float, float, float],
    distances: np.ndarray,
    modules: tuple[int, ...] | None = None,
    n_train: int = 4000,
    n_test: int = 1000,
    ridge: float = 1e-3,
    seed: int = 0,
) -> np.ndarray:
    """How well a *linear* readout recovers the direction to a target from the Eq. 7 code.

    For each distance, agents are drawn uniformly in ``extent`` and targets at that distance in a
    uniform random direction; a ridge regression from the code (plus a bias) to
    ``(cos theta, sin theta)`` is fitted on ``n_train`` pairs and tested on ``n_test`` others.

    Parameters
    ----------
    gc
        The population.
    extent
        ``(xmin, ymin, xmax, ymax)`` in metres where agents are drawn.
    distances
        Agent-target distances (m).
    modules
        Module subset (e.g. ``(0,)`` for the 10 m module alone); default all (nested).
    seed
        Seed of the draws.

    Returns
    -------
    ndarray
        Mean absolute angular error (radians) of the readout per distance. Chance is pi/2.
    """
    rng = np.random.default_rng(seed)
    out = []
    lo = np.array(extent[:2], dtype=float)
    hi = np.array(extent[2:], dtype=float)
    for d in np.asarray(distances, dtype=float):
        errs = []
        sets = []
        for n in (n_train, n_test):
            a = lo + rng.random((n, 2)) * (hi - lo)
            th = rng.uniform(-math.pi, math.pi, n)
            t = a + d * np.stack([np.cos(th), np.sin(th)], -1)
            x = np.hstack([gc.direction_code(a, t, modules), np.ones((n, 1))])
            sets.append((x, th))
        (xtr, thtr), (xte, thte) = sets
        y = np.stack([np.cos(thtr), np.sin(thtr)], -1)
        w = np.linalg.solve(xtr.T @ xtr + ridge * np.eye(xtr.shape[1]), xtr.T @ y)
        p = xte @ w
        est = np.arctan2(p[:, 1], p[:, 0])
        errs = np.abs((est - thte + math.pi) % (2 * math.pi) - math.pi)
        out.append(float(errs.mean()))
    return np.asarray(out)


class GridVectorReadout:
    """A fixed grid-cell vector-navigation read-out: the goal vector from two rate arrays (Eq. 7).

    The read-out sees only the current and the target population's firing rates (Eq. 6), never a
    position. Per module it reads each population's *phase* (the position modulo the module's
    lattice) by template matching: the module's cells' rates are compared with the rates the
    population has at a lattice of candidate phases over the unit cell (``coarse`` x ``coarse``),
    then refined by Gauss-Newton steps on the squared difference of the rates (Eq. 6 has an
    analytic gradient). The goal vector modulo each lattice is the phase difference (target
    minus agent). The modules are combined as in Bush et al. (2015): every translate of the
    largest module's phase difference within ``max_range`` metres is refined through the
    smaller modules in decreasing scale (each adds the nearest translate of its own phase
    difference), and the candidate with the smallest summed squared disagreement wins. The
    result is exact for noise-free rates (to ~1e-9 m) and, since only phase differences enter,
    the same wherever the two points are: shifting both by any vector leaves it unchanged.

    Error with rate noise (SD 0.1, rates peak at 7.8; 2,000 pairs, any place): 0.06 m mean,
    0.21 m at most, the same at every distance up to ``max_range`` (angle error 4.5 degrees
    median at 0.5 m, 1.1 at 2 m, 0.1 at 16 m).

    Parameters
    ----------
    gc
        The population whose rates are read.
    max_range
        Largest goal distance considered (m): beyond it the modules' common period aliases.
    coarse, newton_steps
        Template lattice per axis over the unit cell, and the Gauss-Newton steps after it.
    """

    #: Bit patterns of a template's start position kept per template (:meth:`_first_step`).
    STEP0_VARIANTS = 2

    def __init__(self, gc: GridCells, max_range: float = 40.0, coarse: int = 16,
                 newton_steps: int = 4) -> None:
        self.gc = gc
        self.max_range = float(max_range)
        self.coarse = int(coarse)
        self.newton_steps = int(newton_steps)
        c = gc.config
        self._bases = [np.stack(gc.lattice_basis(s), axis=1) for s in c.scales]  # (2, 2) cols
        self._inv = [np.linalg.inv(b) for b in self._bases]
        self._cells = [np.flatnonzero(gc.module == m) for m in range(gc.n_modules)]
        u = (np.arange(self.coarse) + 0.5) / self.coarse
        uu, vv = np.meshgrid(u, u, indexing="ij")
        self._uv = np.stack([uu.ravel(), vv.ravel()], axis=-1)  # (G^2, 2) lattice coordinates
        self._templates = []
        for m in range(gc.n_modules):
            xy = self._uv @ self._bases[m].T
            self._templates.append(gc.rates(xy, (m,)))  # (G^2, cells of m)
        order = np.argsort(c.scales)[::-1]
        self._order = [int(m) for m in order]  # largest scale first
        # the stacked read-out (:meth:`_phases`): every module at once where they have the
        # same number of cells (the default 3 x 3 each), constants computed once
        sizes = {len(cl) for cl in self._cells}
        self._stack = len(sizes) == 1 and gc.n_modules > 0
        if self._stack:
            k = np.stack([gc.waves[cl] for cl in self._cells])  # (M, c, 3, 2)
            # wave vectors and phases direction-major, (M, 3, c): each direction contiguous
            self._k3x = np.ascontiguousarray(k[..., 0].transpose(0, 2, 1))
            self._k3y = np.ascontiguousarray(k[..., 1].transpose(0, 2, 1))
            self._ph3 = np.ascontiguousarray(
                np.stack([gc._phase[cl] for cl in self._cells]).transpose(0, 2, 1))
            self._tsq = [(t * t).sum(axis=1)[None, :] for t in self._templates]
            self._tT = [t.T for t in self._templates]
            self._bT = [b.T for b in self._bases]
            self._iT = [v.T for v in self._inv]
            # the first Gauss-Newton step's rate-independent parts per template start
            # (:meth:`_first_step`), filled as starts are met: STEP0_VARIANTS bit patterns
            # of each template's start position (the matrix product that makes it can
            # round a row differently with the batch's size), keyed by their bits
            slots = gc.n_modules * self.coarse * self.coarse * self.STEP0_VARIANTS
            nc = len(self._cells[0])
            self._s0_key = np.zeros((slots, 2), dtype=np.int64)
            self._s0_used = np.zeros(slots, dtype=bool)
            self._s0_vec = np.empty((slots, 3, nc))  # P, jx, jy
            self._s0_sca = np.empty((slots, 4))  # a, b, d, det

    def _phase(self, rates: np.ndarray, m: int) -> np.ndarray:
        """Lattice coordinates ``(n, 2)`` in [0, 1) of the phase of module ``m``: the best
        template, then damped Gauss-Newton steps on the squared rate residual (Eq. 6's
        analytic gradient), so noise-free rates give the phase to machine precision."""
        r = rates[:, self._cells[m]]
        t = self._templates[m]
        score = (t * t).sum(axis=1)[None, :] - 2.0 * r @ t.T
        x = self._uv[np.argmin(score, axis=1)] @ self._bases[m].T  # (n, 2) metres
        k = self.gc.waves[self._cells[m]]  # (c, 3, 2)
        nc = k.shape[0]
        kx, ky = k[..., 0].reshape(-1), k[..., 1].reshape(-1)  # (c * 3,)
        ph = self.gc._phase[self._cells[m]].reshape(-1)
        thr = self.gc.config.threshold
        for _ in range(self.newton_steps):
            arg = np.outer(x[:, 0], kx) + np.outer(x[:, 1], ky) - ph  # (n, c * 3)
            one = (1.0 + np.cos(arg)).reshape(len(x), nc, 3)
            sin = np.sin(arg).reshape(len(x), nc, 3)
            o0, o1, o2 = one[..., 0], one[..., 1], one[..., 2]
            prod = o0 * o1 * o2
            res = np.maximum(0.0, prod - thr) - r
            # d prod / d x = sum_d -sin(arg_d) k_d prod_{e != d} one_e (zero where clipped)
            g = -sin * np.stack([o1 * o2, o0 * o2, o0 * o1], axis=-1)  # (n, c, 3)
            g = np.where((prod > thr)[..., None], g, 0.0).reshape(len(x), -1)
            jx = g.reshape(len(x), nc, 3) * k[None, :, :, 0]
            jy = g.reshape(len(x), nc, 3) * k[None, :, :, 1]
            jx, jy = jx.sum(-1), jy.sum(-1)  # (n, c)
            a = (jx * jx).sum(1) + 1e-9
            b = (jx * jy).sum(1)
            d = (jy * jy).sum(1) + 1e-9
            ex, ey = (jx * res).sum(1), (jy * res).sum(1)
            det = a * d - b * b
            x = x - np.stack([(d * ex - b * ey) / det, (a * ey - b * ex) / det], axis=1)
        return (x @ self._inv[m].T) % 1.0

    def _phases(self, rates: list[np.ndarray]) -> list[list[np.ndarray]]:
        """:meth:`_phase` of every module of every rate array in ``rates``, bit for bit, in one
        pass: the template matching per (array, module) (the same matrix products), the
        Gauss-Newton steps on all of them stacked (the same elementwise operations in the same
        order, so the same numbers; one set of array operations instead of one per module and
        array, which at ~100 agents is most of the read-out's time)."""
        n_mod = len(self._cells)
        rs, xs, js = [], [], []
        for rates_ in rates:
            for m in range(n_mod):
                r = rates_[:, self._cells[m]]
                score = self._tsq[m] - 2.0 * r @ self._tT[m]
                j = np.argmin(score, axis=1)
                xs.append(self._uv[j] @ self._bT[m])  # (n, 2) metres
                rs.append(r)
                js.append(j)
        r = np.stack(rs)  # (B, n, c)
        x = np.stack(xs)  # (B, n, 2)
        mods = np.tile(np.arange(n_mod), len(rates))
        # direction-major (3, B, 1, c): the elementwise operations of :meth:`_phase` on the
        # same numbers, each direction's values one contiguous block
        kx = self._k3x[mods].transpose(1, 0, 2)[:, :, None, :]
        ky = self._k3y[mods].transpose(1, 0, 2)[:, :, None, :]
        ph = self._ph3[mods].transpose(1, 0, 2)[:, :, None, :]
        first = 0
        if self.newton_steps > 0 and self.step0_table:
            tpl = np.stack(js) + (mods * len(self._uv))[:, None]  # (B, n) template slots
            x = self._newton_update(x, r, *self._first_step(x, tpl, mods))
            first = 1
        for _ in range(first, self.newton_steps):
            x = self._newton_update(x, r, *self._newton_parts(x, kx, ky, ph))
        out = []
        for i in range(len(rates)):
            out.append([(x[i * n_mod + m] @ self._iT[m]) % 1.0 for m in range(n_mod)])
        return out

    #: Take the first Gauss-Newton step's rate-independent parts from the table kept per
    #: template (:meth:`_first_step`); False computes every step (the reference, in tests).
    step0_table = True

    def _newton_parts(self, x: np.ndarray, kx: np.ndarray, ky: np.ndarray, ph: np.ndarray
                      ) -> tuple[np.ndarray, ...]:
        """What one Gauss-Newton step of :meth:`_phases` computes from the positions alone.

        ``x`` ``(B, n, 2)`` metres; ``kx``, ``ky``, ``ph`` direction-major ``(3, B, 1, c)``
        (or ``(3, 1, n, c)``: one module per row). Returns ``P = max(0, prod - threshold)``
        (Eq. 6's rates at ``x``), the Jacobian's columns ``jx``, ``jy`` ``(B, n, c)`` and the
        normal equations' ``a``, ``b``, ``d``, ``det`` ``(B, n)``: elementwise operations and
        sums over the cells only, so each row's numbers do not depend on the other rows.
        """
        thr = self.gc.config.threshold
        # arg = x0 kx + x1 ky - ph, (3, B, n, c); the operations below in place where they
        # can be (x * y == y * x and 1 + y == y + 1 exactly: the same numbers)
        arg = x[None, :, :, 0:1] * kx
        arg += x[None, :, :, 1:2] * ky
        arg -= ph
        one = np.cos(arg)
        one += 1.0
        nsin = np.sin(arg, out=arg)
        np.negative(nsin, out=nsin)
        o0, o1, o2 = one
        o01 = o0 * o1
        prod = o01 * o2
        # d prod / d x (zero where clipped); the sums over the three directions as
        # numpy's reduction of a length-3 axis adds them: ((0 + g0) + g1) + g2
        dead = ~(prod > thr)  # as np.where(prod > thr, g, 0.0): NaN counts as clipped
        g0 = o1 * o2
        g0 *= nsin[0]
        g1 = o0 * o2
        g1 *= nsin[1]
        g2 = o01
        g2 *= nsin[2]
        for g in (g0, g1, g2):
            np.copyto(g, 0.0, where=dead)
        jx, jy = g0 * kx[0], g0 * ky[0]  # (B, n, c)
        jx += 0.0
        jy += 0.0
        t = np.empty_like(jx)
        for g, k in ((g1, 1), (g2, 2)):
            jx += np.multiply(g, kx[k], out=t)
            jy += np.multiply(g, ky[k], out=t)
        a = (jx * jx).sum(-1) + 1e-9
        b = (jx * jy).sum(-1)
        d = (jy * jy).sum(-1) + 1e-9
        det = a * d - b * b
        prod -= thr
        return np.maximum(0.0, prod, out=prod), jx, jy, a, b, d, det

    @staticmethod
    def _newton_update(x: np.ndarray, r: np.ndarray, P: np.ndarray, jx: np.ndarray,
                       jy: np.ndarray, a: np.ndarray, b: np.ndarray, d: np.ndarray,
                       det: np.ndarray) -> np.ndarray:
        """One damped Gauss-Newton step from :meth:`_newton_parts` and the rates ``r``."""
        res = P - r
        ex, ey = (jx * res).sum(-1), (jy * res).sum(-1)
        return x - np.stack([(d * ex - b * ey) / det, (a * ey - b * ex) / det], axis=-1)

    def _first_step(self, x: np.ndarray, tpl: np.ndarray, mods: np.ndarray
                    ) -> tuple[np.ndarray, ...]:
        """:meth:`_newton_parts` at the template starts ``x`` ``(B, n, 2)``, read from the table
        where these exact starts (bit for bit; ``tpl`` ``(B, n)``: module x template) were met
        before, computed (and kept, up to :attr:`STEP0_VARIANTS` per template) elsewhere.

        The first step's parts depend on the start alone, which is one of ``coarse**2``
        templates per module: a table look-up replaces a quarter of the read-out's cosines and
        sines. The same numbers: each row's parts are its own elementwise operations and sums
        over its cells (:meth:`_newton_parts`), whichever rows they were computed with.
        """
        V = self.STEP0_VARIANTS
        xb = x.view(np.int64)
        slot = np.full(tpl.shape, -1, dtype=np.int64)
        for v in range(V - 1, -1, -1):
            s = tpl * V + v
            hit = self._s0_used[s] & (self._s0_key[s] == xb).all(-1)
            slot[hit] = s[hit]
        miss = slot < 0
        safe = np.maximum(slot, 0)
        vec = self._s0_vec[safe]  # (B, n, 3, c)
        sca = self._s0_sca[safe]  # (B, n, 4)
        if miss.any():
            bi, ni = np.nonzero(miss)
            mm = mods[bi]
            dirs = (slice(None), None)  # (3, 1, k, c): one module per row
            parts = self._newton_parts(
                x[bi, ni][None], self._k3x[mm].transpose(1, 0, 2)[dirs],
                self._k3y[mm].transpose(1, 0, 2)[dirs], self._ph3[mm].transpose(1, 0, 2)[dirs])
            mv = np.stack([p[0] for p in parts[:3]], axis=1)  # (k, 3, c)
            ms = np.stack([p[0] for p in parts[3:]], axis=1)  # (k, 4)
            vec[bi, ni] = mv
            sca[bi, ni] = ms
            # keep each newly met start in a free variant slot of its template
            t_miss = tpl[bi, ni]
            _, first = np.unique(t_miss, return_index=True)
            for q in first.tolist():
                t = int(t_miss[q])
                free = [t * V + v for v in range(V) if not self._s0_used[t * V + v]]
                if free:
                    s0 = free[0]
                    self._s0_key[s0] = xb[bi[q], ni[q]]
                    self._s0_vec[s0] = mv[q]
                    self._s0_sca[s0] = ms[q]
                    self._s0_used[s0] = True
        return (vec[:, :, 0], vec[:, :, 1], vec[:, :, 2], sca[..., 0], sca[..., 1],
                sca[..., 2], sca[..., 3])

    def _wrap(self, d: np.ndarray, m: int) -> np.ndarray:
        """``d`` minus its nearest point of module ``m``'s lattice (shape ``(..., 2)``).

        Squared lengths as ``x * x + y * y``, which is numpy's sum over the length-2 axis
        (``(0 + x * x) + y * y``), kept for the best corner instead of recomputed (the matrix
        products on ``d``'s own shape: a stack of one-row matrices takes another BLAS path)."""
        uv = d @ self._inv[m].T
        base = np.floor(uv)
        bT = self._bases[m].T
        best = bsq = None
        for du in (0.0, 1.0):
            for dv in (0.0, 1.0):
                # base + (du, dv) without a broadcast over the length-2 axis: + 0.0 makes
                # -0.0 +0.0 as the addition of a zero offset does, then + 1.0 where it is one
                if du == dv:
                    c = base + du
                else:
                    c = base + 0.0
                    c[..., 0 if du else 1] += 1.0
                res = d - c @ bT
                sq = res[..., 0] * res[..., 0] + res[..., 1] * res[..., 1]
                if best is None:
                    best, bsq = np.ascontiguousarray(res), sq  # reshaped as a view below
                else:
                    better = sq < bsq
                    np.copyto(best.reshape(-1), res.reshape(-1),
                              where=np.repeat(better.reshape(-1), 2))
                    np.copyto(bsq, sq, where=better)
        return best

    def decode(self, rates_agent: np.ndarray, rates_target: np.ndarray) -> np.ndarray:
        """Goal vectors ``(n, 2)`` (m, target minus agent) from the two populations' rates.

        Parameters
        ----------
        rates_agent, rates_target
            ``(n, n_cells)`` firing rates (Eq. 6, possibly noisy) at the agent and at the target.
        """
        ra = np.atleast_2d(np.asarray(rates_agent, float))
        rt = np.atleast_2d(np.asarray(rates_target, float))
        deltas = {}
        if self._stack:
            pt, pa = self._phases([rt, ra])
            for m in self._order:
                deltas[m] = self._wrap((pt[m] - pa[m]) @ self._bases[m].T, m)
        else:
            for m in self._order:
                dph = self._phase(rt, m) - self._phase(ra, m)
                deltas[m] = self._wrap(dph @ self._bases[m].T, m)  # (n, 2), shortest translate
        top = self._order[0]
        b = self._bases[top]
        scale = float(self.gc.config.scales[top])
        reach = int(math.ceil(self.max_range / scale * 2 / math.sqrt(3)))
        ij = np.array([(i, j) for i in range(-reach, reach + 1) for j in range(-reach, reach + 1)],
                      float)
        cand = deltas[top][:, None, :] + (ij @ b.T)[None, :, :]  # (n, C, 2)
        cost = np.zeros(cand.shape[:2])
        for m in self._order[1:]:
            res = self._wrap(deltas[m][:, None, :] - cand, m)
            cost += (res * res).sum(-1)
            cand = cand + res
        cost = np.where(np.hypot(cand[..., 0], cand[..., 1]) <= self.max_range, cost, np.inf)
        k = np.argmin(cost, axis=1)
        return cand[np.arange(len(ra)), k]

    def goal_vector(self, agent_xy: np.ndarray, target_xy: np.ndarray,
                    rate_noise: float = 0.0, rng: np.random.Generator | None = None
                    ) -> np.ndarray:
        """The decoded goal vector between points, through the populations' (noisy) rates.

        Positions are used only to make the two rate arrays (Eq. 6); Gaussian noise of SD
        ``rate_noise`` (same unit as the rates, peak 7.8) is added to every rate, clipped at 0,
        with draws from ``rng``, and the read-out (:meth:`decode`) sees only the rates.
        """
        ra = self.gc.rates(np.atleast_2d(np.asarray(agent_xy, float)))
        rt = self.gc.rates(np.atleast_2d(np.asarray(target_xy, float)))
        if rate_noise > 0:
            if rng is None:
                raise ValueError("rate_noise > 0 needs an rng")
            ra = np.maximum(0.0, ra + rate_noise * rng.standard_normal(ra.shape))
            rt = np.maximum(0.0, rt + rate_noise * rng.standard_normal(rt.shape))
        return self.decode(ra, rt)
