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
        return int(len(self.offsets))

    @property
    def n_modules(self) -> int:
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
