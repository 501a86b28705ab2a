"""Shortest paths on occupancy grids: A*, Dijkstra distance fields, line of sight, smoothing.

Moves are 8-connected (orthogonal cost 1 cell, diagonal sqrt(2) cells) with **no corner cutting**:
a diagonal step is allowed only when both orthogonal neighbours it passes are free. Lengths are
returned in metres (cells x ``cell_size``).
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Sequence

import numpy as np
import scipy.sparse as sp
from scipy.sparse import csgraph

from snap_behav.spatial.grid import GridMap

SQRT2 = math.sqrt(2.0)
_ORTHO = ((1, 0), (-1, 0), (0, 1), (0, -1))
_DIAG = ((1, 1), (1, -1), (-1, 1), (-1, -1))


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
        wts[k] = (SQRT2 if dr and dc else 1.0) * grid.cell_size
    valid = nbr >= 0
    indptr = np.zeros(grid.n_free + 1, dtype=itype)
    np.cumsum(np.count_nonzero(valid, axis=1), out=indptr[1:])
    data = np.broadcast_to(wts, nbr.shape)[valid]
    n = grid.n_free
    return sp.csr_matrix((data, nbr[valid], indptr), shape=(n, n))


def distance_field(grid: GridMap, sources_xy: np.ndarray | Sequence, *, diagonal: bool = True,
                   adjacency: sp.csr_matrix | None = None) -> np.ndarray:
    """Geodesic distance (m) from the nearest of one or many source points to every cell.

    Returns a ``(rows, cols)`` float array, ``inf`` on walls and unreachable cells. Dijkstra over
    the 8-connected free-cell graph (``scipy.sparse.csgraph``), measured between cell centres.
    """
    src = grid.state_of_xy(np.atleast_2d(np.asarray(sources_xy, dtype=float)))
    src = src[src >= 0]
    out = np.full(grid.shape, np.inf)
    if len(src) == 0:
        return out
    # our adjacency is symmetric: directed=True skips csgraph's symmetrising copy
    directed = adjacency is None
    if adjacency is None:
        adjacency = grid.adjacency if diagonal else grid_adjacency(grid, diagonal=False)
    d = csgraph.dijkstra(adjacency, directed=directed, indices=np.unique(src), min_only=True)
    out[grid.free] = d
    return out


def state_distances(grid: GridMap, states: np.ndarray | None = None, *,
                    adjacency: sp.csr_matrix | None = None) -> np.ndarray:
    """Geodesic distances (m) between states: ``(len(states), n_free)`` (all states if None)."""
    if adjacency is None:  # the grid's own symmetric graph, cached on the grid
        return csgraph.dijkstra(grid.adjacency, directed=True, indices=states)
    return csgraph.dijkstra(adjacency, directed=False, indices=states)


def _flat(grid: GridMap) -> tuple[list[bool], int]:
    rows, cols = grid.shape
    pad = np.zeros((rows + 2, cols + 2), dtype=bool)
    pad[1:-1, 1:-1] = grid.free
    return pad.ravel().tolist(), cols + 2


def astar(grid: GridMap, start_rc: Sequence[int], goal_rc: Sequence[int]) -> np.ndarray | None:
    """A* on the 8-connected grid with the octile heuristic and no corner cutting.

    Parameters
    ----------
    grid
        Occupancy grid.
    start_rc, goal_rc
        (row, col) of start and goal cells.

    Returns
    -------
    ndarray or None
        ``(k, 2)`` cells from start to goal inclusive, or None when the goal is unreachable.
        Its length in metres is :func:`cell_path_length`.
    """
    free, W = _flat(grid)
    s = (int(start_rc[0]) + 1) * W + int(start_rc[1]) + 1
    g = (int(goal_rc[0]) + 1) * W + int(goal_rc[1]) + 1
    if not (0 <= s < len(free) and 0 <= g < len(free)) or not free[s] or not free[g]:
        return None
    gr, gc = divmod(g, W)
    k = SQRT2 - 2.0
    n = len(free)
    gscore = [math.inf] * n
    parent = [-1] * n
    closed = bytearray(n)
    gscore[s] = 0.0
    heap = [(0.0, 0.0, s)]
    push, pop = heapq.heappush, heapq.heappop
    ortho = (1, -1, W, -W)
    diag = ((W + 1, W, 1), (W - 1, W, -1), (-W + 1, -W, 1), (-W - 1, -W, -1))
    while heap:
        _, gs, p = pop(heap)
        if closed[p]:
            continue
        if p == g:
            break
        closed[p] = 1
        for d in ortho:
            q = p + d
            if free[q] and not closed[q]:
                ng = gs + 1.0
                if ng < gscore[q]:
                    gscore[q] = ng
                    parent[q] = p
                    qr, qc = divmod(q, W)
                    dx = qc - gc if qc > gc else gc - qc
                    dy = qr - gr if qr > gr else gr - qr
                    h = dx + dy + k * (dx if dx < dy else dy)
                    push(heap, (ng + h, ng, q))
        for d, a, b in diag:
            q = p + d
            if free[q] and not closed[q] and free[p + a] and free[p + b]:
                ng = gs + SQRT2
                if ng < gscore[q]:
                    gscore[q] = ng
                    parent[q] = p
                    qr, qc = divmod(q, W)
                    dx = qc - gc if qc > gc else gc - qc
                    dy = qr - gr if qr > gr else gr - qr
                    h = dx + dy + k * (dx if dx < dy else dy)
                    push(heap, (ng + h, ng, q))
    if parent[g] == -1 and g != s:
        return None
    path = [g]
    while path[-1] != s:
        path.append(parent[path[-1]])
    path.reverse()
    arr = np.array([divmod(p, W) for p in path], dtype=np.int64) - 1
    return arr


def cell_path_length(grid: GridMap, cells: np.ndarray) -> float:
    """Length in metres of a cell path (cell-centre to cell-centre)."""
    if cells is None or len(cells) < 2:
        return 0.0
    return polyline_length(grid.cell_to_world(cells))


def polyline_length(xy: np.ndarray) -> float:
    """Sum of segment lengths of a ``(k, 2)`` polyline."""
    xy = np.asarray(xy, dtype=float)
    if len(xy) < 2:
        return 0.0
    return float(np.hypot(*np.diff(xy, axis=0).T).sum())


def line_of_sight(grid: GridMap, a: Sequence[float], b: Sequence[float], *,
                  step: float | None = None, clearance: float = 0.0) -> bool:
    """Whether the straight segment a -> b (world metres) stays in free cells.

    Sampled every ``step`` metres (default a tenth of a cell). With ``clearance`` > 0 the two
    parallel segments offset by ``clearance`` must be free too (keeps smoothed paths off corners).
    """
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    step = step or grid.cell_size / 10.0
    dist = float(np.hypot(*(b - a)))
    n = max(2, int(math.ceil(dist / step)) + 1)
    t = np.linspace(0.0, 1.0, n)[:, None]
    pts = a + t * (b - a)
    if clearance > 0 and dist > 0:
        nrm = np.array([-(b - a)[1], (b - a)[0]]) / dist * clearance
        pts = np.concatenate([pts, pts + nrm, pts - nrm])
    return bool(grid.is_free_xy(pts).all())


def lines_of_sight(grid: GridMap, a: Sequence[float], bs: np.ndarray, *,
                   clearance: float = 0.0) -> np.ndarray:
    """:func:`line_of_sight` from one point ``a`` to each of ``bs`` ``(k, 2)`` at once.

    Every segment is sampled at the same number of points, a tenth of a cell apart along the
    longest one (so shorter segments are sampled more densely); with ``clearance`` > 0 the two
    parallel segments offset by ``clearance`` must be free too.
    """
    a = np.asarray(a, dtype=float)
    d = np.asarray(bs, dtype=float) - a
    length = np.hypot(d[:, 0], d[:, 1])
    m = max(2, int(math.ceil(float(length.max(initial=0.0)) / (grid.cell_size / 10.0))) + 1)
    pts = a + np.linspace(0.0, 1.0, m)[None, :, None] * d[:, None, :]  # (k, m, 2)
    ok = grid.is_free_xy(pts).all(axis=1)
    if clearance > 0:
        nrm = np.stack([-d[:, 1], d[:, 0]], axis=1) / np.maximum(length, 1e-12)[:, None]
        off = (nrm * clearance)[:, None, :]
        ok &= grid.is_free_xy(pts + off).all(axis=1)
        ok &= grid.is_free_xy(pts - off).all(axis=1)
    return ok


def smooth_path(grid: GridMap, xy: np.ndarray, clearance: float = 0.0) -> np.ndarray:
    """Any-angle smoothing by line of sight (string pulling) of a world polyline.

    Keeps the first point, then repeatedly jumps to the farthest later point visible from the
    last kept one. The result is never longer than the input and never crosses a wall cell.
    """
    xy = np.asarray(xy, dtype=float)
    if len(xy) <= 2:
        return xy.copy()
    out = [0]
    i = 0
    while i < len(xy) - 1:
        j = len(xy) - 1
        while j > i + 1 and not line_of_sight(grid, xy[i], xy[j], clearance=clearance):
            j -= 1
        out.append(j)
        i = j
    return xy[out]


def shortest_path(grid: GridMap, start_xy: Sequence[float], goal_xy: Sequence[float], *,
                  smooth: bool = True) -> tuple[np.ndarray, float] | None:
    """Shortest path between two world points: A* between their cells, then any-angle smoothing.

    The returned polyline starts exactly at ``start_xy`` and ends at ``goal_xy``; its length is in
    metres. None when unreachable (or either point is not on a free cell).
    """
    s = grid.world_to_cell(np.asarray(start_xy, dtype=float))
    g = grid.world_to_cell(np.asarray(goal_xy, dtype=float))
    if not (grid.in_bounds(s) and grid.in_bounds(g)):
        return None
    cells = astar(grid, s, g)
    if cells is None:
        return None
    pts = grid.cell_to_world(cells).astype(float)
    pts[0] = start_xy
    pts[-1] = goal_xy
    if len(pts) == 1:
        pts = np.vstack([pts, pts])
    if smooth:
        pts = smooth_path(grid, pts)
    return pts, polyline_length(pts)


def cast_rays(grid: GridMap, xy: np.ndarray, angles: np.ndarray, max_range: float,
              step: float | None = None) -> np.ndarray:
    """Distance (m) from points to the nearest wall along each allocentric direction.

    Parameters
    ----------
    xy
        ``(n, 2)`` world points.
    angles
        ``(k,)`` directions in radians, counter-clockwise from +x (east).
    max_range
        Rays that meet no wall within this range return ``max_range``.
    step
        Marching step, default a twentieth of a cell (error at most ``step``).

    Returns
    -------
    ndarray
        ``(n, k)`` distances.
    """
    xy = np.atleast_2d(np.asarray(xy, dtype=float))
    angles = np.asarray(angles, dtype=float)
    step = step or grid.cell_size / 20.0
    ts = np.arange(1, int(math.ceil(max_range / step)) + 1) * step
    dirs = np.stack([np.cos(angles), np.sin(angles)], axis=-1)  # (k, 2)
    pts = xy[:, None, None, :] + dirs[None, :, None, :] * ts[None, None, :, None]
    hit = ~grid.is_free_xy(pts)  # (n, k, m)
    first = np.where(hit.any(axis=-1), hit.argmax(axis=-1), -1)
    out = np.where(first >= 0, ts[np.maximum(first, 0)] - step, max_range)
    return np.minimum(out, max_range)
