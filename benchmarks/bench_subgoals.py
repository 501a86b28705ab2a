"""Benchmark: SR-entropy subgoal discovery (SR + entropy + K-means++, gamma 0.95, k 16).

Open square grids of 2,500, 10,000 and 40,000 free cells. Two routes, each run in its own
subprocess (so its peak resident memory is its own):

- ``ours``: :func:`snap_behav.cognition.subgoals.discover_subgoals` on the large-layout route
  (spectral coordinates of M from a sparse shift-invert eigensolve, every row's entropy from
  block-banded Cholesky solves, float32 screen + float64 refinement of each cluster's best
  states);
- ``dense``: ``M = numpy.linalg.inv(I - gamma T)``, entropies of its rows, then the *same*
  spectral coordinates, K-means++ and argmax (shared code, timed inside the dense route too),
  so the two routes differ only in how M and its entropies are obtained. Skipped where the dense
  ``M`` and its inverse workspace would not fit in memory (40,000 cells: ~26 GB).

Prints problem size, wall time, CPU time of the work (process time: the fair measure on a shared
machine), peak RSS and the time ratios, and at every size where both ran
the accuracy: the largest entropy difference over all states and whether the subgoals are the
same. At 40,000 cells, ours is checked against exact float64 LU rows on a sample of states.

``--sweep`` (issue 18's size sweep): :func:`build_cognitive_map` end to end on rooms-and-doors
plans of 10,000, 40,000, 160,000 and 500,000 cells with ``simulate``'s k rule, the exact
method beside it at 10,000 and 40,000 cells (entropy bounds, subgoal picks), ``simulate``'s
5-map set-up cold and warm up to 160,000 cells, and the fitted exponents: the same run as
``benchmarks/bench_cogmap.py`` (where it is implemented) with these sizes.

Usage::

    python benchmarks/bench_subgoals.py [--sizes 2500,10000,40000] [--threads 1]
    python benchmarks/bench_subgoals.py --sweep [10000,40000,160000,500000]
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

GAMMA = 0.95
K = 16
SEED = 0
DIM = 32
#: The sizes of issue 18's sweep (``--sweep``).
SWEEP = "10000,40000,160000,500000"


def _grid(n_cells: int):
    from snap_behav.spatial.grid import GridMap

    side = int(round(math.sqrt(n_cells)))
    return GridMap(np.ones((side, side), dtype=bool), name=f"open{side}")


def _worker(route: str, n_cells: int, out: str, threads: int) -> None:
    from threadpoolctl import threadpool_limits

    from snap_behav.cognition import subgoals as sg
    from snap_behav.cognition.sr import SRSolver, sr_embedding, transition_matrix

    grid = _grid(n_cells)
    with threadpool_limits(threads):
        t0 = time.perf_counter()
        c0 = time.process_time()
        T = transition_matrix(grid)
        if route == "ours":
            res = sg.discover_subgoals(grid, K, gamma=GAMMA, seed=SEED, T=T, embedding_dim=DIM)
            entropy, states = res.entropy, res.states
            parts = {}
        else:
            t = time.perf_counter()
            M = np.linalg.inv(np.eye(grid.n_free) - GAMMA * T.toarray())
            t_inv = time.perf_counter() - t
            t = time.perf_counter()
            entropy = sg.sr_entropy(M)
            t_ent = time.perf_counter() - t
            del M
            t = time.perf_counter()
            coords, _ = sr_embedding(T, GAMMA, DIM)
            members = np.arange(grid.n_free)
            res = sg._cluster(grid, coords, members, entropy, K, "sr-entropy", SEED, 10)
            states = res.states
            parts = {"inv_s": t_inv, "entropy_s": t_ent, "shared_s": time.perf_counter() - t}
        wall = time.perf_counter() - t0
        cpu = time.process_time() - c0
        check = {"cpu_s": cpu}
        if route == "ours" and grid.n_free > 20000:  # no dense reference: exact rows on a sample
            rng = np.random.default_rng(SEED)
            sample = np.sort(rng.choice(grid.n_free, 128, replace=False))
            exact = sg.sr_entropy(SRSolver(T, GAMMA, method="lu").rows(sample))
            check["sample_max_abs_entropy_err"] = float(np.abs(exact - entropy[sample]).max())
    peak_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    np.save(out + ".entropy.npy", entropy)
    np.save(out + ".states.npy", np.asarray(states))
    print(json.dumps({"wall_s": wall, "peak_mb": peak_mb, **parts, **check}))


def _run(route: str, n_cells: int, tmp: str, threads: int) -> dict:
    out = os.path.join(tmp, f"{route}_{n_cells}")
    proc = subprocess.run([sys.executable, __file__, "--worker", route, str(n_cells), out,
                           "--threads", str(threads)], capture_output=True, text=True)
    if proc.returncode != 0:
        raise RuntimeError(f"{route} {n_cells} failed:\n{proc.stderr[-2000:]}")
    res = json.loads(proc.stdout.strip().splitlines()[-1])
    res["entropy"] = np.load(out + ".entropy.npy")
    res["states"] = np.load(out + ".states.npy")
    return res


def _dense_fits(n: int) -> bool:
    """M and inv's workspace (~3 n^2 doubles) within 60 % of physical memory."""
    phys = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    return 3 * 8 * n * n < 0.6 * phys


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="2500,10000,40000")
    ap.add_argument("--threads", type=int, default=1, help="BLAS threads for both routes")
    ap.add_argument("--sweep", nargs="?", const=SWEEP, default=None, metavar="SIZES",
                    help="issue 18's size sweep of build_cognitive_map on rooms-and-doors "
                         f"plans (benchmarks/bench_cogmap.py; default sizes {SWEEP})")
    ap.add_argument("--worker", nargs=3, metavar=("ROUTE", "N", "OUT"), help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.worker:
        route, n, out = args.worker
        _worker(route, int(n), out, args.threads)
        return
    if args.sweep:
        sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
        import bench_cogmap

        bench_cogmap.main(["--sizes", args.sweep, "--old-max", "40000", "--maps5-max", "160000"])
        return
    print(f"subgoal discovery, gamma={GAMMA}, k={K}, seed={SEED}, embedding dim={DIM}, "
          f"BLAS threads={args.threads}")
    print(f"{'cells':>7} {'route':>6} {'wall s':>8} {'cpu s':>8} {'peak MB':>8}  notes")
    with tempfile.TemporaryDirectory() as tmp:
        for n in (int(s) for s in args.sizes.split(",")):
            ours = _run("ours", n, tmp, args.threads)
            note = ""
            if "sample_max_abs_entropy_err" in ours:
                err = ours["sample_max_abs_entropy_err"]
                note = f"max |H - H_exact| on 128 sampled states {err:.2e}"
            print(f"{n:7d} {'ours':>6} {ours['wall_s']:8.2f} {ours['cpu_s']:8.2f} "
                  f"{ours['peak_mb']:8.0f}  {note}", flush=True)
            if not _dense_fits(n):
                print(f"{n:7d} {'dense':>6} {'-':>8} {'-':>8} {'-':>8}  skipped: dense M needs "
                      f"{3 * 8 * n * n / 1e9:.0f} GB")
                continue
            dense = _run("dense", n, tmp, args.threads)
            err = float(np.abs(dense["entropy"] - ours["entropy"]).max())
            same = bool(np.array_equal(np.sort(dense["states"]), np.sort(ours["states"])))
            print(f"{n:7d} {'dense':>6} {dense['wall_s']:8.2f} {dense['cpu_s']:8.2f} "
                  f"{dense['peak_mb']:8.0f}  "
                  f"inv {dense['inv_s']:.2f} s, entropy {dense['entropy_s']:.2f} s, "
                  f"shared {dense['shared_s']:.2f} s")
            print(f"{n:7d} {'ratio':>6} {dense['wall_s'] / ours['wall_s']:7.1f}x "
                  f"{dense['cpu_s'] / ours['cpu_s']:7.1f}x {'':>8}  max |H_ours - H_dense| = "
                  f"{err:.2e}, same subgoals: {same}", flush=True)


if __name__ == "__main__":
    main()
