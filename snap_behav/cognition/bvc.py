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

__all__ = ["BVCConfig", "BVCField", "BoundaryVectorCells", "grid_ray_distances"]


def grid_ray_distances(grid: GridMap, xy: np.ndarray, angles: np.ndarray,
                       max_range: float) -> np.ndarray:
    """Exact distance (m) from points to the first wall cell along each ray (grid traversal).

    Amanatides & Woo (1987) voxel traversal on the occupancy grid, vectorised over all
    point x angle rays: exact for plans whose walls are grid cells (ASCII maps), and ~100x
    faster than marching (:func:`snap_behav.spatial.paths.cast_rays` gives the same distances
    up to its step). Cells outside the grid count as walls.

    Returns
    -------
    ndarray
        ``(n, k)`` distances, capped at ``max_range``.
    """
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

    def ray_distances(self, grid: GridMap, xy: np.ndarray, chunk: int = 4096) -> np.ndarray:
        """Distance (m) to the nearest wall along each ray; ``inf`` beyond ``max_range``."""
        xy = np.atleast_2d(np.asarray(xy, dtype=float))
        c = self.config
        out = np.empty((len(xy), c.n_rays))
        for i in range(0, len(xy), chunk):
            out[i:i + chunk] = grid_ray_distances(grid, xy[i:i + chunk], self.ray_angles,
                                                  c.max_range)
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


class BVCField:
    """BVC activity precomputed on a lattice over a grid, for fast look-up in batched rollouts.

    Parameters
    ----------
    bvc
        The population.
    grid
        Occupancy grid the rays are cast on (a test-time layout's grid).
    spacing
        Lattice spacing (m); a query takes the nearest lattice point.
    base
        A field of the same lattice over a grid with other doors: its rows are reused where no
        change is within the rays' reach (the same numbers, less work).
    cache
        Read the tables from / write them to the disk cache (:mod:`snap_behav.cache`, off
        when ``$SNAP_BEHAV_CACHE`` is ``off``); the numbers are the same either way.
    """

    def __init__(self, bvc: BoundaryVectorCells, grid: GridMap, spacing: float = 0.25,
                 base: BVCField | None = None, cache: bool = False) -> None:
        self.bvc = bvc
        self.grid = grid
        self.spacing = spacing
        rows, cols = grid.shape
        h, w = rows * grid.cell_size, cols * grid.cell_size
        self.origin = np.asarray(grid.origin, float)
        self.nx = int(math.ceil(w / spacing))
        self.ny = int(math.ceil(h / spacing))
        xs = self.origin[0] + (np.arange(self.nx) + 0.5) * spacing
        ys = self.origin[1] + (np.arange(self.ny) + 0.5) * spacing
        gx, gy = np.meshgrid(xs, ys)
        pts = np.stack([gx.ravel(), gy.ravel()], -1)
        stored = _FieldStore(self, pts) if cache else None
        hit = stored.load() if stored is not None else None
        if hit is not None:
            table, rays = hit
        else:
            table, rays = self._compute(pts, base)
            if stored is not None:
                stored.save(table, rays)
        _fill_blocked(table, rays, grid.is_free_xy(pts).reshape(self.ny, self.nx))
        self.table = table
        self.rays = rays  # capped at max_range

    def _compute(self, pts: np.ndarray, base: BVCField | None
                 ) -> tuple[np.ndarray, np.ndarray]:
        """Rays and activity at every lattice point in a free cell (others 0), cast afresh or
        taken from ``base`` where no grid change is within reach."""
        bvc, grid = self.bvc, self.grid
        redo = self._changed_since(base, pts)
        if redo is None:
            table = np.zeros((len(pts), bvc.n_cells), dtype=np.float32)
            rays = np.zeros((len(pts), bvc.config.n_rays), dtype=np.float32)
            redo = np.arange(len(pts))
        else:
            table, rays = base.table.copy(), base.rays.copy()
            table[redo] = 0.0
            rays[redo] = 0.0
        free = redo[grid.is_free_xy(pts[redo])]
        if len(free):
            r = bvc.ray_distances(grid, pts[free])
            rays[free] = np.minimum(r, bvc.config.max_range)
            table[free] = bvc.rates_from_rays(r)
        return table, rays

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
        near = binary_dilation(changed, np.ones((2 * reach + 1, 2 * reach + 1), bool))
        rc = np.clip(g.world_to_cell(pts), 0, np.array(g.shape) - 1)
        return np.flatnonzero(near[rc[:, 0], rc[:, 1]])

    def _index(self, xy: np.ndarray) -> np.ndarray:
        xy = np.atleast_2d(np.asarray(xy, float))
        ix = np.clip(((xy[:, 0] - self.origin[0]) / self.spacing).astype(int), 0, self.nx - 1)
        iy = np.clip(((xy[:, 1] - self.origin[1]) / self.spacing).astype(int), 0, self.ny - 1)
        return iy * self.nx + ix

    def rates(self, xy: np.ndarray) -> np.ndarray:
        """``(n, n_cells)`` activity at the nearest lattice point of each query."""
        return self.table[self._index(xy)]

    def rays_at(self, xy: np.ndarray) -> np.ndarray:
        """``(n, n_rays)`` distances (m) to the wall along every cast ray (capped)."""
        return self.rays[self._index(xy)]

    def ray_toward(self, xy: np.ndarray, heading: np.ndarray) -> np.ndarray:
        """Distance (m) to the wall along the cast ray nearest each heading (capped)."""
        n_rays = self.rays.shape[1]
        k = np.rint((np.asarray(heading, float) % (2 * math.pi)) / (2 * math.pi / n_rays))
        return self.rays[self._index(xy), k.astype(int) % n_rays]

    def nearest_boundary(self, xy: np.ndarray) -> np.ndarray:
        """Distance (m) to the nearest wall seen by any ray (capped at ``max_range``)."""
        return self.rays[self._index(xy)].min(axis=1)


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

    def __init__(self, field: BVCField, pts: np.ndarray) -> None:
        from dataclasses import asdict
        from hashlib import sha256
        from pathlib import Path

        from snap_behav import cache as disk

        self.disk = disk
        self.field = field
        self.rows = np.flatnonzero(field.grid.is_free_xy(pts))
        self.n = len(pts)
        g = field.grid
        self.key = "" if disk.cache_dir() is None else disk.content_key(
            FIELD_KIND, {"free": np.packbits(g.free, axis=None), "shape": list(g.shape),
                         "cell_size": float(g.cell_size),
                         "origin": [float(v) for v in g.origin]},
            asdict(field.bvc.config), float(field.spacing), FIELD_FORMAT,
            sha256(Path(__file__).read_bytes()).hexdigest())

    def load(self) -> tuple[np.ndarray, np.ndarray] | None:
        """The dense ``(table, rays)`` from the stored rows, or None (absent, off, unusable)."""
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
        table = np.zeros((self.n, bvc.n_cells), dtype=np.float32)
        rays = np.zeros((self.n, bvc.config.n_rays), dtype=np.float32)
        table[self.rows] = a["table"]
        rays[self.rows] = a["rays"]
        return table, rays

    def save(self, table: np.ndarray, rays: np.ndarray) -> None:
        if self.key:
            self.disk.save(FIELD_KIND, self.key, {"table": table[self.rows],
                                                  "rays": rays[self.rows]},
                           {"lattice": [self.field.ny, self.field.nx],
                            "rows": int(len(self.rows))}, compress=True)
