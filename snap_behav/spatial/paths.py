"""Shortest paths on occupancy grids: A*, Dijkstra distance fields, line of sight, smoothing.

Moves are 8-connected (orthogonal cost 1 cell, diagonal sqrt(2) cells) with **no corner cutting**:
a diagonal step is allowed only when both orthogonal neighbours it passes are free. Lengths are
returned in metres (cells x ``cell_size``).
"""

from __future__ import annotations

import heapq
import math
import weakref
from collections.abc import Sequence

import numpy as np
import scipy.sparse as sp
from scipy.sparse import csgraph

from snap_behav.spatial.grid import GridMap, grid_adjacency

SQRT2 = math.sqrt(2.0)
_ORTHO = ((1, 0), (-1, 0), (0, 1), (0, -1))
_DIAG = ((1, 1), (1, -1), (-1, 1), (-1, -1))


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

    Examples
    --------
    >>> from snap_behav.layouts.ascii import parse_ascii
    >>> from snap_behav.spatial.grid import rasterize
    >>> from snap_behav.spatial.paths import astar
    >>> grid = rasterize(parse_ascii("#####\\n#...#\\n#.#.#\\n#...#\\n#####\\n"))
    >>> astar(grid, (1, 1), (3, 3)).tolist()
    [[1, 1], [1, 2], [1, 3], [2, 3], [3, 3]]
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
    # (offset, step cost, the two side cells a diagonal must not cut; 0, 0 for an orthogonal
    # move: free[p] holds for every popped p), orthogonal moves first as before
    moves = ((1, 1.0, 0, 0), (-1, 1.0, 0, 0), (W, 1.0, 0, 0), (-W, 1.0, 0, 0),
             (W + 1, SQRT2, W, 1), (W - 1, SQRT2, W, -1), (-W + 1, SQRT2, -W, 1),
             (-W - 1, SQRT2, -W, -1))
    while heap:
        _, gs, p = pop(heap)
        if closed[p]:
            continue
        if p == g:
            break
        closed[p] = 1
        for d, step, a, b in moves:
            q = p + d
            if free[q] and not closed[q] and free[p + a] and free[p + b]:
                ng = gs + step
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


#: Tolerance (in cells) within which a segment counts as passing through a grid line or a cell
#: corner (:func:`segments_line_of_sight`): such a touch counts the cells on both sides.
LOS_EPS = 1e-9
#: Most crossing points handled at once by :func:`segments_line_of_sight` (bounded memory).
_LOS_CHUNK = 1 << 18

_PADDED: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def _padded_free(grid: GridMap) -> np.ndarray:
    """The grid's free mask with a one-cell wall border, flattened (cached per grid)."""
    flat = _PADDED.get(grid)
    if flat is None:
        rows, cols = grid.shape
        pad = np.zeros((rows + 2, cols + 2), dtype=bool)
        pad[1:-1, 1:-1] = grid.free
        flat = pad.ravel()
        flat.setflags(write=False)
        _PADDED[grid] = flat
    return flat


def _index(x: np.ndarray, n: int) -> np.ndarray:
    """Floored grid coordinates -> padded-array indices (0 .. n + 1; off the grid -> border)."""
    i = x.astype(np.int64)
    np.maximum(i, -1, out=i)
    np.minimum(i, n, out=i)
    i += 1
    return i


def _corner_rule(ll, lh, hl, hh, corner, sign):
    """Whether a segment may pass a grid-line crossing, given the four cells around it.

    ``ll`` .. ``hh``: the cells low/high in the crossed line's own coordinate ``q`` (first
    letter) and before/after the line in the crossing direction ``p`` (second letter); away
    from a corner ``ll is hl`` and ``lh is hh`` (the cell before and the cell after, both must
    be free). At a corner (``corner``) the segment passes from one cell to the diagonal one
    (``sign`` = sign of dp * dq): both must be free and at least one of the two others, so a
    corner between two wall cells touching diagonally blocks while a single wall corner may be
    grazed; a segment lying along the grid line (``sign == 0``) needs one side free before and
    after the corner, on the same side (no slipping between two diagonal walls along it)."""
    plain = ll & lh
    diag = np.where(sign > 0, ll & hh & (lh | hl), hl & lh & (ll | hh))
    along = plain | (hl & hh)
    return np.where(corner, np.where(sign == 0, along, diag), plain)


def _crossings_free(flat: np.ndarray, shape: tuple[int, int], p0: np.ndarray, dp: np.ndarray,
                    q0: np.ndarray, dq: np.ndarray, p_is_col: bool) -> np.ndarray:
    """Per segment, whether every crossing of a grid line ``p = integer`` (strictly inside the
    segment) may be passed (:func:`_corner_rule`; the crossing point is a corner where it lies
    within :data:`LOS_EPS` of a perpendicular grid line too)."""
    rows, cols = shape
    w = cols + 2
    p1 = p0 + dp
    lo, hi = np.minimum(p0, p1), np.maximum(p0, p1)
    first = np.floor(lo) + 1.0
    n = np.maximum(np.ceil(hi) - first, 0.0).astype(np.int64)
    out = np.ones(len(p0), dtype=bool)
    todo = np.flatnonzero(n)
    if len(todo) == 0:
        return out
    nt = n[todo]
    # one flat list of crossings, grouped by segment (no padding to the longest segment)
    start = np.cumsum(nt) - nt
    seg = np.repeat(np.arange(len(todo)), nt)
    i = first[todo][seg] + (np.arange(int(nt.sum())) - start[seg])
    t = (i - p0[todo][seg]) / dp[todo][seg]
    q = q0[todo][seg] + t * dq[todo][seg]
    pn, qn = (cols, rows) if p_is_col else (rows, cols)
    fa, fb = np.floor(q - LOS_EPS), np.floor(q + LOS_EPS)
    qa, qb = _index(fa, qn), _index(fb, qn)
    pa, pb = _index(i - 1.0, pn), _index(i, pn)
    if p_is_col:  # q is the row
        qa *= w
        qb *= w
    else:
        pa *= w
        pb *= w
    sign = (np.sign(dp) * np.sign(dq))[todo][seg]
    ok = _corner_rule(flat[qa + pa], flat[qa + pb], flat[qb + pa], flat[qb + pb], fb > fa,
                      sign)
    out[todo] = np.logical_and.reduceat(ok, start)
    return out


def _segments_clear(grid: GridMap, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Exact supercover test of ``(k, 2)`` world segments ``a -> b`` (see
    :func:`segments_line_of_sight`)."""
    flat = _padded_free(grid)
    shape = rows, cols = grid.shape
    w = cols + 2
    s = float(grid.cell_size)
    ox, oy = float(grid.origin[0]), float(grid.origin[1])
    # grid units; the same arithmetic as GridMap.world_to_cell, so the end cells agree with
    # GridMap.is_free_xy exactly
    u0, v0 = (a[:, 0] - ox) / s, (a[:, 1] - oy) / s
    u1, v1 = (b[:, 0] - ox) / s, (b[:, 1] - oy) / s
    ok = flat[_index(np.floor(v0), rows) * w + _index(np.floor(u0), cols)]
    ok &= flat[_index(np.floor(v1), rows) * w + _index(np.floor(u1), cols)]
    idx = np.flatnonzero(ok)
    if len(idx) == 0:
        return ok
    du, dv = u1 - u0, v1 - v0
    ok[idx] &= _crossings_free(flat, shape, u0[idx], du[idx], v0[idx], dv[idx], p_is_col=True)
    idx = idx[ok[idx]]
    ok[idx] &= _crossings_free(flat, shape, v0[idx], dv[idx], u0[idx], du[idx], p_is_col=False)
    return ok


_PADDED_LIST: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def _padded_list(grid: GridMap) -> list[bool]:
    """:func:`_padded_free` as a Python list (fast single lookups; cached per grid)."""
    out = _PADDED_LIST.get(grid)
    if out is None:
        out = _padded_free(grid).tolist()
        _PADDED_LIST[grid] = out
    return out


#: Segments crossing more grid lines than this are tested with arrays, not in plain Python.
_PY_MAX_CROSSINGS = 64


def _segment_clear_py(grid: GridMap, ax: float, ay: float, bx: float, by: float) -> bool:
    """:func:`_segments_clear` for one segment in plain Python (the same arithmetic, the same
    answer; no array set-up, so short segments cost microseconds). Long segments go to
    :func:`_segments_clear`."""
    s = float(grid.cell_size)
    ox, oy = float(grid.origin[0]), float(grid.origin[1])
    if abs(bx - ax) + abs(by - ay) > _PY_MAX_CROSSINGS * s:
        return bool(_segments_clear(grid, np.array([[ax, ay]]), np.array([[bx, by]]))[0])
    flat = _padded_list(grid)
    rows, cols = grid.shape
    w = cols + 2
    floor = math.floor
    eps = LOS_EPS

    def free(r: float, c: float) -> bool:
        r = min(max(int(r), -1), rows)
        c = min(max(int(c), -1), cols)
        return flat[(r + 1) * w + c + 1]

    u0, v0 = (ax - ox) / s, (ay - oy) / s
    u1, v1 = (bx - ox) / s, (by - oy) / s
    if not (free(floor(v0), floor(u0)) and free(floor(v1), floor(u1))):
        return False
    du, dv = u1 - u0, v1 - v0
    for p0, dp, q0, dq, p_is_col in ((u0, du, v0, dv, True), (v0, dv, u0, du, False)):
        lo, hi = (p0, p0 + dp) if dp >= 0 else (p0 + dp, p0)
        sign = (dp > 0) - (dp < 0)
        sign *= (dq > 0) - (dq < 0)
        for i in range(floor(lo) + 1, math.ceil(hi)):
            t = (i - p0) / dp
            q = q0 + t * dq
            qa, qb = floor(q - eps), floor(q + eps)
            if p_is_col:
                ll, lh, hl, hh = free(qa, i - 1), free(qa, i), free(qb, i - 1), free(qb, i)
            else:
                ll, lh, hl, hh = free(i - 1, qa), free(i, qa), free(i - 1, qb), free(i, qb)
            if qb == qa:
                ok = ll and lh
            elif sign == 0:
                ok = (ll and lh) or (hl and hh)
            elif sign > 0:
                ok = ll and hh and (lh or hl)
            else:
                ok = hl and lh and (ll or hh)
            if not ok:
                return False
    return True


def segments_line_of_sight(grid: GridMap, a: np.ndarray | Sequence, b: np.ndarray | Sequence,
                           *, clearance: float = 0.0) -> np.ndarray:
    """Exact line of sight of many segments ``a[i] -> b[i]`` (world metres) at once.

    A segment has line of sight iff **every cell it passes through is free** (a supercover
    traversal, Amanatides & Woo's kept exact: no sampling): the cells holding its two end points
    (the cell :meth:`GridMap.is_free_xy` reads) and every cell whose interior it enters. Where
    it passes **exactly through a cell corner** it goes from one cell to the diagonal one; both
    must be free, and so must at least one of the corner's two other cells (its "neighbours"):
    two wall cells touching at a corner are one continuous wall (a diagonal wall, or a thin
    wall rasterised at an angle), so the segment may not slip between them -- the leak of the
    old sampled rule, which let segments through such corners on turned plans. A single wall
    corner may be grazed: the segment then only touches the wall's corner point, as a taut
    shortest path around a corner does, and on plans drawn on the grid (ASCII) the old answers
    and lengths stay (the stricter rule, both neighbours free as A*'s own diagonal steps need,
    would change 10 % of fourroom's visible pairs, all of them only touching a wall corner). A
    segment lying along a grid line may run beside a wall cell, with a free cell on the other
    side. "Exactly" is within :data:`LOS_EPS` cells, so floating-point noise neither opens nor
    closes a corner.

    Computed from the points where the segment crosses the grid lines (about
    ``|dx| + |dy|`` per segment, in cells): at each, the cells before and after it, four at a
    corner.

    Parameters
    ----------
    grid
        Occupancy grid (cells off the grid are walls).
    a, b
        ``(k, 2)`` start and end points; either may be one ``(2,)`` point shared by all.
    clearance
        With ``clearance`` > 0 (m) the two parallel segments offset sideways by ``clearance``
        must have line of sight too (keeps smoothed paths and aims off wall corners).

    Returns
    -------
    ndarray
        ``(k,)`` bool.
    """
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    k = max(len(a) if a.ndim == 2 else 1, len(b) if b.ndim == 2 else 1)
    a = np.broadcast_to(a, (k, 2))
    b = np.broadcast_to(b, (k, 2))
    if k == 0:
        return np.zeros(0, dtype=bool)
    d = b - a
    if clearance > 0:  # the segment and its two offset copies, tested in one pass
        length = np.hypot(d[:, 0], d[:, 1])
        nrm = np.stack([-d[:, 1], d[:, 0]], axis=1) / np.maximum(length, 1e-12)[:, None]
        off = nrm * clearance
        off[length <= 0] = 0.0
        a = np.concatenate([a, a + off, a - off])
        b = np.concatenate([b, b + off, b - off])
    # chunks of bounded crossing count
    cells = np.abs(b - a).sum(axis=1) / float(grid.cell_size) + 2.0
    total = float(cells.sum())
    if total <= _LOS_CHUNK:
        ok = _segments_clear(grid, a, b)
    else:
        bounds = np.searchsorted(np.cumsum(cells),
                                 np.arange(1, int(total // _LOS_CHUNK) + 1) * _LOS_CHUNK)
        ok = np.concatenate([_segments_clear(grid, a[lo:hi], b[lo:hi])
                             for lo, hi in zip(np.r_[0, bounds], np.r_[bounds, len(a)],
                                               strict=True) if hi > lo])
    return ok.reshape(-1, k).all(axis=0) if clearance > 0 else ok


def line_of_sight(grid: GridMap, a: Sequence[float], b: Sequence[float], *,
                  clearance: float = 0.0) -> bool:
    """Whether the straight segment a -> b (world metres) passes through free cells only.

    Exact: every cell the segment passes through must be free; through a cell corner the two
    diagonal cells and at least one of the other two (:func:`segments_line_of_sight` states the
    rule; this is the same test for one segment, in plain Python). With ``clearance`` > 0 the
    two parallel segments offset by ``clearance`` must be free too (keeps smoothed paths off
    corners).
    """
    ax, ay = float(a[0]), float(a[1])
    bx, by = float(b[0]), float(b[1])
    if not _segment_clear_py(grid, ax, ay, bx, by):
        return False
    if clearance > 0:
        dx, dy = bx - ax, by - ay
        length = float(np.hypot(dx, dy))
        if length > 0:
            n = max(length, 1e-12)
            ox, oy = -dy / n * clearance, dx / n * clearance
            for sgn in (1.0, -1.0):
                if not _segment_clear_py(grid, ax + sgn * ox, ay + sgn * oy,
                                         bx + sgn * ox, by + sgn * oy):
                    return False
    return True


def lines_of_sight(grid: GridMap, a: Sequence[float], bs: np.ndarray, *,
                   clearance: float = 0.0) -> np.ndarray:
    """:func:`line_of_sight` from one point ``a`` to each of ``bs`` ``(k, 2)`` at once (exact,
    :func:`segments_line_of_sight`)."""
    bs = np.asarray(bs, dtype=float).reshape(-1, 2)
    return segments_line_of_sight(grid, np.asarray(a, dtype=float), bs, clearance=clearance)


def sampled_line_of_sight(grid: GridMap, a: Sequence[float], b: Sequence[float], *,
                          step: float | None = None, clearance: float = 0.0) -> bool:
    """The old, *sampled* line of sight: points every ``step`` m (default a tenth of a cell)
    along a -> b lie in free cells. **Not exact**: a segment may slip diagonally between two
    wall cells that touch at a corner. Use :func:`line_of_sight`; this is kept only for the task
    generator's suite-stable choices (``smooth_path(..., sampled=True)``, see
    :func:`sampled_lines_of_sight`) and to compare with the exact rule (tests,
    ``benchmarks/bench_los.py``).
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


def sampled_lines_of_sight(grid: GridMap, a: Sequence[float], bs: np.ndarray, *,
                           clearance: float = 0.0) -> np.ndarray:
    """The old, *sampled* line of sight from ``a`` to each of ``bs`` ``(k, 2)`` -- kept only so
    that the committed seed lists of the task suites (``snap_behav/layouts/suites.yaml``) keep
    defining the same plans and tasks: the generator (:mod:`snap_behav.layouts.generate`)
    chooses goals hidden from the start with it. A pair it calls hidden is hidden under the
    exact rule too (a sample in a wall cell lies in a cell the segment passes through), so the
    chosen goals stay truly hidden -- but for a segment that only touches a wall cell's corner
    or edge, which the exact rule lets graze while a sample rounded onto that corner or edge
    reads the wall cell (every dev, test and train suite task was checked: none). Everything
    else uses the exact :func:`lines_of_sight`.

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


def smooth_path(grid: GridMap, xy: np.ndarray, clearance: float = 0.0, *,
                sampled: bool = False) -> np.ndarray:
    """Any-angle smoothing by line of sight (string pulling) of a world polyline.

    Keeps the first point, then repeatedly jumps to the farthest later point visible from the
    last kept one (exact :func:`line_of_sight`, with ``clearance``; the candidates are tested
    in batches from the far end). The result is never longer than the input and, when the
    input's consecutive points see each other (an A* cell path does), passes through free
    cells only. ``sampled=True`` uses the old sampled :func:`sampled_line_of_sight` instead,
    one candidate at a time, as it always did -- kept only for the task generator's
    suite-stable choices (:mod:`snap_behav.layouts.generate`).
    """
    xy = np.asarray(xy, dtype=float)
    if len(xy) <= 2:
        return xy.copy()
    out = [0]
    i = 0
    n = len(xy)
    while i < n - 1:
        j = i + 1  # the next point is always kept reachable
        if sampled:
            j = n - 1
            while j > i + 1 and not sampled_line_of_sight(grid, xy[i], xy[j],
                                                          clearance=clearance):
                j -= 1
        else:
            hi = n - 1
            while hi > i + 1:
                lo = max(i + 2, hi - 63)
                cand = np.arange(hi, lo - 1, -1)
                seen = lines_of_sight(grid, xy[i], xy[cand], clearance=clearance)
                if seen.any():
                    j = int(cand[int(np.argmax(seen))])
                    break
                hi = lo - 1
        out.append(j)
        i = j
    return xy[out]


def shortest_path(grid: GridMap, start_xy: Sequence[float], goal_xy: Sequence[float], *,
                  smooth: bool = True, sampled: bool = False,
                  ) -> tuple[np.ndarray, float] | None:
    """Shortest path between two world points: A* between their cells, then any-angle smoothing.

    The returned polyline starts exactly at ``start_xy`` and ends at ``goal_xy``; its length is in
    metres. None when unreachable (or either point is not on a free cell). ``sampled`` smooths
    with the old sampled line of sight (:func:`smooth_path`; only for the task generator).

    Examples
    --------
    Around the pillar of a 3 x 3 m ring, from one corner cell to the opposite one:

    >>> from snap_behav.layouts.ascii import parse_ascii
    >>> from snap_behav.spatial.grid import rasterize
    >>> from snap_behav.spatial.paths import shortest_path
    >>> grid = rasterize(parse_ascii("#####\\n#...#\\n#.#.#\\n#...#\\n#####\\n"))
    >>> xy, length = shortest_path(grid, (1.5, 1.5), (3.5, 3.5))
    >>> xy.tolist(), length
    ([[1.5, 1.5], [3.5, 1.5], [3.5, 3.5]], 4.0)
    >>> shortest_path(grid, (1.5, 1.5), (2.5, 2.5)) is None  # the pillar's cell is a wall
    True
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
        pts = smooth_path(grid, pts, sampled=sampled)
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
