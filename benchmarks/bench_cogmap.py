"""Benchmark: cognitive maps of building-sized plans (issue 18), new path against the old one.

Rooms-and-doors grids (12 x 12-cell rooms, one-cell walls, a 2-cell door to every neighbour) of
about 10,000, 40,000 and 160,000 free cells (``--sizes``; 500,000 on request). Every measurement
runs in its own subprocess (its peak resident memory is its own), one BLAS thread:

- ``new``: :func:`~snap_behav.cognition.cogmap.build_cognitive_map` end to end as ``simulate``
  calls it (k from :func:`~snap_behav.agent.simulate.subgoal_count`, tau = 16 m, seed 0): on
  these sizes the large-plan rule (windowed entropies, mini-batch K-means with 3 restarts,
  bounded graph distances);
- ``old``: the landed path (k = cells / 40, exact entropies from the block-banded Cholesky,
  K-means with 10 restarts, the graph from k full distance fields held at once), at the sizes
  where it finishes in minutes (default up to 40,000 cells);
- ``maps5``: ``simulate``'s set-up, 5 seeds, through
  :func:`~snap_behav.cognition.cogmap.build_cognitive_maps` with an empty disk cache (cold) and
  again in a new process (warm: read from the cache); the old set-up built 5 maps independently,
  so its cost is 5 x ``old``.

Where ``old`` ran, the accuracy: the largest ``|H_window - H_exact|`` against the largest stated
bound (and whether every error is within its own bound), and the subgoals picked in the new
clustering with exact entropies against the windowed ones (equal, or differing where the two
candidates' exact entropies are closer than their bounds: accepted).

Prints the problem size of every row, wall and CPU seconds, peak RSS, the ratios measured in
this run and the fitted exponent of the new path's CPU time (cells^p) between the two largest
sizes. Usage::

    python benchmarks/bench_cogmap.py [--sizes 10000,40000,160000] [--old-max 40000]
"""

from __future__ import annotations

import argparse
import json
import math
import os
import resource
import subprocess
import sys
import tempfile
import time

import numpy as np

SEED = 0
TAU = 16.0


def rooms_grid(n_cells: int, room: int = 12, door: int = 2):
    """Square rooms-and-doors grid with about ``n_cells`` free cells."""
    from snap_behav.spatial.rooms import rooms_grid as grid
    from snap_behav.spatial.rooms import rooms_side

    return grid(rooms_side(n_cells, room, door), room, door)


def _old_map(grid):
    """The landed path: exact entropies, K-means n_init 10, full distance fields."""
    from snap_behav.cognition.arr import OptimalARR
    from snap_behav.cognition.subgoals import discover_subgoals
    from snap_behav.cognition.topograph import TopologicalGraph

    k = max(32, int(round(grid.n_free / 40)))
    sub = discover_subgoals(grid, k, seed=SEED, entropy="exact", kmeans="full")
    arr = OptimalARR(grid)
    graph = TopologicalGraph(grid, sub.states, arr, tau=TAU,
                             dist=arr.distance(sub.states, sub.states))
    graph._sums  # noqa: B018 - the old graph computed the ARR sums up front
    return sub, graph


def _time_phases() -> dict:
    """CPU seconds of the map's phases (embedding, windowed entropies, clustering, graph),
    accumulated into the returned dict by wrapping the functions the build calls."""
    from snap_behav.cognition import subgoals, topograph

    acc: dict = {}

    def wrap(owner, name: str, key: str) -> None:
        f = getattr(owner, name)

        def timed(*a, **k):
            c = time.process_time()
            try:
                return f(*a, **k)
            finally:
                acc[key] = acc.get(key, 0.0) + time.process_time() - c
        setattr(owner, name, timed)

    wrap(subgoals, "sr_embedding", "embedding")
    wrap(subgoals, "sr_entropy_windowed", "entropy")
    wrap(subgoals, "cluster_subgoals", "kmeans")
    wrap(topograph.TopologicalGraph, "__init__", "graph")
    return acc


def _worker(route: str, n_cells: int, out: str) -> None:
    from threadpoolctl import threadpool_limits

    from snap_behav.agent.simulate import subgoal_count
    from snap_behav.cognition.cogmap import (
        CognitiveMapConfig,
        build_cognitive_map,
        build_cognitive_maps,
    )

    grid = rooms_grid(n_cells)
    grid.adjacency  # noqa: B018 - part of loading the plan, not of the map
    res: dict = {"cells": grid.n_free}
    phases = _time_phases() if route == "new" else {}
    with threadpool_limits(1):
        t0, c0 = time.perf_counter(), time.process_time()
        if route == "new":
            k = subgoal_count(grid.n_free)
            cmap = build_cognitive_map(grid, CognitiveMapConfig(k=k, tau=TAU, seed=SEED))
            sub, graph = cmap.subgoals, cmap.graph
            np.save(out + ".bound.npy", sub.entropy_bound)
        elif route == "old":
            sub, graph = _old_map(grid)
            k = len(sub.states)
        else:  # maps5: cold, or warm from the cache left by the cold run
            k = subgoal_count(grid.n_free)
            maps = build_cognitive_maps(grid, CognitiveMapConfig(k=k, tau=TAU),
                                        [SEED * 1000 + j for j in range(5)])
            sub, graph = maps[0].subgoals, maps[0].graph
        res.update(wall_s=time.perf_counter() - t0, cpu_s=time.process_time() - c0, k=k,
                   edges=len(graph.edges))
    res["peak_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    res["phases"] = phases
    np.save(out + ".entropy.npy", sub.entropy)
    np.save(out + ".labels.npy", sub.labels)
    np.save(out + ".states.npy", sub.states)
    print(json.dumps(res))


def _run(route: str, n: int, out: str, env: dict | None = None) -> dict:
    proc = subprocess.run([sys.executable, __file__, "--worker", route, str(n), out],
                          capture_output=True, text=True, env=env)
    if proc.returncode != 0:
        raise RuntimeError(f"{route} {n} failed:\n{proc.stderr[-3000:]}")
    res = json.loads(proc.stdout.strip().splitlines()[-1])
    for name in ("entropy", "labels", "states", "bound"):
        if os.path.exists(f"{out}.{name}.npy"):
            res[name] = np.load(f"{out}.{name}.npy")
    return res


def _picks(new: dict, exact_entropy: np.ndarray) -> tuple[int, int, int]:
    """(equal, accepted within bounds, wrong) over the new clustering's subgoals."""
    from snap_behav.cognition.subgoals import _pick_max

    labels, bound = new["labels"], new["bound"]
    eq = acc = bad = 0
    for s in new["states"]:
        members = np.flatnonzero(labels == labels[s])
        ref = _pick_max(exact_entropy[members], members)
        if ref == s:
            eq += 1
        elif exact_entropy[ref] - exact_entropy[s] <= bound[ref] + bound[s]:
            acc += 1
        else:
            bad += 1
    return eq, acc, bad


def _row(n, route, r, note=""):
    print(f"{n:8d} {route:>10} {r['k']:6d} {r['wall_s']:8.1f} {r['cpu_s']:8.1f} "
          f"{r['peak_mb']:8.0f}  {note} (load {os.getloadavg()[0]:.1f})", flush=True)


def main(argv: list[str] | None = None) -> None:
    """Run the sweep (``argv``: the command line's arguments, default ``sys.argv[1:]``)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="10000,40000,160000")
    ap.add_argument("--old-max", type=int, default=40000,
                    help="largest size to run the old path at (it grows ~cells^2.2)")
    ap.add_argument("--no-maps5", action="store_true", help="skip the 5-seed cold/warm rows")
    ap.add_argument("--maps5-max", type=int, default=10**9,
                    help="largest size (as asked for) to run the 5-seed cold/warm rows at")
    ap.add_argument("--worker", nargs=3, metavar=("ROUTE", "N", "OUT"), help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.worker:
        route, n, out = args.worker
        _worker(route, int(n), out)
        return
    print(f"cognitive map of rooms-and-doors grids, tau={TAU} m, seed={SEED}, one BLAS thread; "
          f"{os.cpu_count()} cores (shared: timings are of a loaded box, ratios of this run); "
          f"load average {os.getloadavg()[0]:.1f} at the start")
    print(f"{'cells':>8} {'route':>10} {'k':>6} {'wall s':>8} {'cpu s':>8} {'peak MB':>8}  notes")
    sweep = []
    with tempfile.TemporaryDirectory() as tmp:
        for n in (int(s) for s in args.sizes.split(",")):
            new = _run("new", n, os.path.join(tmp, f"new{n}"))
            cells = new["cells"]
            sweep.append((cells, new["cpu_s"], new["wall_s"]))
            ph = ", ".join(f"{k} {v:.1f}" for k, v in new.get("phases", {}).items())
            _row(cells, "new", new, f"max entropy bound {new['bound'].max():.1e} nats; "
                 f"CPU-s {ph}")
            if cells <= args.old_max:
                old = _run("old", n, os.path.join(tmp, f"old{n}"))
                err = np.abs(new["entropy"] - old["entropy"])
                within = bool((err <= new["bound"] + 1e-12).all())
                eq, acc, bad = _picks(new, old["entropy"])
                _row(cells, "old", old, f"new is {old['wall_s'] / new['wall_s']:.1f}x faster "
                     f"(wall), {old['cpu_s'] / new['cpu_s']:.1f}x (cpu), "
                     f"{old['peak_mb'] / new['peak_mb']:.1f}x less memory")
                print(f"{cells:8d} {'accuracy':>10} max |H_win - H_exact| {err.max():.1e} "
                      f"vs max bound {new['bound'].max():.1e}, all within own bound: {within}; "
                      f"picks equal {eq}, within bounds {acc}, wrong {bad}", flush=True)
            if not args.no_maps5 and n <= args.maps5_max:
                env = dict(os.environ, SNAP_BEHAV_CACHE=os.path.join(tmp, f"cache{n}"))
                cold = _run("maps5", n, os.path.join(tmp, f"cold{n}"), env)
                _row(cells, "5 maps cold", cold, "simulate's set-up, empty cache")
                warm = _run("maps5", n, os.path.join(tmp, f"warm{n}"), env)
                same = bool(np.array_equal(cold["states"], warm["states"]))
                speed = cold["wall_s"] / warm["wall_s"]
                _row(cells, "5 maps warm", warm, f"from the cache, {speed:.0f}x faster than "
                     f"cold; same subgoals: {same}")
    for (n1, t1, w1), (n2, t2, w2) in zip(sweep[:-1], sweep[1:], strict=True):
        print(f"fitted exponent of the new path's time (cells^p), {n1} -> {n2} cells: "
              f"CPU {math.log(t2 / t1) / math.log(n2 / n1):.2f}, "
              f"wall {math.log(w2 / w1) / math.log(n2 / n1):.2f}")


if __name__ == "__main__":
    main()
