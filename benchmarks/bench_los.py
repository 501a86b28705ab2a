"""Benchmark: exact line of sight (supercover) against the old sampled one (stranger check s8).

Two parts, on random pairs of free-cell centres (fixed seeds):

- ``verdicts``: per plan (the shipped deepmind, fep, fourroom, antmaze, MAGELLAN town A, and
  generated plans turned 37 deg), how many pairs each rule calls visible, how many change verdict
  (``old only``: the sampled rule saw, through a wall corner or between two samples; ``new
  only``: the segment grazes a single wall corner and a sample rounded onto it read the wall),
  and how many visible pairs leave the plan's free area by more than 1 cm (shapely), with how
  deep into the wall they reach. On a 1 m raster the exact rule's residue is a segment grazing
  part of a wall that lies inside a free cell (a jamb, a corner; less than half a cell deep).
- ``cpu``: CPU seconds (``time.process_time``, best of ``--repeat``) of the calls on the hot
  paths, old and new in the same run: one ``line_of_sight`` per segment (``topograph``,
  ``targets``), ``lines_of_sight`` from one point to a route's cells (``agent/route.py``), one
  batch of many short segments (``targets``), and ``smooth_path`` of A* paths (``shortest_path``,
  ``humans/synthetic.py``; the new one tests the candidates in batches).

Run: ``python benchmarks/bench_los.py [--pairs 3000] [--repeat 3] [--part verdicts,cpu]``.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import shapely

from snap_behav.catalog import load_venue
from snap_behav.humans.magellan import load_any_venue
from snap_behav.layouts.generate import generate_venue
from snap_behav.spatial.grid import rasterize
from snap_behav.spatial.paths import (
    astar,
    line_of_sight,
    lines_of_sight,
    sampled_line_of_sight,
    sampled_lines_of_sight,
    segments_line_of_sight,
    smooth_path,
)


def plans():
    for name in ("deepmind", "fep", "fourroom", "antmaze"):
        yield name, load_venue(name).layout
    yield "magellan:A", load_any_venue("magellan:A").layout
    for kind in ("office", "maze", "hall"):
        lay, _ = generate_venue(kind, 7, 37.0)
        yield f"gen:{kind}:7:37", lay


def _sampled_segments(grid, a, b, step=0.1):
    """The old agent/targets.py batch (points every ``step`` m in free cells)."""
    length = np.hypot(*(b - a).T)
    k = max(2, int(np.ceil(length.max(initial=0.0) / step)) + 1)
    t = np.linspace(0.0, 1.0, k)
    pts = a[:, None, :] + (b - a)[:, None, :] * t[None, :, None]
    return grid.is_free_xy(pts.reshape(-1, 2)).reshape(len(a), k).all(axis=1)


def _depth(outside, area) -> np.ndarray:
    """How far (m) each segment's part outside the free area reaches into the walls."""
    out = np.zeros(len(outside))
    for k, geom in enumerate(outside):
        if geom.is_empty:
            continue
        parts = [p for p in shapely.get_parts(geom) if p.length > 0]
        probe = [shapely.line_interpolate_point(p, np.linspace(0, 1, 30), normalized=True)
                 for p in parts]
        out[k] = max((float(shapely.distance(q, area).max()) for q in probe), default=0.0)
    return out


def verdicts(n: int) -> None:
    print(f"verdicts: {n} random pairs of free-cell centres per plan (seed 0); 'leave' = visible "
          "pairs whose segment leaves the free area by > 1 cm (count, % of visible, median and "
          "max depth into the wall, m)")
    print(f"{'plan':<16} {'cells':>6} {'old vis':>8} {'new vis':>8} {'old only':>8} "
          f"{'new only':>8} {'old leave':>24} {'new leave':>24}")
    rng = np.random.default_rng(0)
    for name, lay in plans():
        g = rasterize(lay)
        xy = g.cell_to_world(g.free_cells)
        i, j = rng.integers(len(xy), size=(2, n))
        a, b = xy[i], xy[j]
        old = np.array([sampled_line_of_sight(g, p, q) for p, q in zip(a, b, strict=True)])
        new = segments_line_of_sight(g, a, b)
        segs = shapely.linestrings(np.stack([a, b], axis=1))
        outside = shapely.difference(segs, lay.free_area)
        leave = shapely.length(outside) > 0.01
        cols = []
        for m in (old, new):
            sel = m & leave
            d = _depth(outside[sel], lay.free_area) if sel.any() else np.zeros(1)
            cols.append(f"{sel.sum():>5} {100 * sel.sum() / max(m.sum(), 1):>3.0f}% "
                        f"{np.median(d):5.2f} {d.max():5.2f}")
        print(f"{name:<16} {g.n_free:>6} {old.sum():>8} {new.sum():>8} {(old & ~new).sum():>8} "
              f"{(new & ~old).sum():>8} {cols[0]:>24} {cols[1]:>24}", flush=True)


def best(fn, repeat: int, *args) -> float:
    out = []
    for _ in range(repeat):
        t0 = time.process_time()
        fn(*args)
        out.append(time.process_time() - t0)
    return min(out)


def _each(fn, g, a, b):
    return [fn(g, p, q) for p, q in zip(a, b, strict=True)]


def _fans(fn, g, routes):
    return [fn(g, r[0], r[1:], clearance=0.25) for r in routes]


def _smooth(g, routes, sampled):
    return [smooth_path(g, r, sampled=sampled) for r in routes]


def cpu(repeat: int) -> None:
    print(f"cpu: CPU seconds, best of {repeat}; ratio = new / old")
    rng = np.random.default_rng(1)
    rows = []
    for name in ("deepmind", "magellan:A"):
        lay = load_venue(name).layout if name == "deepmind" else load_any_venue(name).layout
        g = rasterize(lay)
        xy = g.cell_to_world(g.free_cells)
        i, j = rng.integers(len(xy), size=(2, 2000))
        a, b = xy[i], xy[j]
        med = float(np.median(np.hypot(*(b - a).T)))
        rows.append((f"{name} ({g.n_free} cells): 2000 x line_of_sight (median {med:.0f} m)",
                     best(_each, repeat, sampled_line_of_sight, g, a, b),
                     best(_each, repeat, line_of_sight, g, a, b)))
        # route aims: one point to the cells of an A* route, with clearance
        routes = []
        for k in range(40):
            cells = astar(g, g.free_cells[i[k]], g.free_cells[j[k]])
            if cells is not None and len(cells) > 2:
                routes.append(g.cell_to_world(cells))
        n_pts = sum(len(r) for r in routes)
        rows.append((f"{name}: lines_of_sight to {len(routes)} routes ({n_pts} cells), "
                     "clearance 0.25",
                     best(_fans, repeat, sampled_lines_of_sight, g, routes),
                     best(_fans, repeat, lines_of_sight, g, routes)))
        # many short segments at once (controller targets: within tau = 8 m), both ends free
        s = xy[rng.integers(len(xy), size=60000)]
        t = s + rng.uniform(-6, 6, s.shape)
        keep = g.is_free_xy(t)
        s, t = s[keep][:20000], t[keep][:20000]
        rows.append((f"{name}: one batch of {len(s)} segments <= 8.5 m, ends free",
                     best(_sampled_segments, repeat, g, s, t),
                     best(segments_line_of_sight, repeat, g, s, t)))
        rows.append((f"{name}: smooth_path of the {len(routes)} routes",
                     best(_smooth, repeat, g, routes, True),
                     best(_smooth, repeat, g, routes, False)))
    for label, old, new in rows:
        print(f"  {label:<76} old {old:7.3f} s  new {new:7.3f} s  ratio {new / old:5.2f}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pairs", type=int, default=3000)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--part", default="verdicts,cpu")
    args = ap.parse_args()
    parts = args.part.split(",")
    if "verdicts" in parts:
        verdicts(args.pairs)
    if "cpu" in parts:
        cpu(args.repeat)


if __name__ == "__main__":
    main()
