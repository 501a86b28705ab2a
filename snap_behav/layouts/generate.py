"""Procedural floorplans with wayfinding tasks: offices, halls, corridors, mazes, street grids.

:func:`generate_venue` draws one plan of a kind from a seed and picks its tasks; the same
``(kind, seed, rotation)`` always gives the same geometry and tasks (every random draw comes
from a :class:`numpy.random.Generator` seeded by ``(seed, kind)``, never from global state).

Kinds (:data:`KINDS`):

``office``
    A corridor with rooms on both sides; every room has a door onto the corridor, some
    neighbouring rooms share a door (open: detours through the neighbour), one or two of those
    shared doors are closed in training (shortcuts).
``hall``
    An open hall with pillars and free-standing screens, split by a partition wall with three
    openings: two open (detour candidates), one closed in training (shortcut).
``corridors``
    Parallel corridors separated by solid blocks and joined by cross links; a door in each link,
    one or two links closed in training.
``maze``
    A grid maze (depth-first, with extra openings that make loops); some passages are doors, one
    or two walls between far-apart cells are closed doors (shortcuts).
``streets``
    A street grid like MAGELLAN's towns (solid building blocks, a few street segments missing);
    road blocks across streets are doors, one or two alleys through blocks are closed in training.

The layout as returned is the **training** layout (paper section 5): detour doors open,
shortcut doors closed. Tasks (:func:`pick_tasks`): 2-3 ``shortest`` (``S1``..), up to 2
``detour`` (``D1``, ``D2``: an open door closed at test time) and 1-2 ``shortcut`` (``C1``..:
a closed door opened), each checked on the 1 m occupancy grid (:func:`task_measures`):

* shortest and detour goals are out of straight line of sight from the start (test-time grid);
  shortcut goals preferably so;
* a detour adds at least 25 % to the A* length (test-time vs training layout);
* a shortcut door lies within 2 m of the straight start-goal line or of the training A* path,
  and opening it shortens the A* path by at least 15 %;
* every goal is reachable at test time; goal radius 1 m; time limit 3 x the test-time A* length
  (smoothed with the exact line of sight) at 1 m/s, rounded up to 10 s, at least 30 s.

These checks use the old *sampled* line of sight (points every 0.1 m in free cells,
:func:`~snap_behav.spatial.paths.sampled_lines_of_sight`) for visibility and for the smoothed
A* lengths, so that the committed seed lists (``suites.yaml``) keep defining the same plans and
tasks; the time limit and everything else in the package use the exact line of sight (every cell
the segment passes through is free). A goal hidden under the sampled rule is hidden under the
exact one too; the sampled lengths may be shorter than the exact smoothed A* lengths, where the
sampled smoothing slipped through a wall corner.

Each door is checked on the grid (:func:`check_doors`): open it passes a 1 m grid, closed it
blocks. Plans are 20-150 m across with a free area of at most :data:`MAX_FREE_AREA` m^2; the
plan's lower-left lies anywhere in +-5 km (drawn from the seed; coordinates are kept as given).
A rotation (``rotation_deg``, or ``"random"`` for a seed-drawn angle) turns the plan about its
centre before it is placed; tasks are then picked on the rotated plan's own grid.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import lru_cache, partial
from pathlib import Path
from typing import Any

import numpy as np
import shapely
import shapely.affinity
from scipy.sparse import csgraph
from shapely.geometry import Point, Polygon, box
from shapely.geometry.base import BaseGeometry

from snap_behav.errors import LayoutError, UsageError
from snap_behav.io.jsonable import json_default, jsonable
from snap_behav.layouts.model import Door, Layout
from snap_behav.layouts.tasks import Task
from snap_behav.spatial.grid import GridMap, rasterize
from snap_behav.spatial.paths import (
    distance_field,
    line_of_sight,
    sampled_line_of_sight,
    sampled_lines_of_sight,
    shortest_path,
)

KINDS = ("office", "hall", "corridors", "maze", "streets")
GENERATOR_VERSION = 1
MAX_FREE_AREA = 6000.0
"""Upper bound (m^2) on a generated plan's walkable area (the cognitive map grows ~cells^2.2)."""
ORIGIN_RANGE_M = 5000.0
DOOR_WIDTH = (2.2, 2.6)
"""Door widths drawn from this range (m): at least 2 m, so an open door passes a 1 m grid at
any rotation."""

# task thresholds (the checks) and the margins used while picking (grid distances)
DETOUR_MIN_ADDED = 0.25
SHORTCUT_MIN_GAIN = 0.15
SHORTCUT_DOOR_DIST = 2.0
_PICK_DETOUR_RATIO = 1.32
_PICK_SHORTCUT_RATIO = 0.80
_PICK_DOOR_DIST = 1.5
_CLEARANCE = 0.7
_OVERLAP = 0.01


# --------------------------------------------------------------------------------------------
# drafts: a plan in its own frame (lower-left near (0, 0)) before it is turned and placed
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class _DoorDraft:
    name: str
    geometry: Polygon
    is_open: bool
    role: str  # "detour" (open, may be closed at test time), "shortcut" (closed), "plain"
    sides: tuple[tuple[float, float], tuple[float, float]]  # a point on each side of it


@dataclass
class _Draft:
    free: list[BaseGeometry] = field(default_factory=list)
    obstacles: list[BaseGeometry] = field(default_factory=list)
    doors: list[_DoorDraft] = field(default_factory=list)
    title: str = ""

    def door(self, role: str, geom: Polygon, sides, is_open: bool | None = None) -> None:
        """Add a door of ``role`` (open unless a shortcut, or ``is_open``), a point each side."""
        is_open = (role != "shortcut") if is_open is None else is_open
        self.doors.append(_DoorDraft(f"door{len(self.doors) + 1}", geom, is_open, role,
                                     (tuple(map(float, sides[0])), tuple(map(float, sides[1])))))

    def walkable(self) -> BaseGeometry:
        """The walkable area: the free parts and the doors, less the obstacles."""
        walk = shapely.union_all(self.free + [d.geometry for d in self.doors])
        if self.obstacles:
            walk = walk.difference(shapely.union_all(self.obstacles))
        return walk


def _door_across(x: float, y: float, width: float, depth: float, vertical_wall: bool,
                 side: float) -> tuple[Polygon, tuple]:
    """A door centred at (x, y) in a wall; ``vertical_wall``: the wall runs north-south (the
    door is passed east-west). ``side``: distance of the check points from the centre. The
    footprint reaches :data:`_OVERLAP` into the floor on both sides (no float seams)."""
    depth = depth + 2 * _OVERLAP
    if vertical_wall:
        geom = box(x - depth / 2, y - width / 2, x + depth / 2, y + width / 2)
        sides = ((x - side, y), (x + side, y))
    else:
        geom = box(x - width / 2, y - depth / 2, x + width / 2, y + depth / 2)
        sides = ((x, y - side), (x, y + side))
    return geom, sides


def _office(rng: np.random.Generator) -> _Draft:
    d = _Draft()
    t = rng.uniform(0.5, 1.0)
    cw = rng.uniform(2.2, 3.2)
    length = rng.uniform(30.0, 100.0)
    depth_s, depth_n = rng.uniform(5.0, 9.0, 2)
    yc0 = depth_s + t  # corridor south edge
    yc1 = yc0 + cw
    d.free.append(box(0.0, yc0, length, yc1))
    # a lobby at one end of the corridor, sometimes
    rooms = {"s": [], "n": []}
    for side, (y0, y1) in (("s", (0.0, depth_s)), ("n", (yc1 + t, yc1 + t + depth_n))):
        cuts = [0.0]
        while length - cuts[-1] > 11.0:
            cuts.append(cuts[-1] + min(rng.uniform(4.5, 9.0), length - cuts[-1] - 4.5))
        cuts.append(length)
        for i in range(len(cuts) - 1):
            x0 = cuts[i] + (t / 2 if i else 0.0)
            x1 = cuts[i + 1] - (t / 2 if i < len(cuts) - 2 else 0.0)
            d.free.append(box(x0, y0, x1, y1))
            rooms[side].append((x0, x1, y0, y1))
    n_rooms = len(rooms["s"]) + len(rooms["n"])
    shared: list[tuple[float, float, float]] = []  # (x, y) of shared-wall doors, per side
    for side, rs in rooms.items():
        for i, (x0, x1, y0, y1) in enumerate(rs):
            w = rng.uniform(*DOOR_WIDTH)
            dx = rng.uniform(x0 + w / 2 + 0.3, max(x0 + w / 2 + 0.3, x1 - w / 2 - 0.3))
            yd = (y1 + t / 2) if side == "s" else (y0 - t / 2)
            geom, sides = _door_across(dx, yd, w, t, False, t / 2 + 0.9)
            d.door("detour", geom, sides)
            if i + 1 < len(rs):
                # a door in the wall shared with the next room, away from the corridor
                xs = x1 + t / 2
                lo, hi = (y0 + w / 2 + 0.3, y1 - w / 2 - 0.3)
                ys = rng.uniform(lo, lo + 0.5 * (hi - lo)) if side == "s" else \
                    rng.uniform(lo + 0.5 * (hi - lo), hi)
                shared.append((xs, ys, w))
    rng.shuffle(shared)
    n_short = int(rng.integers(1, 3))
    keep = shared[: max(n_short, int(round(0.6 * len(shared))))]
    for k, (xs, ys, w) in enumerate(keep):
        geom, sides = _door_across(xs, ys, w, t, True, t / 2 + 0.9)
        d.door("shortcut" if k < n_short else "plain", geom, sides)
    # doors sharing a wall with an open shared door are the detour doors; others stay plain
    d.title = (f"synthetic office floor: a corridor, {n_rooms} rooms "
               f"({length:.0f} x {yc1 + t + depth_n:.0f} m)")
    return d


def _hall(rng: np.random.Generator) -> _Draft:
    d = _Draft()
    w = rng.uniform(30.0, 75.0)
    h = rng.uniform(25.0, min(70.0, MAX_FREE_AREA / w))
    t = rng.uniform(0.6, 1.0)
    xp = w * rng.uniform(0.35, 0.65)  # partition wall centre
    d.free += [box(0.0, 0.0, xp - t / 2, h), box(xp + t / 2, 0.0, w, h)]
    # three openings along the partition, one closed in training
    slots = np.sort(rng.choice(np.linspace(0.12, 0.88, 7), 3, replace=False)) * h
    roles = ["detour", "detour", "shortcut"]
    rng.shuffle(roles)
    keep_clear = []
    for y, role in zip(slots, roles, strict=True):
        dw = rng.uniform(*DOOR_WIDTH)
        geom, sides = _door_across(xp, float(y), dw, t, True, t / 2 + 0.9)
        d.door(role, geom, sides)
        keep_clear.append(Point(xp, float(y)).buffer(3.0))
    clear = shapely.union_all(keep_clear + [box(xp - 2.5, -1, xp + 2.5, h + 1)])
    # pillars on a grid
    step = rng.uniform(6.0, 10.0)
    size = rng.uniform(1.0, 1.8)
    for px in np.arange(step / 2 + rng.uniform(0, step / 2), w - 2.0, step):
        for py in np.arange(step / 2 + rng.uniform(0, step / 2), h - 2.0, step):
            p = box(px - size / 2, py - size / 2, px + size / 2, py + size / 2)
            if not p.intersects(clear) and px > 2.0 and py > 2.0:
                d.obstacles.append(p)
    # free-standing screens that hide goals
    for _ in range(int(rng.integers(2, 6))):
        ln = rng.uniform(5.0, 12.0)
        th = rng.uniform(0.6, 1.0)
        cx, cy = rng.uniform(4.0, w - 4.0), rng.uniform(4.0, h - 4.0)
        s = (box(cx - ln / 2, cy - th / 2, cx + ln / 2, cy + th / 2) if rng.random() < 0.5
             else box(cx - th / 2, cy - ln / 2, cx + th / 2, cy + ln / 2))
        s = s.intersection(box(2.5, 2.5, w - 2.5, h - 2.5))
        if not s.is_empty and not s.intersects(clear):
            d.obstacles.append(s)
    d.title = f"synthetic open hall with pillars and a partition wall ({w:.0f} x {h:.0f} m)"
    return d


def _corridors(rng: np.random.Generator) -> _Draft:
    d = _Draft()
    n = int(rng.integers(3, 6))
    cw = rng.uniform(2.4, 3.2)
    bd = rng.uniform(3.0, 8.0)
    length = rng.uniform(40.0, 130.0)
    ys = [j * (cw + bd) for j in range(n)]
    for y in ys:
        d.free.append(box(0.0, y, length, y + cw))
    n_short = int(rng.integers(1, 3))
    gaps = list(range(n - 1))
    short_gaps = set(rng.choice(gaps, size=min(n_short, len(gaps)), replace=False).tolist())
    for j in gaps:
        k = int(rng.integers(3 if j in short_gaps else 2, 5))
        slots = np.arange(3.0, length - 3.0, 8.5)  # links at least 8.5 m apart
        xs = np.sort(rng.choice(slots, min(k, len(slots)), replace=False)
                     + rng.uniform(-0.5, 0.5, min(k, len(slots))))
        sc = int(rng.integers(len(xs))) if (j in short_gaps and len(xs) >= 3) else -1
        y0, y1 = ys[j] + cw, ys[j + 1]
        for i, x in enumerate(xs):
            lw = rng.uniform(*DOOR_WIDTH)
            if i == sc:  # the whole link is the closed door
                geom = box(x - lw / 2, y0 - _OVERLAP, x + lw / 2, y1 + _OVERLAP)
                d.door("shortcut", geom, ((x, y0 - 0.9), (x, y1 + 0.9)))
                continue
            d.free.append(box(x - lw / 2, y0 - _OVERLAP, x + lw / 2, y1 + _OVERLAP))
            geom, sides = _door_across(float(x), (y0 + y1) / 2, lw, 1.0, False, 0.5 + 0.9)
            d.door("detour", geom, sides)
    d.title = (f"synthetic building: {n} parallel corridors with cross links "
               f"({length:.0f} x {ys[-1] + cw:.0f} m)")
    return d


def _maze_graph(nx: int, ny: int, rng: np.random.Generator) -> set[tuple]:
    """Passages of a depth-first maze on ``nx x ny`` cells, as ``((i, j), (i2, j2))`` pairs."""
    seen = {(0, 0)}
    stack = [(0, 0)]
    passages: set[tuple] = set()
    while stack:
        i, j = stack[-1]
        nbrs = [(i + a, j + b) for a, b in ((1, 0), (-1, 0), (0, 1), (0, -1))
                if 0 <= i + a < nx and 0 <= j + b < ny and (i + a, j + b) not in seen]
        if not nbrs:
            stack.pop()
            continue
        nxt = nbrs[int(rng.integers(len(nbrs)))]
        passages.add(tuple(sorted(((i, j), nxt))))
        seen.add(nxt)
        stack.append(nxt)
    return passages


def _cell_distances(nx: int, ny: int, passages: set[tuple], src: tuple) -> dict[tuple, int]:
    nbr: dict[tuple, list] = {}
    for a, b in passages:
        nbr.setdefault(a, []).append(b)
        nbr.setdefault(b, []).append(a)
    dist = {src: 0}
    frontier = [src]
    while frontier:
        nxt = []
        for c in frontier:
            for e in nbr.get(c, []):
                if e not in dist:
                    dist[e] = dist[c] + 1
                    nxt.append(e)
        frontier = nxt
    return dist


def _maze(rng: np.random.Generator) -> _Draft:
    d = _Draft()
    p = rng.uniform(3.6, 5.0)
    t = rng.uniform(0.6, 1.0)
    nmax = int(min(16, 140 // p))
    nx, ny = (int(v) for v in rng.integers(6, nmax + 1, 2))
    while nx * ny * (p - t) ** 2 * 1.4 > MAX_FREE_AREA:
        nx, ny = max(6, nx - 1), max(6, ny - 1)
    passages = _maze_graph(nx, ny, rng)
    walls = [tuple(sorted(((i, j), (i + a, j + b)))) for i in range(nx) for j in range(ny)
             for a, b in ((1, 0), (0, 1)) if i + a < nx and j + b < ny]
    walls = [w for w in walls if w not in passages]
    extra = rng.permutation(len(walls))[: int(round(rng.uniform(0.08, 0.15) * len(walls)))]
    passages |= {walls[k] for k in extra}
    walls = [w for k, w in enumerate(walls) if k not in set(extra.tolist())]

    def room(c):
        i, j = c
        return box(i * p + t / 2, j * p + t / 2, (i + 1) * p - t / 2, (j + 1) * p - t / 2)

    def slab(a, b):
        (i, j), (i2, _) = a, b
        if i2 != i:  # east-west neighbours: the wall runs north-south at x = (i + 1) p
            x = (i + 1) * p
            return _door_across(x, (j + 0.5) * p, p - t, t, True, t / 2 + 0.9)
        y = (j + 1) * p
        return _door_across((i + 0.5) * p, y, p - t, t, False, t / 2 + 0.9)

    for i in range(nx):
        for j in range(ny):
            d.free.append(room((i, j)))
    # doors: passages on loops (closing one leaves the maze connected)
    plist = sorted(passages)
    order = rng.permutation(len(plist))
    door_pass = []
    for k in order:
        a, b = plist[k]
        rest = passages - {plist[k]}
        if b in _cell_distances(nx, ny, rest, a):
            door_pass.append(plist[k])
        if len(door_pass) >= 8:
            break
    for pa in plist:
        if pa in door_pass:
            continue
        d.free.append(slab(*pa)[0])
    for pa in door_pass:
        d.door("detour", *slab(*pa))
    # shortcuts: walls between cells that lie far apart through the maze
    n_short = int(rng.integers(1, 3))
    far = []
    for k in rng.permutation(len(walls))[:60]:
        a, b = walls[k]
        far.append((_cell_distances(nx, ny, passages, a).get(b, 0), int(k)))
    far.sort(reverse=True)
    for _, k in far[:n_short]:
        d.door("shortcut", *slab(*walls[k]))
    d.title = f"synthetic maze: {nx} x {ny} cells of {p:.1f} m ({nx * p:.0f} x {ny * p:.0f} m)"
    return d


def _streets(rng: np.random.Generator) -> _Draft:
    d = _Draft()
    sw = rng.uniform(3.0, 5.0)
    nx, ny = (int(v) for v in rng.integers(4, 8, 2))
    bx = rng.uniform(12.0, 28.0, nx - 1)
    by = rng.uniform(12.0, 28.0, ny - 1)
    bx *= min(1.0, 140.0 / bx.sum())
    by *= min(1.0, 140.0 / by.sum())
    xs = np.concatenate([[sw / 2], sw / 2 + np.cumsum(bx)])
    ys = np.concatenate([[sw / 2], sw / 2 + np.cumsum(by)])
    segs = [("h", i, j) for j in range(ny) for i in range(nx - 1)] + \
           [("v", i, j) for i in range(nx) for j in range(ny - 1)]

    def ends(s):
        k, i, j = s
        return ((i, j), (i + 1, j)) if k == "h" else ((i, j), (i, j + 1))

    def connected(ss) -> bool:
        pas = {tuple(sorted(ends(s))) for s in ss}
        nodes = {n for e in pas for n in e}
        return len(_cell_distances(nx, ny, pas, (0, 0))) == len(nodes) == nx * ny

    kept = list(segs)
    for k in rng.permutation(len(segs))[: int(round(rng.uniform(0.05, 0.15) * len(segs)))]:
        trial = [s for s in kept if s != segs[k]]
        if connected(trial):
            kept = trial

    def rect(s):
        k, i, j = s
        if k == "h":
            return box(xs[i] - sw / 2, ys[j] - sw / 2, xs[i + 1] + sw / 2, ys[j] + sw / 2)
        return box(xs[i] - sw / 2, ys[j] - sw / 2, xs[i] + sw / 2, ys[j + 1] + sw / 2)

    d.free += [rect(s) for s in kept]
    # road blocks on segments whose loss keeps the town connected
    blocks = []
    for k in rng.permutation(len(kept)):
        s = kept[k]
        if connected([x for x in kept if x != s]):
            blocks.append(s)
        if len(blocks) >= 6:
            break
    for kind, i, j in blocks:
        if kind == "h":
            mx = (xs[i] + xs[i + 1]) / 2
            d.door("detour", *_door_across(mx, ys[j], sw, 1.0, True, 0.5 + 1.3))
        else:
            my = (ys[j] + ys[j + 1]) / 2
            d.door("detour", *_door_across(xs[i], my, sw, 1.0, False, 0.5 + 1.3))
    # alleys through blocks whose two facing streets exist, closed in training
    kept_set = set(kept)
    cand = [(i, j) for i in range(nx - 1) for j in range(ny - 1)
            if ("h", i, j) in kept_set and ("h", i, j + 1) in kept_set]
    n_short = int(rng.integers(1, 3))
    for k in rng.permutation(len(cand))[:n_short]:
        i, j = cand[k]
        x = xs[i] + (xs[i + 1] - xs[i]) * rng.uniform(0.35, 0.65)
        aw = rng.uniform(*DOOR_WIDTH)
        geom = box(x - aw / 2, ys[j] + sw / 2 - _OVERLAP, x + aw / 2,
                   ys[j + 1] - sw / 2 + _OVERLAP)
        d.door("shortcut", geom, ((x, ys[j]), (x, ys[j + 1])))
    d.title = (f"synthetic town: a {nx} x {ny} street grid "
               f"({xs[-1] + sw / 2:.0f} x {ys[-1] + sw / 2:.0f} m)")
    return d


_BUILDERS = {"office": _office, "hall": _hall, "corridors": _corridors, "maze": _maze,
             "streets": _streets}


# --------------------------------------------------------------------------------------------
# placing a draft and checking its doors on the grid
# --------------------------------------------------------------------------------------------
def _place(g: BaseGeometry, rot: float, centre: tuple[float, float], shift: np.ndarray):
    if rot:
        g = shapely.affinity.rotate(g, rot, origin=centre)
    g = shapely.affinity.translate(g, float(shift[0]), float(shift[1]))
    return shapely.set_precision(g, 1e-6)


def _place_xy(xy: Sequence[float], rot: float, centre, shift) -> tuple[float, float]:
    p = _place(Point(xy), rot, centre, shift)
    return (float(p.x), float(p.y))


def check_doors(layout: Layout, sides: dict[str, tuple], *, cell_size: float = 1.0) -> list[str]:
    """Check each door on the occupancy grid; return the problems (empty when all pass).

    A door passes when, between a point on each side of it (``sides[name]``), the grid path
    with the door open is at most 9 % + 1.5 m longer than the straight line (8-connected moves
    along a turned line) and with it closed at least 3 m longer than that (or absent). Two
    grids are used: every door open and every door closed.
    """
    every_open = layout.with_doors(**{d.name: True for d in layout.doors})
    every_closed = layout.with_doors(**{d.name: False for d in layout.doors})
    grids = {"open": rasterize(every_open, cell_size), "closed": rasterize(every_closed, cell_size)}
    problems = []
    for d in layout.doors:
        a, b = sides[d.name]
        direct = math.dist(a, b)
        res = shortest_path(grids["open"], a, b, smooth=False)
        # an 8-connected path along a turned line is up to ~8 % longer than the line
        if res is None or res[1] > 1.09 * direct + 1.5:
            problems.append(f"{d.name} open does not pass the grid")
            continue
        shut = shortest_path(grids["closed"], a, b, smooth=False)
        if shut is not None and shut[1] < res[1] + 3.0:
            problems.append(f"{d.name} closed does not block the grid")
    return problems


def _single_component(grid: GridMap) -> bool:
    n, _ = csgraph.connected_components(grid.adjacency, directed=False)
    return n == 1


# --------------------------------------------------------------------------------------------
# tasks
# --------------------------------------------------------------------------------------------
def _time_limit(length: float) -> float:
    return float(max(30.0, math.ceil(3.0 * length / 10.0 - 1e-9) * 10.0))


def _seg_dist(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance from point ``p`` to each segment ``a[k] -> b`` (or ``a -> b[k]``)."""
    a, b = np.broadcast_arrays(np.asarray(a, float), np.asarray(b, float))
    ab = b - a
    den = np.maximum((ab ** 2).sum(-1), 1e-12)
    u = np.clip(((p - a) * ab).sum(-1) / den, 0.0, 1.0)
    q = a + u[..., None] * ab
    return np.hypot(*(p - q).T)


def task_measures(layout: Layout, task: Task, grids: dict | None = None, *,
                  sampled: bool = False) -> dict[str, Any]:
    """The checked quantities of one task on the 1 m grid.

    Parameters
    ----------
    layout, task
        The training layout and the task.
    grids
        Cache of rasterised test-time grids, keyed by ``(doors_closed, doors_opened)``.
    sampled
        Measure with the old *sampled* line of sight
        (:func:`~snap_behav.spatial.paths.sampled_line_of_sight`), as the generator's own task
        choice does (:func:`task_ok`, :func:`pick_tasks`): kept only so that the committed suite
        seeds define the same tasks. Default: the exact line of sight.

    Returns
    -------
    dict
        ``out_of_sight`` (goal not in straight line of sight from the start on the test-time
        grid), ``train_length`` / ``test_length`` (A* + smoothing, metres; None when
        unreachable) and for shortcut tasks ``door_line_dist`` / ``door_route_dist`` (m, from
        the opened door's centre to the straight start-goal segment / the training A* path).
    """
    grids = {} if grids is None else grids

    def grid(key: tuple) -> GridMap:
        if key not in grids:
            closed, opened = key
            lay = Task("x", (0, 0), (0, 0), doors_closed=closed, doors_opened=opened)
            grids[key] = rasterize(lay.test_layout(layout))
        return grids[key]

    g0 = grid(((), ()))
    gt = grid((tuple(task.doors_closed), tuple(task.doors_opened)))
    train = shortest_path(g0, task.start, task.goal, sampled=sampled)
    test = shortest_path(gt, task.start, task.goal, sampled=sampled)
    seen = sampled_line_of_sight if sampled else line_of_sight
    out: dict[str, Any] = {
        "out_of_sight": not seen(gt, task.start, task.goal),
        "train_length": None if train is None else train[1],
        "test_length": None if test is None else test[1],
    }
    if task.doors_opened:
        c = np.array([layout.door(n).centre for n in task.doors_opened])
        out["door_line_dist"] = float(min(
            _seg_dist(ci, np.asarray(task.start), np.asarray(task.goal)) for ci in c))
        if train is not None:
            pts = train[0]
            out["door_route_dist"] = float(min(_seg_dist(ci, pts[:-1], pts[1:]).min()
                                               for ci in c))
    return out


class _Picker:
    """Picks start/goal pairs on the grid (cell centres) for the three task kinds."""

    def __init__(self, layout: Layout, rng: np.random.Generator) -> None:
        self.layout = layout
        self.rng = rng
        self.grids: dict[tuple, GridMap] = {}
        self.g0 = self.grid((), ())
        self.used: list[tuple[float, float]] = []
        self._inner: dict[int, np.ndarray] = {}

    def grid(self, closed: tuple = (), opened: tuple = ()) -> GridMap:
        """The raster of the layout with doors ``closed`` closed and ``opened`` open (cached)."""
        key = (tuple(closed), tuple(opened))
        if key not in self.grids:
            states = {n: False for n in closed} | {n: True for n in opened}
            self.grids[key] = rasterize(self.layout.with_doors(**states))
        return self.grids[key]

    def interior(self, grid: GridMap, layout: Layout | None = None) -> np.ndarray:
        """Free cells whose centre lies at least :data:`_CLEARANCE` m inside the free area."""
        lay = self.layout if layout is None else layout
        key = id(grid)
        if key not in self._inner:
            area = lay.free_area
            rc = np.argwhere(grid.free)
            xy = grid.cell_to_world(rc)
            clear = shapely.distance(shapely.points(xy), area.boundary) >= _CLEARANCE
            out = np.zeros(grid.shape, bool)
            out[rc[clear, 0], rc[clear, 1]] = True
            self._inner[key] = out
        return self._inner[key]

    def xy(self, grid: GridMap, rc: np.ndarray) -> np.ndarray:
        """World coordinates of the centres of cells ``rc`` of ``grid``."""
        return grid.cell_to_world(rc)

    def field(self, grid: GridMap, xy) -> np.ndarray:
        """Geodesic distance field on ``grid`` from the point ``xy``."""
        return distance_field(grid, np.asarray([xy], float))

    def hidden(self, grid: GridMap, goal, cands: np.ndarray) -> np.ndarray:
        """Candidates hidden from ``goal`` by the old *sampled* line of sight
        (:func:`~snap_behav.spatial.paths.sampled_lines_of_sight`), kept so that the committed
        suite seeds define the same tasks; sampled-hidden implies hidden under the exact rule."""
        out = np.zeros(len(cands), bool)
        for k in range(0, len(cands), 64):  # bounded memory
            out[k:k + 64] = ~sampled_lines_of_sight(grid, goal, cands[k:k + 64])
        return out

    def fresh(self, xy: np.ndarray) -> np.ndarray:
        """Mask of points at least 3 m from every start or goal used so far."""
        if not self.used:
            return np.ones(len(xy), bool)
        u = np.asarray(self.used)
        return np.hypot(*(xy[:, None, :] - u[None]).transpose(2, 0, 1)).min(1) >= 3.0

    def choose(self, mask: np.ndarray, k: int = 1) -> np.ndarray:
        """Up to ``k`` distinct indices of True entries of ``mask``, drawn at random."""
        idx = np.flatnonzero(mask)
        if len(idx) == 0:
            return idx
        return self.rng.choice(idx, size=min(k, len(idx)), replace=False)

    # --- kinds ----------------------------------------------------------------------------
    def shortest(self) -> tuple | None:
        """A shortest-path task: ``(start, goal, (), ())``, or None when none was found.

        The goal is a fresh interior cell; the start lies at least 12 m (and within the 90th
        percentile) of geodesic distance from it and is hidden from it.
        """
        g = self.g0
        inner = self.interior(g)
        rc = np.argwhere(inner)
        xy = self.xy(g, rc)
        for gi in self.choose(self.fresh(xy), 8):
            goal = xy[gi]
            dist = self.field(g, goal)[rc[:, 0], rc[:, 1]]
            far = np.isfinite(dist) & (dist >= 12.0) & self.fresh(xy)
            far &= dist <= np.quantile(dist[np.isfinite(dist)], 0.9)
            sub = self.choose(far, 200)
            if len(sub) == 0:
                continue
            ok = sub[self.hidden(g, goal, xy[sub])]
            if len(ok):
                si = ok[int(self.rng.integers(len(ok)))]
                return tuple(xy[si]), tuple(goal), (), ()
        return None

    def detour(self, door: str) -> tuple | None:
        """A detour task closing ``door``: ``(start, goal, (door,), ())``, or None if none found.

        The goal lies 2-18 m from the door; with it closed, the start's path is at least
        ``_PICK_DETOUR_RATIO`` times (and at most 4 times plus 20 m) the open one, and hidden.
        """
        g0, gd = self.g0, self.grid((door,), ())
        inner = self.interior(gd, self.layout.with_doors(**{door: False})) & self.interior(g0)
        rc = np.argwhere(inner)
        xy = self.xy(g0, rc)
        near = self.field(g0, self.layout.door(door).centre)[rc[:, 0], rc[:, 1]]
        for gi in self.choose((near >= 2.0) & (near <= 18.0) & self.fresh(xy), 6):
            goal = xy[gi]
            d0 = self.field(g0, goal)[rc[:, 0], rc[:, 1]]
            dd = self.field(gd, goal)[rc[:, 0], rc[:, 1]]
            ok = np.isfinite(dd) & (d0 >= 8.0) & (dd >= _PICK_DETOUR_RATIO * d0) & self.fresh(xy)
            ok &= dd <= 4.0 * d0 + 20.0  # not an absurd detour
            sub = self.choose(ok, 200)
            if len(sub) == 0:
                continue
            hid = sub[self.hidden(gd, goal, xy[sub])]
            if len(hid):
                si = hid[int(self.rng.integers(len(hid)))]
                return tuple(xy[si]), tuple(goal), (door,), ()
        return None

    def shortcut(self, door: str) -> tuple | None:
        """A shortcut task opening ``door``: ``(start, goal, (), (door,))``, or None.

        Opening the door must shorten the path to at most ``_PICK_SHORTCUT_RATIO`` of the closed
        one, with the door near the start-goal line or the training route; a start hidden from
        the goal is preferred.
        """
        g0, gc = self.g0, self.grid((), (door,))
        inner = self.interior(gc, self.layout.with_doors(**{door: True})) & self.interior(g0)
        rc = np.argwhere(inner)
        xy = self.xy(g0, rc)
        c = np.asarray(self.layout.door(door).centre)
        eu = np.hypot(*(xy - c).T)
        for gi in self.choose((eu >= 3.0) & (eu <= 25.0) & self.fresh(xy), 8):
            goal = xy[gi]
            d0 = self.field(g0, goal)[rc[:, 0], rc[:, 1]]
            dc = self.field(gc, goal)[rc[:, 0], rc[:, 1]]
            ok = np.isfinite(d0) & (dc <= _PICK_SHORTCUT_RATIO * d0) & (dc >= 6.0)
            ok &= self.fresh(xy)
            line = ok & (_seg_dist(c, xy, goal) <= _PICK_DOOR_DIST)
            sub = self.choose(line, 200)
            if len(sub) == 0:  # next to the training route instead
                for si in self.choose(ok, 15):
                    res = shortest_path(g0, xy[si], goal, sampled=True)
                    if res is not None and _seg_dist(c, res[0][:-1], res[0][1:]).min() <= \
                            _PICK_DOOR_DIST:
                        sub = np.array([si])
                        break
            if len(sub) == 0:
                continue
            hid = sub[self.hidden(gc, goal, xy[sub])]
            pick = hid if len(hid) else sub
            si = pick[int(self.rng.integers(len(pick)))]
            return tuple(xy[si]), tuple(goal), (), (door,)
        return None


def _make_task(tid: str, kind: str, pair: tuple, length: float) -> Task:
    start, goal, closed, opened = pair
    start = (round(float(start[0]), 6), round(float(start[1]), 6))
    goal = (round(float(goal[0]), 6), round(float(goal[1]), 6))
    desc = {"shortest": "shortest path to the goal",
            "detour": f"detour: {', '.join(closed)} closed at test time",
            "shortcut": f"shortcut: {', '.join(opened)} opened at test time"}[kind]
    return Task(tid, start, goal, goal_radius=1.0, time_limit=_time_limit(length), kind=kind,
                doors_closed=tuple(closed), doors_opened=tuple(opened), description=desc)


def task_ok(layout: Layout, task: Task, grids: dict | None = None, *,
            sampled: bool = True) -> bool:
    """Whether ``task`` meets its kind's constraints (see the module docstring) on the grid.

    The generator's own acceptance rule: by default measured with the old sampled line of
    sight (``task_measures(..., sampled=True)``), so that the committed suite seeds keep
    defining the same tasks; a goal hidden under it is hidden under the exact rule too.
    """
    return _meets(task.kind, task_measures(layout, task, grids, sampled=sampled))


def _meets(kind: str, m: dict[str, Any]) -> bool:
    """Whether a task of ``kind`` with measures ``m`` (:func:`task_measures`) meets its kind's
    constraints."""
    if m["test_length"] is None or m["train_length"] is None:
        return False
    if kind == "detour":
        return m["out_of_sight"] and m["test_length"] >= (1 + DETOUR_MIN_ADDED) * m["train_length"]
    if kind == "shortcut":
        near = min(m["door_line_dist"], m.get("door_route_dist", math.inf))
        return (near <= SHORTCUT_DOOR_DIST
                and m["test_length"] <= (1 - SHORTCUT_MIN_GAIN) * m["train_length"])
    return m["out_of_sight"]


def pick_tasks(layout: Layout, detour_doors: Sequence[str], shortcut_doors: Sequence[str],
               rng: np.random.Generator) -> tuple[Task, ...]:
    """Pick 2-3 shortest, up to 2 detour and 1-2 shortcut tasks on ``layout``'s grid.

    Parameters
    ----------
    layout
        The training layout.
    detour_doors, shortcut_doors
        Open doors that may be closed at test time; closed doors that may be opened.
    rng
        Source of every random choice.
    """
    pk = _Picker(layout, rng)
    n_s = int(rng.integers(2, 4))
    n_c = int(rng.integers(1, 3))
    found: dict[str, list[Task]] = {"shortest": [], "detour": [], "shortcut": []}
    prefix = {"shortest": "S", "detour": "D", "shortcut": "C"}

    def add(kind: str, pair: tuple | None) -> bool:
        if pair is None:
            return False
        tid = f"{prefix[kind]}{len(found[kind]) + 1}"
        probe = _make_task(tid, kind, pair, 0.0)
        if not _meets(kind, task_measures(layout, probe, pk.grids, sampled=True)):
            return False
        # the time limit from the real (exact line-of-sight) route: the sampled length may cut
        # through a wall corner (test gen:maze:3004:random D1: 20 m against an 82 m route);
        # the choice above never reads it
        task = _make_task(tid, kind, pair, task_measures(layout, probe, pk.grids)["test_length"])
        found[kind].append(task)
        pk.used += [task.start, task.goal]
        return True

    for _ in range(3 * n_s):
        if len(found["shortest"]) >= n_s:
            break
        add("shortest", pk.shortest())
    doors = [detour_doors[k] for k in rng.permutation(len(detour_doors))]
    for dname in doors[:6]:
        if len(found["detour"]) >= 2:
            break
        add("detour", pk.detour(dname))
    sdoors = [shortcut_doors[k] for k in rng.permutation(len(shortcut_doors))]
    for dname in (sdoors * 2)[: 2 * max(n_c, 1)]:
        if len(found["shortcut"]) >= n_c:
            break
        add("shortcut", pk.shortcut(dname))
    return tuple(found["shortest"] + found["detour"] + found["shortcut"])


# --------------------------------------------------------------------------------------------
# the public entry point
# --------------------------------------------------------------------------------------------
def _check_kind(kind: str) -> None:
    if kind not in KINDS:
        raise UsageError(f"unknown plan kind {kind!r}; expected one of {', '.join(KINDS)}")


def _rotation(rotation_deg: float | str | None, seed_seq: np.random.SeedSequence) -> float:
    if rotation_deg is None:
        return 0.0
    if isinstance(rotation_deg, str):
        if rotation_deg.strip().lower() != "random":
            try:
                return float(rotation_deg)
            except ValueError:
                raise UsageError(f"rotation {rotation_deg!r}: expected degrees or 'random'") \
                    from None
        return round(float(np.random.default_rng(seed_seq).uniform(0.0, 360.0)), 3)
    return float(rotation_deg)


def generate_venue(kind: str, seed: int, rotation_deg: float | str | None = None,
                   ) -> tuple[Layout, tuple[Task, ...]]:
    """Generate one plan of ``kind`` from ``seed`` with its tasks.

    Parameters
    ----------
    kind
        One of :data:`KINDS`.
    seed
        Non-negative integer; the same ``(kind, seed, rotation_deg)`` gives identical geometry
        and tasks.
    rotation_deg
        None (default): no rotation; a number: degrees counter-clockwise about the plan's centre;
        ``"random"``: an angle in [0, 360) drawn from the seed.

    Returns
    -------
    layout, tasks
        The training layout (named ``gen-KIND-SEED``, or ``gen-KIND-SEED-rROT``) and its tasks.
    """
    _check_kind(kind)
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
        raise UsageError(f"seed {seed!r}: expected a non-negative integer")
    return _generate(kind, int(seed), rotation_deg if isinstance(rotation_deg, str)
                     else (None if rotation_deg is None else float(rotation_deg)))


@lru_cache(maxsize=64)
def _generate(kind: str, seed: int, rotation_deg: float | str | None):
    ss = np.random.SeedSequence([seed, KINDS.index(kind), GENERATOR_VERSION])
    s_geom, s_origin, s_rot, s_tasks = ss.spawn(4)
    rot = _rotation(rotation_deg, s_rot) % 360.0
    geom_rng = np.random.default_rng(s_geom)
    origin = np.round(np.random.default_rng(s_origin).uniform(-ORIGIN_RANGE_M, ORIGIN_RANGE_M,
                                                                2), 2)
    task_rng = np.random.default_rng(s_tasks)
    name = f"gen-{kind}-{seed}" + (f"-r{rot:g}" if rot else "")
    last = ""
    for attempt in range(25):
        draft = _BUILDERS[kind](geom_rng)
        walk = draft.walkable()
        if walk.area > MAX_FREE_AREA:
            last = f"free area {walk.area:.0f} m^2 over {MAX_FREE_AREA:.0f}"
            continue
        xmin, ymin, xmax, ymax = walk.bounds
        centre = ((xmin + xmax) / 2, (ymin + ymax) / 2)
        turned = shapely.affinity.rotate(walk, rot, origin=centre) if rot else walk
        shift = origin - np.asarray(turned.bounds[:2])
        walk = _place(walk, rot, centre, shift)
        doors = tuple(Door(d.name, _place(d.geometry, rot, centre, shift), d.is_open)
                      for d in draft.doors)
        # footprints inside the walkable area exactly (placement snaps each to 1e-6 m)
        walk = shapely.union_all([walk] + [d.geometry for d in doors])
        if not isinstance(walk, Polygon) or not walk.is_valid:
            last = "walkable area is not one valid polygon"
            continue
        sides = {d.name: tuple(_place_xy(s, rot, centre, shift) for s in d.sides)
                 for d in draft.doors}
        w, h = (walk.bounds[2] - walk.bounds[0], walk.bounds[3] - walk.bounds[1])
        meta = {
            "title": draft.title + f", seed {seed}" + (f", turned {rot:g} deg" if rot else ""),
            "synthetic_plan": True,
            "generator": {"kind": kind, "seed": seed, "version": GENERATOR_VERSION,
                          "rotation_deg": rot},
            "origin": [float(origin[0]), float(origin[1])],
            "units": "m",
            "licence": "MIT (generated by snap-behav)",
        }
        layout = Layout(name, walk, doors, {}, {}, meta)
        if not 20.0 <= max(w, h) <= 150.0:
            last = f"size {w:.0f} x {h:.0f} m outside 20-150 m"
            continue
        problems = check_doors(layout, sides)
        if problems:
            last = "; ".join(problems)
            continue
        if not _single_component(rasterize(layout)):
            last = "training grid is not connected"
            continue
        roles = {d.name: d.role for d in draft.doors}
        tasks = pick_tasks(layout, [n for n, r in roles.items() if r == "detour"],
                           [n for n, r in roles.items() if r == "shortcut"], task_rng)
        kinds = [t.kind for t in tasks]
        if kinds.count("shortest") < 2 or "detour" not in kinds or "shortcut" not in kinds:
            last = f"could host only tasks {[t.id for t in tasks]}"
            continue
        points = {}
        for t in tasks:
            points[f"start_{t.id}"] = t.start
            points[f"goal_{t.id}"] = t.goal
        meta["generator"]["attempt"] = attempt
        return Layout(name, walk, doors, points, {}, meta), tasks
    raise LayoutError(f"no valid plan in 25 attempts (last: {last})", source=f"gen:{kind}:{seed}")


# --------------------------------------------------------------------------------------------
# specs, suites and writing
# --------------------------------------------------------------------------------------------
def parse_spec(spec: str) -> tuple[str, int, float | str | None]:
    """``"gen:KIND:SEED[:ROT]"`` -> ``(kind, seed, rotation)``; ROT is degrees or ``random``."""
    parts = spec.split(":")
    if len(parts) not in (3, 4) or parts[0] != "gen":
        raise UsageError(f"generated plan {spec!r}: expected gen:KIND:SEED or gen:KIND:SEED:ROT "
                         f"(KIND one of {', '.join(KINDS)})")
    _check_kind(parts[1])
    try:
        seed = int(parts[2])
    except ValueError:
        raise UsageError(f"generated plan {spec!r}: seed {parts[2]!r} is not an integer") \
            from None
    rot: float | str | None = None
    if len(parts) == 4:
        rot = "random" if parts[3].lower() == "random" else None
        if rot is None:
            try:
                rot = float(parts[3])
            except ValueError:
                raise UsageError(f"generated plan {spec!r}: rotation {parts[3]!r} is not degrees "
                                 "or 'random'") from None
    return parts[1], seed, rot


def write_venue(layout: Layout, tasks: Sequence[Task], path: str | Path) -> tuple[Path, Path]:
    """Write ``layout`` as a local-metre GeoJSON plan and ``tasks`` beside it.

    ``X.geojson`` gets ``X.tasks.yaml``, which :func:`snap_behav.catalog.load_venue` finds, so
    ``load_venue("X.geojson")`` gives back the same layout and tasks. Returns both paths.
    """
    import json

    import yaml

    path = Path(path)
    if path.suffix.lower() != ".geojson":
        raise UsageError(f"{path}: expected a .geojson output file")
    from snap_behav.layouts.geojson import layout_to_geojson

    # the features as the GeoJSON module writes them; the metadata whole (numpy values made
    # plain), so the generator's record survives the round trip
    meta = jsonable(layout.metadata, strict=True)
    meta["name"] = layout.name
    feats = layout_to_geojson(layout)["features"]
    doc = {"type": "FeatureCollection", "properties": meta, "features": feats}
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(doc, default=partial(json_default, strict=True)))
    tpath = path.with_suffix(".tasks.yaml")
    rows = []
    for t in tasks:
        row: dict[str, Any] = {"id": t.id, "kind": t.kind, "start": [t.start[0], t.start[1]],
                               "goal": [t.goal[0], t.goal[1]], "goal_radius": t.goal_radius,
                               "time_limit": t.time_limit}
        if t.doors_closed:
            row["doors_closed"] = list(t.doors_closed)
        if t.doors_opened:
            row["doors_opened"] = list(t.doors_opened)
        if t.description:
            row["description"] = t.description
        rows.append(row)
    head = f"# Tasks of {layout.name} ({layout.metadata.get('title', '')}).\n"
    tpath.write_text(head + yaml.safe_dump({"tasks": rows}, sort_keys=False,
                                           default_flow_style=None, width=100))
    return path, tpath


def spec_of(kind: str, seed: int, rotation: float | str | None = None) -> str:
    """The ``gen:KIND:SEED[:ROT]`` spec of a generated plan."""
    return f"gen:{kind}:{seed}" + ("" if rotation is None else f":{rotation}")


__all__ = ["KINDS", "GENERATOR_VERSION", "MAX_FREE_AREA", "generate_venue", "pick_tasks",
           "task_measures", "task_ok", "check_doors", "write_venue", "parse_spec", "spec_of"]
