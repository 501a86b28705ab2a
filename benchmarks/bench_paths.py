"""Benchmark: our A* and geodesic distance field against networkx on the same grid.

Grid: 300 x 300 cells, 25 % random obstacles (fixed seed), 8-connected without corner cutting,
the start and goal corners forced free. A* runs corner to corner (bottom-left to top-right);
the distance field is a single-source Dijkstra from the start corner to every cell. networkx
gets the same graph (built from our adjacency, its build timed apart and excluded from the
ratios) and runs ``astar_path`` (octile heuristic) and ``single_source_dijkstra_path_length``.
Both sides must agree on the path length and on every distance.

Run: ``python benchmarks/bench_paths.py [--size 300] [--repeat 3]``.
Targets (issue 2): distance field >= 10x networkx, A* >= 2x networkx (build excluded).
"""

from __future__ import annotations

import argparse
import math
import time

import networkx as nx
import numpy as np

from snap_behav.spatial.grid import GridMap, grid_adjacency
from snap_behav.spatial.paths import astar, cell_path_length, distance_field


def make_grid(size: int, density: float, seed: int) -> GridMap:
    rng = np.random.default_rng(seed)
    free = rng.random((size, size)) >= density
    free[0, 0] = free[-1, -1] = True
    return GridMap(free)


def best_of(fn, repeat: int) -> tuple[float, object]:
    times, out = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return min(times), out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", type=int, default=300)
    ap.add_argument("--density", type=float, default=0.25)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()

    grid = make_grid(args.size, args.density, args.seed)
    start, goal = (0, 0), (args.size - 1, args.size - 1)
    cells = grid.free_cells
    s_idx, g_idx = int(grid.state_index[start]), int(grid.state_index[goal])
    print(f"grid {args.size} x {args.size}, {args.density:.0%} obstacles (seed {args.seed}), "
          f"{grid.n_free} free cells")

    t_adj, adj = best_of(lambda: grid_adjacency(grid), args.repeat)
    t_build, graph = best_of(lambda: nx.from_scipy_sparse_array(adj), 1)
    print(f"graph: {adj.nnz // 2} undirected edges; our adjacency {t_adj * 1e3:.1f} ms, "
          f"networkx graph build {t_build * 1e3:.1f} ms (excluded from ratios)")

    # --- A*, corner to corner ---------------------------------------------------------------
    t_ours, path = best_of(lambda: astar(grid, start, goal), args.repeat)
    assert path is not None, "no corner-to-corner path on this seed"

    def octile(u: int, v: int) -> float:
        dy, dx = abs(cells[u, 0] - cells[v, 0]), abs(cells[u, 1] - cells[v, 1])
        return float(max(dx, dy) + (math.sqrt(2) - 1) * min(dx, dy))

    t_nx, nx_path = best_of(lambda: nx.astar_path(graph, s_idx, g_idx, heuristic=octile,
                                                  weight="weight"), args.repeat)
    ours_len = cell_path_length(grid, path)
    nx_len = sum(graph[u][v]["weight"] for u, v in zip(nx_path[:-1], nx_path[1:], strict=True))
    assert abs(ours_len - nx_len) < 1e-6, (ours_len, nx_len)
    print(f"A*      ours {t_ours * 1e3:8.1f} ms   networkx {t_nx * 1e3:8.1f} ms   "
          f"ratio {t_nx / t_ours:6.1f}x  (path {ours_len:.2f} m, target >= 2x)")

    # --- distance field from one source -----------------------------------------------------
    src = grid.cell_to_world(np.array(start))
    # cold: a fresh GridMap each time, so the field includes building our graph (nx's build is
    # excluded); warm: the graph cached on the grid (GridMap.adjacency), as repeated calls get
    t_cold, field = best_of(lambda: distance_field(GridMap(grid.free), [src]), args.repeat)
    _ = grid.adjacency
    t_warm, _ = best_of(lambda: distance_field(grid, [src]), args.repeat)
    t_nd, nd = best_of(lambda: nx.single_source_dijkstra_path_length(graph, s_idx), args.repeat)
    ours = field[grid.free]
    ref = np.full(grid.n_free, np.inf)
    ref[list(nd)] = list(nd.values())
    assert np.allclose(ours, ref, equal_nan=False), "distance fields differ"
    print(f"field   ours {t_cold * 1e3:8.1f} ms   networkx {t_nd * 1e3:8.1f} ms   "
          f"ratio {t_nd / t_cold:6.1f}x  (cold: our graph build included; target >= 10x)")
    print(f"field   ours {t_warm * 1e3:8.1f} ms   networkx {t_nd * 1e3:8.1f} ms   "
          f"ratio {t_nd / t_warm:6.1f}x  (warm: graph cached on the grid, like networkx's)")


if __name__ == "__main__":
    main()
