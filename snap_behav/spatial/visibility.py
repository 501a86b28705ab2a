"""Exact shortest paths in a polygon with holes, from points to a disc: a visibility graph.

The **geodesic** from a point ``s`` to the goal disc ``B(g, r)`` inside a free area ``F`` (a
polygon or multipolygon with holes, in metres) is the length of the shortest curve in ``F`` from
``s`` to any point of ``F`` within ``r`` of ``g``. It is computed exactly (up to floating point),
not on a grid:

- a shortest path in a polygonal domain is a polyline that bends only at **reflex** vertices of
  ``F`` (interior angle over 180 degrees: the outer ring's inward corners and the holes' corners),
  and each of its segments is **tangent** there (both ring neighbours of a bend vertex lie on one
  side of the segment's line);
- the path's last segment, from its last bend ``v`` (or from ``s``), ends where it first meets the
  disc: at the disc point nearest ``v`` (on the line from ``v`` towards ``g``, length
  ``|v - g| - r``) when that segment lies in ``F``, or else at a point where the disc's circle
  crosses the boundary of ``F`` (those points are nodes of the graph);
- so with ``D(v)`` the geodesic from node ``v`` to the disc (Dijkstra over the visibility graph,
  each node linked to a virtual goal node by its last segment), the geodesic from ``s`` is
  ``min(|s - g| - r`` (if that segment lies in F), ``min over nodes v visible from s of
  |s - v| + D(v))``, and ``0`` when ``s`` is in the disc.

"Lies in F" is ``shapely.covers`` (a segment along the boundary counts as inside). The graph of
a free area is built once and cached by the area's WKB (:func:`visibility_graph`); the goal's
part once per (area, goal, radius) (:func:`disc_geodesic`); starts are answered in batches with
one vectorised ``covers`` call per round (:meth:`DiscGeodesic.lengths`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
import shapely
from scipy.sparse import csgraph
from shapely.geometry import MultiPolygon, Polygon
from shapely.geometry.base import BaseGeometry
from shapely.geometry.polygon import orient

__all__ = ["VisibilityGraph", "DiscGeodesic", "visibility_graph", "disc_geodesic",
           "geodesic_to_disc"]

_EPS = 1e-9


def _polygons(area: BaseGeometry) -> list[Polygon]:
    if isinstance(area, Polygon):
        return [area]
    if isinstance(area, MultiPolygon):
        return list(area.geoms)
    return [g for g in getattr(area, "geoms", []) if isinstance(g, Polygon)]


def _rings(area: BaseGeometry) -> list[np.ndarray]:
    """Each ring's vertices (not closed), oriented so that the free area lies on the left."""
    out = []
    for poly in _polygons(area):
        p = orient(poly, 1.0)  # exterior counter-clockwise, holes clockwise
        for ring in (p.exterior, *p.interiors):
            xy = np.asarray(ring.coords, dtype=float)[:-1]
            if len(xy) >= 3:
                out.append(xy)
    return out


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def _covered(area: BaseGeometry, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Whether each segment ``a[i] -> b[i]`` lies in ``area`` (boundary included)."""
    a = np.asarray(a, dtype=float).reshape(-1, 2)
    b = np.asarray(b, dtype=float).reshape(-1, 2)
    out = np.zeros(len(a), dtype=bool)
    if not len(a):
        return out
    short = np.hypot(*(b - a).T) <= _EPS
    if short.any():
        out[short] = shapely.intersects_xy(area, a[short, 0], a[short, 1])
    long_ = ~short
    if long_.any():
        lines = shapely.linestrings(np.stack([a[long_], b[long_]], axis=1))
        out[long_] = shapely.covers(area, lines)
    return out


@dataclass
class VisibilityGraph:
    """The reflex vertices of a free area and the tangent segments between them that lie in it.

    Attributes
    ----------
    area
        The free area (prepared).
    nodes
        ``(n, 2)`` reflex vertices.
    prev, next
        ``(n, 2)`` each node's ring neighbours (for the tangency test).
    edges
        ``(n, n)`` symmetric CSR matrix of the lengths (m) of the visible tangent segments.
    """

    area: BaseGeometry
    nodes: np.ndarray
    prev: np.ndarray
    next: np.ndarray
    edges: sp.csr_matrix
    _discs: dict = field(default_factory=dict, repr=False)

    @property
    def n(self) -> int:
        """Number of nodes."""
        return len(self.nodes)

    def tangent(self, i: np.ndarray, towards: np.ndarray) -> np.ndarray:
        """Whether the segment from node ``i`` to ``towards`` is tangent at the node (both ring
        neighbours on one side of its line, or on it)."""
        v = self.nodes[i]
        d = towards - v
        sp_ = _cross(d, self.prev[i] - v)
        sn = _cross(d, self.next[i] - v)
        scale = np.hypot(*d.T) * np.maximum(np.hypot(*(self.prev[i] - v).T),
                                            np.hypot(*(self.next[i] - v).T))
        tol = 1e-12 * np.maximum(scale, 1.0)
        return ~(((sp_ > tol) & (sn < -tol)) | ((sp_ < -tol) & (sn > tol)))


def build_visibility_graph(area: BaseGeometry) -> VisibilityGraph:
    """The :class:`VisibilityGraph` of ``area`` (one vectorised ``covers`` over candidate pairs)."""
    nodes, prev, nxt = [], [], []
    for xy in _rings(area):
        p = np.roll(xy, 1, axis=0)
        q = np.roll(xy, -1, axis=0)
        turn = _cross(xy - p, q - xy)
        scale = np.hypot(*(xy - p).T) * np.hypot(*(q - xy).T)
        reflex = turn < -1e-12 * np.maximum(scale, 1.0)  # a right turn: free area on the left
        nodes.append(xy[reflex])
        prev.append(p[reflex])
        nxt.append(q[reflex])
    nodes_a = np.concatenate(nodes) if nodes else np.zeros((0, 2))
    g = VisibilityGraph(area, nodes_a, np.concatenate(prev) if prev else np.zeros((0, 2)),
                        np.concatenate(nxt) if nxt else np.zeros((0, 2)),
                        sp.csr_matrix((len(nodes_a), len(nodes_a))))
    shapely.prepare(area)
    n = len(nodes_a)
    if n >= 2:
        i, j = np.triu_indices(n, 1)
        keep = g.tangent(i, nodes_a[j]) & g.tangent(j, nodes_a[i])
        i, j = i[keep], j[keep]
        vis = _covered(area, nodes_a[i], nodes_a[j])
        i, j = i[vis], j[vis]
        w = np.hypot(*(nodes_a[i] - nodes_a[j]).T)
        g.edges = sp.csr_matrix((np.concatenate([w, w]), (np.concatenate([i, j]),
                                                           np.concatenate([j, i]))), shape=(n, n))
    return g


_GRAPHS: dict[bytes, VisibilityGraph] = {}


def visibility_graph(area: BaseGeometry) -> VisibilityGraph:
    """The cached :class:`VisibilityGraph` of a free area (one per distinct geometry)."""
    key = shapely.to_wkb(area)
    if key not in _GRAPHS:
        if len(_GRAPHS) > 64:
            _GRAPHS.clear()
        _GRAPHS[key] = build_visibility_graph(area)
    return _GRAPHS[key]


def _circle_crossings(area: BaseGeometry, goal: np.ndarray, radius: float) -> np.ndarray:
    """Points where the circle ``|p - goal| = radius`` crosses the boundary of ``area``."""
    pts = []
    for xy in _rings(area):
        a, b = xy, np.roll(xy, -1, axis=0)
        d = b - a
        f = a - goal
        qa = (d * d).sum(1)
        qb = 2 * (f * d).sum(1)
        qc = (f * f).sum(1) - radius * radius
        disc = qb * qb - 4 * qa * qc
        ok = (disc >= 0) & (qa > 0)
        root = np.sqrt(np.where(ok, disc, 0.0))
        for sign in (-1.0, 1.0):
            u = (-qb + sign * root) / np.where(qa > 0, 2 * qa, 1.0)
            hit = ok & (u >= 0) & (u <= 1)
            pts.append(a[hit] + u[hit, None] * d[hit])
    if not pts:
        return np.zeros((0, 2))
    out = np.concatenate(pts)
    return np.unique(np.round(out, 12), axis=0) if len(out) else out


@dataclass
class DiscGeodesic:
    """Geodesic distances to one goal disc in one free area (see the module docstring).

    Attributes
    ----------
    graph
        The area's :class:`VisibilityGraph`.
    goal, radius
        The disc (m).
    points
        ``(k, 2)`` graph points: the reflex nodes, then the circle-boundary crossings.
    to_goal
        ``(k,)`` geodesic (m) from each point to the disc (``inf`` where it cannot be reached).
    succ
        ``(k,)`` next point on that geodesic (``-1``: the last segment goes to ``end[i]``).
    end
        ``(k, 2)`` where a point's last segment meets the disc.
    """

    graph: VisibilityGraph
    goal: np.ndarray
    radius: float
    points: np.ndarray
    to_goal: np.ndarray
    succ: np.ndarray
    end: np.ndarray

    def _radial_end(self, p: np.ndarray) -> np.ndarray:
        d = p - self.goal
        n = np.hypot(*d.T)
        with np.errstate(divide="ignore", invalid="ignore"):
            unit = np.where(n[:, None] > 0, d / np.where(n > 0, n, 1.0)[:, None], 0.0)
        return self.goal + self.radius * unit

    def lengths(self, starts: np.ndarray, batch: int = 8) -> np.ndarray:
        """Geodesic (m) from each start to the disc; ``nan`` for a start outside the area or one
        that cannot reach the disc. Starts must lie in the area (snap them first)."""
        return self._solve(np.asarray(starts, dtype=float).reshape(-1, 2), batch)[0]

    def _solve(self, s: np.ndarray, batch: int) -> tuple[np.ndarray, np.ndarray]:
        m, k = len(s), len(self.points)
        out = np.full(m, np.nan)
        first = np.full(m, -2, dtype=np.int64)  # -1: straight to the disc; >= 0: via point i
        if not m:
            return out, first
        area = self.graph.area
        dist_g = np.hypot(*(s - self.goal).T)
        inside = dist_g <= self.radius
        in_area = shapely.intersects_xy(area, s[:, 0], s[:, 1])
        out[inside & in_area] = 0.0
        first[inside & in_area] = -1
        todo = np.flatnonzero(in_area & ~inside)
        if not len(todo):
            return out, first
        st = s[todo]
        # candidate values: column 0 straight to the disc, then one per graph point
        cand = np.empty((len(todo), k + 1))
        cand[:, 0] = dist_g[todo] - self.radius
        if k:
            cand[:, 1:] = (np.hypot(st[:, None, 0] - self.points[None, :, 0],
                                    st[:, None, 1] - self.points[None, :, 1])
                           + self.to_goal[None, :])
        order = np.argsort(cand, axis=1, kind="stable")
        ends = np.concatenate([self._radial_end(st)[:, None, :],
                               np.broadcast_to(self.points[None], (len(todo), k, 2))], axis=1) \
            if k else self._radial_end(st)[:, None, :]
        active = np.arange(len(todo))
        pos = 0
        while len(active) and pos <= k:
            cols = order[active, pos: pos + batch]
            vals = np.take_along_axis(cand[active], cols, axis=1)
            finite = np.isfinite(vals)
            r, c = np.nonzero(finite)
            vis = np.zeros(vals.shape, dtype=bool)
            vis[r, c] = _covered(area, st[active[r]], ends[active[r], cols[r, c]])
            found = vis.any(axis=1)
            hit = np.argmax(vis, axis=1)
            rows = active[found]
            chosen = cols[found, hit[found]]
            out[todo[rows]] = cand[rows, chosen]
            first[todo[rows]] = chosen - 1
            # stop where nothing finite is left to try
            exhausted = ~found & ~np.isfinite(vals[:, -1])
            active = active[~found & ~exhausted]
            pos += batch
        return out, first

    def path(self, start: np.ndarray) -> np.ndarray | None:
        """The geodesic polyline from ``start`` to the disc (None when there is none)."""
        s = np.asarray(start, dtype=float).reshape(1, 2)
        length, first = self._solve(s, 8)
        if not np.isfinite(length[0]):
            return None
        if np.hypot(*(s[0] - self.goal)) <= self.radius:
            return s.copy()
        pts = [s[0]]
        i = int(first[0])
        if i < 0:
            pts.append(self._radial_end(s)[0])
            return np.asarray(pts)
        while i >= 0:
            pts.append(self.points[i])
            nxt = int(self.succ[i])
            if nxt < 0:
                if np.hypot(*(self.end[i] - self.points[i])) > _EPS:
                    pts.append(self.end[i])
                break
            i = nxt
        return np.asarray(pts)


def build_disc_geodesic(graph: VisibilityGraph, goal, radius: float) -> DiscGeodesic:
    """Dijkstra from the disc over ``graph`` plus the circle's boundary crossings."""
    goal = np.asarray(goal, dtype=float).reshape(2)
    area = graph.area
    cross = _circle_crossings(area, goal, radius)
    n, q = graph.n, len(cross)
    pts = np.concatenate([graph.nodes, cross]) if q else graph.nodes.copy()
    k = n + q
    # each point's last segment: 0 inside the disc, else straight to its nearest disc point
    dg = DiscGeodesic(graph, goal, float(radius), pts, np.full(k, np.inf),
                      np.full(k, -1, dtype=np.int64), pts.copy())
    d = np.hypot(*(pts - goal).T)
    inside = d <= radius + 1e-9
    cost = np.where(inside, 0.0, d - radius)
    end = np.where(inside[:, None], pts, dg._radial_end(pts))
    ok = inside.copy()
    if (~inside).any():
        ok[~inside] = _covered(area, pts[~inside], end[~inside])
    # node <-> crossing segments (tangent at the node's end)
    coo = graph.edges.tocoo()
    rows, cols, w = [coo.row], [coo.col], [coo.data]
    if n and q:
        i, j = np.meshgrid(np.arange(n), np.arange(q), indexing="ij")
        i, j = i.ravel(), j.ravel()
        keep = graph.tangent(i, cross[j])
        i, j = i[keep], j[keep]
        vis = _covered(area, graph.nodes[i], cross[j])
        i, j = i[vis], j[vis] + n
        ww = np.hypot(*(pts[i] - pts[j]).T)
        rows += [i, j]
        cols += [j, i]
        w += [ww, ww]
    # the virtual goal node k; every goal edge carries +1 m (csgraph drops zero weights; each
    # path uses exactly one goal edge, so the offset changes no choice and is taken off below)
    gi = np.flatnonzero(ok)
    rows += [gi, np.full(len(gi), k)]
    cols += [np.full(len(gi), k), gi]
    w += [cost[gi] + 1.0, cost[gi] + 1.0]
    mat = sp.csr_matrix((np.concatenate(w), (np.concatenate(rows), np.concatenate(cols))),
                        shape=(k + 1, k + 1))
    dist, pred = csgraph.dijkstra(mat, directed=True, indices=k, return_predecessors=True)
    dg.to_goal = dist[:k] - 1.0
    succ = pred[:k].astype(np.int64)
    dg.succ = np.where(succ == k, -1, succ)
    dg.succ[~np.isfinite(dg.to_goal)] = -1
    dg.end = end
    return dg


def disc_geodesic(area: BaseGeometry, goal, radius: float) -> DiscGeodesic:
    """The cached :class:`DiscGeodesic` of a free area and goal disc."""
    graph = visibility_graph(area)
    key = (float(goal[0]), float(goal[1]), float(radius))
    if key not in graph._discs:
        graph._discs[key] = build_disc_geodesic(graph, goal, radius)
    return graph._discs[key]


def geodesic_to_disc(area: BaseGeometry, starts, goal, radius: float) -> np.ndarray:
    """Geodesic (m) from each start (``(m, 2)``) to the disc ``B(goal, radius)`` in ``area``."""
    return disc_geodesic(area, goal, radius).lengths(np.asarray(starts, dtype=float))
