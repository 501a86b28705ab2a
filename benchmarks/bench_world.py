"""Benchmark: the agent's world tables (BVC lattice, collision raster) built against read from the
disk cache (issue 18).

A :class:`~snap_behav.agent.world.NavWorld` holds a BVC table over a 0.25 m lattice of the
plan's bounding box (84 rates and 72 ray lengths per point, float32) and a 0.05 m collision
raster; every ``simulate``, ``evaluate`` and controller training used to build them again.
They are now stored in :mod:`snap_behav.cache` (the rows of lattice points in free cells,
float32 as computed, deflated; the raster as packed bits) and read back by later runs.

For every plan this prints the problem size (free 1 m cells, lattice points, stored rows), the
CPU and wall seconds of a build without cache, of the first build with the cache (build +
write), of a read from the cache, their ratio, the entry's bytes against the dense tables'
bytes, and checks that the read tables equal the built ones bit for bit. Plans: the shipped
``deepmind`` and ``fep``, the first ``--suite-n`` worlds of the controller's training set
(``training_layouts`` of the default :class:`~snap_behav.agent.training.TrainConfig`) and
rooms-and-doors plans (12 x 12 m rooms, 1 m walls, a 2 m door to each neighbour) of about
``--rooms`` free cells. One process, one BLAS thread; the box's load average is printed with
the results (CPU seconds are the comparable figure on a shared box).

With ``--rays RES,..`` (default ``1.0,0.25``) it also compares, per plan and BVC raster
resolution, the skipping ray caster (:class:`~snap_behav.cognition.bvc.RayGrid`) with the plain
Amanatides-Woo traversal in the same process: the raster's cells, the lattice points in free
cells and their rays (72 each), the CPU seconds of the two casters and of a whole
:class:`~snap_behav.cognition.bvc.BVCField` built with each (rays + rates), the ratios
skip / plain, and whether the rays and tables are bit-identical. ``--no-tables`` runs only
this comparison; ``--magellan`` adds MAGELLAN town A at 10 m per block.

Usage::

    python benchmarks/bench_world.py [--suite-n 6] [--rooms 10000,40000] [--rays 1.0,0.25]
                                     [--no-tables] [--magellan] [--out FILE.json]
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402


def rooms_layout(n_cells: int, room: int = 12, door: int = 2):
    """A square rooms-and-doors plan with about ``n_cells`` free 1 m cells (an ASCII layout)."""
    from snap_behav.spatial.rooms import rooms_layout as layout
    from snap_behav.spatial.rooms import rooms_side

    return layout(rooms_side(n_cells, room, door), room, door)


def _timed(fn):
    c0, w0 = time.process_time(), time.perf_counter()
    out = fn()
    return out, time.process_time() - c0, time.perf_counter() - w0


def _entry_bytes(root: Path) -> int:
    return sum(p.stat().st_size for p in root.rglob("*.npz"))


def measure(name: str, layout, root: Path) -> dict:
    from snap_behav.agent.world import NavWorld

    folder = root / name.replace(":", "_")
    os.environ["SNAP_BEHAV_CACHE"] = str(folder)
    fresh, c_build, w_build = _timed(lambda: NavWorld(layout, cache=False))
    _, c_cold, w_cold = _timed(lambda: NavWorld(layout))
    warm, c_warm, w_warm = _timed(lambda: NavWorld(layout))
    f, g = fresh.bvc_field, warm.bvc_field
    same = (np.array_equal(f.table, g.table) and np.array_equal(f.rays, g.rays)
            and np.array_equal(fresh.collision.free, warm.collision.free))
    stored = int(fresh.grid.is_free_xy(_lattice(f)).sum())
    dense = f.table.nbytes + f.rays.nbytes + fresh.collision.free.nbytes
    return {"plan": name, "free_cells": int(fresh.grid.n_free),
            "lattice_points": int(len(f.table)), "stored_rows": stored,
            "collision_pixels": int(fresh.collision.free.size),
            "build_cpu_s": c_build, "build_wall_s": w_build,
            "cold_cpu_s": c_cold, "cold_wall_s": w_cold,
            "warm_cpu_s": c_warm, "warm_wall_s": w_warm,
            "ratio_cpu": c_build / max(c_warm, 1e-9), "entry_bytes": _entry_bytes(folder),
            "dense_bytes": int(dense), "identical": bool(same)}


def measure_rays(name: str, layout, resolution: float) -> dict:
    """Skipping against plain ray casting on the BVC lattice of ``layout``'s raster."""
    import math

    from snap_behav.cognition import bvc as bvc_mod
    from snap_behav.spatial.grid import rasterize

    grid = rasterize(layout, resolution)
    bvc = bvc_mod.BoundaryVectorCells()
    c = bvc.config
    probe = bvc_mod.BVCField.__new__(bvc_mod.BVCField)  # only for its lattice
    probe.origin, probe.spacing = np.asarray(grid.origin, float), 0.25
    rows, cols = grid.shape
    probe.nx = int(math.ceil(cols * grid.cell_size / 0.25))
    probe.ny = int(math.ceil(rows * grid.cell_size / 0.25))
    pts = _lattice(probe)
    pts = pts[grid.is_free_xy(pts)]

    def cast(method: str) -> np.ndarray:
        prepared = (bvc_mod.RayGrid(grid, int(math.ceil(c.max_range / resolution)) + 4)
                    if method == "skip" else None)
        return np.concatenate([bvc_mod.grid_ray_distances(
            grid, pts[i:i + 4096], bvc.ray_angles, c.max_range, method=method,
            prepared=prepared) for i in range(0, len(pts), 4096)])

    plain, c_plain, w_plain = _timed(lambda: cast("plain"))
    skip, c_skip, w_skip = _timed(lambda: cast("skip"))
    field_skip, cf_skip, _ = _timed(lambda: bvc_mod.BVCField(bvc, grid))
    original = bvc_mod.grid_ray_distances
    try:  # the whole field with the plain traversal (the module's caster swapped for a while)
        bvc_mod.grid_ray_distances = lambda *a, **k: original(
            *a, **{**k, "method": "plain", "prepared": None})
        field_plain, cf_plain, _ = _timed(lambda: bvc_mod.BVCField(bvc, grid))
    finally:
        bvc_mod.grid_ray_distances = original
    same_field = (np.array_equal(field_skip.rays, field_plain.rays)
                  and np.array_equal(field_skip.table, field_plain.table))
    return {"plan": name, "resolution": resolution, "raster_cells": int(grid.free.size),
            "points": int(len(pts)), "rays": int(plain.size),
            "plain_cpu_s": c_plain, "skip_cpu_s": c_skip, "plain_wall_s": w_plain,
            "skip_wall_s": w_skip, "ratio_cpu": c_skip / max(c_plain, 1e-9),
            "field_plain_cpu_s": cf_plain, "field_skip_cpu_s": cf_skip,
            "field_ratio_cpu": cf_skip / max(cf_plain, 1e-9),
            "identical": bool(np.array_equal(plain, skip) and same_field)}


def _lattice(f) -> np.ndarray:
    xs = f.origin[0] + (np.arange(f.nx) + 0.5) * f.spacing
    ys = f.origin[1] + (np.arange(f.ny) + 0.5) * f.spacing
    gx, gy = np.meshgrid(xs, ys)
    return np.stack([gx.ravel(), gy.ravel()], -1)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--suite-n", type=int, default=6,
                    help="worlds of the controller's training set (0: none)")
    ap.add_argument("--rooms", default="10000,40000",
                    help="free cells of the rooms-and-doors plans (comma list; '' none)")
    ap.add_argument("--rays", default="1.0,0.25",
                    help="BVC raster resolutions (m) of the ray-caster comparison ('' none)")
    ap.add_argument("--no-tables", action="store_true",
                    help="skip the table build / cache measurement (rays comparison only)")
    ap.add_argument("--magellan", action="store_true",
                    help="add MAGELLAN town A at 10 m per block to the plans")
    ap.add_argument("--out", default=None, help="write the rows as JSON here")
    args = ap.parse_args()

    import scipy  # noqa: F401 - imported before the timings (content_key reads versions)
    import shapely  # noqa: F401
    import sklearn  # noqa: F401

    from snap_behav.catalog import load_layout

    plans = [("deepmind", load_layout("deepmind")), ("fep", load_layout("fep"))]
    if args.suite_n > 0:
        from snap_behav.agent.training import TrainConfig, training_layouts

        for i, lay in enumerate(training_layouts(TrainConfig())[: args.suite_n]):
            plans.append((f"train{i}:{lay.name}", lay))
    for n in [int(v) for v in args.rooms.split(",") if v.strip()]:
        plans.append((f"rooms{n}", rooms_layout(n)))
    if args.magellan:
        from snap_behav.humans.magellan import town_venue

        plans.append(("magellan:A:10", town_venue("magellan:A", 10.0).layout))
    ray_rows = []
    for res in [float(v) for v in args.rays.split(",") if v.strip()]:
        for name, lay in plans:
            r = measure_rays(name, lay, res)
            ray_rows.append(r)
            print(f"rays {r['plan']:>32s} @ {res:4.2f} m  raster {r['raster_cells']:>8d} cells"
                  f"  points {r['points']:>7d}  rays {r['rays']:>9d}  plain "
                  f"{r['plain_cpu_s']:6.2f} CPU-s  skip {r['skip_cpu_s']:6.2f}  ratio "
                  f"{r['ratio_cpu']:5.2f}  field plain {r['field_plain_cpu_s']:6.2f} skip "
                  f"{r['field_skip_cpu_s']:6.2f} ratio {r['field_ratio_cpu']:5.2f}  identical "
                  f"{r['identical']}  load {os.getloadavg()[0]:.1f}", flush=True)
    if ray_rows:
        tp = sum(r["plain_cpu_s"] for r in ray_rows)
        ts = sum(r["skip_cpu_s"] for r in ray_rows)
        print(f"rays total: plain {tp:.1f} CPU-s, skip {ts:.1f} CPU-s (ratio {ts / tp:.2f}); "
              f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores", flush=True)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for name, lay in ([] if args.no_tables else plans):
            r = measure(name, lay, Path(tmp))
            rows.append(r)
            print(f"{r['plan']:>32s}  cells {r['free_cells']:>7d}  lattice "
                  f"{r['lattice_points']:>8d} (stored {r['stored_rows']:>8d})  build "
                  f"{r['build_cpu_s']:7.2f} CPU-s  cold {r['cold_cpu_s']:7.2f}  warm "
                  f"{r['warm_cpu_s']:6.3f}  ratio {r['ratio_cpu']:6.1f}x  entry "
                  f"{r['entry_bytes'] / 1e6:7.2f} MB of {r['dense_bytes'] / 1e6:7.1f} MB dense"
                  f"  identical {r['identical']}", flush=True)
    tot_b = sum(r["build_cpu_s"] for r in rows)
    tot_w = sum(r["warm_cpu_s"] for r in rows)
    summary = {"rows": rows, "rays": ray_rows, "total_build_cpu_s": tot_b,
               "total_warm_cpu_s": tot_w, "load_average": os.getloadavg(),
               "cores": os.cpu_count()}
    if rows:
        print(f"total: build {tot_b:.1f} CPU-s, read {tot_w:.2f} CPU-s ({tot_b / tot_w:.0f}x); "
              f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    if args.out:
        Path(args.out).parent.mkdir(parents=True, exist_ok=True)
        Path(args.out).write_text(json.dumps(summary, indent=1) + "\n")


if __name__ == "__main__":
    main()
