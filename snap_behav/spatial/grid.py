"""Occupancy grids: rasterising a layout, cell <-> world conversion, state indexing.

Rasterising rule (partial cells): a cell is free when its **centre** lies in the layout's free area
(closed doors are walls); ``shapely.contains_xy`` tests all centres at once. Walls thinner than a
cell (real plans, IMDF, meshes) could fall between two centres and leak, so a second pass keeps
them: wherever the segment joining two free 8-neighbour centres leaves the free area, the one of
the two cells whose centre is nearer the free area's boundary becomes a wall
(:func:`seal_thin_walls`). Maps drawn on the grid (ASCII) are unchanged by it. An opening
narrower than a cell that no centre-to-centre segment passes through stays closed. Cells are
``cell_size`` metres square (default 1 m, DESIGN.md), indexed ``(row, col)`` with row 0 at the
**bottom** (south); cell ``(r, c)`` spans ``x in [x0 + c*s, x0 + (c+1)*s)``,
``y in [y0 + r*s, y0 + (r+1)*s)``.

Free cells are also the agent's *states* (paper 3.1): state ``i`` is the ``i``-th free cell in
row-major order (:attr:`GridMap.free_cells`).
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from contextlib import contextmanager
from contextvars import ContextVar
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
import scipy.sparse as sp
import shapely

from snap_behav.errors import LayoutError
from snap_behav.layouts.model import Layout

#: Largest plan :func:`rasterize` accepts unless told otherwise, in 1 m cells (analysis grids;
#: ``analyze --max-cells`` raises it): 4 M cells are 2 km x 2 km, ~100 MB while rasterising.
MAX_CELLS = 4_000_000
#: Largest plan ``simulate`` / ``compare`` accept, in 1 m cells (``--max-cells``): an agent's
#: world holds a 0.05 m collision raster (400 cells per 1 m cell) and a 0.25 m lattice of BVC
#: rates (16 points x 84 cells), which grow with the plan's area -- building the world of a
#: 100 m x 100 m plan took 440 MB more (peak RSS), ~45 KB per cell, so 100,000 cells
#: (316 m x 316 m; the generated plans are at most 150 m x 150 m) need about 4.5 GB.
MAX_SIMULATE_CELLS = 100_000
#: Most cells of any one grid, whatever its resolution (a 1 mm grid over a 100 m plan is refused;
#: fine rasters such as the 0.1 m wall raster of log validation size themselves below it).
MAX_GRID_CELLS = 16_000_000

#: (cap, what it is for, the option that raises it) in force for :func:`rasterize`.
_CAP: ContextVar[tuple[int, str, str]] = ContextVar(
    "snap_behav_grid_cap", default=(MAX_CELLS, "analysis", "--max-cells"))


@contextmanager
def cell_cap(max_cells: int, purpose: str = "analysis",
             option: str = "--max-cells") -> Iterator[None]:
    """Within the block, :func:`rasterize` refuses grids of more than ``max_cells`` cells.

    Parameters
    ----------
    max_cells
        The cap (cells of one grid).
    purpose, option
        Named in the refusal: what the grid is for and the option that raises the cap.
    """
    token = _CAP.set((int(max_cells), purpose, option))
    try:
        yield
    finally:
        _CAP.reset(token)


def grid_frame(layout: Layout, cell_size: float) -> tuple[float, float, int, int]:
    """``(x0, y0, rows, cols)`` of the grid :func:`rasterize` would build, without building it.

    Raises
    ------
    LayoutError
        When ``cell_size`` is not a positive finite number or ``metadata["extent"]`` is not four
        finite numbers.
    """
    if (isinstance(cell_size, bool) or not isinstance(cell_size, int | float | np.number)
            or not math.isfinite(cell_size) or cell_size <= 0):
        raise LayoutError(f"expected a positive finite cell size (m), got {cell_size!r}",
                          source=layout.name, field="cell_size")
    xmin, ymin, xmax, ymax = layout.walkable.bounds
    if "extent" in layout.metadata:  # the plan's full drawn extent, outer walls included
        ex = layout.metadata["extent"]
        ok = (isinstance(ex, list | tuple) and len(ex) == 4
              and all(isinstance(v, int | float) and not isinstance(v, bool)
                      and math.isfinite(v) for v in ex))
        if not ok:
            raise LayoutError(f"expected [xmin, ymin, xmax, ymax], four finite numbers (m), got "
                              f"{str(ex)[:80]}", source=layout.name, field="metadata.extent")
        xmin, ymin = min(xmin, ex[0]), min(ymin, ex[1])
        xmax, ymax = max(xmax, ex[2]), max(ymax, ex[3])
    x0 = math.floor(xmin / cell_size) * cell_size
    y0 = math.floor(ymin / cell_size) * cell_size
    span = max(xmax - x0, ymax - y0) / cell_size
    if not math.isfinite(span) or span > 1e12:
        raise LayoutError(f"the plan spans {xmax - xmin:.4g} x {ymax - ymin:.4g} m, "
                          f"{span:.4g} cells of {cell_size:g} m a side; expected a plan of "
                          "sane size", source=layout.name, field="cell_size")
    cols = int(math.ceil((xmax - x0) / cell_size - 1e-9))
    rows = int(math.ceil((ymax - y0) / cell_size - 1e-9))
    return x0, y0, rows, cols


def check_cells(layout: Layout, cell_size: float = 1.0, max_cells: int | None = None, *,
                purpose: str | None = None, option: str | None = None) -> tuple[int, int]:
    """``(rows, cols)`` of ``layout``'s grid at ``cell_size``, refusing an oversized plan.

    Two limits, both checked before any array is made, each refused in one line naming the
    layout, the count, the limit and how to get past it:

    * the plan's size in 1 m cells (its grid frame's area in m^2; for cells coarser than 1 m,
      the grid's own cell count) at most ``max_cells`` -- by default the cap in force
      (:func:`cell_cap`; :data:`MAX_CELLS` for analysis), raised with ``option``;
    * the grid's own cell count at most :data:`MAX_GRID_CELLS` (or the cap, if larger): a
      resolution absurdly fine for the plan.
    """
    cap, what, opt = _CAP.get()
    cap = cap if max_cells is None else int(max_cells)
    what, opt = purpose or what, option or opt
    _, _, rows, cols = grid_frame(layout, cell_size)
    cells = rows * cols
    plan = cells * min(1.0, float(cell_size) ** 2)  # in 1 m cells
    if plan > cap:
        w, h = cols * cell_size, rows * cell_size
        raise LayoutError(
            f"the plan spans {w:,.0f} x {h:,.0f} m, {plan:,.0f} cells of 1 m; at most {cap:,} "
            f"are accepted for {what} (a smaller plan, or raise the cap with {opt})",
            source=layout.name, field="extent")
    limit = max(MAX_GRID_CELLS, cap)
    if cells > limit:
        raise LayoutError(
            f"at {cell_size:g} m cells the plan's grid would be {cols:,} x {rows:,} = {cells:,} "
            f"cells; at most {limit:,} are built (expected a coarser cell size)",
            source=layout.name, field="cell_size")
    return rows, cols


@dataclass(frozen=True, eq=False)
class GridMap:
    """A boolean occupancy grid in the world frame.

    Parameters
    ----------
    free
        ``(rows, cols)`` bool array, True where walkable; row 0 is the bottom row.
    cell_size
        Cell edge in metres.
    origin
        World coordinates of the lower-left corner of cell (0, 0).
    """

    free: np.ndarray
    cell_size: float = 1.0
    origin: tuple[float, float] = (0.0, 0.0)
    name: str = field(default="", compare=False)

    def __post_init__(self) -> None:
        arr = np.ascontiguousarray(self.free, dtype=bool)
        if arr is self.free or np.shares_memory(arr, self.free):
            arr = arr.copy()  # never freeze the caller's array
        arr.setflags(write=False)
        object.__setattr__(self, "free", arr)

    @property
    def shape(self) -> tuple[int, int]:
        """``(rows, cols)`` of the grid.

        Examples
        --------
        >>> import numpy as np
        >>> from snap_behav.spatial.grid import GridMap
        >>> GridMap(np.array([[True, False, True], [True, True, True]])).shape
        (2, 3)
        """
        return self.free.shape  # type: ignore[return-value]

    @property
    def n_free(self) -> int:
        """Number of walkable cells.

        Examples
        --------
        >>> import numpy as np
        >>> from snap_behav.spatial.grid import GridMap
        >>> GridMap(np.array([[True, False, True], [True, True, True]])).n_free
        5
        """
        return int(self.free.sum())

    # --- frames -----------------------------------------------------------------------------
    def world_to_cell(self, xy: np.ndarray) -> np.ndarray:
        """World points ``(..., 2)`` -> integer cells ``(..., 2)`` as (row, col). Not clipped."""
        xy = np.asarray(xy, dtype=float)
        col = np.floor((xy[..., 0] - self.origin[0]) / self.cell_size).astype(np.int64)
        row = np.floor((xy[..., 1] - self.origin[1]) / self.cell_size).astype(np.int64)
        return np.stack([row, col], axis=-1)

    def cell_to_world(self, rc: np.ndarray) -> np.ndarray:
        """Cells ``(..., 2)`` as (row, col) -> world coordinates of their centres ``(..., 2)``."""
        rc = np.asarray(rc)
        x = self.origin[0] + (rc[..., 1] + 0.5) * self.cell_size
        y = self.origin[1] + (rc[..., 0] + 0.5) * self.cell_size
        return np.stack([x, y], axis=-1)

    def in_bounds(self, rc: np.ndarray) -> np.ndarray:
        """Mask of the ``(..., 2)`` (row, col) indices ``rc`` that lie on the grid.

        Examples
        --------
        >>> import numpy as np
        >>> from snap_behav.spatial.grid import GridMap
        >>> grid = GridMap(np.ones((2, 3), bool))
        >>> grid.in_bounds(np.array([[0, 0], [2, 0], [1, -1]])).tolist()
        [True, False, False]
        """
        rc = np.asarray(rc)
        return (rc[..., 0] >= 0) & (rc[..., 0] < self.shape[0]) & (rc[..., 1] >= 0) & (
            rc[..., 1] < self.shape[1]
        )

    def is_free_xy(self, xy: np.ndarray) -> np.ndarray:
        """Vectorised: is the cell under each world point free? (outside the grid -> False)."""
        rc = self.world_to_cell(xy)
        ok = self.in_bounds(rc)
        out = np.zeros(ok.shape, dtype=bool)
        out[ok] = self.free[rc[..., 0][ok], rc[..., 1][ok]]
        return out

    # --- states -----------------------------------------------------------------------------
    @cached_property
    def free_cells(self) -> np.ndarray:
        """``(n_free, 2)`` (row, col) of the free cells, row-major: state ``i`` is row ``i``.

        Read-only (grids are shared); copy before modifying."""
        cells = np.argwhere(self.free)
        cells.setflags(write=False)
        return cells

    @cached_property
    def state_index(self) -> np.ndarray:
        """``(rows, cols)`` int array: state id of each free cell, -1 for walls."""
        idx = np.full(self.shape, -1, dtype=np.int64)
        idx[self.free] = np.arange(self.n_free)
        idx.setflags(write=False)
        return idx

    @cached_property
    def adjacency(self):
        """The 8-connected free-cell graph (:func:`grid_adjacency`), built once per grid and
        reused by distance fields and state distances. Read-only."""
        adj = grid_adjacency(self)
        for a in (adj.data, adj.indices, adj.indptr):
            a.setflags(write=False)
        return adj

    def state_of_xy(self, xy: np.ndarray) -> np.ndarray:
        """State id under each world point (-1 where not free): the cells of
        :meth:`world_to_cell`, without stacking them (the planners ask for a few points at a
        time, thousands of times per rollout)."""
        xy = np.asarray(xy, dtype=float)
        col = np.floor((xy[..., 0] - self.origin[0]) / self.cell_size).astype(np.int64)
        row = np.floor((xy[..., 1] - self.origin[1]) / self.cell_size).astype(np.int64)
        ok = (row >= 0) & (row < self.shape[0]) & (col >= 0) & (col < self.shape[1])
        out = np.full(ok.shape, -1, dtype=np.int64)
        out[ok] = self.state_index[row[ok], col[ok]]
        return out

    def xy_of_state(self, s: np.ndarray) -> np.ndarray:
        """World centre of each state id."""
        return self.cell_to_world(self.free_cells[np.asarray(s)])


def rasterize(layout: Layout, cell_size: float = 1.0, *, seal: bool = True,
              max_cells: int | None = None) -> GridMap:
    """Rasterise ``layout`` (its free area: closed doors are walls) into a :class:`GridMap`.

    The grid covers the plan's ``metadata["extent"]`` when given (ASCII maps: the whole drawing,
    outer walls included) or else the walkable bounds; its origin is the plan's lower-left snapped
    down to a multiple of the cell size, wherever the plan lies (a plan 5 km from the world
    origin gets a grid of its own size, and cells stay aligned to the world's metre lines, so
    shifting a plan by whole metres shifts its grid with it). ``seal`` runs
    :func:`seal_thin_walls` (default on; see the module docstring for the rule). A grid of more
    than ``max_cells`` cells (default: the cap in force, :func:`cell_cap`, else
    :data:`MAX_CELLS`) is refused before it is built (:func:`check_cells`).

    Examples
    --------
    >>> from snap_behav.layouts.ascii import parse_ascii
    >>> from snap_behav.spatial.grid import rasterize
    >>> grid = rasterize(parse_ascii("#####\\n#...#\\n#.#.#\\n#...#\\n#####\\n"))
    >>> grid.shape, grid.n_free, grid.cell_size
    ((5, 5), 8, 1.0)
    >>> grid.free.astype(int)
    array([[0, 0, 0, 0, 0],
           [0, 1, 1, 1, 0],
           [0, 1, 0, 1, 0],
           [0, 1, 1, 1, 0],
           [0, 0, 0, 0, 0]])
    """
    check_cells(layout, cell_size, max_cells)
    x0, y0, rows, cols = grid_frame(layout, cell_size)
    xs = x0 + (np.arange(cols) + 0.5) * cell_size
    ys = y0 + (np.arange(rows) + 0.5) * cell_size
    gx, gy = np.meshgrid(xs, ys)
    area = layout.free_area
    shapely.prepare(area)
    free = shapely.contains_xy(area, gx, gy)
    if seal:
        free = seal_thin_walls(free, area, gx, gy)
    return GridMap(free, cell_size, (x0, y0), name=layout.name)


def seal_thin_walls(free: np.ndarray, area, gx: np.ndarray, gy: np.ndarray) -> np.ndarray:
    """Close leaks through walls thinner than a cell (second pass of :func:`rasterize`).

    First for orthogonal, then for diagonal neighbours (a diagonal move exists only when both
    orthogonal cells it passes are free, :mod:`snap_behav.spatial.paths`): for every pair of
    free neighbour cells whose centre-to-centre segment is not covered by ``area``, the cell
    whose centre is nearer ``area``'s boundary is made a wall (ties: the lower / left cell).
    Blocking only removes moves, so the two passes close every leak.

    Parameters
    ----------
    free
        ``(rows, cols)`` centre-rule occupancy.
    area
        The free-area geometry (prepared).
    gx, gy
        ``(rows, cols)`` world coordinates of the cell centres.
    """
    free = free.copy()
    near = _near_boundary(area, gx, gy)
    _seal(free, area, gx, gy, ((0, 1), (1, 0)), near)
    _seal(free, area, gx, gy, ((1, 1), (1, -1)), near)
    return free


def _near_boundary(area, gx: np.ndarray, gy: np.ndarray) -> np.ndarray | None:
    """Cells whose centre lies within two cell sizes of ``area``'s boundary (a superset: the
    boundary buffered by 2 cells, whose polygon lies within 0.5 % of that distance), or None
    for a grid too small to tell its cell size.

    A neighbour pair's segment (at most sqrt 2 cells long) between two centres inside ``area``
    can leave it only where the boundary comes within the segment's length of an end: pairs
    with neither end in this mask are covered, and only the others are tested (issue 18: the
    0.25 m grid of the BVC rays on a 160,000 m2 plan tested millions of segments, 16 CPU-s).
    """
    rows, cols = gx.shape
    if rows < 2 or cols < 2:
        return None
    cell = max(abs(float(gx[0, 1] - gx[0, 0])), abs(float(gy[1, 0] - gy[0, 0])))
    band = shapely.buffer(area.boundary, 2.0 * cell)
    shapely.prepare(band)
    return shapely.intersects_xy(band, gx, gy)


def _seal(free: np.ndarray, area, gx: np.ndarray, gy: np.ndarray,
          moves: tuple[tuple[int, int], ...], near: np.ndarray | None = None) -> None:
    rows, cols = free.shape
    a_idx, b_idx = [], []
    for dr, dc in moves:
        r0, r1 = max(0, -dr), rows - max(0, dr)
        c0, c1 = max(0, -dc), cols - max(0, dc)
        if r1 <= r0 or c1 <= c0:
            continue
        rr, cc = np.mgrid[r0:r1, c0:c1]
        rr, cc = rr.ravel(), cc.ravel()
        ok = free[rr, cc] & free[rr + dr, cc + dc]
        if dr and dc:
            ok &= free[rr + dr, cc] & free[rr, cc + dc]
        if near is not None:  # the others are covered (see _near_boundary)
            ok &= near[rr, cc] | near[rr + dr, cc + dc]
        a_idx.append(np.stack([rr[ok], cc[ok]], 1))
        b_idx.append(np.stack([rr[ok] + dr, cc[ok] + dc], 1))
    if not a_idx:
        return
    a = np.concatenate(a_idx)
    b = np.concatenate(b_idx)
    if len(a) == 0:
        return
    pa = np.stack([gx[a[:, 0], a[:, 1]], gy[a[:, 0], a[:, 1]]], 1)
    pb = np.stack([gx[b[:, 0], b[:, 1]], gy[b[:, 0], b[:, 1]]], 1)
    leak = ~shapely.covers(area, shapely.linestrings(np.stack([pa, pb], 1)))
    if not leak.any():
        return
    boundary = area.boundary
    da = shapely.distance(shapely.points(pa[leak]), boundary)
    db = shapely.distance(shapely.points(pb[leak]), boundary)
    near = np.where((da <= db + 1e-9)[:, None], a[leak], b[leak])
    free[near[:, 0], near[:, 1]] = False


# neighbour offsets in increasing state-id order (row-major), so CSR rows come out sorted
_NEIGHBOUR_ORDER = ((-1, -1), (-1, 0), (-1, 1), (0, -1), (0, 1), (1, -1), (1, 0), (1, 1))


def grid_adjacency(grid: GridMap, diagonal: bool = True) -> sp.csr_matrix:
    """Sparse ``(n_free, n_free)`` adjacency of free cells, weights = step length in metres.

    Symmetric; diagonal moves without corner cutting when ``diagonal``. Built directly in CSR
    form: the eight neighbour offsets are visited in row-major order, so each row's column
    indices are already sorted and no COO sort is needed.
    """
    free = grid.free
    rows, cols = free.shape
    pad = np.zeros((rows + 2, cols + 2), dtype=bool)
    pad[1:-1, 1:-1] = free
    itype = np.int32 if grid.n_free < 2**31 - 1 else np.int64
    pidx = np.full((rows + 2, cols + 2), -1, dtype=itype)
    pidx[1:-1, 1:-1] = grid.state_index

    def window(a: np.ndarray, dr: int, dc: int) -> np.ndarray:
        return a[1 + dr: rows + 1 + dr, 1 + dc: cols + 1 + dc]

    moves = [m for m in _NEIGHBOUR_ORDER if diagonal or not (m[0] and m[1])]
    nbr = np.empty((grid.n_free, len(moves)), dtype=itype)
    wts = np.empty(len(moves))
    for k, (dr, dc) in enumerate(moves):
        ids = window(pidx, dr, dc)
        if dr and dc:  # no corner cutting: both orthogonal cells passed must be free
            ok = window(pad, dr, 0) & window(pad, 0, dc)
            ids = np.where(ok, ids, -1)
        nbr[:, k] = ids[free]
        wts[k] = (math.sqrt(2.0) if dr and dc else 1.0) * grid.cell_size
    valid = nbr >= 0
    indptr = np.zeros(grid.n_free + 1, dtype=itype)
    np.cumsum(np.count_nonzero(valid, axis=1), out=indptr[1:])
    data = np.broadcast_to(wts, nbr.shape)[valid]
    n = grid.n_free
    return sp.csr_matrix((data, nbr[valid], indptr), shape=(n, n))
