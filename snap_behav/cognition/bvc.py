"""Boundary vector cells (Barry et al. 2006; paper 2.1 and 3.5), driven by rays cast to the walls.

A BVC ``i`` prefers a boundary at distance ``d_i`` in the allocentric direction ``phi_i``. With
``r(theta)`` the distance to the nearest wall along direction ``theta`` (rays cast on the layout's
occupancy grid), its firing is the Barry et al. (2006) sum over the boundary seen in every
direction::

    f_i = sum_theta  G(r(theta); d_i, sigma_rad(d_i)) * G(theta; phi_i, sigma_ang) * dtheta
    sigma_rad(d) = sigma_0 * (1 + d / beta)      (tuning width grows with preferred distance)

with ``G`` a Gaussian (wrapped in angle). Each cell is divided by its response to an infinite
straight wall at its preferred distance, perpendicular to its preferred direction, so that rates
are ~1 at the preferred boundary. Rays longer than ``max_range`` count as no boundary.

Barry et al. give sigma_0 = 122 mm, beta = 1830 mm, sigma_ang = 0.2 rad for a rat's 1-2 m box; the
paper gives none for a building. Ours (docs/architecture.md): sigma_0 = 0.2 m, beta = 1.5 m,
sigma_ang = 0.2 rad, distances 0.25-6 m, 12 directions (84 cells).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from snap_behav.spatial.grid import GridMap

__all__ = ["BVCConfig", "BVCField", "BoundaryVectorCells", "RayGrid", "grid_ray_distances",
           "lattice_points"]


def grid_ray_distances(grid: GridMap, xy: np.ndarray, angles: np.ndarray,
                       max_range: float, *, method: str = "skip",
                       prepared: RayGrid | None = None) -> np.ndarray:
    """Exact distance (m) from points to the first wall cell along each ray (grid traversal).

    Amanatides & Woo (1987) voxel traversal on the occupancy grid, vectorised over all
    point x angle rays: exact for plans whose walls are grid cells (ASCII maps), and ~100x
    faster than marching (:func:`snap_behav.spatial.paths.cast_rays` gives the same distances
    up to its step). Cells outside the grid count as walls.

    Parameters
    ----------
    grid
        The occupancy grid.
    xy
        ``(n, 2)`` ray origins (world metres).
    angles
        ``(k,)`` ray directions (rad).
    max_range
        Rays are followed this far (m).
    method
        ``"skip"`` (default): the traversal jumps over cells that a chessboard distance
        transform shows free (:class:`RayGrid`); ``"plain"``: one cell per step. Both return
        the same bits (the skip replays the plain traversal's floating-point sums exactly).
    prepared
        The grid's :class:`RayGrid` (``"skip"`` only), to build it once for many calls.

    Returns
    -------
    ndarray
        ``(n, k)`` distances, capped at ``max_range``.
    """
    if method == "plain":
        return _plain_ray_distances(grid, xy, angles, max_range)
    if method != "skip":
        raise ValueError(f"grid_ray_distances: method must be 'skip' or 'plain', got {method!r}")
    if prepared is None and not _worth_preparing(grid, len(np.atleast_2d(xy)) * np.size(angles)):
        return _plain_ray_distances(grid, xy, angles, max_range)  # the same bits, no set-up
    rg = prepared if prepared is not None else RayGrid(grid)
    if rg.grid is not grid:
        raise ValueError("grid_ray_distances: `prepared` was built for another grid")
    return rg.cast(xy, angles, max_range)


def _worth_preparing(grid: GridMap, n_rays: int) -> bool:
    """Whether a :class:`RayGrid` (a few passes over the grid) pays for ``n_rays`` rays."""
    return n_rays >= 4 * grid.free.size


class RayGrid:
    """A grid prepared for :func:`grid_ray_distances`'s skipping traversal (issue 18).

    The traversal of the plain caster visits the cells a ray crosses in the order of its
    crossing parameters ``t``: ``X_j``, where it crosses its ``j``-th vertical cell line
    (``X_0`` from the origin's offset in its cell, then ``X_{j+1} = X_j + 1/|dx|``, summed in
    floating point one step at a time), merged with the horizontal crossings ``Y_j``; equal
    ``X`` and ``Y`` are a diagonal step through a corner, which a ray passes only if both cells
    beside it are free. After ``a`` vertical and ``b`` horizontal crossings the ray is in cell
    ``(row0 + b * step_r, col0 + a * step_c)``, and it stops at the first crossing into a wall
    (its distance is that crossing's ``t``) or at the first ``t >= max_range``.

    A ray only ever enters cells on its side of its origin: ``step_c`` along the columns and
    ``step_r`` along the rows. This class keeps, for every free cell and each of the four
    quadrants, the side ``S`` of the largest all-free square with a corner in the cell that
    extends towards the quadrant (cells outside the grid are walls), and for rays along an axis
    the free run along the cell's row or column. From a state ``(a, b)`` in a cell with
    ``S > 1``, every crossing before ``T = min(X_{a+m}, Y_{b+m})``, ``m = S - 1``, stays in the
    square, and so does every corner step's pair of side cells: the ray takes them all with no
    wall to check. The axis that reaches ``T`` takes its ``m`` crossings; the other takes
    ``#{Y_j < T}`` (or ``#{X_j < T}``), found by a guess from its step and exact single-entry
    corrections; a ray whose ``T`` is past ``max_range`` is done (no wall in range). One plain
    step then follows (the crossing that may enter a wall), and the two repeat. ``X_j`` and
    ``Y_j`` are the plain caster's sums, taken once per distinct origin coordinate and angle
    with a sequential ``np.add.accumulate`` (the same additions in the same order as its
    ``t += 1/|d|``), and a distance is always one of them, so the distances returned are the
    plain caster's bits (``tests/cognition/test_bvc_skip.py``).

    Parameters
    ----------
    grid
        The occupancy grid.
    reach
        Largest square side / run kept (cells, at most 64); jumps are at most this long. The
        range over the cell size (+ a few) is all a ray can use.
    """

    def __init__(self, grid: GridMap, reach: int = 64) -> None:
        self.grid = grid
        rows, cols = grid.shape
        pad = np.zeros((rows + 2, cols + 2), dtype=bool)
        pad[1:-1, 1:-1] = grid.free
        self.width = cols + 2
        self.n_pad = pad.size
        self.blocked = ~pad.ravel()  # (rows + 2) x (cols + 2), a ring of walls around the grid
        # layers 0-3: free squares towards (row step, col step) = (-,-), (-,+), (+,-), (+,+);
        # 4, 5: free run along the row towards -col, +col; 6, 7: along the column, -row, +row
        cap = max(min(int(reach), _MAX_REACH), 1)
        self.reach = cap
        layers = [_free_squares(pad, sr, sc, cap) for sr in (-1, 1) for sc in (-1, 1)]
        layers += [_free_run(pad, axis, sgn, cap) for axis in (1, 0) for sgn in (-1, 1)]
        self.free_box = np.concatenate([lay.ravel() for lay in layers]).astype(np.int32)

    def cast(self, xy: np.ndarray, angles: np.ndarray, max_range: float) -> np.ndarray:
        """``(n, k)`` distances (m) to the first wall, capped at ``max_range``."""
        xy = np.atleast_2d(np.asarray(xy, dtype=float))
        ang = np.asarray(angles, dtype=float)
        s = self.grid.cell_size
        length = int(math.ceil(max_range / s)) + 4  # X_j >= j: the last ones are past the range
        n_coord = len(np.unique(xy[:, 0])) + len(np.unique(xy[:, 1]))
        if len(xy) > 1 and n_coord * len(ang) * length > _TABLE_BUDGET:
            half = len(xy) // 2  # crossing tables too large: cast the points in two halves
            return np.concatenate([self.cast(xy[:half], ang, max_range),
                                   self.cast(xy[half:], ang, max_range)])
        return self._cast(xy, ang, max_range, length)

    def _cast(self, xy: np.ndarray, ang: np.ndarray, max_range: float,
              length: int) -> np.ndarray:
        grid = self.grid
        s = grid.cell_size
        n, k = len(xy), len(ang)
        rows, cols = grid.shape
        limit = max_range / s
        cx, cy = _unit_vectors(ang)
        px = (xy[:, 0] - grid.origin[0]) / s
        py = (xy[:, 1] - grid.origin[1]) / s
        # one table of crossings: per distinct x (then y) origin coordinate and angle, ``length``
        # crossings; a ray's pointers xp, yp index its next vertical and horizontal crossing
        ux, ix = np.unique(px, return_inverse=True)
        uy, iy = np.unique(py, return_inverse=True)
        tab = np.concatenate([_crossings(ux, cx, length), _crossings(uy, cy, length)])
        a_idx = np.tile(np.arange(k), n)
        xp = (np.repeat(ix.ravel(), k) * k + a_idx) * length
        yp = (np.repeat(iy.ravel(), k) * k + a_idx + len(ux) * k) * length
        col = np.repeat(np.floor(px).astype(np.int64), k)
        row = np.repeat(np.floor(py).astype(np.int64), k)
        w = self.width
        step_c = np.broadcast_to(np.where(cx > 0, 1, -1), (n, k)).ravel()
        step_rw = np.broadcast_to(np.where(cy > 0, w, -w), (n, k)).ravel()
        # the free-box layer each ray reads (RayGrid.__init__): its quadrant's squares, or the
        # run along its row (column) for a ray that never leaves it
        layer = np.where(cy > 0, 2, 0) + np.where(cx > 0, 1, 0)
        layer = np.where(np.abs(cy) <= 1e-12, np.where(cx > 0, 5, 4), layer)
        layer = np.where(np.abs(cx) <= 1e-12, np.where(cy > 0, 7, 6), layer)
        box_off = np.broadcast_to(layer * self.n_pad, (n, k)).ravel()
        out = np.full(n * k, limit)
        inside = (row >= 0) & (row < rows) & (col >= 0) & (col < cols)
        cell = np.where(inside, (row + 1) * w + col + 1, 0)  # flat index in the padded grid
        start_block = ~inside | self.blocked[cell]
        out[start_block] = 0.0
        active = np.flatnonzero(~start_block)
        cell, xp, yp = cell[active], xp[active], yp[active]
        sc, srw, bo = step_c[active], step_rw[active], box_off[active]
        blocked, box = self.blocked, self.free_box
        while len(active):
            gone = np.zeros(len(active), dtype=bool)
            # jump: all crossings before min(X[a + m], Y[b + m]) stay in the free box
            m = box[bo + cell] - 1
            j = np.flatnonzero(m > 0)
            if len(j):
                mj, x0, y0 = m[j], xp[j], yp[j]
                # at most to the rows' last crossings (past the range)
                xj = np.minimum(x0 + mj, x0 - x0 % length + (length - 1))
                yj = np.minimum(y0 + mj, y0 - y0 % length + (length - 1))
                tx, ty = tab[xj], tab[yj]
                t_end = np.minimum(tx, ty)
                done = t_end >= limit  # every crossing short of the range is free: no wall
                gone[j[done]] = True
                go = np.flatnonzero(~done)
                jg, xf, t_end = j[go], tx[go] <= ty[go], t_end[go]
                # the limiting axis takes its m crossings, the other its crossings below t_end
                cnt = _first_at_least(tab, np.where(xf, yp[jg], xp[jg]),
                                      np.where(xf, yj[go], xj[go]), t_end)
                new_x = np.where(xf, xj[go], cnt)
                new_y = np.where(xf, cnt, yj[go])
                cell[jg] += (new_x - xp[jg]) * sc[jg] + (new_y - yp[jg]) * srw[jg]
                xp[jg], yp[jg] = new_x, new_y
            # one plain step (Amanatides-Woo, as the plain caster's)
            mx, my = tab[xp], tab[yp]
            ax = mx < my
            ay = my < mx
            corner = np.flatnonzero(~ax & ~ay)  # through a cell corner exactly
            t = np.where(ax, mx, my)
            squeeze = blocked[cell[corner] + sc[corner]] | blocked[cell[corner] + srw[corner]]
            cell += np.where(ax, sc, srw)
            cell[corner] += sc[corner]
            xp += ~ay
            yp += ~ax
            hit = blocked[cell]
            hit[corner] |= squeeze
            far = t >= limit
            hit &= ~far & ~gone
            out[active[hit]] = t[hit]
            keep = np.flatnonzero(~hit & ~far & ~gone)
            active, cell, xp, yp = active[keep], cell[keep], xp[keep], yp[keep]
            sc, srw, bo = sc[keep], srw[keep], bo[keep]
        return np.minimum(out * s, max_range).reshape(n, k)


#: Longest square side / run a :class:`RayGrid` keeps (cells): longer jumps save little, and
#: the squares take one pass over the grid per cell of side.
_MAX_REACH = 64
#: Most entries (float64) of one call's crossing tables in :meth:`RayGrid.cast` (32 MB).
_TABLE_BUDGET = 1 << 22


def _crossings(coord: np.ndarray, direction: np.ndarray, n_cross: int) -> np.ndarray:
    """Flat ``(len(coord) * len(direction) * n_cross)`` table of a ray's crossing parameters of
    the cell lines along one axis: for origin coordinate ``coord[u]`` (cells) and direction
    component ``direction[a]``, entry ``j`` is the plain caster's ``t`` after ``j`` steps along
    the axis (its first crossing, then ``+ 1/|d|`` at a time, accumulated in order)."""
    u = coord[:, None]
    d = direction[None, :]
    cell = np.floor(u).astype(np.int64)
    with np.errstate(divide="ignore", invalid="ignore"):
        td = np.where(np.abs(d) > 1e-12, 1.0 / np.abs(d), np.inf)
        first = np.where(d > 0, (cell + 1 - u), (u - cell)) * td
    first = np.nan_to_num(first, nan=np.inf)
    seq = np.empty(first.shape + (n_cross,))
    seq[..., 0] = first
    seq[..., 1:] = np.broadcast_to(td, first.shape)[..., None]
    np.add.accumulate(seq, axis=-1, out=seq)  # sequential: the same sums as ``t += td``
    return seq.ravel()


def _first_at_least(tab: np.ndarray, lo: np.ndarray, hi: np.ndarray,
                    t: np.ndarray) -> np.ndarray:
    """Per ray, the least index ``i`` in ``[lo, hi]`` with ``tab[i] >= t``, given that the table
    rises from ``lo`` to ``hi`` in near-equal steps and ``tab[hi] >= t``: a guess from the first
    step's size, then moved by single entries until exact (the answer does not depend on the
    guess)."""
    t0 = tab[lo]
    with np.errstate(invalid="ignore", divide="ignore"):
        step = tab[np.minimum(lo + 1, len(tab) - 1)] - t0
        guess = np.ceil((t - t0) / step)
    guess = np.where((t0 < t) & np.isfinite(guess), guess, 0.0)
    i = np.clip(lo + guess.astype(np.int64), lo, hi)
    while True:  # up while below t, down while the one before is not
        up = np.flatnonzero(tab[i] < t)
        i[up] += 1
        dn = np.flatnonzero(i > lo)
        dn = dn[tab[i[dn] - 1] >= t[dn]]
        i[dn] -= 1
        if not len(up) and not len(dn):
            return i


def _free_squares(free: np.ndarray, step_r: int, step_c: int, cap: int) -> np.ndarray:
    """Per cell, the side ``S`` (at most ``cap``) of the largest all-free square with a corner in
    the cell and extending towards ``(step_r, step_c)``: cells ``(r + i * step_r, c + j *
    step_c)``, ``0 <= i, j < S``, are free (0 in a wall). ``free`` must end in walls."""
    a = free[:: -1 if step_r < 0 else 1, :: -1 if step_c < 0 else 1]
    sq = a.astype(np.int16)
    for _ in range(cap - 1):  # S = 1 + min(S below, S beside, S diagonal), to a fixed point
        nb = np.zeros_like(sq)
        nb[:-1, :-1] = np.minimum(np.minimum(sq[1:, :-1], sq[:-1, 1:]), sq[1:, 1:])
        new = np.where(a, np.minimum(nb + 1, cap), 0).astype(np.int16)
        if np.array_equal(new, sq):
            break
        sq = new
    return sq[:: -1 if step_r < 0 else 1, :: -1 if step_c < 0 else 1]


def _free_run(free: np.ndarray, axis: int, step: int, cap: int) -> np.ndarray:
    """Per cell, how many cells from it on (itself included, at most ``cap``) are free going
    ``step`` along ``axis`` (0 in a wall). ``free`` must end in walls."""
    a = free if axis == 1 else free.T
    a = a[:, ::-1] if step < 0 else a
    idx = np.arange(a.shape[1])
    wall = np.where(a, a.shape[1], idx[None, :])
    nxt = np.minimum.accumulate(wall[:, ::-1], axis=1)[:, ::-1]  # next wall at or after
    run = np.minimum(nxt - idx[None, :], cap).astype(np.int16)
    run = run[:, ::-1] if step < 0 else run
    return run if axis == 1 else run.T


def _plain_ray_distances(grid: GridMap, xy: np.ndarray, angles: np.ndarray,
                         max_range: float) -> np.ndarray:
    """The plain traversal of :func:`grid_ray_distances` (one cell per step; the reference)."""
    xy = np.atleast_2d(np.asarray(xy, dtype=float))
    ang = np.asarray(angles, dtype=float)
    s = grid.cell_size
    n, k = len(xy), len(ang)
    cx, cy = _unit_vectors(ang)
    dx = np.broadcast_to(cx, (n, k)).ravel()
    dy = np.broadcast_to(cy, (n, k)).ravel()
    px = np.repeat((xy[:, 0] - grid.origin[0]) / s, k)
    py = np.repeat((xy[:, 1] - grid.origin[1]) / s, k)
    col = np.floor(px).astype(np.int64)
    row = np.floor(py).astype(np.int64)
    step_c = np.where(dx > 0, 1, -1)
    step_r = np.where(dy > 0, 1, -1)
    with np.errstate(divide="ignore", invalid="ignore"):
        tdx = np.where(np.abs(dx) > 1e-12, 1.0 / np.abs(dx), np.inf)
        tdy = np.where(np.abs(dy) > 1e-12, 1.0 / np.abs(dy), np.inf)
        tmx = np.where(dx > 0, (col + 1 - px), (px - col)) * tdx
        tmy = np.where(dy > 0, (row + 1 - py), (py - row)) * tdy
    tmx = np.nan_to_num(tmx, nan=np.inf)
    tmy = np.nan_to_num(tmy, nan=np.inf)
    rows, cols = grid.shape
    free = grid.free
    limit = max_range / s
    out = np.full(n * k, limit)

    def blocked(r: np.ndarray, c: np.ndarray) -> np.ndarray:
        inside = (r >= 0) & (r < rows) & (c >= 0) & (c < cols)
        res = ~inside
        res[inside] = ~free[r[inside], c[inside]]
        return res

    start_block = blocked(row, col)
    out[start_block] = 0.0
    active = np.flatnonzero(~start_block)
    for _ in range(int(2 * math.ceil(limit)) + 4):
        if len(active) == 0:
            break
        mx, my = tmx[active], tmy[active]
        ax = mx < my
        ay = my < mx
        corner = ~ax & ~ay  # through a cell corner exactly: a diagonal step
        t = np.where(ax, mx, my)
        r0, c0 = row[active], col[active]
        sc, sr = step_c[active], step_r[active]
        # a ray passes a corner only if both cells beside the diagonal are free (as a diagonal
        # move on the grid, spatial.paths): the same rule whichever axis comes first, so a plan
        # turned by 90 degrees casts the turned rays
        squeeze = corner & (blocked(r0, c0 + sc) | blocked(r0 + sr, c0))
        col[active] += np.where(ax | corner, sc, 0)
        row[active] += np.where(ay | corner, sr, 0)
        tmx[active] += np.where(ax | corner, tdx[active], 0.0)
        tmy[active] += np.where(ay | corner, tdy[active], 0.0)
        far = t >= limit
        hit = (blocked(row[active], col[active]) | squeeze) & ~far
        out[active[hit]] = t[hit]
        active = active[~hit & ~far]
    return np.minimum(out * s, max_range).reshape(n, k)


def _unit_vectors(angles: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(cos, sin)`` of ray angles, built so that the plan's symmetries are exact in floating
    point: an angle ``a`` in [0, pi/2] gets ``cos a`` and ``sin a = cos(pi/2 - a)`` (so 45
    degrees has equal components), other quadrants the exact quarter-turn swaps of these."""
    a = np.asarray(angles, float) % (2 * math.pi)
    q = np.floor(a / (math.pi / 2) + 1e-12).astype(int) % 4
    r = a - q * (math.pi / 2)
    r = np.clip(r, 0.0, math.pi / 2)
    c, s = np.cos(r), np.cos(math.pi / 2 - r)
    c = np.where(r == 0.0, 1.0, c)
    s = np.where(r == 0.0, 0.0, s)
    cx = np.choose(q, [c, -s, -c, s])
    cy = np.choose(q, [s, c, -s, -c])
    return cx, cy


@dataclass(frozen=True)
class BVCConfig:
    """BVC population parameters (Barry et al. 2006, scaled from a rat box to a building)."""

    distances: tuple[float, ...] = (0.25, 0.5, 1.0, 2.0, 3.0, 4.5, 6.0)  # preferred distances (m)
    n_directions: int = 12  # preferred allocentric directions, evenly spaced from east
    sigma_0: float = 0.2  # radial width at zero distance (m); Barry: 0.122 m
    beta: float = 1.5  # distance at which the radial width doubles (m); Barry: 1.83 m
    sigma_ang: float = 0.2  # angular width (rad); Barry: 0.2 rad
    n_rays: int = 72  # rays cast per point (every 5 degrees)
    max_range: float = 9.0  # rays reaching this far see no boundary (m)


class BoundaryVectorCells:
    """A population of BVCs over the preferred distances x directions of :class:`BVCConfig`.

    Cell ``j * n_directions + i`` prefers distance ``distances[j]`` and direction ``phi_i = 2 pi i /
    n_directions``.

    Examples
    --------
    >>> from snap_behav.catalog import load_venue
    >>> bvc = BoundaryVectorCells()
    >>> grid = load_venue("fourroom").grid()
    >>> bvc.rates(grid, [[2.5, 2.5]]).shape
    (1, 84)
    """

    def __init__(self, config: BVCConfig | None = None) -> None:
        self.config = config or BVCConfig()
        c = self.config
        self.directions = 2 * math.pi * np.arange(c.n_directions) / c.n_directions
        self.ray_angles = 2 * math.pi * np.arange(c.n_rays) / c.n_rays
        d, phi = np.meshgrid(np.asarray(c.distances, float), self.directions, indexing="ij")
        self.pref_distance = d.ravel()  # (cells,)
        self.pref_direction = phi.ravel()
        self.sigma_rad = c.sigma_0 * (1.0 + self.pref_distance / c.beta)
        dtheta = self.ray_angles[None, :] - self.pref_direction[:, None]
        dtheta = (dtheta + math.pi) % (2 * math.pi) - math.pi
        ang = np.exp(-0.5 * (dtheta / c.sigma_ang) ** 2) * (2 * math.pi / c.n_rays)
        # keep, per cell, only the rays within 3.5 sigma_ang (the rest weigh < 0.3 %)
        m = int(min(c.n_rays, 2 * math.ceil(3.5 * c.sigma_ang / (2 * math.pi / c.n_rays)) + 1))
        keep = np.argsort(-ang, axis=1, kind="stable")[:, :m]
        weights = np.zeros_like(ang)
        np.put_along_axis(weights, keep, np.take_along_axis(ang, keep, axis=1), axis=1)
        # per preferred direction (the same for every preferred distance): its kept rays, in
        # ascending ray order, and their angular weights, (directions, m) each
        self._ang_rays = np.sort(keep[: c.n_directions], axis=1)
        self._ang_weights = np.take_along_axis(weights[: c.n_directions], self._ang_rays,
                                               axis=1).astype(np.float32)
        # normalisation: infinite wall at d_i perpendicular to phi_i
        with np.errstate(divide="ignore"):
            cosd = np.cos(dtheta)
            r_wall = np.where(cosd > 1e-6, self.pref_distance[:, None] / np.maximum(cosd, 1e-6),
                              np.inf)
        self._norm = 1.0
        r_wall = np.where(r_wall <= c.max_range, r_wall, np.inf)
        # each cell's own response to its own wall
        self._norm = np.array([self._response(r_wall[i])[i] for i in range(self.n_cells)])

    @property
    def n_cells(self) -> int:
        """Number of cells (preferred distances x preferred directions)."""
        return int(len(self.pref_distance))

    def _response(self, r: np.ndarray, chunk: int = 8192) -> np.ndarray:
        """Rates from ray distances ``r`` (..., n_rays); inf = no boundary.

        The sum is separable: the radial term depends only on a cell's preferred distance and
        the angular weight only on its preferred direction, so the radial Gaussians are taken
        once per (ray, preferred distance) and summed, per preferred direction, over its kept
        rays (within 3.5 sigma_ang) in a fixed order, one elementwise pass per kept ray. Every
        row's sum is thus computed the same way however many rows come with it (a BLAS matrix
        product is not: its rounding depends on the batch's shape and the CPU's kernels), so a
        :class:`BVCField` rebuilt in part equals one built from scratch, bit for bit.
        """
        r = np.asarray(r, dtype=np.float32)
        lead = r.shape[:-1]
        flat = r.reshape(-1, r.shape[-1])
        nd = self.config.n_directions
        dist = self.pref_distance[::nd].astype(np.float32)[:, None]  # (distances, 1)
        sig = self.sigma_rad[::nd].astype(np.float32)[:, None]
        out = np.empty((len(flat), self.n_cells), dtype=np.float32)
        for i in range(0, len(flat), chunk):
            z = (flat[i:i + chunk, None, :] - dist) / sig  # (m, distances, rays)
            rad = np.exp(-0.5 * z**2) / (math.sqrt(2 * math.pi) * sig)
            acc = rad[:, :, self._ang_rays[:, 0]] * self._ang_weights[:, 0]
            for k in range(1, self._ang_rays.shape[1]):
                acc += rad[:, :, self._ang_rays[:, k]] * self._ang_weights[:, k]
            out[i:i + chunk] = acc.reshape(len(z), -1)  # (m, distances x directions)
        return (out / self._norm).astype(float).reshape(*lead, self.n_cells)

    def prepare(self, grid: GridMap) -> RayGrid:
        """The :class:`RayGrid` :meth:`ray_distances` builds for ``grid`` (to share it across
        calls on parts of one lattice)."""
        return RayGrid(grid, int(math.ceil(self.config.max_range / grid.cell_size)) + 4)

    def ray_distances(self, grid: GridMap, xy: np.ndarray, chunk: int = 4096,
                      prepared: RayGrid | None = None) -> np.ndarray:
        """Distance (m) to the nearest wall along each ray; ``inf`` beyond ``max_range``
        (``prepared``: :meth:`prepare`'s grid, else built here where it pays)."""
        xy = np.atleast_2d(np.asarray(xy, dtype=float))
        c = self.config
        out = np.empty((len(xy), c.n_rays))
        if prepared is None and _worth_preparing(grid, len(xy) * c.n_rays):
            prepared = self.prepare(grid)
        for i in range(0, len(xy), chunk):
            out[i:i + chunk] = grid_ray_distances(grid, xy[i:i + chunk], self.ray_angles,
                                                  c.max_range, prepared=prepared)
        return np.where(out >= c.max_range - 1e-9, np.inf, out)

    def rates_from_rays(self, rays: np.ndarray) -> np.ndarray:
        """Population activity ``(..., n_cells)`` from ray distances ``(..., n_rays)``."""
        return self._response(rays)

    def rates(self, grid: GridMap, xy: np.ndarray) -> np.ndarray:
        """Population activity at each point ``(n, 2)`` -> ``(n, n_cells)``."""
        return self.rates_from_rays(self.ray_distances(grid, xy))

    def boundary_signal(self, rates: np.ndarray, heading: np.ndarray,
                        within: float | np.ndarray = 4.5) -> np.ndarray:
        """Strength of "a boundary near in heading h" read from the population.

        The activity of the cells whose preferred distance is at most ``within`` metres,
        interpolated between the two preferred directions around ``heading`` and maximised over
        distance.

        Parameters
        ----------
        rates
            ``(n, n_cells)`` activity.
        heading
            ``(n,)`` allocentric headings (rad).
        within
            Only cells preferring boundaries at most this far count (scalar or ``(n,)``); a
            point with no such cell gets 0.

        Returns
        -------
        ndarray
            ``(n,)`` signal, ~1 for a wall across the heading at a preferred distance, ~0 with
            open space ahead.
        """
        c = self.config
        rates = np.atleast_2d(rates)
        nd = c.n_directions
        grid = rates.reshape(len(rates), len(c.distances), nd)
        within = np.broadcast_to(np.asarray(within, float), (len(rates),))
        keep = np.asarray(c.distances)[None, :] <= within[:, None] + 1e-9  # (n, distances)
        pos = (np.asarray(heading, float) % (2 * math.pi)) / (2 * math.pi / nd)
        i0 = np.floor(pos).astype(int) % nd
        i1 = (i0 + 1) % nd
        w = pos - np.floor(pos)
        rows = np.arange(len(rates))
        sig = (1 - w)[:, None] * grid[rows, :, i0] + w[:, None] * grid[rows, :, i1]
        return np.where(keep, sig, 0.0).max(axis=1)

    def boundary_near(self, rates: np.ndarray, heading: np.ndarray, within: float = 4.5,
                      threshold: float = 0.5) -> np.ndarray:
        """True where :meth:`boundary_signal` exceeds ``threshold`` (the planner's switch, 3.5)."""
        return self.boundary_signal(rates, heading, within) > threshold


#: Version of what :class:`BVCField` tables hold; bump it whenever their contents change for the
#: same inputs (disk caches of the tables put it in their keys). 2: blocked lattice points take
#: the nearest free point's activity (was all zero).
FIELD_VERSION = 2
#: Lattice points whose rays and rates a :class:`BVCField` computes at once (bounds the float64
#: temporaries to ~100 MB; the numbers do not depend on it).
FIELD_CHUNK = 1 << 16


def _fill_blocked(table: np.ndarray, rays: np.ndarray, free: np.ndarray) -> None:
    """Give every lattice point in a blocked grid cell the activity and rays of the nearest
    lattice point in a free cell (in place).

    The occupancy grid the rays are cast on has 1 m cells; the agent's body area is finer,
    so an agent can stand in a cell the grid marks blocked (beside a door slab or a wall
    corner). Rays cast from such a point would report no boundary at all (all-zero rates),
    and an agent there saw open space in every heading and stayed in vector navigation,
    pressed against the wall (dev plan gen:streets:2000 D1, issue 13). It senses what it
    would sense a step away instead.
    """
    if free.all() or not free.any():
        return
    from scipy.ndimage import distance_transform_edt

    iy, ix = distance_transform_edt(~free, return_distances=False, return_indices=True)
    src = (iy * free.shape[1] + ix).ravel()
    blocked = np.flatnonzero(~free.ravel())
    table[blocked] = table[src[blocked]]
    rays[blocked] = rays[src[blocked]]


#: Lattice points from which a :class:`BVCField` with ``lazy=None`` computes its rows on first
#: read instead of all at once (agents visit a small part of a large plan; issue 18).
LAZY_POINTS = 1 << 20


class _Rows:
    """One field's own rows: the activity and capped rays of lattice points ``pts`` (all in
    free cells of ``grid``), computed at once, given (``table``, ``rays``), or each on its
    first read (``lazy``: the arrays are allocated zero, pages the reads never reach stay
    unused). A row is computed from its point's rays alone, so the numbers do not depend on
    when or with which others it is computed."""

    def __init__(self, bvc: BoundaryVectorCells, grid: GridMap, pts: np.ndarray,
                 table: np.ndarray | None = None, rays: np.ndarray | None = None,
                 lazy: bool = False) -> None:
        self.bvc, self.grid, self.pts = bvc, grid, pts
        self.done: np.ndarray | None = None  # None: every row computed
        self.prepared = None
        if table is not None:
            self.table, self.rays = table, rays
            return
        self.table = np.zeros((len(pts), bvc.n_cells), dtype=np.float32)
        self.rays = np.zeros((len(pts), bvc.config.n_rays), dtype=np.float32)
        if lazy and len(pts):
            self.done = np.zeros(len(pts), dtype=bool)
        else:
            self._compute(np.arange(len(pts)))

    def __len__(self) -> int:
        return len(self.table)

    def _compute(self, rows: np.ndarray) -> None:
        bvc, grid = self.bvc, self.grid
        # in parts of FIELD_CHUNK points (the float64 rays and rates of all of them at once
        # were ~3 GB at 2.5 M points, issue 18), one prepared grid for all: every point's
        # rays and rates are computed on their own, so the numbers are the same
        if self.prepared is None and len(rows) and _worth_preparing(
                grid, len(rows) * bvc.config.n_rays):
            self.prepared = bvc.prepare(grid)
        for i in range(0, len(rows), FIELD_CHUNK):
            part = rows[i:i + FIELD_CHUNK]
            r = bvc.ray_distances(grid, self.pts[part], prepared=self.prepared)
            self.rays[part] = np.minimum(r, bvc.config.max_range)
            self.table[part] = bvc.rates_from_rays(r)

    def ensure(self, rows: np.ndarray) -> None:
        """Compute the rows among ``rows`` not computed yet."""
        if self.done is None:
            return
        need = rows[~self.done[rows]]
        if len(need):
            need = np.unique(need)
            self._compute(need)
            self.done[need] = True


def lattice_points(grid: GridMap, spacing: float = 0.25) -> tuple[np.ndarray, int, int]:
    """The BVC lattice over ``grid``'s bounding box: cell centres of a ``spacing`` raster from
    the grid's origin, row-major from the lower left (what :class:`BVCField` tabulates).

    Returns
    -------
    tuple
        ``(points (nx * ny, 2), nx, ny)``.

    Examples
    --------
    >>> from snap_behav.catalog import load_venue
    >>> from snap_behav.cognition.bvc import lattice_points
    >>> grid = load_venue("fourroom").grid()
    >>> pts, nx, ny = lattice_points(grid, 0.5)
    >>> (nx, ny) == (2 * grid.shape[1], 2 * grid.shape[0]), pts.shape == (nx * ny, 2)
    (True, True)
    """
    rows, cols = grid.shape
    nx = int(math.ceil(cols * grid.cell_size / spacing))
    ny = int(math.ceil(rows * grid.cell_size / spacing))
    origin = np.asarray(grid.origin, float)
    xs = origin[0] + (np.arange(nx) + 0.5) * spacing
    ys = origin[1] + (np.arange(ny) + 0.5) * spacing
    gx, gy = np.meshgrid(xs, ys)
    return np.stack([gx.ravel(), gy.ravel()], -1), nx, ny


class BVCField:
    """BVC activity precomputed on a lattice over a grid, for fast look-up in batched rollouts.

    Only the lattice points in free grid cells have rows of their own; a point in a blocked
    cell reads the row of the nearest free point (:func:`_fill_blocked`'s rule, through an
    index per lattice point), and a field built from a ``base`` shares the base's rows
    wherever no grid change is within the rays' reach (the task worlds of one plan hold
    only the rows their doors change, not a copy of the whole table; issue 18). The numbers
    read are those of a dense table over the whole lattice, bit for bit (:attr:`table` and
    :attr:`rays` build that dense table on request).

    Parameters
    ----------
    bvc
        The population.
    grid
        Occupancy grid the rays are cast on (a test-time layout's grid).
    spacing
        Lattice spacing (m); a query takes the nearest lattice point.
    base
        A field of the same lattice over a grid with other doors: its rows are shared where no
        change is within the rays' reach (the same numbers, less work and memory).
    cache
        Read the tables from / write them to the disk cache (:mod:`snap_behav.cache`, off
        when ``$SNAP_BEHAV_CACHE`` is ``off``); the numbers are the same either way.
    lazy
        Compute each row on its first read instead of all at once (a field read by a few
        agents on a large plan needs a small part of its rows; issue 18). None: where the
        lattice has more than :data:`LAZY_POINTS` points and no stored table is found. A lazy
        field is not stored on disk. The numbers are the same either way.
    """

    def __init__(self, bvc: BoundaryVectorCells, grid: GridMap, spacing: float = 0.25,
                 base: BVCField | None = None, cache: bool = False,
                 lazy: bool | None = None) -> None:
        self.bvc = bvc
        self.grid = grid
        self.spacing = spacing
        self.origin = np.asarray(grid.origin, float)
        pts, self.nx, self.ny = lattice_points(grid, spacing)
        free = grid.is_free_xy(pts)
        redo = self._changed_since(base, pts)  # None: every point (no usable base)
        own = np.flatnonzero(free) if redo is None else redo[free[redo]]
        stored = _FieldStore(self, free) if cache else None
        hit = stored.load() if stored is not None else None
        if lazy is None:
            lazy = hit is None and len(pts) > LAZY_POINTS
        self.lazy = bool(lazy) and hit is None
        if hit is not None:
            table, rays = hit
            if redo is not None:  # keep the rows the base does not share
                rank = np.cumsum(free) - 1
                table, rays = table[rank[own]], rays[rank[own]]
            mine = _Rows(bvc, grid, pts[own], table, rays)
        else:
            mine = _Rows(bvc, grid, pts[own], lazy=self.lazy)
        shared = base._parts if redo is not None else []
        off = sum(len(p) for p in shared)
        # global row of every lattice point: its own row, the base's, or (blocked cell) the
        # nearest free point's
        index = np.full(len(pts), -1, dtype=np.int64)
        if redo is not None:
            keep = np.ones(len(pts), dtype=bool)
            keep[redo] = False
            index[keep] = base._index_rows[keep]
        index[own] = off + np.arange(len(own))
        parts = [*shared, mine]
        if free.any() and not free.all():
            from scipy.ndimage import distance_transform_edt

            iy, ix = distance_transform_edt(~free.reshape(self.ny, self.nx),
                                            return_distances=False, return_indices=True)
            src = (iy * self.nx + ix).ravel()
            blocked = np.flatnonzero(~free)
            index[blocked] = index[src[blocked]]
        if (index < 0).any():  # no free point at all: rows of zeros (as a dense table held)
            index[index < 0] = off + len(mine)  # mine holds no row here: replaced
            parts[-1] = _Rows(bvc, grid, np.zeros((1, 2)),
                              np.zeros((1, bvc.n_cells), np.float32),
                              np.zeros((1, bvc.config.n_rays), np.float32))
        self._shared = shared
        self._parts = parts
        self._index_rows = index
        if hit is None and stored is not None and not self.lazy:
            if redo is None:
                stored.save(mine.table, mine.rays)
            else:  # the free points' rows in lattice order (shared ones included)
                rows = index[np.flatnonzero(free)]
                stored.save(self._gather(0, rows), self._gather(1, rows))

    def _changed_since(self, base: BVCField | None, pts: np.ndarray) -> np.ndarray | None:
        """Lattice points whose rays can differ from ``base``'s (None: compute all).

        A ray stops at ``max_range``, so it only visits cells within that many metres: a point
        whose cell is farther (Chebyshev, plus one cell) from every cell where the two grids
        differ casts exactly the same rays, and keeps ``base``'s rows.
        """
        g = self.grid
        if (base is None or base.bvc.config != self.bvc.config or base.spacing != self.spacing
                or base.grid.shape != g.shape or base.grid.cell_size != g.cell_size
                or not np.array_equal(base.origin, self.origin)):
            return None
        from scipy.ndimage import binary_dilation

        changed = base.grid.free != g.free
        reach = int(math.ceil(self.bvc.config.max_range / g.cell_size)) + 1
        # the square's dilation as a column's then a row's (the same cells: a square is the
        # Minkowski sum of the two segments), 2 (2 reach + 1) instead of (2 reach + 1)^2
        # operations per cell (~12 CPU-s at 160,000 m2 at 0.25 m cells; issue 18)
        near = binary_dilation(binary_dilation(changed, np.ones((2 * reach + 1, 1), bool)),
                               np.ones((1, 2 * reach + 1), bool))
        rc = np.clip(g.world_to_cell(pts), 0, np.array(g.shape) - 1)
        return np.flatnonzero(near[rc[:, 0], rc[:, 1]])

    def _gather(self, which: int, rows: np.ndarray, col: np.ndarray | None = None
                ) -> np.ndarray:
        """Rows ``rows`` (global row numbers) of the activity (``which`` 0) or rays (1), or
        with ``col`` the one entry ``col`` of each."""
        parts = self._parts
        p0 = parts[0]
        if len(parts) == 1:
            p0.ensure(rows)
            first = p0.rays if which else p0.table
            return first[rows] if col is None else first[rows, col]
        # the first part (the base's rows: most reads), then the few rows of the others
        lo = len(p0)
        head = np.minimum(rows, lo - 1)
        if p0.done is not None:
            p0.ensure(rows[rows < lo])
        first = p0.rays if which else p0.table
        out = first[head] if col is None else first[head, col]
        for j, part in enumerate(parts[1:], 2):
            sel = np.flatnonzero((rows >= lo) if j == len(parts)
                                 else (rows >= lo) & (rows < lo + len(part)))
            if len(sel):
                local = rows[sel] - lo
                part.ensure(local)
                a = part.rays if which else part.table
                out[sel] = a[local] if col is None else a[local, col[sel]]
            lo += len(part)
        return out

    @property
    def n_rows(self) -> int:
        """Rows this field holds itself (not shared with its base)."""
        return sum(len(p) for p in self._parts[len(self._shared):])

    @property
    def rows_computed(self) -> int:
        """Rows this field has computed or read so far (all of them unless ``lazy``)."""
        own = self._parts[len(self._shared):]
        return sum(len(p) if p.done is None else int(p.done.sum()) for p in own)

    @property
    def table(self) -> np.ndarray:
        """``(ny * nx, n_cells)`` activity of every lattice point, as a new dense array."""
        return self._gather(0, self._index_rows)

    @property
    def rays(self) -> np.ndarray:
        """``(ny * nx, n_rays)`` capped ray distances of every lattice point (a new array)."""
        return self._gather(1, self._index_rows)

    def _index(self, xy: np.ndarray) -> np.ndarray:
        xy = np.atleast_2d(np.asarray(xy, float))
        ix = np.clip(((xy[:, 0] - self.origin[0]) / self.spacing).astype(int), 0, self.nx - 1)
        iy = np.clip(((xy[:, 1] - self.origin[1]) / self.spacing).astype(int), 0, self.ny - 1)
        return self._index_rows[iy * self.nx + ix]

    def reads_own_row(self, xy: np.ndarray) -> np.ndarray:
        """``(n,)`` bool: the lattice point each query reads lies in a free cell of this
        field's grid (False: it reads the nearest free point's row, e.g. a doorway that is
        closed here)."""
        xy = np.atleast_2d(np.asarray(xy, float))
        ix = np.clip(((xy[:, 0] - self.origin[0]) / self.spacing).astype(int), 0, self.nx - 1)
        iy = np.clip(((xy[:, 1] - self.origin[1]) / self.spacing).astype(int), 0, self.ny - 1)
        pts = self.origin + (np.stack([ix, iy], axis=1) + 0.5) * self.spacing
        return self.grid.is_free_xy(pts)

    def rates(self, xy: np.ndarray) -> np.ndarray:
        """``(n, n_cells)`` activity at the nearest lattice point of each query."""
        return self._gather(0, self._index(xy))

    def rays_at(self, xy: np.ndarray) -> np.ndarray:
        """``(n, n_rays)`` distances (m) to the wall along every cast ray (capped)."""
        return self._gather(1, self._index(xy))

    def ray_toward(self, xy: np.ndarray, heading: np.ndarray) -> np.ndarray:
        """Distance (m) to the wall along the cast ray nearest each heading (capped)."""
        n_rays = self.bvc.config.n_rays
        k = np.rint((np.asarray(heading, float) % (2 * math.pi)) / (2 * math.pi / n_rays))
        rows = self._index(xy)
        col = k.astype(int) % n_rays
        if col.shape != rows.shape:
            col = np.broadcast_to(col, rows.shape)
        return self._gather(1, rows, col)

    def nearest_boundary(self, xy: np.ndarray) -> np.ndarray:
        """Distance (m) to the nearest wall seen by any ray (capped at ``max_range``)."""
        return self.rays_at(xy).min(axis=1)


#: Cache kind of the BVC lattice tables (:mod:`snap_behav.cache`).
FIELD_KIND = "bvc-field"
#: Bump when what a stored BVC table holds changes meaning (the key also hashes this module's
#: source, so an edited ray caster or response never reads an old table).
FIELD_FORMAT = 1


class _FieldStore:
    """A :class:`BVCField`'s tables on disk (issue 18): the rows of the lattice points in free
    grid cells (every other row is 0 before :func:`_fill_blocked`), float32 as computed (the
    controller reads these numbers; float16 would change its actions), deflate-compressed.

    The key holds everything the rows depend on: the grid (cells, cell size, origin), the
    BVC configuration, the lattice spacing, :data:`FIELD_FORMAT` and the SHA-256 of this
    module's source (plus, through :func:`snap_behav.cache.content_key`, the package and
    numpy versions). A ``base`` field changes how the rows are computed, not their values
    (the rebuilt-in-part field equals a fresh one bit for bit), so it is not in the key.
    """

    def __init__(self, field: BVCField, free: np.ndarray) -> None:
        from dataclasses import asdict
        from hashlib import sha256
        from pathlib import Path

        from snap_behav import cache as disk

        self.disk = disk
        self.field = field
        self.rows = np.flatnonzero(free)
        self.n = len(free)
        g = field.grid
        self.key = "" if disk.cache_dir() is None else disk.content_key(
            FIELD_KIND, {"free": np.packbits(g.free, axis=None), "shape": list(g.shape),
                         "cell_size": float(g.cell_size),
                         "origin": [float(v) for v in g.origin]},
            asdict(field.bvc.config), float(field.spacing), FIELD_FORMAT,
            sha256(Path(__file__).read_bytes()).hexdigest())

    def load(self) -> tuple[np.ndarray, np.ndarray] | None:
        """The stored ``(table, rays)`` rows of the free lattice points (in lattice order), or
        None (absent, off, unusable)."""
        if not self.key:
            return None
        hit = self.disk.load(FIELD_KIND, self.key)
        if hit is None:
            return None
        a, _ = hit
        bvc = self.field.bvc
        shapes = {"table": (len(self.rows), bvc.n_cells), "rays": (len(self.rows),
                                                                    bvc.config.n_rays)}
        if any(name not in a or a[name].shape != shp or a[name].dtype != np.float32
               for name, shp in shapes.items()):
            import logging

            logging.getLogger(__name__).warning(
                "cache: BVC table %s does not fit its grid; rebuilding", self.key[:12])
            return None
        return a["table"], a["rays"]

    def save(self, table: np.ndarray, rays: np.ndarray) -> None:
        """Store the free lattice points' rows ``table``, ``rays`` (in lattice order)."""
        if self.key:
            self.disk.save(FIELD_KIND, self.key, {"table": table, "rays": rays},
                           {"lattice": [self.field.ny, self.field.nx],
                            "rows": int(len(self.rows))}, compress=True)
