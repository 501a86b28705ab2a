"""A plan's roadmap: its corridor / street centre lines and their junctions (decision points).

Used by the synthetic wayfinder's topological wrong turns
(:mod:`snap_behav.humans.synthetic`, ``SynthConfig.wrong_turn_unit = "junctions"``): a person
who keeps to corridors or streets plans along the centre lines, decides at the junctions, and a
wrong turn follows a wrong branch to the next junction. Every length here is the plan's own
(clearances of its free space), none is a stated number of metres.

Construction, on the plan's occupancy grid (cells outside the grid count as walls):

1. **Centre lines** (a filtered medial axis). The Euclidean feature transform gives each free
   cell its nearest wall cell ``f`` and clearance ``d``. Between two 4-neighbouring free cells
   ``a``, ``b`` the axis passes when their nearest walls lie far apart relative to the
   clearance: ``|f(a) - f(b)| >= max(2 cells, AXIS_RATIO * min(d(a), d(b)))`` (the cell of the
   pair with the larger clearance is marked; both on a tie). A corridor's or street's centre
   gives ``|f(a) - f(b)| ~ 2 d`` (walls on both sides) and is kept; the bisector of a
   room's convex corner gives ``sqrt(2) d`` and is dropped (``AXIS_RATIO = 1.7`` lies between),
   the angle filter of the medial axis (Attali, Boissonnat & Edelsbrunner 2009, "Stability and
   computation of medial axes", Tracts in Mathematics and Visualization), so rooms do not
   sprout spurs into their corners.
2. **Junctions.** An axis cell is a junction cell when the nearest walls of its 3 x 3
   neighbourhood form three or more separate groups (single linkage at ``JUNCTION_LINK *
   d``, at least 2 cells): three or more ways meet there. Junction cells, grown by the axis
   cells touching them (so branches leaving one junction do not touch each other diagonally),
   form one junction where they touch, placed at its cell of largest clearance.
3. **Branches.** The axis cells that are not junction cells, split into 8-connected pieces;
   a piece touching junction ``j`` is a branch of ``j`` and leads to the other junction it
   touches (or ends: a dead end). A dead end shorter than ``SPUR_CLEARANCES`` clearances of
   its junction (a loose piece: of its own largest clearance) is a spur into a corner (near a
   corner the clearance is too small for the angle filter to tell): it is dropped.

On a MAGELLAN town the walls are the buildings, so the centre lines are the streets and the
junctions their intersections; on an indoor plan they are corridor centres, room axes and the
meeting points of corridors.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy import ndimage
from scipy.sparse import csgraph

from snap_behav.spatial.grid import GridMap, grid_adjacency

#: Axis test: nearest walls of neighbours at least this many clearances apart (see docstring).
AXIS_RATIO = 1.7
#: Junction test: nearest walls within this many clearances are one group.
JUNCTION_LINK = 0.8
#: A dead-end branch shorter than this many clearances of its junction is a spur (dropped).
SPUR_CLEARANCES = 2.0


@dataclass
class Roadmap:
    """Centre lines, junctions and branches of one occupancy grid (module docstring).

    Attributes
    ----------
    grid
        The occupancy grid it was built on.
    axis
        ``(rows, cols)`` bool: centre-line cells (junction cells included).
    junction
        ``(rows, cols)`` int: junction id of a junction cell, -1 elsewhere.
    branch
        ``(rows, cols)`` int: branch id of a non-junction axis cell, -1 elsewhere.
    junction_xy
        ``(J, 2)`` world position of each junction.
    clearance
        ``(J,)`` clearance (m) of each junction.
    branches_at
        Junction id -> its branch ids.
    ends
        Branch id -> the junction ids it touches.
    """

    grid: GridMap
    axis: np.ndarray
    junction: np.ndarray
    branch: np.ndarray
    junction_xy: np.ndarray
    clearance: np.ndarray
    branches_at: dict[int, list[int]]
    ends: dict[int, list[int]]
    _paths: dict[tuple[int, int], tuple[np.ndarray, int]] = field(default_factory=dict)

    def follow(self, j: int, b: int) -> tuple[np.ndarray, int]:
        """The walk from junction ``j`` along branch ``b``: ``(xy polyline, next junction)``,
        next junction -1 at a dead end (the polyline then ends at the branch's far end)."""
        key = (j, b)
        if key not in self._paths:
            self._paths[key] = self._follow(j, b)
        return self._paths[key]

    def direction(self, j: int, b: int) -> np.ndarray:
        """Unit vector from junction ``j`` into branch ``b`` (over about two clearances)."""
        path, _ = self.follow(j, b)
        reach = max(2.0 * float(self.clearance[j]), 2.0 * self.grid.cell_size)
        seg = np.hypot(*np.diff(path, axis=0).T)
        k = int(np.searchsorted(np.cumsum(seg), reach)) + 1
        v = path[min(k, len(path) - 1)] - path[0]
        n = float(np.hypot(*v))
        return v / n if n > 0 else v

    def _follow(self, j: int, b: int) -> tuple[np.ndarray, int]:
        others = [e for e in self.ends.get(b, []) if e != j]
        nxt = others[0] if others else -1
        if len(others) > 1:  # a piece touching several junctions: the nearest one
            d = np.hypot(*(self.junction_xy[others] - self.junction_xy[j]).T)
            nxt = others[int(np.argmin(d))]
        mask = (self.branch == b) | (self.junction == j)
        if nxt >= 0:
            mask |= self.junction == nxt
        # grown by a cell (on free ground): the grid's steps never cut a corner, and axis
        # cells may touch only diagonally
        mask = ndimage.binary_dilation(mask) & self.grid.free
        sub = GridMap(mask, self.grid.cell_size, self.grid.origin)
        src = int(sub.state_of_xy(self.junction_xy[j][None])[0])
        if src < 0:
            src = _nearest_state(sub, self.junction_xy[j])
        dist, pred = csgraph.dijkstra(grid_adjacency(sub), directed=False, indices=src,
                                      return_predecessors=True)
        if nxt >= 0:
            dst = int(sub.state_of_xy(self.junction_xy[nxt][None])[0])
            if dst < 0 or not np.isfinite(dist[dst]):
                dst = _nearest_state(sub, self.junction_xy[nxt], np.isfinite(dist))
        else:  # dead end: the farthest reachable cell of the branch
            on_branch = self.branch[tuple(sub.free_cells.T)] == b
            reach = np.where(on_branch & np.isfinite(dist), dist, -1.0)
            dst = int(np.argmax(reach))
        states = [dst]
        while pred[states[-1]] >= 0:
            states.append(int(pred[states[-1]]))
        pts = sub.xy_of_state(np.array(states[::-1])).astype(float)
        pts[0] = self.junction_xy[j]
        if nxt >= 0:
            pts[-1] = self.junction_xy[nxt]
        return pts, nxt


def _nearest_state(grid: GridMap, xy: np.ndarray, ok: np.ndarray | None = None) -> int:
    centres = grid.xy_of_state(np.arange(grid.n_free))
    d = np.hypot(*(centres - xy).T)
    if ok is not None:
        d = np.where(ok, d, np.inf)
    return int(np.argmin(d))


def _groups(points: np.ndarray, link: float) -> int:
    """Number of single-linkage groups of ``points`` at distance ``link``."""
    n = len(points)
    d = np.hypot(*(points[:, None, :] - points[None, :, :]).transpose(2, 0, 1))
    n_comp, _ = csgraph.connected_components(d <= link, directed=False)
    return int(n_comp) if n else 0


def build_roadmap(grid: GridMap) -> Roadmap:
    """The roadmap of ``grid`` (module docstring)."""
    free = np.pad(grid.free, 1, constant_values=False)
    dist, (fr, fc) = ndimage.distance_transform_edt(free, return_indices=True)
    rows, cols = free.shape
    axis = np.zeros_like(free)
    for dr, dc in ((0, 1), (1, 0)):
        a = (slice(0, rows - dr), slice(0, cols - dc))
        b = (slice(dr, rows), slice(dc, cols))
        both = free[a] & free[b]
        sep = np.hypot(fr[a] - fr[b], fc[a] - fc[b])
        need = np.maximum(2.0, AXIS_RATIO * np.minimum(dist[a], dist[b]))
        hit = both & (sep >= need)
        axis[a] |= hit & (dist[a] >= dist[b])
        axis[b] |= hit & (dist[b] >= dist[a])
    junction_cell = np.zeros_like(axis)
    for r, c in np.argwhere(axis):
        r0, r1, c0, c1 = max(r - 1, 0), min(r + 2, rows), max(c - 1, 0), min(c + 2, cols)
        nb = free[r0:r1, c0:c1]
        pts = np.stack([fr[r0:r1, c0:c1][nb], fc[r0:r1, c0:c1][nb]], axis=1).astype(float)
        pts = np.unique(pts, axis=0)
        if len(pts) >= 3 and _groups(pts, max(2.0, JUNCTION_LINK * dist[r, c])) >= 3:
            junction_cell[r, c] = True
    eight = np.ones((3, 3), dtype=bool)
    # a junction takes in the axis cells touching it, so that the branches leaving it do not
    # touch each other diagonally (they would merge into one piece)
    junction_cell = ndimage.binary_dilation(junction_cell, structure=eight) & axis
    jlab, n_j = ndimage.label(junction_cell, structure=eight)
    blab, n_b = ndimage.label(axis & ~junction_cell, structure=eight)
    inner = (slice(1, -1), slice(1, -1))
    jlab, blab, dist_in = jlab[inner] - 1, blab[inner] - 1, dist[inner]
    junction_xy = np.zeros((n_j, 2))
    clearance = np.zeros(n_j)
    for j in range(n_j):
        cells = np.argwhere(jlab == j)
        best = cells[int(np.argmax(dist_in[tuple(cells.T)]))]
        junction_xy[j] = grid.cell_to_world(best)
        clearance[j] = float(dist_in[tuple(best)]) * grid.cell_size
    branches_at: dict[int, list[int]] = {j: [] for j in range(n_j)}
    ends: dict[int, list[int]] = {}
    axis = axis[inner].copy()
    for b in range(n_b):
        on = blab == b
        touch = sorted(int(v) for v in np.unique(jlab[ndimage.binary_dilation(
            on, structure=eight)]) if v >= 0)
        if len(touch) <= 1:  # a dead end (or a loose piece): a spur into a corner if short
            ref = clearance[touch[0]] / grid.cell_size if touch else float(dist_in[on].max())
            if on.sum() < max(3.0, SPUR_CLEARANCES * ref):
                axis[on], blab[on] = False, -1
                continue
        ends[b] = touch
        for j in touch:
            branches_at[j].append(b)
    return Roadmap(grid, axis, jlab, blab, junction_xy, clearance, branches_at, ends)


def junction_near(roadmap: Roadmap, xy: np.ndarray) -> int:
    """The junction whose cells include the cell under ``xy`` (-1 if none)."""
    rc = roadmap.grid.world_to_cell(np.asarray(xy, dtype=float))
    if not roadmap.grid.in_bounds(rc):
        return -1
    return int(roadmap.junction[rc[0], rc[1]])


def geometric_count(mean: float, rng: np.random.Generator) -> int:
    """A count ``N >= 1`` with ``P(N = n) = q (1 - q)**(n - 1)``, ``q = 1 / mean`` (mean
    ``mean``; 1 when ``mean <= 1``): after each branch the error is noticed with chance ``q``."""
    if mean <= 1.0:
        return 1
    return int(rng.geometric(1.0 / mean))


__all__ = ["AXIS_RATIO", "JUNCTION_LINK", "SPUR_CLEARANCES", "Roadmap", "build_roadmap",
           "geometric_count", "junction_near"]
